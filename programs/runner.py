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
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from motion.speed_cap import OperatingMode
from motion.stopping import StopReport
from outputs.interface import MotionOutput
from programs.plan import Motion, ProgramPlan, TimedEvent, capped_motion
from programs.resolve import EventKind

# How often a waitdi looks at its input [s].
INPUT_POLL_S = 0.01


class RunStatus(enum.Enum):
    COMPLETED = "completed"
    STOPPED = "stopped"  # the operator stopped it (or declined a step)
    TIMED_OUT = "timed_out"  # a waitdi's input did not come
    REJECTED = "rejected"  # the safety gate or the collision check refused a motion
    FAILED = "failed"  # the output failed
    INFEASIBLE = "infeasible"  # after a pause: the path or the rest cannot be planned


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
    pauses: tuple = ()  # RecordedPause, in order
    stop: StopReport | None = None  # how the last motion came to rest, when it was stopped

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


@dataclass(frozen=True)
class RecordedPause:
    line: int | None  # the line it goes on from
    t_s: float  # when it paused, on the run's clock [s]
    held_s: float  # how long it held [s]
    regain_mm: float  # how far the resume brought the TCP back (0: it had not moved)
    stop: StopReport | None = None  # the deceleration to the hold (None: paused between items)


def run_program(plan: ProgramPlan, model, output: MotionOutput | None = None, io=None, *,
                clock=None, sleep=None,
                before: Callable[[object], bool] | None = None,
                on_line: Callable[[int], None] | None = None,
                control=None, program=None, replan=None,
                on_sample: Callable[[int, object], None] | None = None,
                say: Callable[[str], None] = lambda text: None,
                on_event: Callable[[RecordedEvent, int], None] | None = None,
                mode: OperatingMode = OperatingMode.AUTO) -> RunResult:
    """Execute the plan's items in order; ``output`` None checks motions without moving.

    ``before(item)`` is asked before each item (the step mode; False stops);
    ``on_line(line)`` hears the current line; ``on_sample(line, q)`` hears every sample
    the output delivered.
    ``control`` (:class:`programs.run_control.RunControl`): a pause stops the output at
    once and holds until resume or stop; resume regains the stop pose when the robot is
    no longer there (:mod:`programs.resume`), then ``replan(point, q)`` plans the rest of
    ``program`` from the pause's line (a ProgramPlan) and the run goes on with it;
    ``say(text)`` hears the pause and the resume; ``on_event(event, started_ns)`` hears
    each event as it is kept (a recorder), with the wall clock [ns] when the run started
    (its ``t_s`` counts from there). ``mode``: every motion within its speed cap (T1).
    """
    from programs import resume as pausing

    io = RecordingIO() if io is None else io
    virtual = None
    if output is None and clock is None:
        virtual = VirtualClock()
        clock, sleep = virtual, virtual.sleep
    clock = time.monotonic if clock is None else clock
    sleep = time.sleep if sleep is None else sleep
    t0 = clock()
    events: list[RecordedEvent] = _KeptEvents(on_event, time.time_ns())
    pauses: list[RecordedPause] = []
    items = list(plan.items)
    base, share = 0.0, 1.0  # of the program done before the current items, and their share
    q_now = plan.start_q
    halted = control.halted if control is not None else (lambda: False)

    def pausing_now() -> bool:
        return control is not None and control.pause_pending and not control.stop_requested
    if control is not None:
        control.output = output

    # The program's arc schedule (0 = off) and what the torch has now: a pause, a stop and
    # an early end switch it off at once (``halt_process``, from the thread that asks, while
    # the robot decelerates); the program's schedule is kept for the resume's strike.
    arc = {"schedule": 0, "on": 0, "restart_m": 0.0}
    arc_lock = threading.Lock()  # an arc event never strikes after a halt switched it off
    at_line: list = [None]  # the line being carried out, for the halt's event
    at_sample: list = [-1]  # the current motion's last sample delivered
    arc_off_at: list = [None]  # the sample a halt put the arc out at (None: it was off)

    def set_arc(schedule: int, line) -> None:
        """The runner's own arc switch (a halt, a resume, an end): on the timeline too."""
        io.set_arc(schedule)
        arc["on"] = schedule
        events.append(RecordedEvent(clock() - t0, line, EventKind.ARC.value, "arc", schedule))

    def halt_process() -> None:
        with arc_lock:
            if arc["on"]:
                arc_off_at[0] = at_sample[0]
                set_arc(0, at_line[0])

    if control is not None:
        control.on_halt = halt_process

    def result(status, message, line, done, stop=None):
        if status is not RunStatus.COMPLETED:
            halt_process()  # a run that ends early never leaves the torch burning
        return RunResult(status, message, line, tuple(events), clock() - t0,
                         base + share * done / max(len(items), 1), tuple(pauses), stop)

    def pause(point, done, stop):
        """Hold, then regain and replan: (new items, None) or (None, the RunResult)."""
        nonlocal q_now
        control.take_pause()
        schedule = arc["schedule"]
        halt_process()  # a held robot (and its regain) never welds (off already when asked)
        t_pause, held_from = clock() - t0, time.monotonic()
        held_q = q_now if output is None else output.status().last_q  # the last sent
        say(f"Paused at line {point.line}; holding position." if point.line is not None
            else "Paused after the last line; holding position.")
        while True:  # a pause during the regain holds again; its resume regains the same point
            resumed = control.wait_resume(time.sleep)  # real time, even on a virtual clock
            held_s = time.monotonic() - held_from
            if not resumed:
                pauses.append(RecordedPause(point.line, t_pause, held_s, 0.0, stop))
                return None, result(RunStatus.STOPPED, f"Stopped while paused at line "
                                    f"{point.line}.", point.line, done)
            # where the output holds now (a robot that lags the stream converges to it; the
            # next stream must start there); away from the stop pose only if something moved it
            q = held_q if output is None else output.status().last_q
            regain_mm = 0.0 if q is None else pausing.regain_distance_mm(model, q, point)
            say(f"Resuming: regaining {regain_mm:.1f} mm, then on from line {point.line}.")
            if q is None or not pausing.off_path(model, q, point):
                break
            back = pausing.regain_plan(model, q, point, pausing.REGAIN_SPEED_MM_S)
            if not back.ok:
                pauses.append(RecordedPause(point.line, t_pause, held_s, 0.0, stop))
                return None, result(RunStatus.INFEASIBLE, f"The path cannot be regained: "
                                    f"{back.message}", point.line, done)
            failure = _move(Motion(back.trajectory, np.full(len(back.trajectory), point.line),
                                   0.0), model, output, None, virtual, on_sample)
            if failure is None:
                q = back.trajectory.q[-1]
                break
            if not (failure[0] is RunStatus.STOPPED and pausing_now()):
                pauses.append(RecordedPause(point.line, t_pause, held_s, 0.0, stop))
                return None, result(failure[0], f"Regaining the path: {failure[1]}",
                                    point.line, done)
            control.take_pause()
            say(f"Paused while regaining line {point.line}; holding position.")
        pauses.append(RecordedPause(point.line, t_pause, held_s,
                                    regain_mm if pausing.off_path(model, held_q, point)
                                    or regain_mm > 0.0 else 0.0, stop))
        if point.line is None:
            return [], None
        rest = replan(point, q)
        if not rest.ok:
            return None, result(RunStatus.INFEASIBLE, f"The rest of the program from line "
                                f"{point.line}: {rest.message}", rest.line, done)
        q_now = q
        rest_items = list(rest.items)
        if schedule and not (rest_items and isinstance(rest_items[0], TimedEvent)
                             and rest_items[0].event.kind is EventKind.ARC):
            # back on the seam, inside a welded segment: strike again before moving on
            with arc_lock:
                set_arc(schedule, point.line)
        return rest_items, None

    done = 0
    while done < len(items):
        item = items[done]
        if isinstance(item, Motion):
            item = capped_motion(model, item, mode)
        line = item.event.line if isinstance(item, TimedEvent) else int(item.lines[0])
        point = None
        if control is not None and control.pause_pending:
            point = pausing.paused_before(model, line, q_now)
        elif (control is not None and control.stop_requested) or (
                before is not None and not before(item)):
            return result(RunStatus.STOPPED, f"Stopped before line {line}.", line, done)
        at_line[0] = line
        stopped = None  # how a motion came to rest for the pause
        if point is None:
            if on_line is not None:
                on_line(line)
            if isinstance(item, TimedEvent) and item.event.kind is EventKind.ARC:
                with arc_lock:  # a halt asked since the loop's check takes this turn
                    if halted():
                        continue
                    _event(item, io, clock, sleep, halted, events, t0, pausing_now)
                    arc["schedule"] = arc["on"] = item.event.value
                    arc["restart_m"] = item.event.restart_m
                done += 1
                continue
            if isinstance(item, Motion):
                arc_off_at[0] = None
                failure = _move(item, model, output, on_line, virtual, on_sample, at_sample)
                if failure is None:
                    q_now = item.trajectory.q[-1]
                    done += 1
                    continue
                status, message, rest_index, stopped = failure
                if not (status is RunStatus.STOPPED and pausing_now()):
                    return result(status, f"Line {line}: {message}", line, done, stopped)
                point = pausing.paused_in_motion(
                    model, program, item, rest_index, output.status().last_q,
                    None if stopped is None else stopped.rest_path_time_s,
                    None if arc_off_at[0] is None else (arc_off_at[0], arc["restart_m"]))
            else:
                outcome = _event(item, io, clock, sleep, halted, events, t0, pausing_now)
                if outcome is None:
                    done += 1
                    continue
                status, message = outcome
                if not pausing_now():
                    return result(status, message.format(line=line), line, done)
                point = pausing.paused_before(model, line, q_now)
        base += share * done / max(len(items), 1)
        share = 1.0 - base
        rest, ended = pause(point, done, stopped)
        if ended is not None:
            return ended
        items, done = rest, 0
    return result(RunStatus.COMPLETED, f"Program completed in {clock() - t0:.2f} s.", None,
                  len(items))


class _KeptEvents(list):
    """The run's events; each one kept is told to ``on_event`` too (a recorder)."""

    def __init__(self, on_event, started_ns: int):
        super().__init__()
        self._on_event, self._started_ns = on_event, started_ns

    def append(self, event) -> None:
        super().append(event)
        if self._on_event is not None:
            self._on_event(event, self._started_ns)


def _event(item: TimedEvent, io, clock, sleep, halted, events, t0, pausing_now):
    """Carry out an event: None when done, else (status, message with ``{line}``)."""
    event = item.event
    line = event.line
    t = clock() - t0
    if event.kind is EventKind.WAIT:
        if not _wait(event.duration_s, clock, sleep, halted):
            return RunStatus.STOPPED, "Stopped while waiting at line {line}."
    elif event.kind is EventKind.WAITDI:
        outcome = _wait_input(event, io, clock, sleep, halted)
        if outcome is not None:
            status, message = outcome
            if not (status is RunStatus.STOPPED and pausing_now()):  # a pause waits again
                events.append(RecordedEvent(t, line, event.kind.value, event.name,
                                            event.value))
            return status, f"Line {{line}}: {message}"
    elif event.kind is EventKind.SET:
        io.set_output(event.name, event.value)
    elif event.kind is EventKind.ARC:
        io.set_arc(event.value)
    events.append(RecordedEvent(t, line, event.kind.value, event.name,
                                event.duration_s if event.kind is EventKind.WAIT
                                else event.value))
    return None


def _move(item: Motion, model, output, on_line, virtual, on_sample=None, at_sample=None):
    """None when the motion is done, else (status, message, the plan's sample at or before
    where the robot came to rest (-1 when none was sent), the StopReport or None).
    ``at_sample[0]`` follows the last sample delivered."""
    trajectory = item.trajectory
    if output is None:
        from outputs.safety_gate import SafetyError, SafetyGate

        gate = SafetyGate(model)
        gate.start_at(trajectory.q[0], -1.0 / trajectory.rate_hz)
        try:
            gate.check_trajectory(trajectory.joint_names, trajectory.times, trajectory.q)
        except SafetyError as exc:
            return RunStatus.REJECTED, f"the safety gate refuses the motion: {exc}", -1, None
        if on_line is not None:
            for line in _changes(item.lines):
                on_line(line)
        virtual.sleep(trajectory.duration)
        return None
    lines = item.lines
    last = [int(lines[0])]

    def sample(k, t, q):
        if at_sample is not None:
            at_sample[0] = k
        if on_line is not None and int(lines[k]) != last[0]:
            last[0] = int(lines[k])
            on_line(last[0])
        if on_sample is not None:
            on_sample(int(lines[k]), q)

    streamed = output.stream(trajectory, on_sample=sample)
    if streamed.ok:
        return None
    status = {"stopped": RunStatus.STOPPED, "rejected": RunStatus.REJECTED}.get(
        streamed.status.value, RunStatus.FAILED)
    rest = streamed.rest_index
    return status, streamed.message, -1 if rest is None else rest, streamed.stop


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
