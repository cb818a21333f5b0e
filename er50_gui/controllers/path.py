"""Weld paths (arm) and foot paths (leg): open, preview, check, replay, pause, regain, export.

No tkinter here. A path is a list of targets from a CSV file
(:func:`programs.weld_path.load_path_csv`) or, for a leg, from the step
generator (:func:`programs.foot_steps.make_gait`). It belongs to the robot it
was loaded for: a robot change clears it. The preview marks each waypoint
reachable (some IK solution within the joint limits) or not before anything
is planned; the check plans the whole path and says where it fails.

Pause stops the robot at once, remembering the point of the path where it
stopped. While paused the operator may jog; **Resume** first regains the
path (a short, slow MoveL back to that point, drawn and announced), then
continues from there through the waypoints not yet reached: the line from
the stop point to the next waypoint is the rest of the same seam segment, and
its SLERP the rest of the same rotation, so the TCP continues on the seam.

Every motion made while a replay is under way (the replay, pauses, jogs,
regains, the resumed parts) is recorded as executed, and Export writes that
whole executed motion; a replay that did not finish is marked partial.
"""

from __future__ import annotations

import dataclasses
import enum
from pathlib import Path

import numpy as np

from er50_gui.controllers.motion_runner import MotionOutcome, MotionRunner, MotionStatus
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.settings import SettingsForm
from errors import ControllerError
from motion.stopping import StopKind
from programs import resume as pausing
from units import m_to_mm, mm_to_m

# A waypoint counts as reached when the planned TCP passes this close to it.
REACHED_TOLERANCE_M = 1e-4
# The TCP is back on the path when it is this close to where it stopped.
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
        self.state = ReplayState.IDLE
        self.trajectory = None  # the last planned path trajectory
        self.executed: list = []  # executed Trajectory parts of the replay under way or last
        self.completed = False  # the last replay reached its end
        self.revision = 0
        self._next_waypoint = 0  # index of the first waypoint not yet reached
        self._stop_pose: np.ndarray | None = None  # where the replay paused (SI target)
        self._progress_base = 0.0
        self._pausing = False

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
        self.state = ReplayState.IDLE
        self.trajectory, self.executed, self.completed = None, [], False
        self._next_waypoint, self._stop_pose, self._progress_base = 0, None, 0.0
        self._pausing = False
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
        """Plan and replay the whole path from its first waypoint."""
        if not self._loaded_or_refuse("replay"):
            return False
        self._next_waypoint, self._progress_base, self._stop_pose = 0, 0.0, None
        self.executed, self.completed = [], False
        if self.gait is not None:
            return self._start_gait()
        return self._start(list(self.waypoints), "replay path")

    def _start_gait(self) -> bool:
        settings = self.settings.settings("replayed")
        if settings is None:
            return False
        from programs.foot_steps import plan_steps

        runner = self.runner
        model, q_start = runner.model, runner.q.copy()
        # The step starts where the foot is now (it may have been jogged since).
        gait = dataclasses.replace(self.gait, neutral_m=model.fk(q_start)[:3, 3])
        override = settings.speed_percent / 100.0

        def plan():
            return plan_steps(model, q_start, gait, speed_override=override)

        return self._run("replay step", plan, [], 0)

    def pausable(self) -> bool:
        return self.state in (ReplayState.REPLAYING, ReplayState.REGAINING)

    def pause(self) -> bool:
        """Decelerate along the path (within the joints' acceleration limits) and hold."""
        if not self.pausable():
            self.log.say(Level.ERROR, "Nothing to pause: no path is being replayed.")
            return False
        self._pausing = True
        self.runner.stop("Pause pressed", stopped_as="paused", kind=StopKind.PAUSE)
        return True

    def resume(self) -> bool:
        """Regain the path where it paused, then continue through the waypoints not reached."""
        if self.state is not ReplayState.PAUSED:
            self.log.say(Level.ERROR, "Nothing to resume: pause a replay first.")
            return False
        if not self.runner.idle_or_refuse("resume"):
            return False
        if self.gait is not None:
            self.state = ReplayState.IDLE
            self.revision += 1
            self.log.say(Level.ERROR, "A generated step cannot resume mid-stride; Replay runs "
                         "it again from where the foot is now.")
            return False
        if self._off_path():
            return self._regain()
        return self._continue()

    def _off_path(self) -> bool:
        return pausing.off_path(self.runner.model, self.runner.q, self._stop_pose)

    def _regain(self) -> bool:
        """The shared regain (:mod:`programs.resume`, as a program's): a slow MoveL back to
        where the replay paused."""
        settings = self.settings.settings("resumed")
        if settings is None:
            return False
        runner = self.runner
        model, q_start, goal = runner.model, runner.q.copy(), self._stop_pose.copy()
        distance_mm = pausing.regain_distance_mm(model, q_start, goal)
        speed_mm_s = min(pausing.REGAIN_SPEED_MM_S, settings.tcp_speed_mm_s)

        def plan():
            return pausing.regain_plan(model, q_start, goal, speed_mm_s,
                                       settings.speed_percent / 100.0)

        def regained(outcome: MotionOutcome) -> None:
            if self.state is not ReplayState.REGAINING:
                return  # stopped meanwhile: the replay was abandoned
            if outcome.status is MotionStatus.COMPLETED and not self._off_path():
                self._continue()
            else:
                self.state = ReplayState.PAUSED
                self._pausing = False
                self.revision += 1
                self.log.say(Level.WARNING, "The path was not regained; the replay stays "
                             "paused. Resume tries again.")

        self.log.say(Level.INFO, f"Regaining the path: the TCP goes back {distance_mm:.1f} mm "
                     f"at {speed_mm_s:g} mm/s to where the replay paused.")
        if not runner.run_motion("regain path", plan, regained):
            return False
        self.state = ReplayState.REGAINING
        self.revision += 1
        return True

    def _continue(self) -> bool:
        first = self._next_waypoint
        if first < len(self.waypoints) and np.linalg.norm(
                _position(self.waypoints[first]) - _position(self._stop_pose)) < \
                REACHED_TOLERANCE_M:
            first += 1  # stopped right on it
        if first >= len(self.waypoints):
            self._progress_base = 1.0
            self._finished_replay(True)
            self.log.say(Level.INFO, "The path was already complete.")
            return False
        # Waypoint 0 of the resumed path is the stop point; its waypoint 1 is waypoints[first].
        return self._start([self._stop_pose.copy(), *self.waypoints[first:]], "resume path",
                           offset=first - 1)

    def stop(self) -> None:
        """Stop at once and end the replay (a paused one is abandoned)."""
        self._pausing = False
        if self.state in (ReplayState.PAUSED, ReplayState.REGAINING):
            self.log.say(Level.INFO, "Replay abandoned.")
            self._finished_replay(False)
        self.runner.stop()

    def progress(self) -> float:
        """0..1 of the path replayed so far."""
        if self.state is ReplayState.REPLAYING:
            run = self.runner.progress
            if run is not None:
                return self._progress_base + (1.0 - self._progress_base) * run
        return self._progress_base

    def _start(self, waypoints, label: str, offset: int = 0) -> bool:
        """Replay ``waypoints``; ``offset`` maps their indices to the loaded path's."""
        settings = self.settings.settings("replayed")
        if settings is None:
            return False
        runner = self.runner
        model, q_start = runner.model, runner.q.copy()
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_path

            return plan_path(model, q_start, waypoints, speed, speed_override=override)

        return self._run(label, plan, waypoints, offset)

    def _run(self, label, plan, waypoints, offset) -> bool:
        def finished(outcome: MotionOutcome):
            self._replayed(outcome, waypoints, offset)

        previous = self.state
        self.state = ReplayState.REPLAYING  # before the run: its end records the motion
        if not self.runner.run_motion(label, plan, on_finish=finished):
            self.state = previous
            return False
        self._pausing = False
        self.revision += 1
        return True

    def _replayed(self, outcome: MotionOutcome, waypoints, offset: int) -> None:
        trajectory = outcome.trajectory
        if trajectory is not None:
            self.trajectory = trajectory
        done = outcome.samples_done / len(trajectory) if trajectory is not None and len(
            trajectory) else 0.0
        if outcome.status is MotionStatus.STOPPED and self._pausing and trajectory is not None:
            reached = _waypoints_reached(self.runner.model, trajectory, waypoints,
                                         outcome.samples_done)
            self._next_waypoint = max(self._next_waypoint, offset + reached)
            self._progress_base = self._progress_base + (1.0 - self._progress_base) * done
            self._stop_pose = _target_of(self.runner.model, self.runner.q)
            self.state = ReplayState.PAUSED
            self._pausing = False
            self.log.say(Level.INFO, f"Paused at {self.progress():.0%} of the path. You may "
                         "jog; Resume first brings the TCP back to where it stopped.")
            self.revision += 1
        elif outcome.status is MotionStatus.COMPLETED:
            self._progress_base = 1.0
            self._finished_replay(True)
        else:
            self._finished_replay(False)

    def _finished_replay(self, completed: bool) -> None:
        self.state = ReplayState.IDLE
        self.completed = completed
        self._pausing = False
        self.revision += 1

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


def _target_of(model, q) -> np.ndarray:
    """The TCP at q as a path target: (4, 4), or (3,) for a position-only robot."""
    tcp = model.fk(q)
    return tcp[:3, 3].copy() if model.position_only else tcp


def _tcp_positions(model, trajectory) -> np.ndarray:
    if trajectory.tcp is not None:
        return np.asarray(trajectory.tcp)
    return model.fk(trajectory.q)[:, :3, 3]


def _waypoints_reached(model, trajectory, waypoints, samples_done: int) -> int:
    """How many of ``waypoints`` the first ``samples_done`` samples passed, in order."""
    tcp = _tcp_positions(model, trajectory)[:samples_done]
    reached, start = 0, 0
    for waypoint in waypoints:
        distance = np.linalg.norm(tcp[start:] - _position(waypoint), axis=1)
        hits = np.flatnonzero(distance < REACHED_TOLERANCE_M)
        if len(hits) == 0:
            break
        start += int(hits[0])
        reached += 1
    return reached
