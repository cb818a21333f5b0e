"""The monitor's state from the operator's window: ``OperatorState.state_dict()`` and more.

A Tk ``after()`` tick (30 Hz, the publisher's rate) adds what the page
needs to the window's own state: the joints' ranges and speeds, the links
for the 3D view, the planned path and the TCP trace (bounded), the
program and its progress, the last log entries with their times. Sending
never waits (see :mod:`.channel`), so the window is never held up.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from monitor.launch import open_publisher
from monitor.readings import SeamOffsets
from monitor.snapshot import MAX_MESSAGES, StateSource, path_row, touch_rows

log = logging.getLogger(__name__)

TICK_MS = 33


class WindowSource:
    """``clock`` must be the operator log's (OperatorState's), to date its entries."""

    def __init__(self, state, publisher, clock=time.monotonic, wall=time.time):
        self.state = state
        self.source = StateSource(publisher, "window", clock=clock, wall=wall)
        self._log_to_wall_s = wall() - clock()  # fixed: a message keeps its time
        self._outcome: str | None = None  # how the last motion ended, until the next starts
        self._heard = None  # the output's SeamHeard being plotted (a new one each track on)
        self._seam = SeamOffsets()
        self._seam_taken = 0
        state.runner.motion_listeners.append(self._motion_finished)

    def _motion_finished(self, outcome) -> None:
        self._outcome = outcome.status.value

    def publish(self, force: bool = False) -> bool:
        if not force and not self.source.publisher.due():
            return False
        state, runner = self.state, self.state.runner
        shown = state.state_dict()
        activity = shown["activity"]
        if activity != "idle":
            self._outcome = None
        elif state.path.state.value == "paused":
            activity = "paused"
        elif self._outcome == "stopped":
            activity = "stopped"
        elif self._outcome in ("rejected", "failed"):
            activity = "error"
        message = {**shown, **self.source.activity(activity),
                   "program": self._program(shown), "touches": touch_rows(state.program.events)}
        if runner.model is not None:
            message.update(self.source.kinematics(runner.model, runner.q))
        message.update(self._seam_offsets())
        self._messages()
        return self.source.publish(message, geometry_key=(id(runner.planned_path),
                                                          state.path.revision),
                                   path_m=runner.planned_path,
                                   trace_m=runner.trace if runner.trace else None, force=force)

    def _seam_offsets(self) -> dict:
        """The page's seam offset plot: the readings the output's process sent back
        (``ProcessOutput.seam_heard``) since the last state, into one SeamOffsets a tracking
        (the CLI's page has the same from the recorder's observer)."""
        seam_heard = getattr(self.state.runner.output, "seam_heard", None)
        heard = None if seam_heard is None else seam_heard()
        if heard is not self._heard:
            self._heard, self._seam, self._seam_taken = heard, SeamOffsets(), 0
        if heard is None:
            return {"seam_offsets": None}
        count = heard.count
        for stamp_ns, reading in heard.since(self._seam_taken)[:count - self._seam_taken]:
            self._seam.on_seam(reading, stamp_ns)
        self._seam_taken = count
        return self._seam.state()

    def _program(self, shown: dict) -> dict:
        program = shown["program"]
        if program["state"] != "idle":  # a weld program runs: its file and moving line
            progress = self.state.runner.progress
            return {"name": Path(program["file"]).name if program["file"] else None,
                    "line": f"line {program['line']}, {program['state']}, arc {program['arc']}",
                    "progress": None if progress is None else round(progress, 4)}
        path = shown["path"]
        label = shown["motion"] or (f"path {path['source']}" if path["source"] else None)
        line = ""
        if path["source"]:
            line = f"{path['waypoints']} waypoints, {path['state']}"
            if path["state"] != "idle" and self.state.runner.model is not None:
                runner = self.state.runner
                row = path_row(self.state.path.positions(), runner.model.fk(runner.q)[:3, 3])
                line = f"row {row} of {path['waypoints']}, {path['state']}"
        progress = path["progress"] if path["state"] != "idle" else self.state.runner.progress
        return {"name": label, "line": line,
                "progress": None if progress is None else round(progress, 4)}

    def _messages(self) -> None:
        """The log's last entries, times turned from the log's clock into wall time."""
        self.source.messages.clear()
        for entry in self.state.log.entries[-MAX_MESSAGES:]:
            self.source.say(entry.level.value, entry.text, entry.time_s + self._log_to_wall_s)


def attach(root, state, port: int) -> WindowSource:
    """Publish the window's state to the monitor on ``port`` from Tk's event loop."""
    source = WindowSource(state, open_publisher(port))

    def tick():
        try:
            source.publish()
        except Exception:  # noqa: BLE001 - the monitor must never stop the window
            log.warning("monitor: the state could not be published", exc_info=True)
        root.after(TICK_MS, tick)

    root.after(TICK_MS, tick)
    return source
