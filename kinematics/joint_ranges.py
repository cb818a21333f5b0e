"""Joint ranges that are not centred on zero or span more than one turn.

An analytic solver returns each joint angle modulo 2*pi. A joint whose range
is 85..250 deg or -350..350 deg must see every 2*pi-equivalent that lies in its
range as a solution of its own, and must never lose one by wrapping to
[-pi, pi) first (the toolbox's solvers do, and reject valid solutions).
"""

from __future__ import annotations

import math

import numba
import numpy as np

TWO_PI = 2.0 * math.pi
# A value this far past a limit is rounding, not a violation; it is clipped.
LIMIT_SLACK_RAD = 1e-9
# Solutions closer than this (max over joints) are one configuration.
DUPLICATE_RAD = 1e-6


@numba.njit(cache=True)
def _joint_candidates(q, lower, upper, out):
    """2*pi-equivalents of q inside [lower, upper]; returns the count."""
    k_low = math.ceil((lower - LIMIT_SLACK_RAD - q) / TWO_PI)
    k_high = math.floor((upper + LIMIT_SLACK_RAD - q) / TWO_PI)
    count = 0
    for k in range(k_low, k_high + 1):
        value = q + k * TWO_PI
        out[count] = min(max(value, lower), upper)
        count += 1
    return count


@numba.njit(cache=True)
def _nearest_to_range(q, lower, upper):
    """The 2*pi-equivalent of q nearest to [lower, upper] (for a q with none inside)."""
    below = q + math.ceil((lower - q) / TWO_PI) * TWO_PI  # first one above lower
    above = below - TWO_PI  # last one below lower
    if below - upper < lower - above:
        return below
    return above


@numba.njit(cache=True)
def _joint_options(theta, offset, lower, upper, respect_limits, per_joint, per_count):
    """Fill the per-joint candidate lists of one solution; returns (usable, inside)."""
    inside = True
    for j in range(theta.shape[0]):
        q = theta[j] - offset[j]
        c = _joint_candidates(q, lower[j], upper[j], per_joint[j])
        if c == 0:
            inside = False
            if respect_limits:
                return False, False
            per_joint[j, 0] = _nearest_to_range(q, lower[j], upper[j])
            c = 1
        per_count[j] = c
    return True, inside


@numba.njit(cache=True)
def _count_bound(theta, labels, offset, lower, upper, respect_limits):
    """An upper bound on the solutions one pose expands to (before removing duplicates)."""
    n = theta.shape[1]
    per_joint = np.empty((n, 8))
    per_count = np.empty(n, dtype=np.int64)
    bound = 0
    for s in range(theta.shape[0]):
        if labels[s] < 0:
            continue
        usable, _ = _joint_options(theta[s], offset, lower, upper, respect_limits,
                                   per_joint, per_count)
        if usable:
            bound += np.prod(per_count)
    return bound


@numba.njit(cache=True)
def _expand_pose(theta, labels, offset, lower, upper, respect_limits, q_out, label_out, within):
    """Write one pose's distinct in-range solutions; returns their count."""
    n = theta.shape[1]
    per_joint = np.empty((n, 8))
    per_count = np.empty(n, dtype=np.int64)
    index = np.empty(n, dtype=np.int64)
    count = 0
    for s in range(theta.shape[0]):
        if labels[s] < 0:
            continue
        usable, inside = _joint_options(theta[s], offset, lower, upper, respect_limits,
                                        per_joint, per_count)
        if not usable:
            continue
        index[:] = 0
        while True:
            for j in range(n):
                q_out[count, j] = per_joint[j, index[j]]
            duplicate = False
            for other in range(count):
                worst = 0.0
                for j in range(n):
                    worst = max(worst, abs(q_out[other, j] - q_out[count, j]))
                if worst < DUPLICATE_RAD:
                    duplicate = True
                    break
            if duplicate:
                q_out[count, :] = np.nan
            else:
                label_out[count] = labels[s]
                within[count] = inside
                count += 1
            j = 0  # next combination of equivalents (an odometer over the joints)
            while j < n:
                index[j] += 1
                if index[j] < per_count[j]:
                    break
                index[j] = 0
                j += 1
            if j == n:
                break
    return count


@numba.njit(cache=True)
def _bounds_serial(theta, labels, offset, lower, upper, respect_limits, bounds):
    for p in range(theta.shape[0]):
        bounds[p] = _count_bound(theta[p], labels[p], offset, lower, upper, respect_limits)


@numba.njit(cache=True, parallel=True)
def _bounds_parallel(theta, labels, offset, lower, upper, respect_limits, bounds):
    for p in numba.prange(theta.shape[0]):
        bounds[p] = _count_bound(theta[p], labels[p], offset, lower, upper, respect_limits)


@numba.njit(cache=True)
def _expand_serial(theta, labels, offset, lower, upper, respect_limits, q, lab, within, counts):
    for p in range(theta.shape[0]):
        counts[p] = _expand_pose(theta[p], labels[p], offset, lower, upper, respect_limits,
                                 q[p], lab[p], within[p])


@numba.njit(cache=True, parallel=True)
def _expand_parallel(theta, labels, offset, lower, upper, respect_limits, q, lab, within, counts):
    for p in numba.prange(theta.shape[0]):
        counts[p] = _expand_pose(theta[p], labels[p], offset, lower, upper, respect_limits,
                                 q[p], lab[p], within[p])


def expand_into_ranges(theta, labels, offset, lower, upper, respect_limits: bool,
                       parallel: bool = False):
    """Joint values for model angles: every in-range 2*pi-equivalent, duplicates removed.

    theta: (N, m, n) model angles; labels: (N, m), -1 where a row is absent.
    Returns q (N, M, n) NaN-padded, labels (N, M) (-1 absent), within (N, M)
    bool and the per-pose counts (N,); M is the largest count.
    With ``respect_limits`` False, a joint with no equivalent in range takes
    the one nearest its range and the solution is marked not within limits.
    """
    n_pose, _, n = theta.shape
    args = (theta, labels, offset, lower, upper, respect_limits)
    bounds = np.zeros(n_pose, dtype=np.int64)
    (_bounds_parallel if parallel else _bounds_serial)(*args, bounds)
    width = max(int(bounds.max(initial=0)), 1)
    q = np.full((n_pose, width, n), np.nan)
    lab = np.full((n_pose, width), -1, dtype=np.int64)
    within = np.zeros((n_pose, width), dtype=np.bool_)
    counts = np.zeros(n_pose, dtype=np.int64)
    (_expand_parallel if parallel else _expand_serial)(*args, q, lab, within, counts)
    return q, lab, within, counts
