"""A planned program executed: motions streamed on an output, events between them.

Events run between motions, at their place on the timeline: ``arc`` and
``set`` go to the program's I/O (:class:`RecordingIO` keeps them, with the
time; the ROS I/O also publishes them), ``wait`` waits, ``waitdi`` waits for
an input until its timeout, and a timeout stops the program at its line.
Without an output (``none``) nothing waits in real time: motions are checked
by the safety gate and the clock advances by their planned durations.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from programs.plan import Motion, ProgramPlan, TimedEvent
from programs.resolve import EventKind

# How often a waitdi looks at its input [s].
INPUT_POLL_S = 0.01


class RunStatus(enum.Enum):
    COMPLETED = "completed"
    STOPPED = "stopped"  # the operator stopped it (or declined a step)
    TIMED_OUT = "timed_out"  # a waitdi's input did not come
    REJECTED = "rejected"  # the safety gate or the collision check refused a motion
    FAILED = "failed"  # the output failed


@dataclass(frozen=True)
class RecordedEvent:
    t_s: float
    line: int
    kind: str
    name: str
    value: float


@dataclass(frozen=True)
class RunResult:
    status: RunStatus
    message: str
    line: int | None  # the line it stopped at (None when completed)
    events: tuple[RecordedEvent, ...]
    duration_s: float
    fraction: float  # share of the program's items done

    @property
    def ok(self) -> bool:
        return self.status is RunStatus.COMPLETED


@dataclass
class RecordingIO:
    """Digital I/O of ``none`` and ``sim``: inputs given (``--input``, the window's toggles),
    outputs and the arc kept as last set."""

    inputs: dict[str, int] = field(default_factory=dict)
    outputs: dict[str, int] = field(default_factory=dict)
    arc: int = 0

    def set_output(self, name: str, value: int) -> None:
        self.outputs[name] = value

    def set_arc(self, schedule: int) -> None:
        self.arc = schedule

    def read_input(self, name: str) -> int | None:
        return self.inputs.get(name)

    @property
    def inputs_change(self) -> bool:
        """Whether waiting can change an input (a fixed set of inputs cannot)."""
        return False


class VirtualClock:
    """Time for a run without an output: advances only by what the program does."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(seconds, 0.0)


def run_program(plan: ProgramPlan, model, output=None, io=None, *, clock=None, sleep=None,
                before: Callable[[object], bool] | None = None,
                on_line: Callable[[int], None] | None = None,
                stopped: Callable[[], bool] = lambda: False) -> RunResult:
    """Execute the plan's items in order; ``output`` None checks motions without moving.

    ``before(item)`` is asked before each item (the step mode; False stops);
    ``on_line(line)`` hears the current line; ``stopped()`` is polled between items
    and while waiting.
    """
    io = RecordingIO() if io is None else io
    virtual = None
    if output is None and clock is None:
        virtual = VirtualClock()
        clock, sleep = virtual, virtual.sleep
    clock = time.monotonic if clock is None else clock
    sleep = time.sleep if sleep is None else sleep
    t0 = clock()
    events: list[RecordedEvent] = []
    items = plan.items

    def result(status, message, line, done):
        return RunResult(status, message, line, tuple(events), clock() - t0,
                         done / max(len(items), 1))

    for done, item in enumerate(items):
        line = item.event.line if isinstance(item, TimedEvent) else int(item.lines[0])
        if stopped() or (before is not None and not before(item)):
            return result(RunStatus.STOPPED, f"Stopped before line {line}.", line, done)
        if on_line is not None:
            on_line(line)
        if isinstance(item, Motion):
            failure = _move(item, model, output, on_line, virtual)
            if failure is not None:
                status, message = failure
                return result(status, f"Line {line}: {message}", line, done)
            continue
        event = item.event
        t = clock() - t0
        if event.kind is EventKind.WAIT:
            if not _wait(event.duration_s, clock, sleep, stopped):
                return result(RunStatus.STOPPED, f"Stopped while waiting at line {line}.",
                              line, done)
        elif event.kind is EventKind.WAITDI:
            outcome = _wait_input(event, io, clock, sleep, stopped)
            if outcome is not None:
                status, message = outcome
                events.append(RecordedEvent(t, line, event.kind.value, event.name,
                                            event.value))
                return result(status, f"Line {line}: {message}", line, done)
        elif event.kind is EventKind.SET:
            io.set_output(event.name, event.value)
        elif event.kind is EventKind.ARC:
            io.set_arc(event.value)
        events.append(RecordedEvent(t, line, event.kind.value, event.name,
                                    event.duration_s if event.kind is EventKind.WAIT
                                    else event.value))
    return result(RunStatus.COMPLETED, f"Program completed in {clock() - t0:.2f} s.", None,
                  len(items))


def _move(item: Motion, model, output, on_line, virtual):
    trajectory = item.trajectory
    if output is None:
        from outputs.safety_gate import SafetyError, SafetyGate

        gate = SafetyGate(model)
        gate.start_at(trajectory.q[0], -1.0 / trajectory.rate_hz)
        try:
            gate.check_trajectory(trajectory.joint_names, trajectory.times, trajectory.q)
        except SafetyError as exc:
            return RunStatus.REJECTED, f"the safety gate refuses the motion: {exc}"
        if on_line is not None:
            for line in _changes(item.lines):
                on_line(line)
        virtual.sleep(trajectory.duration)
        return None
    lines = item.lines
    last = [int(lines[0])]

    def on_sample(k, t, q):
        if on_line is not None and int(lines[k]) != last[0]:
            last[0] = int(lines[k])
            on_line(last[0])

    streamed = output.stream(trajectory, on_sample=on_sample)
    if streamed.ok:
        return None
    status = {"stopped": RunStatus.STOPPED, "rejected": RunStatus.REJECTED}.get(
        streamed.status.value, RunStatus.FAILED)
    return status, streamed.message


def _changes(lines):
    previous = None
    for line in lines:
        if line != previous:
            previous = int(line)
            yield previous


def _wait(duration_s, clock, sleep, stopped) -> bool:
    end = clock() + duration_s
    while clock() < end - 1e-9:
        if stopped():
            return False
        sleep(min(INPUT_POLL_S * 10, end - clock()))
    return True


def _wait_input(event, io, clock, sleep, stopped):
    """None when the input came; else (status, message)."""
    start = clock()
    while True:
        if io.read_input(event.name) == event.value:
            return None
        if stopped():
            return RunStatus.STOPPED, f"stopped while waiting for {event.name} = {event.value}"
        waited = clock() - start
        if event.timeout_s is not None and waited >= event.timeout_s - 1e-9:
            return RunStatus.TIMED_OUT, (f"waitdi {event.name} = {event.value} timed out after "
                                         f"{event.timeout_s:g} s (input {event.name} is "
                                         f"{io.read_input(event.name)})")
        if not io.inputs_change:
            if event.timeout_s is not None:
                sleep(event.timeout_s - waited)
                continue
            return RunStatus.TIMED_OUT, (f"waitdi {event.name} = {event.value} can never be "
                                         f"met: the input is {io.read_input(event.name)} and "
                                         "the inputs are fixed (--input NAME=VALUE)")
        sleep(INPUT_POLL_S)
