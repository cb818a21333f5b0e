"""Weld paths (arm) and foot paths (leg): open, preview, check, replay, pause, resume, export.

No tkinter here. A path is a list of targets from a CSV file
(:func:`motion.weld_path.load_path_csv`) or, for a leg, from the step
generator (:func:`motion.foot_steps.step_waypoints`). The preview marks each
waypoint reachable (some IK solution within the joint limits) or not before
anything is planned; the check plans the whole path and says where it fails.

Pause stops the robot at once like Stop, remembering where it was on the path;
resume plans a new path from the pose it stopped at through the waypoints not
yet reached, so the TCP continues along the same seam from rest.
"""

from __future__ import annotations

import dataclasses
import enum
from pathlib import Path

import numpy as np

from er50_gui.operator_controller import Level, MotionOutcome, MotionStatus, OperatorController
from errors import ControllerError
from units import mm_to_m

# A waypoint counts as reached when the planned TCP passes this close to it.
REACHED_TOLERANCE_M = 1e-4


class ReplayState(enum.Enum):
    IDLE = "idle"
    REPLAYING = "replaying"
    PAUSED = "paused"


class PathController:
    def __init__(self, operator: OperatorController):
        self.operator = operator
        self.waypoints: list[np.ndarray] = []
        self.reachable: np.ndarray = np.zeros(0, bool)
        self.source = ""
        self.gait = None
        self.check_message = ""
        self.state = ReplayState.IDLE
        self.trajectory = None  # the last planned path trajectory
        self.revision = 0
        self._next_waypoint = 0  # index of the first waypoint not yet reached
        self._progress_base = 0.0
        self._run_samples = 0
        self._pausing = False
        self._sample_of_waypoint: np.ndarray | None = None

    # ------------------------------------------------------------ loading
    def open_csv(self, path) -> bool:
        """Read a path file; a bad row is reported with its row and column, nothing is kept."""
        operator = self.operator
        if not self._idle_or_refuse("open a path"):
            return False
        from motion.weld_path import load_path_csv

        try:
            waypoints = load_path_csv(path, operator.model,
                                      reference_pose=operator.model.fk(operator.q))
        except ControllerError as exc:
            operator.say(Level.ERROR, f"{Path(path).name}: {exc}")
            return False
        return self._take_waypoints(waypoints, Path(path).name)

    def generate_steps(self, length_mm: float, height_mm: float, duration_s: float) -> bool:
        """A foot step of the leg from the step generator, previewed like a file."""
        operator = self.operator
        if not self._idle_or_refuse("generate a step"):
            return False
        if not operator.model.position_only:
            operator.say(Level.ERROR, "The step generator is for a leg; this robot is an arm.")
            return False
        from motion.foot_steps import make_gait

        foot = operator.model.fk(operator.q)[:3, 3]
        try:
            gait = make_gait(operator.model, float(mm_to_m(length_mm)), float(mm_to_m(height_mm)),
                             float(duration_s), neutral_m=foot)
        except ControllerError as exc:
            operator.say(Level.ERROR, f"Step generator: {exc}")
            return False
        total = gait.total_s
        samples = gait.position_at(np.linspace(0.0, total, max(int(total * 50), 2) + 1))
        return self._take_waypoints(samples, f"step {length_mm:g} mm long, {height_mm:g} mm "
                                    f"high, {total:g} s", gait)

    def _take_waypoints(self, waypoints, source: str, gait=None) -> bool:
        operator = self.operator
        self.gait = gait  # a generated step replays as one timed motion, not waypoint by waypoint
        self.waypoints = [np.asarray(w, float) for w in waypoints]
        self.source = source
        self.state = ReplayState.IDLE
        self.trajectory = None
        self.check_message = ""
        self.reachable = self._reachability()
        self.revision += 1
        bad = np.flatnonzero(~self.reachable)
        if len(bad):
            rows = ", ".join(str(i + 1) for i in bad[:10]) + (" ..." if len(bad) > 10 else "")
            operator.say(Level.WARNING, f"{source}: {len(self.waypoints)} waypoints, "
                         f"{len(bad)} unreachable within the joint limits (rows {rows}); "
                         "marked red in the 3D view.")
        else:
            operator.say(Level.INFO, f"{source}: {len(self.waypoints)} waypoints, each "
                         "reachable within the joint limits.")
        return True

    def _reachability(self) -> np.ndarray:
        if not self.waypoints:
            return np.zeros(0, bool)
        targets = np.array(self.waypoints)
        if self.operator.model.position_only and targets.ndim == 3:
            targets = targets[:, :3, 3]
        found = self.operator.model.ik_all_detailed(targets, respect_limits=True)
        return np.asarray(found.counts) > 0

    def positions(self) -> np.ndarray:
        """(N, 3) waypoint positions [m] for the 3D view."""
        if not self.waypoints:
            return np.zeros((0, 3))
        return np.array([w[:3, 3] if w.shape == (4, 4) else w for w in self.waypoints])

    # ------------------------------------------------------------ check and replay
    def check(self) -> bool:
        """Plan the whole path in the worker; the result names the first failing row."""
        if not self._loaded_or_refuse("check"):
            return False
        operator = self.operator
        settings = operator.settings()
        if settings is None:
            return False
        model, q_start, waypoints = operator.model, operator.q.copy(), list(self.waypoints)
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0
        gait = self.gait

        def work():
            from motion.weld_path import PathCheck, check_path

            if gait is None:
                return check_path(model, waypoints, q_start, speed, speed_override=override)
            from motion.foot_steps import plan_steps

            plan = plan_steps(model, q_start, gait, speed_override=override)
            return PathCheck(plan.status, plan.message, None, plan)

        return operator.run_task("checking the path", work, self._checked)

    def _checked(self, check) -> None:
        self.check_message = check.message
        if check.plan is not None and check.plan.trajectory is not None:
            self.trajectory = check.plan.trajectory
            self.operator.last_trajectory = check.plan.trajectory
            self.operator.planned_path = _tcp_positions(self.operator.model, self.trajectory)
        level = Level.INFO if check.ok else Level.WARNING
        self.operator.say(level, f"Path check: {check.message}")
        self.revision += 1

    def replay(self) -> bool:
        """Plan and replay the whole path from its first waypoint."""
        if not self._loaded_or_refuse("replay"):
            return False
        self._next_waypoint = 0
        self._progress_base = 0.0
        if self.gait is not None:
            return self._start_gait()
        return self._start(list(self.waypoints), "replay path")

    def _start_gait(self) -> bool:
        operator = self.operator
        settings = operator.settings()
        if settings is None:
            return False
        from motion.foot_steps import plan_steps

        model, q_start = operator.model, operator.q.copy()
        # The step starts where the foot is now (it may have been jogged since).
        gait = dataclasses.replace(self.gait, neutral_m=model.fk(q_start)[:3, 3])
        override = settings.speed_percent / 100.0

        def plan():
            return plan_steps(model, q_start, gait, speed_override=override)

        def finished(outcome: MotionOutcome):
            self._replayed(outcome, [], 0)

        if not operator.run_motion("replay step", plan, on_finish=finished):
            return False
        self.state = ReplayState.REPLAYING
        self.revision += 1
        return True

    def pause(self) -> bool:
        if self.state is not ReplayState.REPLAYING:
            self.operator.say(Level.ERROR, "Nothing to pause: no path is being replayed.")
            return False
        self._pausing = True
        self.operator.stop()
        return True

    def resume(self) -> bool:
        """Continue from where the robot stopped through the waypoints not yet reached."""
        operator = self.operator
        if self.state is not ReplayState.PAUSED:
            operator.say(Level.ERROR, "Nothing to resume: pause a replay first.")
            return False
        if self.gait is not None:
            self.state = ReplayState.IDLE
            self.revision += 1
            operator.say(Level.ERROR, "A generated step cannot resume mid-stride; Replay runs "
                         "it again from where the foot is now.")
            return False
        first = self._next_waypoint
        here = operator.model.fk(operator.q)
        start = here[:3, 3].copy() if operator.model.position_only else here
        if first < len(self.waypoints) and np.linalg.norm(
                _position(self.waypoints[first]) - here[:3, 3]) < REACHED_TOLERANCE_M:
            first += 1  # stopped right on it
        if first >= len(self.waypoints):
            self.state = ReplayState.IDLE
            operator.say(Level.INFO, "The path was already complete.")
            self.revision += 1
            return False
        # Waypoint 0 of the resumed path is "here"; its waypoint 1 is self.waypoints[first].
        return self._start([start, *self.waypoints[first:]], "resume path", offset=first - 1)

    def stop(self) -> None:
        """Stop at once and forget the paused position."""
        self._pausing = False
        if self.state is ReplayState.PAUSED:
            self.state = ReplayState.IDLE
            self.operator.say(Level.INFO, "Replay abandoned.")
            self.revision += 1
        self.operator.stop()

    def progress(self) -> float:
        """0..1 of the path replayed so far."""
        if self.state is ReplayState.REPLAYING:
            run = self.operator.live_state().progress
            if run is not None:
                return self._progress_base + (1.0 - self._progress_base) * run
        return self._progress_base

    def _start(self, waypoints, label: str, offset: int = 0) -> bool:
        """Replay ``waypoints``; ``offset`` maps their indices to the loaded path's."""
        operator = self.operator
        settings = operator.settings()
        if settings is None:
            return False
        model, q_start = operator.model, operator.q.copy()
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_path

            return plan_path(model, q_start, waypoints, speed, speed_override=override)

        def finished(outcome: MotionOutcome):
            self._replayed(outcome, waypoints, offset)

        if not operator.run_motion(label, plan, on_finish=finished):
            return False
        self.state = ReplayState.REPLAYING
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
            reached = _waypoints_reached(self.operator.model, trajectory, waypoints,
                                         outcome.samples_done)
            self._next_waypoint = max(self._next_waypoint, offset + reached)
            self._progress_base = self._progress_base + (1.0 - self._progress_base) * done
            self.state = ReplayState.PAUSED
            self.operator.say(Level.INFO, f"Paused at {self.progress():.0%} of the path; "
                              "Resume continues from here.")
        elif outcome.status is MotionStatus.COMPLETED:
            self._progress_base = 1.0
            self.state = ReplayState.IDLE
        else:
            self.state = ReplayState.IDLE
        self._pausing = False
        self.revision += 1

    # ------------------------------------------------------------ export
    def export(self, csv_path, png_path) -> bool:
        """Write the last path trajectory as CSV (degrees) and its plot as PNG."""
        from motion.trajectory_csv import export_trajectory_csv
        from motion.trajectory_plot import plot_trajectory

        trajectory = self.trajectory
        if trajectory is None:
            self.operator.say(Level.ERROR, "Nothing to export: check or replay a path first.")
            return False
        try:
            export_trajectory_csv(trajectory, csv_path)
            plot_trajectory(trajectory, self.operator.model, png_path)
        except ControllerError as exc:
            self.operator.say(Level.ERROR, str(exc))
            return False
        self.operator.say(Level.INFO, f"Exported {len(trajectory)} samples to "
                          f"{Path(csv_path).name} and the plot to {Path(png_path).name}.")
        return True

    # ------------------------------------------------------------ helpers
    def _loaded_or_refuse(self, what: str) -> bool:
        if not self._idle_or_refuse(what):
            return False
        if not self.waypoints:
            self.operator.say(Level.ERROR, f"Open a path file first, then {what} it.")
            return False
        return True

    def _idle_or_refuse(self, what: str) -> bool:
        operator = self.operator
        if operator.model is None:
            operator.say(Level.ERROR, "The robot is still loading; try again in a moment.")
            return False
        if operator.moving:
            operator.say(Level.ERROR, f"Cannot {what} while moving: wait or press Stop.")
            return False
        return True


def _position(target) -> np.ndarray:
    target = np.asarray(target, float)
    return target[:3, 3] if target.shape == (4, 4) else target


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
