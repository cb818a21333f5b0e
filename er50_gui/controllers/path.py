"""Weld paths (arm) and foot paths (leg): open, preview, check, replay, pause, regain, export.

No tkinter here. A path is a list of targets from a CSV file
(:func:`programs.weld_path.load_path_csv`) or, for a leg, from the step
generator (:func:`programs.foot_steps.make_gait`). It belongs to the robot it
was loaded for: a robot change clears it. The preview marks each waypoint
reachable (some IK solution within the joint limits) or not before anything
is planned; the check plans the whole path and says where it fails.

A replay runs on the engine every program run uses (:mod:`programs.execution`): one
motion whose samples are numbered by the waypoint they head for. Pause brings it to
rest along the path; while paused the operator may jog; **Resume** first regains the
point where it came to rest (a short, slow MoveL back, announced), then goes on from
there through the waypoints not yet reached: the line from the stop point to the next
waypoint is the rest of the same seam segment, and its SLERP the rest of the same
rotation, so the TCP continues on the seam.

Every motion made while a replay is under way (the replay, pauses, jogs,
regains, the resumed parts) is recorded as executed, and Export writes that
whole executed motion; a replay that did not finish is marked partial.
"""

from __future__ import annotations

import dataclasses
import enum
import time
from pathlib import Path

import numpy as np

from er50_gui.controllers.motion_runner import MotionOutcome, MotionRunner
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.program_port import RunnerPort, regain_settings
from er50_gui.controllers.settings import SettingsForm
from errors import ControllerError
from units import m_to_mm, mm_to_m

# A waypoint counts as reached when the planned TCP passes this close to it.
REACHED_TOLERANCE_M = 1e-4
GAIT_SAMPLES_PER_S = 50  # a generated step's preview waypoints


class ReplayState(enum.Enum):
    IDLE = "idle"
    REPLAYING = "replaying"
    PAUSED = "paused"
    REGAINING = "regaining"  # back to where the replay paused, before it continues


@dataclasses.dataclass(frozen=True)
class StepFields:
    """The step generator's fields: (key, label, unit, lower, upper, default)."""

    key: str
    label: str
    unit: str
    lower: float
    upper: float
    default: str


def step_fields():
    """The step generator's fields, bounded by the generator's own limits (which it checks
    again, open at zero, saying what is allowed)."""
    from programs import foot_steps

    return (
        StepFields("length", "length [mm]", "mm", 0.0, float(m_to_mm(foot_steps.MAX_LENGTH_M)),
                   "100"),
        StepFields("height", "height [mm]", "mm", 0.0, float(m_to_mm(foot_steps.MAX_HEIGHT_M)),
                   "50"),
        StepFields("duration", "time [s]", "s", 0.0, foot_steps.MAX_DURATION_S, "1"),
    )


class PathController:
    def __init__(self, log: OperatorLog, runner: MotionRunner, settings: SettingsForm):
        self.log = log
        self.runner = runner
        self.settings = settings
        self.robot = None  # the model the path belongs to
        self.waypoints: list[np.ndarray] = []
        self.reachable: np.ndarray = np.zeros(0, bool)
        self.source = ""
        self.gait = None
        self.check_message = ""
        self.trajectory = None  # the last planned path trajectory
        self.executed: list = []  # executed Trajectory parts of the replay under way or last
        self.revision = 0
        self._engine = None  # programs.execution.ProgramExecution of the last replay
        self._replaying = False  # a replay is being planned
        self._seen = None  # the engine's state at the last poll
        self._reported = False  # its end taken

    # ------------------------------------------------------------ robot
    def robot_changed(self, model) -> str | None:
        """A path belongs to its robot: a new robot clears it."""
        if self.robot is model or not self.waypoints:
            self.robot = model
            return None
        cleared = f"the path {self.source}"
        self._clear()
        self.robot = model
        return cleared

    def _clear(self) -> None:
        self.waypoints, self.reachable = [], np.zeros(0, bool)
        self.source, self.gait, self.check_message = "", None, ""
        self.trajectory, self.executed = None, []
        self._engine, self._replaying = None, False
        self.revision += 1

    def motion_finished(self, outcome: MotionOutcome) -> None:
        """Every motion's end (from the runner): record what moved while a replay is on."""
        if self.state is not ReplayState.IDLE and outcome.executed is not None:
            self.executed.append(outcome.executed)

    # ------------------------------------------------------------ loading
    def open_csv(self, path) -> bool:
        """Read a path file; a bad row is reported with its row and column, nothing is kept."""
        runner = self.runner
        if not self.runner.idle_or_refuse("open a path"):
            return False
        from programs.weld_path import load_path_csv

        try:
            waypoints = load_path_csv(path, runner.model,
                                      reference_pose=runner.model.fk(runner.q))
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"{Path(path).name}: {exc}")
            return False
        return self._take_waypoints(waypoints, Path(path).name)

    def generate_steps(self, texts: dict[str, str]) -> bool:
        """A foot step of the leg from the step generator's fields, previewed like a file."""
        runner = self.runner
        if not self.runner.idle_or_refuse("generate a step"):
            return False
        if not runner.model.position_only:
            self.log.say(Level.ERROR, "The step generator moves a leg's foot; "
                         f"{runner.model.name} is an arm.")
            return False
        values = {}
        from er50_gui.controllers.target_form import FieldSpec, parse_number

        for field in step_fields():
            value, reason = parse_number(FieldSpec(field.key, field.label, field.unit,
                                                   field.lower, field.upper),
                                         texts.get(field.key, ""))
            if reason is not None:
                self.log.say(Level.ERROR, f"Step {field.label}: {reason}; nothing generated.")
                return False
            values[field.key] = value
        from programs.foot_steps import make_gait

        foot = runner.model.fk(runner.q)[:3, 3]
        try:
            gait = make_gait(runner.model, float(mm_to_m(values["length"])),
                             float(mm_to_m(values["height"])), float(values["duration"]),
                             neutral_m=foot)
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"Step generator: {exc}")
            return False
        total = gait.total_s
        samples = gait.position_at(np.linspace(0.0, total,
                                               max(int(total * GAIT_SAMPLES_PER_S), 2) + 1))
        return self._take_waypoints(samples, f"step {values['length']:g} mm long, "
                                    f"{values['height']:g} mm high, {total:g} s", gait)

    def _take_waypoints(self, waypoints, source: str, gait=None) -> bool:
        self._clear()
        self.robot = self.runner.model
        self.gait = gait  # a generated step replays as one timed motion, not waypoint by waypoint
        self.waypoints = [np.asarray(w, float) for w in waypoints]
        self.source = source
        self.reachable = self._reachability()
        bad = np.flatnonzero(~self.reachable)
        if len(bad):
            rows = ", ".join(str(i + 1) for i in bad[:10]) + (" ..." if len(bad) > 10 else "")
            self.log.say(Level.WARNING, f"{source}: {len(self.waypoints)} waypoints, "
                         f"{len(bad)} unreachable within the joint limits (rows {rows}); "
                         "marked red in the 3D view.")
        else:
            self.log.say(Level.INFO, f"{source}: {len(self.waypoints)} waypoints, each "
                         "reachable within the joint limits.")
        return True

    def _reachability(self) -> np.ndarray:
        targets = np.array(self.waypoints)
        if self.robot.position_only and targets.ndim == 3:
            targets = targets[:, :3, 3]
        found = self.robot.ik_all_detailed(targets, respect_limits=True)
        return np.asarray(found.counts) > 0

    def positions(self) -> np.ndarray:
        """(N, 3) waypoint positions [m] for the 3D view."""
        if not self.waypoints:
            return np.zeros((0, 3))
        return np.array([_position(w) for w in self.waypoints])

    # ------------------------------------------------------------ check and replay
    def check(self) -> bool:
        """Plan the whole path in the worker; the result names the first failing row."""
        if not self._loaded_or_refuse("check"):
            return False
        settings = self.settings.settings("checked")
        if settings is None:
            return False
        runner = self.runner
        model, q_start, waypoints = runner.model, runner.q.copy(), list(self.waypoints)
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0
        gait = self.gait

        def work():
            from programs.weld_path import PathCheck, check_path

            if gait is None:
                return check_path(model, waypoints, q_start, speed, speed_override=override)
            from programs.foot_steps import plan_steps

            plan = plan_steps(model, q_start, gait, speed_override=override)
            return PathCheck(plan.status, plan.message, None, plan)

        return runner.run_task("checking the path", work, self._checked,
                               plan_of=lambda check: check.plan)

    def _checked(self, check) -> None:
        self.check_message = check.message
        if check.plan is not None and check.plan.trajectory is not None:
            self.trajectory = check.plan.trajectory
        level = Level.INFO if check.ok else Level.WARNING
        self.log.say(level, f"Path check: {check.message}")
        self.revision += 1

    def replay(self) -> bool:
        """Plan the whole path in the worker, then replay it from its first waypoint."""
        if not self._loaded_or_refuse("replay"):
            return False
        settings = self.settings.settings("replayed")
        if settings is None:
            return False
        runner = self.runner
        model, q_start, waypoints, gait = runner.model, runner.q.copy(), self.waypoints, \
            self.gait
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0

        def work():
            if gait is None:
                from trajectory_planner import plan_path

                result = plan_path(model, q_start, waypoints, speed, speed_override=override)
            else:  # the step starts where the foot is now (it may have been jogged since)
                from programs.foot_steps import plan_steps

                moved = dataclasses.replace(gait, neutral_m=model.fk(q_start)[:3, 3])
                result = plan_steps(model, q_start, moved, speed_override=override)
            numbers = np.arange(1, len(waypoints) + 1) if gait is None else None
            return result, _replay_plan(model, result, q_start, waypoints, numbers)

        self.executed, self._engine = [], None
        self._replaying = True  # planning: Stop ends it before it starts
        self.revision += 1
        if not runner.run_task("planning the replay", work, self._planned,
                               plan_of=lambda planned: planned[0]):
            self._replaying = False
            return False
        return True

    def _planned(self, planned) -> None:
        from programs.execution import Labels, ProgramExecution, RecordingIO

        result, plan = planned
        replaying, self._replaying = self._replaying, False
        if result.trajectory is not None:
            self.trajectory = result.trajectory
        if not replaying:
            return  # stopped while it planned
        if not result.ok:
            self.log.say(Level.WARNING, f"Replay: not moved. {result.message}")
            self.revision += 1
            return
        settings = self.settings.settings("replayed")
        if settings is None:
            return
        self._engine = ProgramExecution(
            plan, self.runner.model, RunnerPort(self.runner), RecordingIO(),
            clock=time.monotonic, replan=self._replanner(settings),
            say=lambda text: self.log.say(Level.INFO, text), mode=self.runner.mode,
            labels=Labels("replay step" if self.gait is not None else "replay path",
                          "regain path", "waypoint"), **regain_settings(settings))
        self._reported = False
        self.poll()

    def _replanner(self, settings):
        """The rest of the path from where it paused: the pause point, then the waypoints
        not yet reached (in the worker)."""
        model, waypoints = self.runner.model, list(self.waypoints)
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0

        def replan(_program, point, q, fine):  # (a replay has no program)
            from trajectory_planner import plan_path

            first = point.line - 1  # the waypoint it was heading for (0-based)
            while first < len(waypoints) and np.linalg.norm(
                    _position(waypoints[first]) - _position(point.stop_pose)) < \
                    REACHED_TOLERANCE_M:
                first += 1  # stopped right on it
            rest = [point.stop_pose, *waypoints[first:]]
            numbers = np.array([first + 1, *range(first + 1, len(waypoints) + 1)])
            return _replay_plan(model, plan_path(model, q, rest, speed,
                                                 speed_override=override), q, rest,
                                np.minimum(numbers, len(waypoints)))
        return replan

    @property
    def state(self) -> ReplayState:
        engine = self._engine
        if self._replaying:
            return ReplayState.REPLAYING
        if engine is None or engine.ended:
            return ReplayState.IDLE
        return _REPLAY_STATES.get(engine.state.value, ReplayState.REPLAYING)

    def poll(self) -> None:
        """The engine's tick (the window's): a replay's end is taken here."""
        engine = self._engine
        if engine is None or self._reported:
            return
        engine.mode = self.runner.mode  # changed only while nothing moves: the next motion's
        engine.poll()
        if engine.state is not self._seen:
            self._seen = engine.state
            self.revision += 1
        if engine.ended:
            self._reported = True
            result = engine.result
            if not result.ok:
                self.log.say(Level.WARNING if result.status.value != "stopped" else Level.INFO,
                             f"Replay: {result.message}")
            self.revision += 1

    @property
    def completed(self) -> bool:
        """The last replay reached its end."""
        engine = self._engine
        return engine is not None and engine.ended and engine.result.ok

    def pausable(self) -> bool:
        return self.state in (ReplayState.REPLAYING, ReplayState.REGAINING)

    def pause(self) -> bool:
        """Decelerate along the path (within the joints' acceleration limits) and hold."""
        if not self.pausable() or self._engine is None or self._engine.ended:
            self.log.say(Level.ERROR, "Nothing to pause: no path is being replayed.")
            return False
        self._engine.pause()
        self.poll()
        return True

    def resume(self) -> bool:
        """Regain the path where it paused, then continue through the waypoints not reached."""
        from programs.execution import Labels

        if self.state is not ReplayState.PAUSED:
            self.log.say(Level.ERROR, "Nothing to resume: pause a replay first.")
            return False
        if not self.runner.idle_or_refuse("resume"):
            return False
        if self.gait is not None:
            self._engine.stop()
            self.poll()
            self.log.say(Level.ERROR, "A generated step cannot resume mid-stride; Replay runs "
                         "it again from where the foot is now.")
            return False
        settings = self.settings.settings("resumed")
        if settings is None:
            return False
        engine = self._engine
        engine.replan = self._replanner(settings)
        engine.labels = Labels(*_RESUMED_LABELS)
        for name, value in regain_settings(settings).items():
            setattr(engine, name, value)
        engine.resume()
        self.poll()
        return True

    def stop(self) -> None:
        """Stop (the quickest deceleration along the path) and end the replay (a paused one
        is abandoned)."""
        self._replaying = False
        if self._engine is not None and not self._engine.ended:
            self._engine.stop()
            self.poll()
        else:
            self.runner.stop()

    def progress(self) -> float:
        """0..1 of the path replayed so far."""
        return 0.0 if self._engine is None else self._engine.fraction()

    # ------------------------------------------------------------ export
    def export(self, csv_path, png_path) -> bool:
        """Write what the last replay executed (else the checked plan) as CSV and a plot."""
        from programs.trajectory_csv import export_trajectory_csv
        from programs.trajectory_plot import plot_trajectory

        try:
            trajectory, note = self._exported()
            if trajectory is None:
                self.log.say(Level.ERROR, "Nothing to export: check or replay a path first.")
                return False
            export_trajectory_csv(trajectory, csv_path, note)
            plot_trajectory(trajectory, self.runner.model, png_path)
        except ControllerError as exc:
            self.log.say(Level.ERROR, str(exc))
            return False
        what = "the executed motion" if self.executed else "the planned path"
        self.log.say(Level.INFO, f"Exported {what} ({trajectory.duration:.2f} s"
                     f"{', partial' if note else ''}) to {Path(csv_path).name} and the plot to "
                     f"{Path(png_path).name}.")
        return True

    def _exported(self):
        """(trajectory, partial note or None): the executed motion, else the planned one."""
        if not self.executed:
            return self.trajectory, None
        from motion.trajectory import concatenate

        trajectory = concatenate(self.executed)
        if self.completed and self.state is ReplayState.IDLE:
            return trajectory, None
        return trajectory, (f"{self.progress() * 100:.1f} % of the path, replay "
                            f"{'not finished' if self.state is ReplayState.IDLE else 'paused'}")

    # ------------------------------------------------------------ helpers
    def _loaded_or_refuse(self, what: str) -> bool:
        if not self.runner.idle_or_refuse(what):
            return False
        if not self.waypoints:
            self.log.say(Level.ERROR, f"Open a path file first, then {what} it.")
            return False
        return True


def _position(target) -> np.ndarray:
    target = np.asarray(target, float)
    return target[:3, 3] if target.shape == (4, 4) else target


def _tcp_positions(model, trajectory) -> np.ndarray:
    if trajectory.tcp is not None:
        return np.asarray(trajectory.tcp)
    return model.fk(trajectory.q)[:, :3, 3]


def _heading_for(model, trajectory, waypoints) -> np.ndarray:
    """(N,) for every sample, the index of the waypoint it heads for (or has just reached),
    the waypoints being passed in order."""
    tcp = _tcp_positions(model, trajectory)
    heading = np.full(len(tcp), len(waypoints) - 1)
    start = 0
    for index, waypoint in enumerate(waypoints):
        distance = np.linalg.norm(tcp[start:] - _position(waypoint), axis=1)
        hits = np.flatnonzero(distance < REACHED_TOLERANCE_M)
        if len(hits) == 0:
            heading[start:] = index
            break
        reached = start + int(hits[0])
        heading[start:reached + 1] = index
        start = reached + 1
    return heading


def _replay_plan(model, result, q_start, waypoints, numbers):
    """A planned replay as the engine's plan: one motion whose samples' "lines" are the
    numbers of the waypoints they head for (``numbers``, one a waypoint; None: a generated
    step, one timed motion numbered 1)."""
    from programs.plan import Motion, ProgramPlan, ProgramStatus

    trajectory = result.trajectory
    if not result.ok or trajectory is None:
        return ProgramPlan(ProgramStatus.INFEASIBLE, result.message, None, (), result.fraction,
                           0.0, q_start)
    lines = (np.ones(len(trajectory.q), int) if numbers is None
             else np.asarray(numbers)[_heading_for(model, trajectory, waypoints)])
    return ProgramPlan(ProgramStatus.OK, result.message, None,
                       (Motion(trajectory, lines, 0.0),), 1.0, trajectory.rate_hz, q_start)


# The resumed part of a replay, as the operator hears it.
_RESUMED_LABELS = ("resume path", "regain path", "waypoint")
_REPLAY_STATES = {"paused": ReplayState.PAUSED, "regaining": ReplayState.REGAINING}
