"""Weld programs in the window: open, check, run, step, pause, resume (regaining), stop, edit.

No tkinter here. The program is planned in the worker (the pre-check, from
where the robot is, with the collision check of the whole program against the
output's scene) and then executed item by item: each motion through the
runner (so Stop, the output and the 3D view work as for every motion), the
events between them here: ``set`` and ``arc`` are recorded with their time
(and published with the ros output), ``wait`` and ``waitdi`` wait in
:meth:`poll` (never in a Tk callback), the inputs being the operator's toggles
or, with the ros output, their ``/io/NAME`` topics. Pause stops the robot at once; the
operator may jog; Resume first regains the point where it stopped (a slow
MoveL), then plans the rest of the program again from that line, so the TCP
continues on the same line (on a MoveC, on the same circle: the rest of the
arc's samples give the new via point). Step runs one instruction, every move
fine. Edits (:mod:`.program_edits`) save the file atomically and check it again.
"""

from __future__ import annotations

import dataclasses
import enum
import re
import time
from pathlib import Path

import numpy as np

from er50_gui.controllers import program_edits
from er50_gui.controllers.active_frames import WORLD, ActiveFrames, frames_of_move
from er50_gui.controllers.motion_runner import MotionOutcome, MotionRunner, MotionStatus
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.settings import SettingsForm
from errors import ControllerError
from motion.stopping import StopKind
from programs import resume as pausing

_INPUT = re.compile(r"([A-Za-z_][A-Za-z0-9_.-]*)=([01])\Z")


class ProgramState(enum.Enum):
    IDLE = "idle"
    CHECKING = "checking"
    RUNNING = "running"
    WAITING = "waiting"  # on a wait or a waitdi
    PAUSED = "paused"
    REGAINING = "regaining"


@dataclasses.dataclass(frozen=True)
class ProgramEvent:
    t_s: float
    line: int
    kind: str
    name: str
    value: float


class ProgramController:
    def __init__(self, log: OperatorLog, runner: MotionRunner, settings: SettingsForm, *,
                 clock=time.monotonic, cell_file=None, poses_file=None):
        self.log, self.runner, self.settings = log, runner, settings
        self.on_event = None  # (level, text, kind, fields): a recording hears the events
        self._clock = clock
        self.cell_file = cell_file
        self.poses_file = poses_file
        self.path: Path | None = None
        self.listing: list[str] = []  # the file's lines as written
        # (listing before, line, what) of the edits since the file was opened: undo's
        self.edit_history: list[tuple[list[str], int, str]] = []
        self.program = None  # programs.resolve.Program, when the text is valid
        self.plan = None  # the last ProgramPlan
        self.check_message = ""
        self.state = ProgramState.IDLE
        self.current_line: int | None = None
        self.from_line: int | None = None
        self.inputs: dict[str, int] = {}
        self.outputs: dict[str, int] = {}
        self.arc = 0  # what the torch has now (0 = off)
        self._schedule = 0  # the program's arc as it last set it: struck again on resume
        self._restart_m = 0.0  # its re-strike overlap [m]
        self._arc_off_at: int | None = None  # the sample a pause put the arc out at
        self.events: list[ProgramEvent] = []
        self.revision = 0
        self._items: list = []
        self._index = 0
        self._t0 = 0.0
        self._steps_left: int | None = None  # None: run on; n: pause after n instructions
        self._deadline: float | None = None
        self._pausing = False
        self._moving = None  # the Motion being delivered: the pointer follows its samples
        self._frames_at = None  # ((program, line), ActiveFrames) last worked out
        self._paused_at: pausing.PausePoint | None = None  # where Resume goes on from
        self._ros = None  # programs.ros_io.RosIO, made when the ros output first needs it

    # ------------------------------------------------------------ file
    def open(self, path) -> bool:
        if not self.runner.idle_or_refuse("open a program") or not self._idle():
            return False
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            self.log.say(Level.ERROR, f"{path.name}: cannot be read ({exc}).")
            return False
        self.path, self.listing = path, text.splitlines()
        self.plan, self.current_line, self.events = None, None, []
        self.edit_history = []
        self.revision += 1
        if self._resolve():
            self.log.say(Level.INFO, f"{path.name}: {len(self.program.steps)} instructions; "
                         "Check plans it from where the robot is.")
        return self.program is not None

    def _resolve(self) -> bool:
        from programs.resolve import resolve
        from programs.syntax import parse_program

        self.program = None
        try:
            instructions = parse_program("\n".join(self.listing), str(self.path))
            self.program = resolve(instructions, str(self.path), self.runner.model,
                                   self.cell(), self.pose_store())
        except ControllerError as exc:
            self.check_message = str(exc)
            self.log.say(Level.ERROR, str(exc))
            line = getattr(exc, "line", None)
            if line is not None:
                self.current_line = line
            return False
        return True

    def robot_changed(self, model) -> str | None:
        """A program is checked for its robot: a new robot re-reads it, unchecked."""
        self.plan = None
        self.state = ProgramState.IDLE
        self.revision += 1
        if self.path is not None and model is not None:
            self._resolve()
        return None

    # ------------------------------------------------------------ check, run, step
    def check(self) -> bool:
        return self._plan_then("checking the program", lambda plan: None)

    def run(self) -> bool:
        self._steps_left = None
        return self._plan_then("checking the program", self._start)

    def step(self) -> bool:
        """One instruction (moves fine), from the current line when paused, else from the
        from-line or the top."""
        if self.state is ProgramState.PAUSED:
            self._steps_left = 1
            return self._resume_after_pause()
        self._steps_left = 1
        return self._plan_then("checking the program", self._start, fine=True)

    def _plan_then(self, what, then, fine=False, from_line=None, program=None) -> bool:
        if not self._idle() or not self.runner.idle_or_refuse(what):
            return False
        if self.program is None:
            self.log.say(Level.ERROR, "Open a valid program first.")
            return False
        settings = self.settings.settings("run")
        if settings is None:
            return False
        from programs.plan import plan_program

        model, q = self.runner.model, self.runner.q.copy()
        program = pausing.rest_of_program(self.program if program is None else program,
                                          fine=fine)
        start = self.from_line if from_line is None else from_line
        override = settings.speed_percent / 100.0

        output = self.runner.output
        try:  # what the output checks collisions against: the pre-check checks the same
            scene = None if output is None else output.scene
            urdf = None if output is None else output.urdf_path
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"Program check: the output cannot start ({exc}); "
                         "nothing runs.")
            return False

        def work():
            from programs.plan import with_collision_check

            plan = plan_program(model, program, q, speed_override=override, from_line=start)
            return with_collision_check(model, plan, scene, urdf)

        def done(plan):
            self.state = ProgramState.IDLE
            self._checked(plan)
            if plan.ok:
                then(plan)
            self.revision += 1

        self.state = ProgramState.CHECKING
        self.revision += 1
        return self.runner.run_task(what, work, done,
                                    plan_of=lambda plan: _timeline_plan(model, plan))

    def _checked(self, plan) -> None:
        self.plan = plan
        self.check_message = plan.message
        if not plan.ok:
            self.current_line = plan.line
            self.log.say(Level.WARNING, f"Program check: {plan.message} Nothing runs.")
        else:
            self.log.say(Level.INFO, f"Program check: {plan.message}")
        for text in plan.warnings:  # slowed zones: said at the check, before anything moves
            self.log.say(Level.WARNING, f"Program check: {text}")

    def _start(self, plan) -> None:
        if not self._connect_io():
            return
        self.events, self.outputs, self.arc, self._schedule = [], {}, 0, 0
        self._t0 = self._clock()
        self._begin(plan)

    def _begin(self, plan) -> None:
        from programs.plan import TimedEvent
        from programs.resolve import EventKind

        if not self._connect_io():
            return
        self._items, self._index = list(plan.items), 0
        self.state = ProgramState.RUNNING
        first = self._items[0] if self._items else None
        if self._schedule and not self.arc and not (
                isinstance(first, TimedEvent) and first.event.kind is EventKind.ARC):
            # resumed inside a welded segment: strike again before moving on
            self._set_arc(self._schedule, self.current_line)
        self._advance()

    def _advance(self) -> None:
        from programs.plan import Motion
        from programs.resolve import EventKind

        while self._index < len(self._items):
            if self._steps_left == 0:
                self._paused_at_boundary()
                return
            item = self._items[self._index]
            if isinstance(item, Motion):
                self.current_line = int(item.lines[0])
                self._move(item)
                return
            event = item.event
            self.current_line = event.line
            if event.kind in (EventKind.WAIT, EventKind.WAITDI):
                timeout = event.duration_s if event.kind is EventKind.WAIT else event.timeout_s
                self._deadline = None if timeout is None else self._clock() + timeout
                self.state = ProgramState.WAITING
                self.revision += 1
                self.poll()
                return
            if event.kind is EventKind.SET:
                self.outputs[event.name] = event.value
                if self._ros_io() is not None:
                    self._ros_io().set_output(event.name, event.value)
                self._record(event)
            else:
                self._schedule, self._restart_m = event.value, event.restart_m
                self._set_arc(event.value, event.line)
            self._done_item()
        self._finish("Program completed.", Level.INFO)

    def _done_item(self) -> None:
        self._index += 1
        if self._steps_left is not None:
            self._steps_left -= 1

    def _set_arc(self, schedule: int, line) -> None:
        """The torch on (a schedule) or off (0): published, and kept on the timeline."""
        self.arc = schedule
        if self._ros_io() is not None:
            self._ros_io().set_arc(schedule)
        self._keep(ProgramEvent(self._clock() - self._t0, line, "arc", "arc", schedule))

    def _arc_off(self) -> None:
        """A pause, a stop or an early end: the torch goes out at once, while the robot
        decelerates; the program's schedule stays for the resume."""
        if self.arc:
            self._set_arc(0, self.current_line)

    def _record(self, event, value=None) -> None:
        self._keep(ProgramEvent(self._clock() - self._t0, event.line, event.kind.value,
                                event.name, event.value if value is None else value))

    def _keep(self, kept: ProgramEvent) -> None:
        self.events.append(kept)
        if self.on_event is not None:
            self.on_event("info", f"line {kept.line}: {kept.kind} {kept.name} {kept.value}",
                          "program", {"line": kept.line, "kind": kept.kind,
                                      "name": kept.name or kept.kind, "value": kept.value,
                                      "t_s": round(kept.t_s, 6)})

    def _move(self, item) -> None:
        from programs.plan import capped_motion
        from trajectory_planner import PlanResult, PlanStatus

        item = capped_motion(self.runner.model, item, self.runner.mode)  # lines kept aligned
        trajectory = item.trajectory

        def plan():
            return PlanResult(PlanStatus.OK, f"Line {self.current_line}.", trajectory, 1.0, None)

        def finished(outcome: MotionOutcome) -> None:
            self._moved(item, outcome)

        if not self.runner.run_motion(f"program line {self.current_line}", plan, finished):
            self._finish("The program could not start its motion.", Level.ERROR)
            return
        self._moving = item
        self.state = ProgramState.RUNNING
        self.revision += 1

    def _moved(self, item, outcome: MotionOutcome) -> None:
        self._moving = None
        if outcome.status is MotionStatus.COMPLETED:
            self._done_item()
            if self._pausing:  # pressed as the motion ended: pause before the next item
                self._pausing = False
                self._paused_at_boundary()
            elif self.state is ProgramState.RUNNING:
                self._advance()
            return
        if outcome.status is MotionStatus.STOPPED and self._pausing:
            arc_off = None if self._arc_off_at is None else (self._arc_off_at, self._restart_m)
            self._paused_at = pausing.paused_in_motion(self.runner.model, self.program, item,
                                                       outcome.samples_done - 1, self.runner.q,
                                                       arc_off=arc_off)
            self.current_line = self._paused_at.line
            self._pausing = False
            self.state = ProgramState.PAUSED
            self.log.say(Level.INFO, f"Paused at line {self.current_line}. You may jog; Resume "
                         "first brings the TCP back to where it stopped.")
            self.revision += 1
            return
        self._finish(f"Program stopped at line {self.current_line}: {outcome.message}",
                     Level.WARNING)

    def poll(self) -> None:
        """The pointer on the moving line; waits: a wait's time, a waitdi's input (or its
        timeout)."""
        self._follow_pointer()
        if self.state is not ProgramState.WAITING:
            return
        from programs.resolve import EventKind

        event = self._items[self._index].event
        now = self._clock()
        if event.kind is EventKind.WAITDI and self._input(event.name) == event.value:
            self._record(event)
        elif self._deadline is not None and now >= self._deadline:
            if event.kind is EventKind.WAITDI:
                self._record(event)
                self._finish(f"Line {event.line}: waitdi {event.name} = {event.value} timed out "
                             f"after {event.timeout_s:g} s; the program stops here.",
                             Level.WARNING)
                return
            self._record(event, event.duration_s)
        else:
            return
        self.state = ProgramState.RUNNING
        self._done_item()
        self._advance()

    def _follow_pointer(self) -> None:
        """The line of the sample being delivered: inside a blended group, the line that
        moves, not the group's first."""
        item, passed = self._moving, self.runner.samples_passed
        if item is None or not passed:
            return
        line = int(item.lines[min(passed, len(item.lines)) - 1])
        if line != self.current_line:
            self.current_line = line
            self.revision += 1

    def active_frames(self) -> ActiveFrames:
        """The tool and work object in force at the current line (its move's, or the last
        move's before it): what the TCP is shown and jogged in; the world without one."""
        if self.program is None or self.current_line is None:
            return WORLD
        key = (id(self.program), self.current_line)
        if self._frames_at is not None and self._frames_at[0] == key:
            return self._frames_at[1]
        moves = [s for s in self.program.steps if hasattr(s, "flange_from_tcp")
                 and s.line <= self.current_line]
        frames = WORLD
        if moves:
            move = moves[-1]
            try:
                wobj = np.eye(4) if move.wobj in (None, "world") else \
                    self.cell().wobjs[move.wobj]
            except (ControllerError, KeyError):
                wobj = None
            if wobj is not None:
                frames = frames_of_move(move, wobj)
        self._frames_at = (key, frames)
        return frames

    def state_dict(self) -> dict:
        """What the Program tab shows, as plain data (the window's state file)."""
        return {"file": None if self.path is None else str(self.path),
                "state": self.state.value, "line": self.current_line, "arc": self.arc,
                "outputs": dict(self.outputs), "inputs": dict(self.inputs),
                "events": len(self.events)}

    # ------------------------------------------------------------ pause, resume, stop
    def pause(self) -> bool:
        if self.state is ProgramState.WAITING:
            self._paused_at_boundary()
            return True
        if self.state is not ProgramState.RUNNING or not self.runner.busy:
            self.log.say(Level.ERROR, "Nothing to pause: no program is running.")
            return False
        self._pausing = True
        passed = self.runner.samples_passed
        self._arc_off_at = passed - 1 if self.arc and passed else None
        self.runner.stop("Pause pressed", stopped_as="paused", kind=StopKind.PAUSE)
        self._arc_off()
        return True

    def _paused_at_boundary(self) -> None:
        self._arc_off()
        self._paused_at = pausing.paused_before(self.runner.model, self._next_line(),
                                                self.runner.q)
        self.state = ProgramState.PAUSED
        self.current_line = self._paused_at.line
        self.revision += 1
        if self._paused_at.line is None:
            self._finish("Program completed.", Level.INFO)

    def _next_line(self) -> int | None:
        from programs.plan import Motion

        if self._index >= len(self._items):
            return None
        item = self._items[self._index]
        return int(item.lines[0]) if isinstance(item, Motion) else item.event.line

    def resume(self) -> bool:
        if self.state is not ProgramState.PAUSED:
            self.log.say(Level.ERROR, "Nothing to resume: pause a program first.")
            return False
        self._steps_left = None
        return self._resume_after_pause()

    def _resume_after_pause(self) -> bool:
        if pausing.off_path(self.runner.model, self.runner.q, self._paused_at):
            return self._regain()
        return self._replan_rest()

    def _regain(self) -> bool:
        settings = self.settings.settings("resumed")
        if settings is None:
            return False
        model, q, point = self.runner.model, self.runner.q.copy(), self._paused_at
        distance_mm = pausing.regain_distance_mm(model, q, point)
        speed = min(pausing.REGAIN_SPEED_MM_S, settings.tcp_speed_mm_s)

        def plan():
            return pausing.regain_plan(model, q, point, speed, settings.speed_percent / 100.0)

        def regained(outcome: MotionOutcome) -> None:
            self.state = ProgramState.PAUSED
            if outcome.status is MotionStatus.COMPLETED:
                self._replan_rest()
            else:
                self.log.say(Level.WARNING, "The program's path was not regained; it stays "
                             "paused. Resume tries again.")
            self.revision += 1

        self.log.say(Level.INFO, f"Regaining the program's path: back {distance_mm:.1f} mm at "
                     f"{speed:g} mm/s to where it paused.")
        if not self.runner.run_motion("regain program", plan, regained):
            return False
        self.state = ProgramState.REGAINING
        self.revision += 1
        return True

    def _replan_rest(self) -> bool:
        point = self._paused_at
        if point.line is None:
            self._finish("Program completed.", Level.INFO)
            return False
        self.state = ProgramState.IDLE
        return self._plan_then("planning the rest of the program", self._begin,
                               fine=self._steps_left is not None, from_line=point.line,
                               program=pausing.rest_of_program(self.program, point))

    def _ros_io(self):
        """With the ros output, the program's I/O on ROS topics (:mod:`programs.ros_io`)."""
        return self._ros if self.runner.output_name == "ros" else None

    def _connect_io(self) -> bool:
        """The ros output's I/O node, made before the first event of a run; False if it fails."""
        if self.runner.output_name != "ros" or self._ros is not None:
            return True
        from programs.ros_io import RosIO

        try:
            self._ros = RosIO()
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"The program's I/O cannot reach ROS ({exc}); "
                         "nothing runs.")
            return False
        return True

    def _input(self, name: str) -> int | None:
        """A digital input: from its ROS topic with the ros output, else the toggles."""
        ros = self._ros_io()
        heard = None if ros is None else ros.read_input(name)
        return self.inputs.get(name) if heard is None else heard

    def choose_line(self, line: int) -> None:
        """The operator picked a line of the listing (where Run from line, or an edit, acts)."""
        self.current_line = int(line)
        self.revision += 1

    def stop(self) -> None:
        """Stop (the quickest deceleration along the path, the arc off at once); a running,
        waiting or paused program ends."""
        self.runner.stop()
        self._arc_off()
        if self.state is not ProgramState.IDLE:
            self._finish(f"Program stopped at line {self.current_line}.", Level.INFO)
        self._pausing = False

    def _finish(self, message: str, level: Level) -> None:
        self._arc_off()  # an early end never leaves it burning (a completed run put it out)
        if self.on_event is not None and self.state is not ProgramState.IDLE:
            self.on_event(level.value if level is not Level.DETAIL else "info", message,
                          "program", {"name": "end", "line": self.current_line})
        self.state = ProgramState.IDLE
        self._items, self._index, self._steps_left, self._deadline = [], 0, None, None
        self._pausing = False
        self.log.say(level, message)
        self.revision += 1

    # ------------------------------------------------------------ inputs
    def set_input(self, name: str, value: int) -> bool:
        text = f"{name}={value}"
        match = _INPUT.match(text)
        if match is None:
            self.log.say(Level.ERROR, f"Input {text!r}: allowed NAME=0 or NAME=1.")
            return False
        self.inputs[match.group(1)] = int(match.group(2))
        self.revision += 1
        self.poll()
        return True

    # ------------------------------------------------------------ edits
    def touch_up(self):
        """The question whether the current line's point becomes the TCP pose now (its tool
        and work object): a Confirmation (``confirm()`` saves), None when refused."""
        return program_edits.touch_up(self)

    def undo_edit(self) -> bool:
        """The listing as it was before the last edit (touch-up, insert, delete), saved."""
        return program_edits.undo(self)

    def insert_point(self) -> bool:
        """A MoveL to the TCP pose now, after the current line (its tool and work object)."""
        return program_edits.insert_point(self)

    def delete_line(self) -> bool:
        return program_edits.delete_line(self)

    def edited(self, listing, line, what) -> None:
        """An edit was saved: take the new text, then read and check it again."""
        self.listing = listing
        self.current_line = min(line, len(listing)) if listing else None
        self.revision += 1
        self.log.say(Level.INFO, f"{what}; saved {self.path.name}.")
        if self._resolve():
            self.check()

    def move_at(self, line):
        return pausing.move_at(self.program, line)

    def cell(self):
        from programs.cell import load_cell

        return load_cell(self.cell_file)

    def pose_store(self):
        from programs.pose_store import POSES_FILE, PoseStore

        return PoseStore(self.poses_file or POSES_FILE)

    def editable(self) -> bool:
        """Edits wait until the program is stopped or paused."""
        return self._idle()

    def _idle(self) -> bool:
        if self.state not in (ProgramState.IDLE, ProgramState.PAUSED):
            self.log.say(Level.ERROR, f"The program is {self.state.value}: stop it first.")
            return False
        return True

    # ------------------------------------------------------------ view
    def summary(self) -> str:
        if self.path is None:
            return "No program loaded."
        inputs = " ".join(f"{k}={v}" for k, v in sorted(self.inputs.items())) or "none"
        return (f"{self.path.name}: {self.state.value}, line {self.current_line or '-'}; "
                f"arc {self.arc}; inputs {inputs}. {self.check_message}")


def _timeline_plan(model, plan):
    """The program's whole trajectory as a PlanResult, for the 3D view and the plots."""
    from trajectory_planner import PlanResult, PlanStatus

    trajectory, _ = plan.timeline(model)
    return PlanResult(PlanStatus.OK if plan.ok else PlanStatus.UNREACHABLE, plan.message,
                      trajectory, plan.fraction, None)
