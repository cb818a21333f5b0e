"""MoveL: the TCP on a straight line with SLERP orientation, in the start's configuration.

The line is sampled with a trapezoidal path speed, every sample is solved
with the batch analytic IK and the start's configuration is followed
(:mod:`motion.branch_tracking`). Where a joint would exceed its speed or
acceleration limit the path is slowed locally (:mod:`motion.retiming`); a
branch flip, a joint jump, a singularity, a joint range or the workspace
boundary stops planning, and the result says how far it got (as MoveIt's
Cartesian path does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from motion import path_kernels
from motion.branch_tracking import MAX_SLOWDOWN, explain_stop, follow, label_of
from motion.plan_checks import (
    DEFAULT_RATE_HZ,
    check_accel,
    check_joints,
    check_orientation_speed,
    check_override,
    check_rate,
    check_speed,
    invalid_joints,
    target_pose,
)
from motion.plan_result import PlanResult, PlanStatus, mm_text
from motion.retiming import (
    LIMIT_MARGIN,
    MAX_RETIMING_ROUNDS,
    limit_ratios,
    not_converged_text,
    slowed_law,
    speed_limit_curve,
    stalled,
    stretch_factor,
    within_limits,
    worst_sample,
)
from motion.time_law import StandstillError, trapezoid
from motion.trajectory import Trajectory, TrajectoryTooLongError, at_rest, sampled_trajectory
from robot_model import near_singularity

# The TCP reaches its commanded speed in this time unless an acceleration is given.
DEFAULT_RAMP_S = 0.25
# Fewest nodes of the grid the speed limit curve is built on (a short line is sampled
# by few periods; two nodes, both at rest, leave nothing to shape).
MIN_GRID_NODES = 16
# Orientation speed of a MoveL when it turns more than it travels [rad/s].
DEFAULT_ORIENTATION_SPEED_RAD_S = math.radians(90.0)


@dataclass(frozen=True)
class Line:
    """A straight TCP segment with SLERP orientation, s in [0, 1]."""

    start: np.ndarray  # (4, 4) or (3,)
    end: np.ndarray
    length_m: float
    angle_rad: float
    rotvec: np.ndarray | None  # start -> end rotation, start frame [rad]

    @classmethod
    def between(cls, start, end) -> Line:
        if start.shape == (3,):
            return cls(start, end, float(np.linalg.norm(end - start)), 0.0, None)
        rotvec = Rotation.from_matrix(start[:3, :3].T @ end[:3, :3]).as_rotvec()
        return cls(start, end, float(np.linalg.norm(end[:3, 3] - start[:3, 3])),
                   float(np.linalg.norm(rotvec)), rotvec)

    def position(self, s) -> np.ndarray:
        p0 = self.start if self.rotvec is None else self.start[:3, 3]
        p1 = self.end if self.rotvec is None else self.end[:3, 3]
        return p0 + np.asarray(s)[:, None] * (p1 - p0)

    def targets(self, s) -> np.ndarray:
        """(N, 4, 4) poses, or (N, 3) positions for a position-only robot."""
        position = self.position(s)
        if self.rotvec is None:
            return position
        poses = np.zeros((len(s), 4, 4))
        poses[:, 3, 3] = 1.0
        if self.angle_rad > 0:
            turn = Rotation.from_rotvec(np.asarray(s)[:, None] * self.rotvec).as_matrix()
            poses[:, :3, :3] = self.start[:3, :3] @ turn
        else:
            poses[:, :3, :3] = self.start[:3, :3]
        poses[:, :3, 3] = position
        return poses

    def cut(self, s_end: float) -> Line:
        return Line.between(self.start, self.targets(np.array([s_end]))[0])


@dataclass(frozen=True)
class Stop:
    """Where and why a line stops."""

    status: PlanStatus
    message: str
    s: float  # path parameter of the last good sample


@dataclass(frozen=True)
class Segment:
    """A planned MoveL: the trajectory, or how far the configuration got."""

    trajectory: Trajectory | None
    fraction: float
    stop: Stop | None
    slowed: bool
    slowed_note: str


def plan_movel(model, q_start, target, speed_m_s, rate_hz=DEFAULT_RATE_HZ, speed_override=1.0,
               accel_m_s2=None, orientation_speed_rad_s=None) -> PlanResult:
    """Straight TCP move from FK(q_start) to target at ``speed_m_s`` [m/s].

    ``orientation_speed_rad_s`` bounds how fast the TCP turns [rad/s] (default
    :data:`DEFAULT_ORIENTATION_SPEED_RAD_S`); it reaches either speed in
    DEFAULT_RAMP_S unless ``accel_m_s2`` is given.

    target: (4, 4) pose for an arm, (3,) or (4, 4) for a leg (position only).
    The configuration (branch) of q_start is kept throughout. When the line
    cannot be completed, ``failed_index`` is the index of the last sample of
    the returned (feasible, resting) trajectory, 0 when there is none.
    """
    q_start = check_joints(model, q_start, "start joints")
    goal = target_pose(model, target)
    speed = check_speed(speed_m_s)
    accel = None if accel_m_s2 is None else check_accel(accel_m_s2)
    omega = DEFAULT_ORIENTATION_SPEED_RAD_S if orientation_speed_rad_s is None else \
        check_orientation_speed(orientation_speed_rad_s)
    override = check_override(speed_override)
    dt = 1.0 / check_rate(rate_hz)
    invalid = invalid_joints(model, q_start, "start")
    if invalid is not None:
        return invalid
    start = target_pose(model, model.fk(q_start))
    label = label_of(model, q_start, start)
    segment = plan_line(model, q_start, label, Line.between(start, goal), speed, accel,
                        override, dt, omega)
    if segment.stop is None:
        message = f"Linear move of {segment.trajectory.duration:.2f} s."
        if segment.slowed:
            message += " " + segment.slowed_note
        return PlanResult(PlanStatus.OK, message, segment.trajectory, 1.0, None, segment.slowed)
    stop = segment.stop
    last = 0 if segment.trajectory is None else len(segment.trajectory) - 1
    return PlanResult(stop.status, f"{stop.message} Planned {segment.fraction * 100:.1f} % "
                      "of the move.", segment.trajectory, segment.fraction, last,
                      segment.slowed)


def nominal_duration(line: Line, speed, accel, override) -> float:
    """The line's duration [s] at the commanded TCP speed, before any slowing (0: no motion).

    Weighs the segments of a path by time, so that a turn on the spot counts as
    much as the time it takes.
    """
    if line.length_m < 1e-12 and line.angle_rad < 1e-12:
        return 0.0
    return trapezoid(*_path_bounds(line, speed, accel, override)).duration


def _path_bounds(line: Line, speed, accel, override,
                 omega=DEFAULT_ORIENTATION_SPEED_RAD_S) -> tuple[float, float]:
    """Bounds on ds/dt [1/s] and d2s/dt2 [1/s^2] from the TCP's speed and acceleration
    and its orientation speed ``omega`` [rad/s]."""
    accel = speed / DEFAULT_RAMP_S if accel is None else accel
    v_s, a_s = math.inf, math.inf
    if line.length_m > 0:
        v_s = speed * override / line.length_m
        a_s = accel * override**2 / line.length_m
    if line.angle_rad > 0:
        v_s = min(v_s, omega * override / line.angle_rad)
        a_s = min(a_s, omega / DEFAULT_RAMP_S * override**2 / line.angle_rad)
    return v_s, a_s


def plan_line(model, q_start, label, line: Line, speed, accel, override, dt,
              omega=DEFAULT_ORIENTATION_SPEED_RAD_S) -> Segment:
    """MoveL along ``line`` in configuration ``label``, stopping where it cannot go on.

    speed [m/s] and accel [m/s^2] (None: reach the speed in DEFAULT_RAMP_S) of
    the TCP, checked; q_start [rad] within the ranges; dt [s] the sample period.
    """
    if line.length_m < 1e-12 and line.angle_rad < 1e-12:
        return Segment(at_rest(model, q_start, dt), 1.0, None, False, "")
    v_s, a_s = _path_bounds(line, speed, accel, override, omega)
    vmax = model.max_speed * override
    amax = model.max_accel * override**2
    law = trapezoid(v_s, a_s).on_period(dt)
    times, s, _ = law.sample(dt)
    q, stop = _track(model, q_start, label, line, s, vmax * dt * MAX_SLOWDOWN)
    if stop is not None:
        return _partial_line(model, q_start, label, line, speed, accel, override, dt, stop,
                                 omega)
    ratio_v, ratio_a = limit_ratios(q, dt, vmax, amax)
    if within_limits(ratio_v, ratio_a):
        return Segment(sampled_trajectory(model, times, q, line.position(s), dt), 1.0, None,
                       False, "")
    # Too fast for a joint somewhere: slow the path there (and only there), then resample.
    # A short line has few samples; the speed limit curve needs a grid of its own.
    grid = s if len(s) >= MIN_GRID_NODES else np.linspace(0.0, 1.0, MIN_GRID_NODES)
    q_grid = q
    if grid is not s:
        q_grid, stop = _track(model, q_start, label, line, grid, vmax * dt * MAX_SLOWDOWN)
        if stop is not None:
            return _partial_line(model, q_start, label, line, speed, accel, override, dt,
                                 stop, omega)
    u_limit, _ = speed_limit_curve(grid, q_grid, v_s, vmax * LIMIT_MARGIN)
    try:
        law = slowed_law(grid, q_grid, u_limit, a_s, amax * LIMIT_MARGIN)
    except StandstillError as exc:
        return _standstill(model, q_grid, line, grid, exc)
    converged, worst = False, math.inf
    for _ in range(MAX_RETIMING_ROUNDS):
        law = law.on_period(dt)
        try:
            times, s, _ = law.sample(dt)
        except TrajectoryTooLongError as exc:  # slowed to a crawl: the joints barely follow
            stop = Stop(PlanStatus.SPEED_LIMITS, f"Slowed to keep the joints within their "
                        f"limits, {str(exc).removeprefix('the ')}.", 0.0)
            return Segment(None, 0.0, stop, False, "")
        q, stop = _track(model, q_start, label, line, s, vmax * dt * MAX_SLOWDOWN)
        if stop is not None:
            return _partial_line(model, q_start, label, line, speed, accel, override, dt,
                                 stop, omega)
        ratio_v, ratio_a = limit_ratios(q, dt, vmax, amax)
        converged = within_limits(ratio_v, ratio_a)
        if converged or stalled(worst, ratio_v, ratio_a):
            break
        worst = max(ratio_v, ratio_a)
        # Sampling the profile was slightly too fast: play all of it a little slower.
        law = law.stretched(stretch_factor(ratio_v, ratio_a) * (1.0 + 1e-3))
    if not converged:
        # Each round only slows the motion, which cures any excess that scales with time;
        # what is left is a step in q(s) below the jump threshold. Nothing of the line is
        # offered: cutting it before the step would mean repeating all these rounds.
        sample, joint = worst_sample(q, dt, vmax, amax)
        where = mm_text(line.position(s[[sample]])[0])
        stop = Stop(PlanStatus.SPEED_LIMITS, f"Near {where} "
                    f"{not_converged_text(ratio_v, ratio_a, model.joint_names[joint])}.", 0.0)
        return Segment(None, 0.0, stop, False, "")
    trajectory = sampled_trajectory(model, times, q, line.position(s), dt)
    return Segment(trajectory, 1.0, None, True,
                   _slowed_note(model, trajectory, line, s, v_s, a_s, vmax))


def _slowed_note(model, trajectory, line, s, v_s, a_s, vmax) -> str:
    """Where the sampled TCP runs slowest against the commanded trapezoid, and for which joint.

    The commanded path speed at s is min(v_s, sqrt(2 a_s s), sqrt(2 a_s (1 - s))) [1/s]
    (the unslowed trapezoid); the sampled one is the central difference of s.
    """
    dt = 1.0 / trajectory.rate_hz
    sampled = np.zeros_like(s)
    sampled[1:-1] = (s[2:] - s[:-2]) / (2 * dt)
    commanded = np.minimum(v_s, np.sqrt(2 * a_s * np.minimum(s, 1.0 - s)))
    inner = np.arange(1, len(s) - 1)
    inner = inner[commanded[inner] > 0]
    if not inner.size:
        return "The TCP was slowed to keep the joints within their speed limits."
    ratios = sampled[inner] / commanded[inner]
    where = int(inner[np.argmin(ratios)])
    slowest = min(float(np.min(ratios)), 1.0)
    joint = int(np.argmax(np.abs(trajectory.qd[where]) / vmax))
    return (f"The TCP was slowed to {slowest * 100:.0f} % of the commanded speed near "
            f"{mm_text(line.position(s[[where]])[0])} to keep "
            f"{model.joint_names[joint]} within its speed limit.")


def _standstill(model, q_grid, line, grid, exc: StandstillError) -> Segment:
    """A line whose speed limit curve comes to rest inside it: nothing of it is offered."""
    where = mm_text(line.position(np.array([exc.s]))[0])
    q = q_grid[int(np.argmin(np.abs(grid - exc.s)))]
    nearness = near_singularity(model, q)
    if nearness.near:
        stop = Stop(PlanStatus.SINGULAR, f"At {where} the path passes {nearness.first}: the joints "
                    "cannot follow it at any TCP speed.", 0.0)
    else:
        stop = Stop(PlanStatus.SPEED_LIMITS, f"At {where} the joints cannot follow the path "
                    "at any TCP speed within their limits.", 0.0)
    return Segment(None, 0.0, stop, False, "")


def _track(model, q_start, label, line, s, step_limit):
    """IK of every sample in the start's configuration: (q (N, n), None) or (None, Stop)."""
    q, index, code = follow(model, line.targets(s), q_start, label, step_limit)
    if code == path_kernels.TRACK_OK:
        return q, None
    s_good = 0.0 if index == 0 else float(s[index - 1])
    where = mm_text(line.position(s[[index]])[0])
    status, reason = explain_stop(model, label, q_start, q, index, code, step_limit)
    return None, Stop(status, f"At {where} {reason}.", s_good)


def _partial_line(model, q_start, label, line, speed, accel, override, dt, stop,
                  omega) -> Segment:
    """The part of ``line`` before ``stop``, replanned to end at rest there."""
    trajectory = None
    if stop.s > 0:
        shorter = plan_line(model, q_start, label, line.cut(stop.s), speed, accel, override, dt,
                            omega)
        if shorter.stop is None:
            trajectory = shorter.trajectory
    fraction = stop.s if trajectory is not None else 0.0
    return Segment(trajectory, fraction, stop, False, "")
