"""Weld programs in the window: open, check, run, step, pause, resume (regaining), stop, edit.

No tkinter here. The program is planned in the worker (the pre-check, from
where the robot is, with the collision check of the whole program against the
output's scene) and then executed by the engine every run uses
(:mod:`programs.execution`, driven from :meth:`ProgramController.poll`): its motions
go through the runner (:mod:`.program_port`, so STOP, the output, hold-to-run and
the 3D view work as for every motion), its inputs are the operator's toggles or,
with the ros output, their ``/io/NAME`` topics. Pause brings the robot to rest along
its path with the arc out; the operator may jog; Resume regains where it paused and
goes on along the same line or circle. Step runs one instruction, every move fine.
Edits (:mod:`.program_edits`) save the file atomically and check it again.
Searches (touch sensing, :mod:`.program_touch`) run as on the CLI: on ``sim`` the robot
takes the program's torch first, each search stops at the wire's touch, the touches
shift the work objects and the rest is planned from the corrected frames; ``none``
refuses them with the CLI's sentence.
"""

from __future__ import annotations

import enum
import re
import time
from pathlib import Path

import numpy as np

from er50_gui.controllers import program_edits, program_touch
from er50_gui.controllers.active_frames import WORLD, ActiveFrames, frames_of_move
from er50_gui.controllers.motion_runner import MotionRunner
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.program_port import RunnerPort, WindowIO, regain_settings
from er50_gui.controllers.settings import SettingsForm
from errors import ControllerError
from programs.language.structure import listing_line  # light: no planner behind it

_INPUT = re.compile(r"([A-Za-z_][A-Za-z0-9_.-]*)=([01])\Z")


class ProgramState(enum.Enum):
    """The Program tab's state: the engine's (programs.execution.ExecutionState) while a run
    lasts, else idle or checking."""

    IDLE = "idle"
    CHECKING = "checking"
    RUNNING = "running"
    WAITING = "waiting"  # on a wait or a waitdi
    PAUSING = "pausing"
    PAUSED = "paused"
    REGAINING = "regaining"
    REPLANNING = "replanning"
    STOPPING = "stopping"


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
        self._run_program = None  # the program as started (--from-line: with its approach)
        self.plan = None  # the last ProgramPlan
        self.check_message = ""
        self.current_line: int | None = None  # the listing's line
        self._current_key: int | None = None  # the step's key (the line, unless unrolled)
        self.from_line: int | None = None
        self.inputs: dict[str, int] = {}  # the operator's toggles
        self.revision = 0
        self._engine = None  # programs.execution.ProgramExecution of the last run
        self._unwatch = lambda: None  # ends the run's collision hook on the output
        self._watching = None  # the run's RunControl while its hook is on the output
        runner.output_listeners.append(self._output_changed)
        self._io: WindowIO | None = None  # its I/O
        self._seen = None  # the engine's state at the last poll
        self._reported = False  # its end said to the operator
        self._checking = False  # a check (or the run's pre-check) plans in the worker
        self._steps: int | None = None  # a run's instructions before it holds (None: all)
        self._stops = 0  # STOPs pressed: a check under way when one is never run
        self._frames_at = None  # ((program, line), ActiveFrames) last worked out
        # (output name, programs.ros_io.RosIO or programs.ros2_io.Ros2IO), made when the ros or
        # ros2 output first needs it
        self._ros = None
        self._sensing = None  # program_touch.RunSensing of the last check or run
        self._edits = self._run_edits = 0  # edits saved; and when the run began
        self.run_id = 0  # counts the runs started (what belongs to a run is keyed by it)

    # ------------------------------------------------------------ file
    def open(self, path) -> bool:
        if not self.runner.idle_or_refuse("open a program") or not self._idle():
            return False
        from programs.syntax import read_program_text

        path = Path(path)
        try:  # a regular file within the size cap: a FIFO never blocks the window
            text = read_program_text(path)
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"{path.name}: cannot be read ({exc}).")
            return False
        self.path, self.listing = path, text.splitlines()
        self.plan, self.current_line, self._engine, self._io = None, None, None, None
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
            instructions = parse_program("\n".join(self.listing), str(self.path), self.inputs)
            self.program = resolve(instructions, str(self.path), self.runner.model,
                                   self.cell(), self.pose_store())
        except ControllerError as exc:
            self.check_message = str(exc)
            self.log.say(Level.ERROR, str(exc))
            line = getattr(exc, "line", None)
            if line is not None and getattr(exc, "source", str(self.path)) == str(self.path):
                self.current_line = line  # (an included file's line is not the listing's)
            return False
        refused = self._sensing_refused()
        if refused is not None:  # marked at once; Check and Run refuse it likewise
            self.log.say(Level.WARNING, refused)
        return True

    def _sensing_refused(self) -> str | None:
        """The CLI's sentence when the output cannot carry out the program's sensing (its
        searches, seam tracking, a contact force; the program marked at that line), or None."""
        refused = program_touch.refusal(self.program, self.runner.output_name)
        if refused is None:
            return None
        exc, line = refused
        self.check_message = str(exc)
        self.current_line = listing_line(self.program, line)
        self.revision += 1
        return str(exc)

    def close(self) -> None:
        """The touch sensing's model of the last check (its collision checker) closed."""
        if self._sensing is not None:
            self._sensing.close()
            self._sensing = None

    def robot_changed(self, model) -> str | None:
        """A program is checked for its robot: a new robot re-reads it, unchecked."""
        self.plan, self._engine = None, None  # a paused run ends with its robot (arc off)
        self._watch_collisions(None)
        self.close()
        self.revision += 1
        if self.path is not None and model is not None:
            self._resolve()
        return None

    # ------------------------------------------------------------ check, run, step
    def check(self) -> bool:
        return self._plan_then("checking the program", lambda plan: None)

    def run(self) -> bool:
        self._steps = None
        return self._plan_then("checking the program", self._start)

    def step(self) -> bool:
        """One instruction (moves fine), from the current line when paused, else from the
        from-line or the top."""
        if self.state is ProgramState.PAUSED:
            return self._continue_with(self._engine.step)
        self._steps = 1
        return self._plan_then("checking the program", self._start, fine=True)

    def _plan_then(self, what, then, fine=False) -> bool:
        if not self._idle() or not self.runner.idle_or_refuse(what):
            return False
        if self.program is None:
            self.log.say(Level.ERROR, "Open a valid program first.")
            return False
        settings = self.settings.settings("run")
        if settings is None:
            return False
        refused = self._sensing_refused()
        if refused is not None:
            self.log.say(Level.ERROR, f"{refused}; nothing runs.")
            return False
        try:
            torch = program_touch.torch_needed(self.program, self.cell(),
                                               self.runner.output_name, self.runner.tool)
        except ControllerError as exc:
            self.log.say(Level.ERROR, str(exc))
            return False
        if torch is not None:  # the sim's robot takes it, then the check goes on (no STOP)
            stops = self._stops
            return self.runner.carry_tool(torch, lambda: stops == self._stops and
                                          self._plan_then(what, then, fine))
        from programs import resume as pausing
        from programs.plan import plan_program
        from programs.touch import searches

        model, q = self.runner.model, self.runner.q.copy()
        try:  # the operator's line, as the steps are keyed (programs.language.structure)
            start = self.from_line if self.from_line is None or self.program.structure is None \
                else self.program.structure.key_for_line(self.from_line)
        except ControllerError as exc:
            self.log.say(Level.ERROR, str(exc))
            return False
        # from_line: led by an unwoven approach, run (and resumed) as it was planned
        self._run_program = pausing.starting_at(self.program, start)
        program = pausing.rest_of_program(self._run_program, fine=fine)
        stops = self._stops
        override = settings.speed_percent / 100.0

        output = self.runner.output
        try:  # what the output checks collisions against: the pre-check checks the same
            scene = None if output is None else output.scene
            urdf = None if output is None else output.urdf_path
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"Program check: the output cannot start ({exc}); "
                         "nothing runs.")
            return False

        sensing = None
        if searches(program):
            if self._sensing is not None:
                self._sensing.close()
            sensing = program_touch.RunSensing(model, output, self.runner.output_name,
                                               program, self.cell(), scene, urdf)
        self._sensing = sensing

        def work():
            from dataclasses import replace

            from programs.plan import ProgramStatus, with_collision_check

            plan = with_collision_check(model, plan_program(model, program, q,
                                                            speed_override=override),
                                        scene, urdf)
            unmet = None if sensing is None or not plan.ok else sensing.unmet(plan, program)
            if unmet is not None:  # as the CLI: a search toward nothing weldable never runs
                plan = replace(plan, status=ProgramStatus.INFEASIBLE, message=unmet[1],
                               line=unmet[0])
            return plan

        def done(plan):
            self._checking = False
            self._checked(plan)
            if plan.ok and stops == self._stops:
                then(plan)
            self.revision += 1

        self._checking = True
        self.revision += 1
        if not self.runner.run_task(what, work, done, plan_of=self._timeline_of):
            self._checking = False
            return False
        return True

    def _checked(self, plan) -> None:
        self.plan = plan
        self.check_message = plan.message
        if not plan.ok:
            self.current_line = listing_line(self.program, plan.line)
            self.log.say(Level.WARNING, f"Program check: {plan.message} Nothing runs.")
        else:
            self.log.say(Level.INFO, f"Program check: {plan.message}")
        for text in plan.warnings:  # slowed zones: said at the check, before anything moves
            self.log.say(Level.WARNING, f"Program check: {text}")

    def _start(self, plan) -> None:
        """Checked: the engine runs it (``steps`` instructions, then holds; None: all)."""
        from programs.execution import ProgramExecution
        from programs.run_control import RunControl

        if not self._connect_io():
            return
        settings = self.settings.settings("run")
        if settings is None:
            return
        self._io = WindowIO(self.inputs, self._ros_io())
        touch = None
        if self._sensing is not None:
            try:  # the output's collision model back to the nominal parts
                touch = self._sensing.sensor(self._io, self._run_program)
            except ControllerError as exc:
                self.log.say(Level.ERROR, f"Touch sensing cannot start ({exc}); nothing runs.")
                return
        self._run_edits = self._edits
        self.run_id += 1
        control = RunControl()
        self._watch_collisions(control)
        tracking, on_motion = program_touch.run_tracking(
            self.runner.output, self.runner.output_name, self.cell().sensors, control)
        self._engine = ProgramExecution(
            plan, self.runner.model, RunnerPort(self.runner, self._timeline_of), self._io,
            clock=self._clock, program=self._run_program, replan=self._replanner(settings),
            say=lambda text: self.log.say(Level.INFO, text), on_event=self._heard,
            mode=self.runner.mode, steps=self._steps, fine=self._steps is not None,
            touch=touch, control=control, tracking=tracking, on_motion=on_motion,
            seam=None if tracking is None else program_touch.run_seam(self.runner.output),
            **regain_settings(settings))
        self._reported = False
        self.poll()

    def _watch_collisions(self, control) -> None:
        """The sim's collision detection as ``control``'s stop while a run lasts (the CLI's
        hook, :func:`programs.runner.watch_collisions`: the arc off before the stop's
        deceleration); None ends it."""
        from programs.runner import watch_collisions

        self._unwatch()
        self._watching = control
        self._unwatch = lambda: None
        if control is not None:
            self._unwatch = watch_collisions(self.runner.output, control)

    def _output_changed(self, output) -> None:
        """Another output while a run holds (paused): the hook goes with it."""
        if self._watching is not None:
            self._watch_collisions(self._watching)

    def _replanner(self, settings):
        """The rest of the program from a pause point, planned as a check plans (the
        override and the output's scene); runs in the worker."""
        from programs import resume as pausing
        from programs.plan import plan_program, with_collision_check
        from programs.touch import corrected_scene

        model, override = self.runner.model, settings.speed_percent / 100.0
        output = self.runner.output
        scene = None if output is None else output.scene
        urdf = None if output is None else output.urdf_path

        def replan(program, point, q, fine):
            rest = plan_program(model, pausing.rest_of_program(program, point, fine), q,
                                speed_override=override, from_line=point.line)
            # the parts as touch sensing found them (a program without a shift: the scene)
            return with_collision_check(model, rest, corrected_scene(scene, program), urdf)
        return replan

    def _timeline_of(self, plan):
        return _timeline_plan(self.runner.model, plan)

    def _heard(self, event) -> None:
        """An event the engine kept: into the recording, when one listens."""
        if self.on_event is not None:
            self.on_event("info", f"line {event.line}: {event.kind} {event.name} {event.value}",
                          "program", {"line": event.line, "kind": event.kind,
                                      "name": event.name or event.kind, "value": event.value,
                                      "t_s": round(event.t_s, 6),
                                      **({} if event.found_m is None else
                                         {"found_m": list(event.found_m)})})

    @property
    def state(self) -> ProgramState:
        if self._checking:
            return ProgramState.CHECKING
        engine = self._engine
        if engine is None or engine.ended:
            return ProgramState.IDLE
        return ProgramState(engine.state.value)

    def put_out_arc(self) -> None:
        """The torch off at once, from any thread (the runner's worker, when the window's
        heartbeat stopped under a held program): the pause that follows keeps it off."""
        engine = self._engine
        if engine is not None and engine.control.on_halt is not None:
            engine.control.on_halt()

    @property
    def arc(self) -> int:
        """What the torch has now (0 = off)."""
        return 0 if self._engine is None else self._engine.arc

    @property
    def events(self) -> list:
        """The last run's events (programs.execution.RecordedEvent), in order."""
        return [] if self._engine is None else self._engine.events

    @property
    def touches(self) -> dict:
        """The current run's touches ({search: programs.resolve.Found}, world [m], in the
        order found); empty before a run and from the start of the next."""
        return {} if self._engine is None else self._engine.touches

    @property
    def run_program(self):
        """The program the current run carries out (its work objects shifted by the touches
        so far), or None before a run."""
        return None if self._engine is None else self._engine.program

    @property
    def outputs(self) -> dict[str, int]:
        return {} if self._io is None else self._io.outputs

    def poll(self) -> None:
        """The engine's tick: the pointer on the moving line, waits, ends."""
        engine = self._engine
        if engine is None or self._reported:
            return
        engine.mode = self.runner.mode  # changed only while nothing moves: the next motion's
        engine.poll()  # (it may have ended in the runner's tick: a motion's end goes on)
        self._current_key = engine.line
        line = listing_line(self.program, engine.line)  # the listing's line of the step
        if line is not None and line != self.current_line:
            self.current_line = line
            self.revision += 1
        if engine.state is not self._seen:
            self._seen = engine.state
            self.revision += 1
        if engine.ended:
            self._reported = True
            self._finished(engine.result)

    def _finished(self, result) -> None:
        from programs.execution import RunStatus

        self._watch_collisions(None)
        try:
            program_touch.end_tracking(self.runner.output)
        except ControllerError as exc:
            self.log.say(Level.WARNING, f"Seam tracking or contact force did not turn off ({exc})")

        level = {RunStatus.COMPLETED: Level.INFO, RunStatus.STOPPED: Level.INFO}.get(
            result.status, Level.WARNING)
        if result.line is not None:
            self._current_key = result.line
            self.current_line = listing_line(self.program, result.line)
        if self.on_event is not None:
            self.on_event(level.value, result.message, "program",
                          {"name": "end", "line": self.current_line})
        self.log.say(level, result.message)
        self.revision += 1

    def active_frames(self) -> ActiveFrames:
        """The tool and work object in force at the current line (its move's, or the last
        move's before it): what the TCP is shown and jogged in; the world without one."""
        if self.program is None or self.current_line is None:
            return WORLD
        at = self.current_line if self.program.structure is None else self._current_key
        key = (id(self.program), at)
        if self._frames_at is not None and self._frames_at[0] == key:
            return self._frames_at[1]
        moves = [s for s in self.program.steps if hasattr(s, "flange_from_tcp")
                 and at is not None and s.line <= at]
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
        running = self._engine is not None and not self._engine.ended
        return {"file": None if self.path is None else str(self.path),
                "state": self.state.value, "line": self.current_line,
                "instruction": self._engine.pointer.instruction if running else None,
                "arc": self.arc,
                "outputs": dict(self.outputs), "inputs": dict(self.inputs),
                "events": len(self.events)}

    # ------------------------------------------------------------ pause, resume, stop
    def pause(self) -> bool:
        """Pause: the motion decelerates along its path within the joints' limits, the arc
        goes out at once; it holds until Resume (regaining where it paused) or Stop."""
        if self.state not in (ProgramState.RUNNING, ProgramState.WAITING):
            self.log.say(Level.ERROR, "Nothing to pause: no program is running.")
            return False
        self._engine.pause()
        self.poll()
        return True

    def resume(self) -> bool:
        if self.state is not ProgramState.PAUSED:
            self.log.say(Level.ERROR, "Nothing to resume: pause a program first.")
            return False
        return self._continue_with(self._engine.resume)

    def _continue_with(self, request) -> bool:
        """Resume or Step: the regain and the rest as the settings say now."""
        settings = self.settings.settings("resumed")
        if settings is None:
            return False
        engine = self._engine
        if self._edits != self._run_edits:  # edited while paused: the rest is planned anew
            program = self.program  # with the frames the run's searches found
            if engine.touches and program.again is not None:
                program = program.again(engine.touches)
            engine.use_program(program)
            self._run_edits = self._edits
        engine.replan = self._replanner(settings)
        for name, value in regain_settings(settings).items():
            setattr(engine, name, value)
        request()
        self.poll()
        return True

    def _ros_io(self):
        """With the ros or ros2 output, the program's I/O on ROS topics
        (:mod:`programs.ros_io`, :mod:`programs.ros2_io`)."""
        name = self.runner.output_name
        return self._ros[1] if self._ros is not None and self._ros[0] == name else None

    def _connect_io(self) -> bool:
        """The ROS output's I/O node, made before the first event of a run; False if it fails."""
        name = self.runner.output_name
        if name not in ("ros", "ros2") or self._ros_io() is not None:
            return True
        from programs.ros_io import check_topic_names

        if name == "ros":
            from programs.ros_io import RosIO as RosTopicsIO
        else:
            from programs.ros2_io import Ros2IO as RosTopicsIO

        try:
            check_topic_names(self.program)
            io = RosTopicsIO()
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"The program's I/O cannot reach ROS ({exc}); "
                         "nothing runs.")
            return False
        if self._ros is not None and hasattr(self._ros[1], "close"):
            self._ros[1].close()  # the other ROS output's, no longer in use
        self._ros = (name, io)
        return True

    def choose_line(self, line: int) -> None:
        """The operator picked a line of the listing (where Run from line, or an edit, acts)."""
        self.current_line = int(line)
        self.revision += 1

    def stop(self) -> None:
        """Stop (the quickest deceleration along the path, the arc off at once); a running,
        waiting or paused program ends, a check under way never starts it."""
        self._stops += 1
        if self._engine is not None and not self._engine.ended:
            self._engine.stop()
            self.poll()
        else:
            self.runner.stop()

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
        self._edits += 1
        self.current_line = min(line, len(listing)) if listing else None
        self.revision += 1
        self.log.say(Level.INFO, f"{what}; saved {self.path.name}.")
        if self._resolve():
            self.check()

    def move_at(self, line):
        from programs import resume as pausing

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
