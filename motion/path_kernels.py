"""Compiled per-sample loops of the Cartesian planner.

Both loops carry a state from one sample to the next (the previous joints, the
reachable path speed), so they cannot be vectorised; numba keeps a 1000-sample
path well under a millisecond.
"""

from __future__ import annotations

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)

# Stop codes of :func:`track_branch`.
TRACK_OK = 0
TRACK_NO_SOLUTION = 1  # no IK solution at all: outside the workspace
TRACK_LABEL_LOST = 2  # solutions exist, none in the start's configuration
TRACK_OUTSIDE_LIMITS = 3  # the configuration exists, a joint is outside its range
TRACK_JUMP = 4  # the nearest solution is further than a joint may move in one step


@numba.njit(cache=True)
def track_branch(q, labels, within, label, q_start, step_limit, weight):
    """Follow one configuration through a batch of IK solutions.

    q (N, m, n) [rad] NaN-padded, labels (N, m), within (N, m): the output of
    ``ik_all_detailed(..., respect_limits=False)``. Per sample, the solution
    with ``label`` nearest the previous sample (distance weighted by
    ``weight`` [s/rad]) is taken. Returns (chosen (N, n), stop index, stop
    code); on a stop, rows from the stop index on are NaN and row ``stop``
    holds the offending candidate (or NaN when there is none).
    """
    n_samples, m, n = q.shape
    chosen = np.full((n_samples, n), np.nan)
    previous = q_start.copy()
    for k in range(n_samples):
        best = -1
        best_distance = np.inf
        any_solution = False
        for s in range(m):
            if labels[k, s] < 0:
                continue
            any_solution = True
            if labels[k, s] != label:
                continue
            distance = 0.0
            for j in range(n):
                delta = (q[k, s, j] - previous[j]) * weight[j]
                distance += delta * delta
            if distance < best_distance:
                best_distance = distance
                best = s
        if best < 0:
            return chosen, k, TRACK_LABEL_LOST if any_solution else TRACK_NO_SOLUTION
        chosen[k] = q[k, best]
        if not within[k, best]:
            return chosen, k, TRACK_OUTSIDE_LIMITS
        for j in range(n):
            if abs(q[k, best, j] - previous[j]) > step_limit[j]:
                return chosen, k, TRACK_JUMP
        previous[:] = q[k, best]
    return chosen, n_samples, TRACK_OK


@numba.njit(cache=True)
def _accel_bounds(qp, qpp, u, a_path, amax):
    """Bounds on s'' at one node for s'^2 = u: |q'' u + q' s''| <= amax, |s''| <= a_path."""
    low = -a_path
    high = a_path
    for j in range(qp.shape[0]):
        rest = qpp[j] * u
        if abs(qp[j]) < 1e-12:
            continue
        first = (amax[j] - rest) / qp[j]
        second = (-amax[j] - rest) / qp[j]
        if qp[j] > 0:
            high = min(high, first)
            low = max(low, second)
        else:
            high = min(high, second)
            low = max(low, first)
    return low, high


@numba.njit(cache=True)
def reachable_speed(ds, qp, qpp, u_limit, a_path, amax):
    """Largest s'^2 per node from rest to rest, by forward and backward integration.

    ds (M,) grid steps in s; qp, qpp (M+1, n) dq/ds and d2q/ds2 at the nodes;
    u_limit (M+1,) the velocity limit curve s'^2 [1/s^2]; a_path the path's
    own bound on |s''| [1/s^2]; amax (n,) joint accelerations [rad/s^2].
    Within a step s'' is constant, so s'^2 is linear in s.
    """
    nodes = u_limit.shape[0]
    forward = np.zeros(nodes)
    for i in range(nodes - 1):
        low, high = _accel_bounds(qp[i], qpp[i], forward[i], a_path, amax)
        forward[i + 1] = min(u_limit[i + 1], max(forward[i] + 2.0 * ds[i] * max(high, 0.0), 0.0))
    u = forward.copy()
    u[nodes - 1] = 0.0
    for i in range(nodes - 2, -1, -1):
        low, high = _accel_bounds(qp[i + 1], qpp[i + 1], u[i + 1], a_path, amax)
        u[i] = min(u[i], max(u[i + 1] - 2.0 * ds[i] * min(low, 0.0), 0.0))
    return u
