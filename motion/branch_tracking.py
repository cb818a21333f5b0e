"""Keeping one configuration (IK branch) along a sampled Cartesian motion.

Per sample, the in-limit solution with the start's branch label nearest the
previous sample is taken (:func:`motion.path_kernels.track_branch`); the
result says where and why that stops.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics import ik
from kinematics.ik_method import IKMethod
from motion import path_kernels
from motion.plan_checks import outside_ranges
from motion.plan_result import PlanStatus
from motion.trajectory import TrajectoryTooLongError
from robot_model import near_singularity

# A joint needing more than this many times its speed limit at the commanded
# TCP speed is a jump (or a singularity), not something to slow down for.
MAX_SLOWDOWN = 10.0
# Numeric IK costs about 0.05 ms per sample typically, up to its 20 ms bound, against the
# closed form's 1 us: a Cartesian motion of a robot without structure is kept to what
# that solves in seconds. (A 7-joint arm solved over its redundancy follows a path by
# LM from sample to sample, a few microseconds each: no such cap.)
MAX_NUMERIC_SAMPLES = 1000


def label_of(model, q, pose) -> int:
    """The branch label of the IK solution that is q itself."""
    found = model.ik_all_detailed(pose, respect_limits=False, q_ref=q)
    if found.count == 0:
        return -1
    nearest = int(np.argmin(np.max(np.abs(found.q - q), axis=1)))
    return int(found.labels[nearest])


def follow(model, targets, q_start, label, step_limit):
    """track_branch over the batch IK of targets: (q (N, n), stop index, stop code).

    The in-limit solutions of the start's branch are solved first (the common,
    fast case); only a stop is solved again with every branch and the
    out-of-limit solutions, to tell a branch flip or a joint range from the
    end of the workspace.
    """
    if model.ik_method is IKMethod.REDUNDANT:  # each sample from the previous one
        found = ik.path_set(model, targets, q_start)
        return _track(found, 0, q_start, step_limit, 1.0 / model.max_speed)
    if not model.ik_method.closed_form and len(targets) > MAX_NUMERIC_SAMPLES:
        raise TrajectoryTooLongError(
            f"the motion has {len(targets)} samples; {model.name} is solved by numeric IK, "
            f"which follows at most {MAX_NUMERIC_SAMPLES} samples: raise the speed or lower "
            "the rate")
    weight = 1.0 / model.max_speed
    found = model.ik_all_detailed(targets, respect_limits=True, q_ref=q_start, branch=label)
    result = _track(found, label, q_start, step_limit, weight)
    if result[2] == path_kernels.TRACK_OK:
        return result
    found = model.ik_all_detailed(targets, respect_limits=False, q_ref=q_start)
    return _track(found, label, q_start, step_limit, weight)


def _track(found, label, q_start, step_limit, weight):
    # Contiguous copies: the solution set is a slice whose layout varies with its width,
    # and each layout would be a kernel signature of its own, compiled on first use.
    c = np.ascontiguousarray
    return path_kernels.track_branch(c(found.q), c(found.labels), c(found.within), int(label),
                                     c(q_start, dtype=float), c(step_limit, dtype=float),
                                     c(weight, dtype=float))


def explain_stop(model, label, q_start, q, index, code, step_limit) -> tuple[PlanStatus, str]:
    """Why :func:`follow` stopped at sample ``index``: a status and a clause for the operator.

    q (N, n) [rad] as :func:`follow` returned it (row ``index`` the offending
    candidate); the clause follows 'At <where> ' in a sentence (no final period).
    """
    previous = q_start if index == 0 else q[index - 1]
    if code == path_kernels.TRACK_NO_SOLUTION:
        return PlanStatus.UNREACHABLE, "the path leaves the workspace"
    if code == path_kernels.TRACK_OUTSIDE_LIMITS:
        return (PlanStatus.JOINT_LIMITS,
                f"a joint leaves its range: {'; '.join(outside_ranges(model, q[index]))}")
    config = model.configuration_name(label) or "the start configuration"
    nearness = near_singularity(model, previous)
    if code == path_kernels.TRACK_LABEL_LOST:
        if nearness.names:  # a named one: the branch ends there (the condition cannot tell)
            return (PlanStatus.SINGULAR,
                    f"the path crosses {nearness.first}, beyond which {config} does not continue")
        return (PlanStatus.BRANCH_FLIP,
                f"the configuration {config} ceases to exist; going on would flip it")
    step = q[index] - previous
    wrapped = step - 2 * np.pi * np.round(step / (2 * np.pi))
    jumping = np.abs(step) > step_limit
    if np.all(np.abs(wrapped[jumping]) <= step_limit[jumping]):
        # The joint would go on smoothly, but past its range: only its 2*pi twin is inside.
        joint = int(np.argmax(jumping))
        side = model.limits[joint, 1] if wrapped[joint] > 0 else model.limits[joint, 0]
        return (PlanStatus.JOINT_LIMITS,
                f"{model.joint_names[joint]} reaches its limit of {math.degrees(side):g} deg")
    names = ", ".join(n for n, bad in zip(model.joint_names, jumping, strict=True) if bad)
    if nearness.near:
        return (PlanStatus.SINGULAR, f"the path passes {nearness.first}: {names} would have to "
                f"move more than {MAX_SLOWDOWN:g} times faster than allowed")
    return (PlanStatus.JOINT_JUMP, f"{names} would jump by "
            f"{math.degrees(float(np.max(np.abs(step[jumping])))):.1f} deg between two samples")
