"""A planned program run to its end from the calling thread: the CLI's ``run``.

The engine (:mod:`programs.execution`) is driven in a loop; its motions stream on
the output in this thread (:class:`OutputPort`), so a pause or a stop comes from
another thread or a signal's relay, through the :class:`RunControl` given. Without
an output (``none``) nothing waits in real time: motions are checked by the safety
gate and a virtual clock advances by their planned durations and by the waits. On an
output at pace ``fast`` (sim, none) the run's clock is the output's virtual one: its
motions stream as fast as computed and its waits pass at once, at the same run times.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from motion.contact_force import ContactParams
from motion.speed_cap import OperatingMode
from motion.stopping import StopKind
from outputs.interface import MotionOutput
from programs.execution import (
    EndStatus,
    MotionEnd,
    ProgramExecution,
    RecordedEvent,
    RecordedPause,
    RecordingIO,
    RunResult,
    RunStatus,
)
from programs.plan import ProgramPlan
from programs.resolve import EventKind
from programs.run_control import RunControl

__all__ = ["RecordedEvent", "RecordedPause", "RecordingIO", "RunResult", "RunStatus",
           "run_program"]

# How often the loop looks at a waitdi's input and at a held run's requests [s].
POLL_S = 0.01


class VirtualClock:
    """Time for a run without an output: advances only by what the program does."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(seconds, 0.0)


class OutputPort:
    """The engine's motions on an output, streamed in the calling thread (or, without an
    output, checked by the safety gate while the virtual clock advances)."""

    def __init__(self, model, output: MotionOutput | None, start_q, virtual=None,
                 on_sample: Callable[[int, np.ndarray], None] | None = None,
                 halted: Callable[[], bool] = lambda: False):
        self.model, self.output, self.virtual = model, output, virtual
        self.on_sample = on_sample  # (line, q) of every sample delivered
        self.halted = halted  # a pause or a stop asked (from another thread)
        self._q = np.array(start_q, dtype=float)
        self._passed = 0

    def move(self, label, plan, lines, on_end, on_sample=None, senses=False) -> None:
        # senses: the engine reads the touch at on_sample, in this thread, at every sample
        # Armed first: a pause or a stop asked from here on stops this stream, one asked
        # before is seen below (never a whole motion run with the request lost).
        token = None if self.output is None else self.output.prepare()
        result = plan()
        self._passed = 0
        if not result.ok:
            on_end(MotionEnd(EndStatus.REJECTED, result.message))
            return
        if self.halted():
            on_end(MotionEnd(EndStatus.STOPPED, "stopped before it moved"))
            return
        trajectory = result.trajectory
        if self.output is None:
            on_end(self._check(trajectory, on_sample))
            return

        def sample(k, t, q):
            self._passed = k + 1
            if self.on_sample is not None:
                self.on_sample(-1 if lines is None else int(lines[k]), q)
            if on_sample is not None:
                on_sample(k)  # after the delivery (and the trace's row) of sample k

        tracking = getattr(self.output, "tracking", None)
        if tracking is not None:  # a tracked motion on from the last: where the robot is held
            trajectory = tracking.continuing(trajectory)
        streamed = self.output.stream(trajectory, on_sample=sample, token=token)
        status = {"completed": EndStatus.COMPLETED, "stopped": EndStatus.STOPPED,
                  "rejected": EndStatus.REJECTED}.get(streamed.status.value, EndStatus.FAILED)
        rest = streamed.rest_index
        on_end(MotionEnd(status, streamed.message,
                         len(trajectory.q) - 1 if status is EndStatus.COMPLETED
                         else -1 if rest is None else rest, streamed.stop))

    def _check(self, trajectory, on_sample=None) -> MotionEnd:
        from outputs.safety_gate import SafetyError, SafetyGate

        gate = SafetyGate(self.model)
        gate.start_at(trajectory.q[0], -1.0 / trajectory.rate_hz)
        try:
            gate.check_trajectory(trajectory.joint_names, trajectory.times, trajectory.q)
        except SafetyError as exc:
            return MotionEnd(EndStatus.REJECTED, f"the safety gate refuses the motion: {exc}")
        start = self.virtual.now
        if on_sample is not None:  # the path's events at their samples' times
            for k, t in enumerate(trajectory.times):
                self.virtual.now = start + float(t)
                self._passed = k + 1
                on_sample(k)
        self.virtual.now = start + trajectory.duration
        self._q = np.array(trajectory.q[-1], dtype=float)
        self._passed = len(trajectory.q)
        return MotionEnd(EndStatus.COMPLETED, "checked", len(trajectory.q) - 1)

    def halt(self, kind: StopKind) -> None:
        if self.output is not None:
            self.output.stop(kind)

    def stop_at_touch(self) -> None:
        self.halt(StopKind.STOP)

    def samples_passed(self) -> int:
        return self._passed

    def position(self) -> np.ndarray:
        if self.output is None:
            return self._q
        last = self.output.status().last_q
        return self._q if last is None else np.array(last, dtype=float)

    def compute(self, label, work, on_done) -> bool:
        on_done(work())
        return True


def run_program(plan: ProgramPlan, model, output: MotionOutput | None = None, io=None, *,
                before: Callable[[object], bool] | None = None,
                control: RunControl | None = None, program=None, replan=None,
                on_sample: Callable[[int, object], None] | None = None,
                say: Callable[[str], None] = lambda text: None,
                on_event: Callable[[RecordedEvent, int], None] | None = None,
                mode: OperatingMode = OperatingMode.AUTO, touch=None,
                sensors=None) -> RunResult:
    """Execute the plan's items in order; ``output`` None checks motions without moving.

    ``before(item)`` is asked before each instruction (the step mode; False stops);
    ``on_sample(line, q)`` hears every sample the output delivered; ``control`` takes
    pause, resume and stop from other threads; ``replan(program, point, q, fine)`` plans the rest
    of ``program`` after a pause; ``say(text)`` hears the pause and the resume;
    ``on_event(event, started_ns)`` hears each event as it is kept (a recorder), with the
    wall clock [ns] when the run started (its ``t_s`` counts from there). ``mode``: every
    motion within its speed cap (T1). ``touch``: the searches' sensor (:mod:`programs.touch`).
    ``sensors``: the cell's seam sensors (name -> SensorConfig) for ``track on`` on an
    output that tracks (sim); the seam lost is a stop, as is the contact of a
    ``contact force=`` lost beyond its ``max_mm``.
    """
    # an output at pace fast streams on a virtual clock: the run's waits and times go on it
    virtual = VirtualClock() if output is None else getattr(output, "pace_clock", None)
    clock = time.monotonic if virtual is None else virtual
    control = RunControl() if control is None else control
    port = OutputPort(model, output, plan.start_q, virtual, on_sample, control.halted)
    started_ns = time.time_ns()
    tracking = tracking_events(output, sensors, control)
    engine = ProgramExecution(
        plan, model, port, RecordingIO() if io is None else io, clock=clock, program=program,
        replan=replan, control=control, say=say, mode=mode,
        tracking=tracking, on_motion=None if tracking is None else
        lambda item: expect_motion(output, item),
        seam=None if tracking is None else lambda: output.tracking,
        steps=0 if before is not None else None, fine=before is not None,
        on_event=None if on_event is None else (lambda event: on_event(event, started_ns)),
        touch=touch)
    unwatch = watch_collisions(output, control)
    try:
        return _loop(engine, virtual, before)
    finally:
        unwatch()
        if tracking is not None:  # a run's tracking and contact end with it
            if output.tracking is not None:
                output.track(None)
            if output.pressing is not None:
                output.press(None)


def watch_collisions(output, control):
    """The sim's collision detection (``output.on_collision``: the CLI's sim, the window's
    ProcessOutput, whose child waits for it) as the program's stop: ``control``'s, so the
    arc goes off before the stop's deceleration begins. Returns what ends the hook (the
    run's end). Shared by the CLI's loop and the window's run."""
    if output is None or not hasattr(output, "on_collision"):
        return lambda: None
    output.on_collision = lambda _collision: control.request_stop()

    def unwatch() -> None:
        output.on_collision = None
    return unwatch


def expect_motion(output, item) -> None:
    """A program motion goes to the output next: a MoveL's or MoveC's is tracked while
    tracking is on (its weave's centre and its tool said), nothing else. Shared by the
    CLI's port and the window's (whose output, a ProcessOutput, says it to its child)."""
    if output.tracking is not None and item.centre is not None and item.search is None:
        output.tracking.expect(item.trajectory, item.centre, item.tool)


def tracking_events(output, sensors, control):
    """The engine's ``tracking(event)`` for an output that corrects its samples online (sim:
    seam tracking, contact force), else None. What they lose (the seam, the contact) is
    the program's stop: the arc off, then the output's stop. Shared by the CLI and the
    window (er50_gui.controllers.program: on its ProcessOutput, tracking only)."""
    if output is None or not hasattr(output, "track") or not hasattr(output, "press"):
        return None

    def tracking(event) -> str | None:
        if event.kind is EventKind.CONTACT:
            if not event.value:
                output.press(None)
            else:
                spec = event.contact
                output.press(spec.force_n, spec.direction,
                             ContactParams(max_offset_m=spec.max_offset_m),
                             on_lost=lambda lost: control.request_stop())
        elif not event.value:
            output.track(None)
        elif sensors is None:
            return "seam tracking needs the cell's seam sensors (sensors=)"
        else:
            output.track(sensors[event.name], event.tracking,
                         on_lost=lambda step: control.request_stop())
        return None

    return tracking


def _loop(engine, virtual, before) -> RunResult:
    while True:
        engine.poll()
        if engine.ended:
            return engine.result
        if engine.awaiting_step:
            if before(engine.next_item):
                engine.step()
            else:
                engine.stop()
            continue
        wake = engine.wake_in()
        if virtual is not None and wake is not None:
            virtual.sleep(wake)  # a wait passes at once without an output
        else:
            time.sleep(POLL_S if wake is None else min(POLL_S, wake))
