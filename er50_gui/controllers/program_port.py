"""The window's side of the program engine: motions through the runner, I/O from the toggles.

:class:`RunnerPort` is :class:`programs.execution.MotionPort` on the window's
:class:`~er50_gui.controllers.motion_runner.MotionRunner`: every motion planned and
streamed in its worker (so STOP, the output, the 3D view and hold-to-run work as for
every motion), its end told at a later tick. :class:`WindowIO` gives the engine the
operator's input toggles and, with the ros output, the ``/io`` topics.
"""

from __future__ import annotations

import numpy as np

from er50_gui.controllers.motion_runner import MotionOutcome, MotionRunner, MotionStatus
from motion.stopping import StopKind

# programs.* is imported where it is used: it brings the planner (numba, SciPy), which the
# window loads at its first motion, not at start-up.


class RunnerPort:
    def __init__(self, runner: MotionRunner, plan_of=None):
        self.runner = runner
        self._plan_of = plan_of  # a computed value's PlanResult, for the 3D view

    def move(self, label, plan, lines, on_end, on_sample=None, senses=False) -> None:
        # on_sample: not called; the engine takes a motion's path events and a search's
        # touch at its polls. senses: the output's process reads the touch at every sample
        # and stops there (outputs.process_child), the engine takes it at its next poll.
        from programs.execution import EndStatus, MotionEnd

        ends = {MotionStatus.COMPLETED: EndStatus.COMPLETED,
                MotionStatus.STOPPED: EndStatus.STOPPED, MotionStatus.REJECTED: EndStatus.REJECTED}

        def finished(outcome: MotionOutcome) -> None:
            on_end(MotionEnd(ends.get(outcome.status, EndStatus.FAILED), outcome.message,
                             outcome.samples_done - 1, outcome.stop))

        if not self.runner.run_motion(label, plan, finished, senses=senses):
            on_end(MotionEnd(EndStatus.REJECTED, f"not started: {self.runner.log.status_line}"))

    def halt(self, kind: StopKind) -> None:
        if kind is StopKind.PAUSE:
            self.runner.stop("Pause pressed", stopped_as="paused", kind=kind)
        else:
            self.runner.stop(kind=kind)

    def stop_at_touch(self) -> None:
        self.runner.stop_at_touch()

    def samples_passed(self) -> int:
        return self.runner.samples_passed or 0

    def position(self) -> np.ndarray:
        return self.runner.q.copy()

    def compute(self, label, work, on_done) -> bool:
        return self.runner.run_task(label, work, on_done, plan_of=self._plan_of)


class WindowIO:
    """The program's I/O in the window: inputs from the operator's toggles (or, with the ros
    output, from their ``/io/NAME`` topics), outputs and the arc kept and published."""

    inputs_change = True  # the operator toggles them while the program waits

    def __init__(self, inputs: dict[str, int], ros=None):
        self.inputs, self.outputs, self.arc = inputs, {}, 0
        self._ros = ros  # programs.ros_io.RosIO with the ros output

    def set_output(self, name: str, value: int) -> None:
        self.outputs[name] = value
        if self._ros is not None:
            self._ros.set_output(name, value)

    def declare_output(self, name: str) -> None:
        if self._ros is not None:
            self._ros.declare_output(name)

    def set_arc(self, schedule: int) -> None:
        self.arc = schedule
        if self._ros is not None:
            self._ros.set_arc(schedule)

    def read_input(self, name: str) -> int | None:
        heard = None if self._ros is None else self._ros.read_input(name)
        return self.inputs.get(name) if heard is None else heard


def regain_settings(settings) -> dict:
    """The engine's regain speed and override from the window's settings now."""
    from programs import resume as pausing

    return {"regain_speed_mm_s": min(pausing.REGAIN_SPEED_MM_S, settings.tcp_speed_mm_s),
            "speed_override": settings.speed_percent / 100.0}
