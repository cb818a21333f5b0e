"""One engine that executes a planned program, for the CLI and the window alike.

:class:`ProgramExecution` is a state machine that never blocks: :meth:`~ProgramExecution.poll`
takes what happened (a motion ended, a wait's time came, the operator asked to
pause, resume, step or stop) and starts what comes next. Motions and the work that
needs a worker (planning the rest after a pause) go through a :class:`MotionPort`:
the CLI's streams in the calling thread and ends at once (:mod:`programs.runner`
drives the engine in a loop), the window's plans and streams in its worker and
ends at a later tick (:mod:`er50_gui.controllers.program`).

Requests come through a :class:`~programs.run_control.RunControl`, from any thread
or a signal's relay: a pause or a stop brings the motion to rest along its path at
once and puts the arc out at once (the deceleration runs with the torch off); the
engine takes the request at its next poll. What the engine owns, in one place:

- the arc: off at every hold (a pause, a step's boundary, a stop, a failure, an early
  end), struck again on resume inside a welded segment, from ``restart`` mm back along
  the seam (:mod:`programs.resume`);
- the pointer: the line that moves, inside a blended group too (:attr:`line`);
- the timeline of events (``arc``, ``set``, ``wait``, ``waitdi``), each at the time
  its line began, and every pause with its stop, its hold and its regain;
- the events on the path (triggers, stitch edges, blended schedule changes): each one
  when the port has delivered its sample (:mod:`programs.path_state` for a pause's);
- the searches (:mod:`programs.touch`): a search's motion is stopped at the wire's touch
  (a controlled stop, ``StopKind.STOP``), the touch kept, the program resolved again with
  its work objects shifted (:attr:`programs.resolve.Program.again`) and the rest planned
  from there, as after a pause; no touch within the search's distance ends the run;
- the result, a :class:`RunResult` with the sentence for the operator.
"""

from __future__ import annotations

import enum
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from errors import ControllerError, InputError
from motion.speed_cap import OperatingMode
from motion.stopping import StopKind, StopReport
from programs import path_state
from programs import resume as pausing
from programs.language.structure import listing_line, where
from programs.plan import Motion, ProgramPlan, TimedEvent, capped_motion
from programs.resolve import EventKind, Found
from programs.run_control import RunControl
from programs.touch import oblique
from units import m_to_mm


class RunStatus(enum.Enum):
    COMPLETED = "completed"
    STOPPED = "stopped"  # the operator stopped it (or declined a step)
    TIMED_OUT = "timed_out"  # a waitdi's input did not come
    REJECTED = "rejected"  # the safety gate or the collision check refused a motion
    FAILED = "failed"  # the output failed
    INFEASIBLE = "infeasible"  # after a pause: the rest cannot be planned
    NOT_FOUND = "not_found"  # a search touched nothing within its distance


class ExecutionState(enum.Enum):
    RUNNING = "running"  # a motion moves, or the next item is about to start
    WAITING = "waiting"  # on a wait's time or a waitdi's input
    PAUSING = "pausing"  # a pause asked: the motion decelerates along its path
    PAUSED = "paused"  # holding (a pause, or a step's boundary); resume or stop
    REGAINING = "regaining"  # back to where it paused (the robot was moved, or overshot)
    REPLANNING = "replanning"  # the rest of the program planned from where it paused
    STOPPING = "stopping"  # a stop asked: the motion decelerates along its path
    ENDED = "ended"  # :attr:`ProgramExecution.result` says how


@dataclass(frozen=True)
class Pointer:
    """Where a run is: the instruction carried out (its index in the resolved program's
    steps, from 0) and its source (file and line), as pendants show it."""

    instruction: int | None  # None: no resolved program (a path replay), or nothing there
    source: str | None
    line: int | None


@dataclass(frozen=True)
class RecordedEvent:
    t_s: float  # when its line began, from the run's start [s]
    line: int
    kind: str
    name: str
    value: float
    path_mm: float | None = None  # on the path: from its move's start [mm]
    found_m: tuple[float, float, float] | None = None  # a search's touch: where, world [m]


@dataclass(frozen=True)
class RecordedPause:
    line: int | None  # the line it goes on from
    t_s: float  # when it paused, on the run's clock [s]
    held_s: float  # how long it held [s]
    regain_mm: float  # how far the resume brought the TCP back (0: it had not moved)
    stop: StopReport | None = None  # the deceleration to the hold (None: paused between items)


@dataclass(frozen=True)
class RunResult:
    status: RunStatus
    message: str
    line: int | None  # the line it stopped at (None when completed)
    events: tuple[RecordedEvent, ...]
    duration_s: float
    fraction: float  # share of the program's items done
    pauses: tuple[RecordedPause, ...] = ()
    stop: StopReport | None = None  # how the last motion came to rest, when it was stopped

    @property
    def ok(self) -> bool:
        return self.status is RunStatus.COMPLETED


class EndStatus(enum.Enum):
    COMPLETED = "completed"
    STOPPED = "stopped"  # brought to rest by a pause or a stop
    REJECTED = "rejected"  # refused before moving (the safety gate, the collision check)
    FAILED = "failed"


@dataclass(frozen=True)
class MotionEnd:
    """How a motion given to a :class:`MotionPort` ended."""

    status: EndStatus
    message: str
    rest_index: int = -1  # the plan's last sample passed where it came to rest (-1: none)
    stop: StopReport | None = None  # the deceleration, when it was stopped


class MotionPort(Protocol):
    """Where the engine's motions run: the CLI's output, the window's runner."""

    def move(self, label: str, plan: Callable[[], object], lines: np.ndarray | None,
             on_end: Callable[[MotionEnd], None], on_sample=None) -> None:
        """Plan (``plan()`` gives a PlanResult) and stream it; ``on_end`` once it ends
        (possibly before this returns). ``lines``: each sample's program line.
        ``on_sample(k)``, given only for a motion with events on its path: call it once
        the plan's sample k is delivered (a port that cannot leaves them to the engine's
        polls, which take them by :meth:`samples_passed`). ``senses``, given (True) only for a
        search: the output reads the wire's touch where it streams and stops at it (a port
        whose output streams elsewhere, in a process of its own); the engine still reads
        the touch by its sensor at ``on_sample`` or its polls."""

    def halt(self, kind: StopKind) -> None:
        """Bring the motion to rest along its path (thread-safe; nothing moving: nothing)."""

    def stop_at_touch(self) -> None:
        """A search's own stop at the wire's touch: as ``halt(StopKind.STOP)``, but no
        operator's stop (the program goes on from the touch; the operator hears why)."""

    def samples_passed(self) -> int:
        """The running motion's plan samples delivered so far."""

    def position(self) -> np.ndarray:
        """The joints [rad] the robot holds, or was last sent."""

    def compute(self, label: str, work: Callable[[], object],
                on_done: Callable[[object], None]) -> bool:
        """``on_done(work())``, in a worker where there is one; False: it cannot start."""


@dataclass
class RecordingIO:
    """Digital I/O of ``none`` and ``sim``: inputs given (``--input``, the window's toggles),
    outputs and the arc kept as last set."""

    inputs: dict[str, int] = field(default_factory=dict)
    outputs: dict[str, int] = field(default_factory=dict)
    arc: int = 0
    inputs_change: bool = False  # whether waiting can change an input (the window's toggles)

    def set_output(self, name: str, value: int) -> None:
        self.outputs[name] = value

    def declare_output(self, name: str) -> None:
        """An output set on the path soon: nothing to prepare here."""

    def set_arc(self, schedule: int) -> None:
        self.arc = schedule

    def read_input(self, name: str) -> int | None:
        return self.inputs.get(name)


Replan = Callable[[object, pausing.PausePoint, np.ndarray, bool], ProgramPlan]


@dataclass
class Labels:
    """What the operator hears the engine's motions called: a program's lines, or a path
    replay's waypoints (whose plan's "lines" are the waypoints the samples head for)."""

    move: str = "program line {line}"  # a motion's label, of the line it starts on
    regain: str = "regain program"
    point: str = "line"  # "Paused at line 3"


PROGRAM_LABELS = Labels()
# the events that arm an output's online correction, as the operator reads them
_CORRECTIONS = {EventKind.TRACK: "seam tracking", EventKind.CONTACT: "contact force"}


class ProgramExecution:
    """Executes ``plan``'s items in order on ``port``; see the module's docstring.

    ``program``: the resolved program the plan came from (a pause's rest is planned from
    it); ``replan(program, point, q, fine)`` plans the rest of ``program`` (the one in force:
    :meth:`use_program` replaces it) from a pause point (in the port's
    worker); ``clock()`` the run's time [s]; ``say(text)`` hears what the operator should
    (a pause, a resume); ``on_event(event)`` each event as it is kept; ``tracking(event)``
    arms (a ``track on`` or a ``contact force=`` event) or disarms (``track off``,
    ``contact off``) the output's online correction, seam tracking or contact force,
    returning None or why it cannot (default: refused, nothing is corrected);
    ``on_motion(item)`` hears each program motion just before it goes to the port
    (tracking refers to its centre, the path a weave is about); ``seam()`` the output's
    seam tracking now (``output.tracking``; None: none): a pause in a tracked motion keeps
    its state (``paused()``) and the resume goes on from it after the regain
    (``resume(state, correction, s_m, nominal_pose, q)``, :mod:`programs.resume`).
    ``mode``: every motion
    within its speed cap (T1; the window sets it anew while nothing moves).
    ``steps``: run that many instructions, then hold at the next one's boundary (None:
    run on; 0: hold before the first); :meth:`step` runs one more. ``fine``: the plan's
    moves are fine already (a step may take them as they are). ``touch``: the
    output's touch sensor (:mod:`programs.touch`) for a program with searches.
    """

    def __init__(self, plan: ProgramPlan, model, port: MotionPort, io, *, clock,
                 program=None, replan: Replan | None = None, control: RunControl | None = None,
                 say: Callable[[str], None] = lambda text: None,
                 on_event: Callable[[RecordedEvent], None] | None = None,
                 mode: OperatingMode = OperatingMode.AUTO, steps: int | None = None,
                 fine: bool = False, regain_speed_mm_s: float = pausing.REGAIN_SPEED_MM_S,
                 speed_override: float = 1.0, labels: Labels = PROGRAM_LABELS,
                 touch=None,
                 tracking: Callable[[object], str | None] | None = None,
                 on_motion: Callable[[Motion], None] | None = None,
                 seam: Callable[[], object | None] | None = None):
        self.model, self.port, self.io, self.clock = model, port, io, clock
        self.program, self.replan, self.mode = program, replan, mode
        self.control = RunControl() if control is None else control
        self.control.halt_motion, self.control.on_halt = port.halt, self._put_out_arc
        self.say, self.on_event = say, on_event
        self.regain_speed_mm_s, self.speed_override = regain_speed_mm_s, speed_override
        self.labels = labels
        # track on/off, contact/contact off (Events): arm the output's correction, or say
        # why it cannot
        self._tracking = tracking or (lambda event: None if not event.value else
                                      f"{_CORRECTIONS[event.kind]} needs the sim output (run "
                                      "--output sim)")
        self.on_motion = on_motion
        self._seam = seam or (lambda: None)
        self.state = ExecutionState.RUNNING
        self.result: RunResult | None = None
        self.events: list[RecordedEvent] = []
        self.pauses: list[RecordedPause] = []
        self.t0 = clock()
        self._items = list(plan.items)
        self._index = 0
        self._fine = fine  # the items move fine: a step can take them as they are
        self._steps_left = steps  # None: run on
        self._base, self._share = 0.0, 1.0  # the program done before these items, their share
        self._q = plan.start_q  # where the last item left the robot
        self._moving: Motion | None = None  # the motion the port runs
        self._ended: MotionEnd | None = None  # its end, taken at the next poll
        self._busy = False  # inside poll: a motion's end said at once waits for the loop
        self._line: int | None = self._line_of(self._items[0]) if self._items else None
        self._wait_started = self._deadline = None  # of a wait or a waitdi
        self._point: pausing.PausePoint | None = None  # where the pause goes on from
        # (t_s, held from, the stop, whether between items, the share of the item done)
        self._pause = None
        self._resumed_q = None  # where the robot was when resume was asked
        self._step_hold = False  # the hold is a step's boundary, not an operator's pause
        self._must_replan = False  # the program was edited while held: its plan is stale
        # The program's arc schedule (0: off), its re-strike overlap [m], what the torch has
        # now, and the sample of the running motion a halt put it out at. A halt comes from
        # any thread: the lock keeps an arc event from striking after it put the arc out.
        self._schedule, self._restart_m, self._arc = 0, 0.0, 0
        self._arc_off_at: int | None = None
        self._arc_lock = threading.Lock()
        # The outputs as the program set them; the running motion's next path event and
        # those fired (with the value before each); what a resume restores (path_state).
        self._outputs: dict[str, int] = {}
        self._next_path, self._fired = 0, []
        self._restore: dict | None = None
        # Touch sensing: the sensor, the touches found ({name: Found}), the running search's
        # touch point (world [m], None until it touches).
        self.touch = touch
        self.touches: dict[str, Found] = {}
        self._touch_at = None

    # ------------------------------------------------------------ reading
    @property
    def line(self) -> int | None:
        """The line being carried out: inside a motion, the line of the sample delivered."""
        item, passed = self._moving, 0
        if item is not None:
            passed = self.port.samples_passed()
        if item is not None and passed:
            return int(item.lines[min(passed, len(item.lines)) - 1])
        return self._line

    @property
    def pointer(self) -> Pointer:
        """The moving line's instruction (inside a blended group too) and its source."""
        line, program = self.line, self.program
        if program is None or line is None:
            return Pointer(None, None if program is None else program.source, line)
        index = next((i for i, step in enumerate(program.steps)
                      if getattr(step, "line", None) == line), None)
        return Pointer(index, program.source, listing_line(program, line))

    @property
    def arc(self) -> int:
        """What the torch has now: a schedule, or 0 (off)."""
        return self._arc

    @property
    def ended(self) -> bool:
        return self.state is ExecutionState.ENDED

    @property
    def awaiting_step(self) -> bool:
        """Held at a step's boundary: ``step()`` runs the next instruction."""
        return self.state is ExecutionState.PAUSED and self._step_hold

    @property
    def next_item(self):
        return self._items[self._index] if self._index < len(self._items) else None

    def fraction(self) -> float:
        """0..1 of the plan done, a motion under way counted by its samples delivered."""
        if self.result is not None:
            return self.result.fraction
        done = float(self._index)
        if self._moving is not None:
            done += min(self.port.samples_passed() / max(len(self._moving.lines), 1), 1.0)
        elif self._pause is not None and self.state is ExecutionState.PAUSED:
            done += self._pause[4]
        return self._base + self._share * done / max(len(self._items), 1)

    def wake_in(self) -> float | None:
        """Seconds until the engine has something to do by itself (a wait's end); None when
        it waits on the port or the operator."""
        if self.state is ExecutionState.WAITING and self._deadline is not None:
            return max(self._deadline - self.clock(), 0.0)
        return None

    # ------------------------------------------------------------ requests
    def pause(self) -> None:
        self.control.request_pause()

    def resume(self) -> None:
        self._steps_left = None
        self.control.request_resume()

    def step(self) -> None:
        """Run one instruction, then hold at the next one's boundary."""
        self._steps_left = 1
        self.control.request_resume()

    def stop(self) -> None:
        self.control.request_stop()

    def use_program(self, program) -> None:
        """The program was edited while the run holds: the rest is planned from it."""
        if program is not self.program:
            self.program, self._must_replan = program, True

    # ------------------------------------------------------------ the engine
    def poll(self) -> None:
        """Take what happened and start what comes next; returns when it waits."""
        if self._busy or self.ended:
            return
        self._busy = True
        try:
            while not self.ended and self._turn():
                pass
        finally:
            self._busy = False

    def _turn(self) -> bool:
        """One step of the machine; False when it waits for something outside."""
        control, state = self.control, self.state
        if self._ended is not None:
            end, self._ended = self._ended, None
            self._motion_ended(end)
            return True
        if control.stop_requested and state not in (ExecutionState.STOPPING,
                                                    ExecutionState.REGAINING):
            return self._stop_now()
        if state is ExecutionState.RUNNING and self._moving is None:
            if control.pause_pending:
                self._hold(pausing.paused_before(self.model, self._next_line(), self._q))
                return True
            return self._next()
        if state is ExecutionState.RUNNING and control.pause_pending:
            self.state = ExecutionState.PAUSING  # the halt is on its way: the end follows
            return True
        if state is ExecutionState.RUNNING and self._moving is not None:
            self._path_sample(self.port.samples_passed() - 1)  # a port that does not call
            self._search_sample(self.port.samples_passed() - 1)
        if state is ExecutionState.WAITING:
            if control.pause_pending:
                self._wait_started = self._deadline = None
                self._hold(pausing.paused_before(self.model, self._line, self._q))
                return True
            return self._waited()
        if state is ExecutionState.PAUSED and control.take_resume():
            self._resume()
            return True
        return False

    def _next(self) -> bool:
        if self._index >= len(self._items):
            self._end(RunStatus.COMPLETED, f"Program completed in {self._elapsed():.2f} s.",
                      None)
            return True
        if self._steps_left == 0:
            self._hold(pausing.paused_before(self.model, self._next_line(), self._q),
                       step=True)
            return True
        item = self._items[self._index]
        self._line = self._line_of(item)
        if isinstance(item, Motion):
            if item.search is not None and self.touch is None:  # never a search run blind
                self._end(RunStatus.REJECTED, f"Line {self._where(self._line)}: search "
                          f"{item.search.name} needs an output that senses the touch; this "
                          "run has none (programs.touch).", self._line)
                return True
            self._start_motion(capped_motion(self.model, item, self.mode))
            return True
        event = item.event
        if event.kind in (EventKind.WAIT, EventKind.WAITDI):
            timeout = event.duration_s if event.kind is EventKind.WAIT else event.timeout_s
            now = self.clock()
            self._wait_started = now
            self._deadline = None if timeout is None else now + timeout
            self.state = ExecutionState.WAITING
            return True
        if event.kind is EventKind.SET:
            self.io.set_output(event.name, event.value)
            self._outputs[event.name] = event.value
            self._keep(event, event.value)
        elif event.kind in (EventKind.TRACK, EventKind.CONTACT):  # the following motions'
            refusal = self._tracking(event)  # online correction: seam tracking, contact force
            if refusal is not None:
                self._end(RunStatus.FAILED, f"{self._at(event.line)}: {refusal}", event.line)
                return True
            self._keep(event, event.value)
        else:  # arc: a halt asked since the turn began takes precedence
            with self._arc_lock:
                if self.control.halted():
                    return True
                self._schedule, self._restart_m = event.value, event.restart_m
                self._set_arc(event.value, event.line, record=False)
                self._keep(event, event.value)
        self._item_done()
        return True

    def _start_motion(self, item: Motion) -> None:
        from trajectory_planner import PlanResult, PlanStatus

        self._moving, self._arc_off_at = item, None
        self._next_path, self._fired = 0, []
        line, trajectory = self._line, item.trajectory
        for name in dict.fromkeys(e.event.name for e in item.events
                                  if e.event.kind is EventKind.SET):
            self.io.declare_output(name)  # a new topic's publisher ready before it moves

        def plan():
            return PlanResult(PlanStatus.OK, f"Line {self._where(line)}.", trajectory, 1.0,
                              None)

        self._touch_at = None
        if self.touch is not None:  # the output's check: the wire deep along a search only
            self.touch.searching(item.search is not None)
        hook = {"on_sample": self._path_sample} if item.events else \
            {"on_sample": self._search_sample, "senses": True} if item.search is not None \
            else {}
        if self.on_motion is not None:
            self.on_motion(item)
        self.port.move(self.labels.move.format(line=self._where(line)), plan, item.lines,
                       self._said_ended, **hook)

    def _path_sample(self, k: int) -> None:
        """The running motion's sample k is delivered: its path events up to it happen
        (none once a pause or a stop is asked: the process is off from the request)."""
        item = self._moving
        if item is None or self._next_path >= len(item.events):
            return
        with self._arc_lock:
            while self._next_path < len(item.events) and \
                    item.events[self._next_path].sample <= k and not self.control.halted():
                self._fire(item.events[self._next_path])
                self._next_path += 1

    def _search_sample(self, k: int, ended: Motion | None = None) -> None:
        """A search's sample k is delivered: the wire touching stops it there. ``ended``:
        the search whose motion has ended (its output stopped at the touch itself)."""
        item = self._moving if ended is None else ended
        if item is None or item.search is None or self._touch_at is not None \
                or self.touch is None or k < 0 or self.control.halted():
            return
        found = self.touch.touched(item, k)  # (the point, the contact's normal or None)
        if found is not None:
            self._touch_at = found
            if ended is None:
                self.port.stop_at_touch()  # along its path, within the joints' limits

    def _searched(self, item: Motion) -> None:
        """The search touched: kept, the program resolved again from it, the rest planned
        from where the robot came to rest (as after a pause, before the next line)."""
        spec, (found, real, found_face), self._touch_at = item.search, self._touch_at, None
        line = int(item.lines[-1])
        self._line = line
        seen = self.touch.nominal.point(item)  # (the nominal touch, its part, normal) or None
        if seen is None:
            self._end(RunStatus.FAILED, f"Line {self._where(line)}: search {spec.name} "
                      "touched, but the same search meets no weldable part of the planner's "
                      "model (the scene's nominal poses), which its shift is measured from.",
                      line)
            return
        nominal, part, normal, nominal_face = seen
        why = oblique(spec, normal, f"the taught {part}") or oblique(spec, real, "the part")
        if why is not None:  # not square: its touch would shift the part wrongly
            self._end(RunStatus.FAILED, f"Line {self._where(line)}: {why}; holding there "
                      "with the arc off.", line)
            return
        faces = {} if found_face is None else {"found_face": found_face,
                                                "nominal_face": nominal_face}
        self.touches[spec.name] = Found(found, nominal, part, normal, **faces)
        offset_mm = float(m_to_mm((found - nominal) @ spec.direction))
        self._append(RecordedEvent(self._elapsed(), line, "search", spec.name,
                                   round(offset_mm, 6), found_m=tuple(float(v) for v in found)))
        self.say(f"Search {spec.name} touched {offset_mm:+.3f} mm from the nominal part.")
        q = self._q = self.port.position()
        self._item_done()
        next_line = self._next_line()
        if next_line is None:
            return  # nothing after it: the next turn ends the run
        try:  # a shift its touches cannot give (programs.resolve) ends the run here
            self.program = self.program.again(self.touches)
        except InputError as exc:
            self._end(RunStatus.FAILED, f"{exc}; holding after search {spec.name} with the "
                      "arc off.", line)
            return
        self.touch.use_program(self.program)  # its collision model: the parts as found
        self._base += self._share * self._index / max(len(self._items), 1)
        self._share = 1.0 - self._base
        self._items, self._index = [], 0
        self.state = ExecutionState.REPLANNING
        self._point = point = pausing.paused_before(self.model, next_line, q)
        fine = self._steps_left is not None
        if not self.port.compute("planning the rest from the touch",
                                 lambda: self._planned_rest(point, q, fine),
                                 lambda plan: self._replanned(plan, q, fine)):
            self._end(RunStatus.FAILED, f"The rest from {self._at(next_line)} could not be "
                      "planned: the controller is busy.", next_line)

    def _fire(self, timed) -> None:
        event = timed.event
        path_mm = float(m_to_mm(timed.path_m))
        if event.kind is EventKind.ARC:
            before = self._schedule
            self._fired.append((timed, before))
            self._schedule, self._restart_m = event.value, event.restart_m
            if event.value != self._arc or event.value != before:
                self._set_arc(event.value, event.line, record=False)
                self._append(RecordedEvent(self._elapsed(), event.line, event.kind.value,
                                           event.name, event.value, path_mm))
            return
        self._fired.append((timed, self._outputs.get(event.name, 0)))
        self.io.set_output(event.name, event.value)
        self._outputs[event.name] = event.value
        self._append(RecordedEvent(self._elapsed(), event.line, event.kind.value, event.name,
                                   event.value, path_mm))

    def _said_ended(self, end: MotionEnd) -> None:
        self._ended = end
        self.poll()  # inside poll (a port that ends at once): its loop takes it

    def _motion_ended(self, end: MotionEnd) -> None:
        item, self._moving = self._moving, None
        state = self.state
        if state is ExecutionState.REGAINING:
            self._regained(end)
            return
        line = int(item.lines[max(min(end.rest_index, len(item.lines) - 1), 0)])
        if item.search is not None and state is ExecutionState.RUNNING and \
                end.status in (EndStatus.COMPLETED, EndStatus.STOPPED):
            if self._touch_at is None:  # a port that ends it at a poll: the last reading
                self._search_sample(end.rest_index, ended=item)
            if self._touch_at is not None:
                self._searched(item)
                return
            if end.status is EndStatus.COMPLETED:
                self._q = item.trajectory.q[-1]
                self._end(RunStatus.NOT_FOUND, f"Line {self._where(line)}: search "
                          f"{item.search.name} touched nothing within "
                          f"{m_to_mm(item.search.distance_m):g} mm; holding there with the "
                          "arc off.", line)
                return
        if end.status is EndStatus.COMPLETED:
            self._q = item.trajectory.q[-1]
            self._line = line
            self._path_sample(len(item.lines) - 1)
            if self._next_path < len(item.events):  # halted at its end: kept for the resume
                self._restore = path_state.at_point(item, self._fired, float("inf"))
            self._item_done()
            if state is ExecutionState.STOPPING:
                self._end(RunStatus.STOPPED, f"Stopped after {self._at(line)}.",
                          line)
            elif state is ExecutionState.PAUSING or self.control.pause_pending:
                self._hold(pausing.paused_before(self.model, self._next_line(), self._q))
            return
        self._line = line
        if end.status is EndStatus.STOPPED and self.control.pause_pending \
                and not self.control.stop_requested:
            arc_off = None if self._arc_off_at is None else (self._arc_off_at, self._restart_m)
            point = pausing.paused_in_motion(
                self.model, self.program, item, end.rest_index, self.port.position(),
                None if end.stop is None else end.stop.rest_path_time_s, arc_off,
                self._tracked_at_rest())
            if item.path_m is not None:  # the path's events as the program has them there
                point, self._restore = path_state.resume_point(
                    item, point, end.rest_index, end.stop, arc_off, self._fired)
            self._hold(point, stop=end.stop, between=False,
                       share=(end.rest_index + 1) / max(len(item.lines), 1))
            return
        status = {EndStatus.STOPPED: RunStatus.STOPPED,
                  EndStatus.REJECTED: RunStatus.REJECTED}.get(end.status, RunStatus.FAILED)
        self._end(status, f"{self._at(line).capitalize()}: {end.message}", line,
                  end.stop)

    def _tracked_at_rest(self):
        """Seam tracking's state as the stream just stopped left it (None: not tracked, or
        not to be had: the output's child gone, the programmed path then)."""
        seam = self._seam()
        try:
            return None if seam is None else seam.paused()
        except ControllerError:
            return None

    def _waited(self) -> bool:
        event = self._items[self._index].event
        now, started = self.clock(), self._wait_started
        if event.kind is EventKind.WAIT:
            if now < self._deadline - 1e-9:
                return False
            self._keep(event, event.duration_s, started)
        elif self.io.read_input(event.name) == event.value:
            self._keep(event, event.value, started)
        elif self._deadline is not None and now >= self._deadline - 1e-9:
            self._keep(event, event.value, started)
            self._end(RunStatus.TIMED_OUT, f"Line {self._where(event.line)}: waitdi "
                      f"{event.name} = "
                      f"{event.value} timed out after {event.timeout_s:g} s (input "
                      f"{event.name} is {self.io.read_input(event.name)}).", event.line)
            return True
        elif self._deadline is None and not self.io.inputs_change:
            self._end(RunStatus.TIMED_OUT, f"Line {self._where(event.line)}: waitdi "
                      f"{event.name} = "
                      f"{event.value} can never be met: the input is "
                      f"{self.io.read_input(event.name)} and the inputs are fixed "
                      "(--input NAME=VALUE).", event.line)
            return True
        else:
            return False
        self._wait_started = self._deadline = None
        self.state = ExecutionState.RUNNING
        self._item_done()
        return True

    def _item_done(self) -> None:
        self._index += 1
        if self._steps_left:
            self._steps_left -= 1

    # ------------------------------------------------------------ holding, resuming
    def _hold(self, point: pausing.PausePoint, stop: StopReport | None = None,
              step: bool = False, between: bool = True, share: float = 0.0) -> None:
        """At rest: a pause (or a step's boundary) holds here until resume, step or stop."""
        self.control.take_pause()
        self._put_out_arc()  # a held robot never welds (off already since the request)
        self.state = ExecutionState.PAUSED
        self._point, self._step_hold = point, step
        self._pause = (self._elapsed(), self.clock(), stop, between, share)
        self._line = point.line
        if point.line is None:  # nothing was left: the program is done
            self._end(RunStatus.COMPLETED, f"Program completed in {self._elapsed():.2f} s.",
                      None)
        elif not step:
            self.say(f"Paused at {self._at(point.line)}; holding position.")

    def _resume(self) -> None:
        q = self._resumed_q = self.port.position()
        point = self._point = pausing.trusted_at_resume(self.model, q, self._point)
        if pausing.off_path(self.model, q, point):
            distance = pausing.regain_distance_mm(self.model, q, point)
            self.say(f"Resuming: regaining {distance:.1f} mm, then on from "
                     f"{self._at(point.line)}.{pausing.regain_notice(point)}")
            self.state = ExecutionState.REGAINING
            model, speed, override = self.model, self.regain_speed_mm_s, self.speed_override
            self._moving = None
            self.port.move(self.labels.regain,
                           lambda: pausing.regain_plan(model, q, point, speed, override),
                           None, self._said_ended)
            return
        if not self._step_hold:
            self.say(f"Resuming from {self._at(point.line)}.{pausing.regain_notice(point)}")
        self._go_on(q, regained_mm=0.0)

    def _regained(self, end: MotionEnd) -> None:
        if end.status is EndStatus.COMPLETED:
            q = self.port.position()
            self._go_on(q, regained_mm=pausing.regain_distance_mm(self.model,
                                                                  self._resumed_q,
                                                                  self._point))
            return
        self.state = ExecutionState.PAUSED
        if self.control.stop_requested:
            self._stop_now()
            return
        self.control.take_pause()  # a pause during the regain holds again
        self._put_out_arc()
        # held where the regain left it: only a move from there is the operator's
        self._point = pausing.held_by_regain(self.model, self.port.position(), self._point)
        self.say(f"The path was not regained ({end.message}); it stays paused at "
                 f"{self._at(self._point.line)}: Resume tries again.")

    def _go_on(self, q, regained_mm: float) -> None:
        """Back at the pause point: the same items when it held between them and nothing
        needs planning, else the rest planned from the point."""
        point, (t_s, held_from, stop, between, share) = self._point, self._pause
        seam = self._seam()
        if point.tracked is not None and seam is not None:
            # on the corrected path: tracking goes on from the pause's, and the rest is
            # planned from the programmed path there (the robot held off it, as tracked)
            try:
                tracked = point.tracked
                q = seam.resume(tracked.state, tracked.correction, tracked.s_m,
                                tracked.nominal_pose, q)
            except ControllerError as exc:  # the child gone, no joints for the path there
                self._end(RunStatus.FAILED, f"Seam tracking cannot go on from "
                          f"{self._at(point.line)}: {exc}", point.line)
                return
        if not self._step_hold:
            self.pauses.append(RecordedPause(point.line, t_s, self.clock() - held_from,
                                             regained_mm, stop))
        if between and regained_mm == 0.0 and not self._must_replan and (
                self._fine or self._steps_left is None):
            self.state = ExecutionState.RUNNING
            self._strike_again()
            return
        done = self._index + share
        self._base += self._share * done / max(len(self._items), 1)
        self._share = 1.0 - self._base
        self._items, self._index, self._must_replan = [], 0, False  # done: counted in the base
        self.state = ExecutionState.REPLANNING
        fine = self._steps_left is not None
        if not self.port.compute("planning the rest of the program",
                                 lambda: self._planned_rest(point, q, fine),
                                 lambda plan: self._replanned(plan, q, fine)):
            self._end(RunStatus.FAILED, f"The rest from {self._at(point.line)} "
                      "could not be planned: the controller is busy.", point.line)

    def _planned_rest(self, point, q, fine: bool) -> ProgramPlan:
        """``replan``'s plan; an error of it (in the worker) ends the run as infeasible rather
        than never answering."""
        from programs.plan import ProgramStatus

        try:
            return self.replan(self.program, point, q, fine)
        except Exception as exc:  # a bug or a refusal: said, and the run ends held
            return ProgramPlan(ProgramStatus.INFEASIBLE, f"{exc.__class__.__name__}: {exc}",
                               point.line, (), 0.0, 0.0, q)

    def _replanned(self, plan: ProgramPlan, q, fine: bool) -> None:
        if self.ended:
            return
        if self.control.stop_requested:
            self._stop_now()
            return
        if not plan.ok:
            self._end(RunStatus.INFEASIBLE, f"The rest from "
                      f"{self._at(self._point.line)}: {plan.message}", plan.line)
            return
        self._items, self._index, self._q, self._fine = list(plan.items), 0, q, fine
        self.state = ExecutionState.RUNNING
        self._strike_again()
        self.poll()

    def _strike_again(self) -> None:
        """Back on the seam inside a welded segment: the arc again before moving on (the
        path events' outputs and arc first as the program has them at the point)."""
        self._restore_path_state()
        first = self.next_item
        if self._schedule and not (isinstance(first, TimedEvent)
                                   and first.event.kind is EventKind.ARC):
            with self._arc_lock:
                if not self.control.halted():
                    self._set_arc(self._schedule, self._line)

    # ------------------------------------------------------------ ending
    def _stop_now(self) -> bool:
        """A stop asked: the motion decelerates first; then the run ends."""
        if self._moving is not None:
            self.state = ExecutionState.STOPPING
            return False  # its end comes from the port
        state, line = self.state, self._line
        if state is ExecutionState.PAUSED:
            if not self._step_hold:
                t_s, held_from, stop = self._pause[:3]
                self.pauses.append(RecordedPause(line, t_s, self.clock() - held_from, 0.0,
                                                 stop))
                self._end(RunStatus.STOPPED,
                          f"Stopped while paused at {self._at(line)}.", line)
            else:
                self._end(RunStatus.STOPPED, f"Stopped before {self._at(line)}.", line)
        elif state is ExecutionState.WAITING:
            event = self._items[self._index].event
            text = (f"Line {self._where(line)}: stopped while waiting for {event.name} = "
                    f"{event.value}." if event.kind is EventKind.WAITDI else
                    f"Stopped while waiting at line {self._where(line)}.")
            self._end(RunStatus.STOPPED, text, line)
        else:
            self._end(RunStatus.STOPPED, f"Stopped before {self._at(line)}.", line)
        return True

    def _end(self, status: RunStatus, message: str, line, stop: StopReport | None = None):
        self._put_out_arc()  # a run that ends early never leaves the torch burning
        self.control.paused = self.control.pause_pending = False
        done = self._index / max(len(self._items), 1)
        self.result = RunResult(status, message, line, tuple(self.events), self._elapsed(),
                                self._base + self._share * done, tuple(self.pauses), stop)
        self.state = ExecutionState.ENDED

    # ------------------------------------------------------------ the arc and the timeline
    def _put_out_arc(self) -> None:
        """A pause, a stop or an end: the torch off at once (from any thread); the program's
        schedule stays for the resume's strike."""
        with self._arc_lock:
            if self._arc:
                if self._moving is not None:
                    self._arc_off_at = self.port.samples_passed() - 1
                self._set_arc(0, self._line)

    def _set_arc(self, schedule: int, line, record: bool = True) -> None:
        self.io.set_arc(schedule)
        self._arc = schedule
        if record:
            self._append(RecordedEvent(self._elapsed(), line, EventKind.ARC.value, "arc",
                                       schedule))

    def _restore_path_state(self) -> None:
        restore, self._restore = self._restore, None
        for (kind, name), (value, line) in (restore or {}).items():
            if kind is EventKind.ARC:
                self._schedule = value
            elif self._outputs.get(name) != value:
                self.io.set_output(name, value)
                self._outputs[name] = value
                self._append(RecordedEvent(self._elapsed(), line, kind.value, name, value))

    def _keep(self, event, value, started=None) -> None:
        t = self._elapsed() if started is None else started - self.t0
        self._append(RecordedEvent(t, event.line, event.kind.value, event.name, value))

    def _append(self, event: RecordedEvent) -> None:
        self.events.append(event)
        if self.on_event is not None:
            self.on_event(event)

    def _elapsed(self) -> float:
        return self.clock() - self.t0

    def _where(self, line) -> str:
        """A step's key as the operator reads it: its line, with its call stack when the
        program was unrolled (programs.language.structure)."""
        return where(self.program, line)

    def _at(self, line) -> str:
        return f"{self.labels.point} {self._where(line)}"

    def _next_line(self) -> int | None:
        item = self.next_item
        return None if item is None else self._line_of(item)

    @staticmethod
    def _line_of(item) -> int:
        return item.event.line if isinstance(item, TimedEvent) else int(item.lines[0])
