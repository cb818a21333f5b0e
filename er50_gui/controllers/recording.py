"""The window's Record toggle: every motion while it is on goes into one MCAP recording.

No tkinter here. :class:`RecordingController` makes a recording in
:attr:`folder` (by default :func:`recording.files.default_folder`, shown in the
window), named by the time it starts and the robot, and attaches it to the
output as the recorder (``output.observe``): the plan, the samples sent, what
the output reads back, each motion's outcome, the program's events
(:meth:`event`). Switching the output keeps the recording (the new output is
observed); switching the robot ends it (another robot, other joints). Turning
it off, or closing the window, finishes the file.
"""

from __future__ import annotations

import os
from pathlib import Path

from er50_gui.controllers.operator_log import Level
from errors import ControllerError


class RecordingController:
    def __init__(self, log, runner, folder: str | Path | None = None):
        from recording.files import default_folder

        self.log = log
        self.runner = runner
        self.folder = Path(folder) if folder is not None else default_folder()
        self.recorder = None
        self.last_path: str | None = None  # the file of the current or last recording
        self._motions = 0
        self.revision = 0
        runner.robot_listeners.append(self._robot_changed)
        runner.motion_listeners.append(self._motion_finished)
        runner.output_listeners.append(self._output_changed)

    @property
    def on(self) -> bool:
        return self.recorder is not None

    def set_folder(self, folder) -> bool:
        if self.on:
            self.log.say(Level.ERROR, "Turn Record off before choosing another folder.")
            return False
        self.folder = Path(folder)
        self.revision += 1
        return True

    def start(self) -> bool:
        """Start a recording in the folder (made if missing); False, said, if it cannot be."""
        if self.on:
            return True
        if not self.runner.model_or_refuse():
            return False
        from recording.files import recording_name
        from recording.recorder import Recorder

        model = self.runner.model
        try:
            os.makedirs(self.folder, exist_ok=True)
            recorder = Recorder(recording_name(self.folder, model.name), model.spec,
                                output=self.runner.output_name, label="window")
        except (ControllerError, OSError) as exc:
            text = str(exc) if isinstance(exc, ControllerError) else \
                f"{self.folder}: cannot be made ({exc.strerror or exc})"
            self.log.say(Level.ERROR, f"Not recording: {text}")
            self.revision += 1
            return False
        self.recorder, self.last_path, self._motions = recorder, recorder.path, 0
        self._observe(recorder)
        self.log.say(Level.INFO, f"Recording to {recorder.path}.")
        self.revision += 1
        return True

    def stop(self) -> str | None:
        """Finish the recording; its result in a sentence (None when none ran)."""
        recorder, self.recorder = self.recorder, None
        if recorder is None:
            return None
        self._observe(None)
        result = recorder.close("ended", f"Recording ended by the operator after "
                                         f"{self._motions} motions.", {"motions": self._motions})
        self.log.say(Level.INFO if result.status.value == "complete" else Level.WARNING,
                     result.message)
        self.revision += 1
        return result.message

    def event(self, level: str, text: str, kind: str, fields: dict) -> None:
        """A program event or message, into the recording when one runs."""
        if self.recorder is not None:
            self.recorder.on_event(level, text, kind, fields)

    # ------------------------------------------------------------ listeners
    def _observe(self, observer) -> None:
        """The current output tells ``observer`` (a recorder, or None for none) what it does."""
        if self.runner.output is not None:
            self.runner.output.observe(observer)

    def _output_changed(self, output) -> None:
        if self.recorder is not None and output is not None:
            output.observe(self.recorder)

    def _robot_changed(self, model) -> None:
        if self.recorder is not None:
            self.log.say(Level.INFO, "Another robot: the recording ends here (its joints are "
                         "another robot's).")
            self.stop()

    def _motion_finished(self, outcome) -> None:
        if self.recorder is None:
            return
        self._motions += 1
        level = "info" if outcome.status.value == "completed" else "error"
        self.recorder.on_event(level, outcome.message, "motion",
                               {"status": outcome.status.value, "label": outcome.label,
                                "samples": outcome.samples_done})
