"""Paths through waypoints: MoveJ to the first, then MoveL to each next one, stopping at each.

The path runs in the configuration nearest the start joints among those that
carry all of it; when none does, the result names what stops each.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from errors import InputError
from motion.movej import movej_trajectory
from motion.movel import Line, Stop, nominal_duration, plan_line
from motion.plan_checks import (
    DEFAULT_RATE_HZ,
    check_joints,
    check_override,
    check_rate,
    check_speed,
    invalid_joints,
    target_pose,
)
from motion.plan_result import PlanResult, PlanStatus, unreachable_status
from motion.trajectory import Trajectory, check_length, concatenate


@dataclass(frozen=True)
class _BranchAttempt:
    """One configuration tried for a whole path."""

    configuration: str
    q_first: np.ndarray
    segments: tuple[Trajectory, ...]
    stop: Stop | None
    failed_waypoint: int | None
    fraction: float
    slowed: bool


def plan_path(model, q_start, waypoints, speed_m_s, rate_hz=DEFAULT_RATE_HZ,
              speed_override=1.0) -> PlanResult:
    """MoveJ from q_start to the first waypoint, then MoveL to each next one, stopping at each.

    waypoints: (4, 4) poses for an arm, (3,) positions for a leg. The path runs
    in the configuration nearest q_start among those that carry all of it;
    when none does, the result names what stops each. ``failed_index`` is the
    index of the waypoint the path could not reach (None when OK or INVALID);
    ``fraction`` weighs the segments by their duration at the commanded speed,
    so a turn on the spot counts as much as the time it takes.
    """
    q_start = check_joints(model, q_start, "start joints")
    targets = [target_pose(model, w) for w in waypoints]
    if not targets:
        raise InputError("a path needs at least one waypoint")
    speed = check_speed(speed_m_s)
    override = check_override(speed_override)
    dt = 1.0 / check_rate(rate_hz)
    invalid = invalid_joints(model, q_start, "start")
    if invalid is not None:
        return invalid
    first = model.ik_all_detailed(targets[0], respect_limits=True, q_ref=q_start)
    if first.count == 0:
        explained = model.ik(targets[0], q_start)
        return PlanResult(unreachable_status(explained.status),
                          f"Waypoint 1: {explained.message}", None, 0.0, 0)
    order = np.argsort(model.joint_distance(first.q, q_start), kind="stable")
    # The fraction of a path is weighed by time: a turn on the spot has no length.
    weights = np.array([nominal_duration(Line.between(a, b), speed, None, override)
                        for a, b in zip(targets, targets[1:], strict=False)])
    # Refused before any segment is sampled: a crawl would allocate for hours of samples.
    check_length(float(weights.sum()), dt, f"at {speed * 1000:g} mm/s and "
                 f"{override * 100:g} % override the path")
    attempts = []
    for index in order:
        attempt = _try_branch(model, first.q[index], int(first.labels[index]), targets, weights,
                              speed, override, dt)
        if attempt.stop is None:
            return _path_result(model, q_start, attempt, override, dt, len(targets))
        attempts.append(attempt)
    best = max(attempts, key=lambda a: a.fraction)  # stable: the nearest among the furthest
    return _path_failure(model, q_start, best, attempts, override, dt)


def _try_branch(model, q_first, label, targets, weights, speed, override, dt) -> _BranchAttempt:
    """The path in one configuration; weights [s]: each segment's share of the fraction."""
    segments = []
    q = q_first
    slowed = False
    total = float(weights.sum())
    for i in range(1, len(targets)):
        line = Line.between(targets[i - 1], targets[i])
        segment = plan_line(model, q, label, line, speed, None, override, dt)
        if segment.trajectory is not None:
            segments.append(segment.trajectory)
            q = segment.trajectory.q[-1]
        slowed = slowed or segment.slowed
        if segment.stop is not None:
            done = float(weights[: i - 1].sum()) + segment.fraction * weights[i - 1]
            fraction = float(done / total) if total > 0 else (i - 1) / (len(targets) - 1)
            return _BranchAttempt(model.configuration_name(label), q_first, tuple(segments),
                                  segment.stop, i, fraction, slowed)
    return _BranchAttempt(model.configuration_name(label), q_first, tuple(segments), None, None,
                          1.0, slowed)


def _path_result(model, q_start, attempt, override, dt, count) -> PlanResult:
    approach = movej_trajectory(model, q_start, attempt.q_first, override, dt)
    trajectory = concatenate((approach, *attempt.segments))
    config = f" in configuration {attempt.configuration}" if attempt.configuration else ""
    message = (f"Path of {count} waypoints{config}: {trajectory.duration:.2f} s "
               f"({approach.duration:.2f} s joint move to the first waypoint).")
    if attempt.slowed:
        message += " The TCP was slowed in places to keep the joints within their speed limits."
    return PlanResult(PlanStatus.OK, message, trajectory, 1.0, None, attempt.slowed)


def _path_failure(model, q_start, best, attempts, override, dt) -> PlanResult:
    approach = movej_trajectory(model, q_start, best.q_first, override, dt)
    trajectory = concatenate((approach, *best.segments))
    lines = []
    for i, a in enumerate(attempts):
        line = (f"{a.configuration or 'solution ' + str(i + 1)} stops before waypoint "
                f"{a.failed_waypoint + 1}: {a.stop.message[0].lower()}{a.stop.message[1:-1]}")
        if line not in lines:  # 2*pi twins of one configuration often stop alike
            lines.append(line)
    stops = "; ".join(lines)
    head = ("No configuration carries the whole path" if len(attempts) > 1
            else "The path cannot be carried out")
    message = f"{head} ({best.fraction * 100:.1f} % at best): {stops}."
    return PlanResult(best.stop.status, message, trajectory, best.fraction, best.failed_waypoint,
                      best.slowed)
