"""A timed path: targets given as a function of time, followed in the start's configuration.

When a joint would be too fast the whole motion is played slower, never
faster than given (the leg's step, :mod:`programs.foot_steps`, is one).
"""

from __future__ import annotations

import math

import numpy as np

from motion import path_kernels
from motion.branch_tracking import MAX_SLOWDOWN, explain_stop, follow, label_of
from motion.plan_checks import (
    DEFAULT_RATE_HZ,
    check_duration,
    check_joints,
    check_override,
    check_rate,
    invalid_joints,
    target_pose,
)
from motion.plan_result import PlanResult, PlanStatus, mm_text
from motion.retiming import (
    MAX_RETIMING_ROUNDS,
    limit_ratios,
    not_converged_text,
    stalled,
    stretch_factor,
    within_limits,
    worst_sample,
)
from motion.trajectory import check_length, sampled_trajectory

# Fewest samples a phase of a timed motion gets (see plan_timed_path's shortest_phase_s):
# fewer would leave its motion between the samples, or outside them altogether.
MIN_PHASE_SAMPLES = 10


def plan_timed_path(model, q_start, target_at, duration_s, rate_hz=DEFAULT_RATE_HZ,
                    speed_override=1.0, shortest_phase_s=None) -> PlanResult:
    """Follow targets given as a function of time, in the configuration of q_start.

    ``target_at(times)`` maps (N,) times [s] in [0, duration_s] to (N, 4, 4)
    poses or (N, 3) positions; it must start at FK(q_start) and end at rest.
    When a joint would be too fast the whole motion is played slower (reported
    as ``slowed``), never faster than given. A motion that stays too fast however
    slow it is played (a step in the targets) is SPEED_LIMITS. duration_s [s] is
    checked by :func:`motion.plan_checks.check_duration`. Nothing of a motion that
    stops is returned (``trajectory`` None, ``failed_index`` 0); the message says
    when, where and why it stops, as MoveL's does. ``shortest_phase_s`` [s], the
    shortest stretch of the targets that moves on its own (a swing, a stance): the
    motion is played slower when that stretch would get fewer than
    MIN_PHASE_SAMPLES samples at the rate, so that the trajectory holds the motion.
    """
    q_start = check_joints(model, q_start, "start joints")
    duration_s = check_duration(duration_s)
    override = check_override(speed_override)
    dt = 1.0 / check_rate(rate_hz)
    invalid = invalid_joints(model, q_start, "start")
    if invalid is not None:
        return invalid
    label = label_of(model, q_start, target_pose(model, model.fk(q_start)))
    vmax, amax = model.max_speed * override, model.max_accel * override**2
    factor = 1.0 / override
    resampled = False
    if shortest_phase_s is not None and shortest_phase_s * factor < MIN_PHASE_SAMPLES * dt:
        factor = MIN_PHASE_SAMPLES * dt / shortest_phase_s
        resampled = True
    slowed = False
    worst = math.inf
    for _ in range(MAX_RETIMING_ROUNDS):
        check_length(duration_s * factor, dt)
        count = max(math.ceil(duration_s * factor / dt - 1e-9), 1)
        times = np.arange(count + 1) * dt
        given = np.minimum(times / (count * dt) * duration_s, duration_s)
        targets = np.asarray(target_at(given), float)
        step_limit = vmax * dt * MAX_SLOWDOWN
        q, index, code = follow(model, targets, q_start, label, step_limit)
        if code != path_kernels.TRACK_OK:
            status, reason = explain_stop(model, label, q_start, q, index, code, step_limit)
            return PlanResult(status, f"The motion stops at {given[index]:.2f} s: at "
                              f"{mm_text(_position(targets, index))} {reason}.", None,
                              float(given[index] / duration_s), 0)
        ratio_v, ratio_a = limit_ratios(q, dt, vmax, amax)
        if within_limits(ratio_v, ratio_a):
            tcp = targets if targets.ndim == 2 else targets[:, :3, 3]
            trajectory = sampled_trajectory(model, times, q, tcp, dt)
            message = f"Motion of {trajectory.duration:.2f} s."
            reasons = []
            if resampled:
                reasons.append(f"to give its shortest phase ({shortest_phase_s * 1000:.3g} ms) "
                               f"at least {MIN_PHASE_SAMPLES} samples at {1 / dt:g} Hz")
            if slowed:
                reasons.append("to keep the joints within their speed and acceleration limits")
            if reasons:
                message += (f" Played {factor * override:.2f} times slower than asked "
                            f"{' and '.join(reasons)}.")
            return PlanResult(PlanStatus.OK, message, trajectory, 1.0, None,
                              slowed or resampled)
        if stalled(worst, ratio_v, ratio_a):
            break
        worst = max(ratio_v, ratio_a)
        factor *= stretch_factor(ratio_v, ratio_a) * 1.01
        slowed = True
    # Each round slows by the excess, which cures any excess that scales with time: what
    # is left is a step in the targets (or in their joints) below the jump threshold.
    index, _ = worst_sample(q, dt, vmax, amax)
    return PlanResult(PlanStatus.SPEED_LIMITS, f"At {given[index]:.2f} s, at "
                      f"{mm_text(_position(targets, index))}, "
                      f"{not_converged_text(ratio_v, ratio_a)}.", None, 0.0, 0)


def _position(targets, index) -> np.ndarray:
    """The TCP position [m] of target ``index`` ((N, 3) positions or (N, 4, 4) poses)."""
    return targets[index] if targets.ndim == 2 else targets[index, :3, 3]
