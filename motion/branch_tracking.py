"""Keeping one configuration (IK branch) along a sampled Cartesian motion.

Per sample, the in-limit solution with the start's branch label nearest the
previous sample is taken (:func:`motion.path_kernels.track_branch`); the
result says where and why that stops.
"""

from __future__ import annotations

import numpy as np

from motion import path_kernels

# A joint needing more than this many times its speed limit at the commanded
# TCP speed is a jump (or a singularity), not something to slow down for.
MAX_SLOWDOWN = 10.0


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
    weight = 1.0 / model.max_speed
    found = model.ik_all_detailed(targets, respect_limits=True, q_ref=q_start, branch=label)
    result = path_kernels.track_branch(found.q, found.labels, found.within, label, q_start,
                                       step_limit, weight)
    if result[2] == path_kernels.TRACK_OK:
        return result
    found = model.ik_all_detailed(targets, respect_limits=False, q_ref=q_start)
    return path_kernels.track_branch(found.q, found.labels, found.within, label, q_start,
                                     step_limit, weight)
