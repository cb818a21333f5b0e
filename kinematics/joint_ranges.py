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


def equivalents_capacity(lower: np.ndarray, upper: np.ndarray) -> int:
    """How many 2*pi-equivalents of one solution can lie in the ranges at most."""
    widths = np.asarray(upper) - np.asarray(lower) + 2 * LIMIT_SLACK_RAD
    return int(np.prod(np.floor(widths / TWO_PI) + 1))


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
def expand_into_ranges(theta, labels, offset, lower, upper, respect_limits, capacity):
    """Joint values for model angles: every in-range 2*pi-equivalent, duplicates removed.

    theta: (N, m, n) model angles, NaN rows absent; labels: (N, m).
    Returns q (N, capacity, n) NaN-padded, labels (N, capacity) (-1 absent),
    within (N, capacity) bool, and the per-pose counts (N,).
    With ``respect_limits`` False, a joint with no equivalent in range takes
    the one nearest its range and the solution is marked not within limits.
    """
    n_pose, m, n = theta.shape
    q_out = np.full((n_pose, capacity, n), np.nan)
    label_out = np.full((n_pose, capacity), -1, dtype=np.int64)
    within = np.zeros((n_pose, capacity), dtype=np.bool_)
    counts = np.zeros(n_pose, dtype=np.int64)
    per_joint = np.empty((n, 8))
    per_count = np.empty(n, dtype=np.int64)
    index = np.empty(n, dtype=np.int64)
    candidate = np.empty(n)
    for p in range(n_pose):
        for s in range(m):
            if labels[p, s] < 0:
                continue
            inside = True
            for j in range(n):
                q = theta[p, s, j] - offset[j]
                c = _joint_candidates(q, lower[j], upper[j], per_joint[j])
                if c == 0:
                    inside = False
                    if respect_limits:
                        break
                    per_joint[j, 0] = _nearest_to_range(q, lower[j], upper[j])
                    c = 1
                per_count[j] = c
            if respect_limits and not inside:
                continue
            index[:] = 0
            while True:
                for j in range(n):
                    candidate[j] = per_joint[j, index[j]]
                duplicate = False
                for r in range(counts[p]):
                    worst = 0.0
                    for j in range(n):
                        worst = max(worst, abs(q_out[p, r, j] - candidate[j]))
                    if worst < DUPLICATE_RAD:
                        duplicate = True
                        break
                if not duplicate and counts[p] < capacity:
                    r = counts[p]
                    q_out[p, r, :] = candidate
                    label_out[p, r] = labels[p, s]
                    within[p, r] = inside
                    counts[p] += 1
                # next combination of equivalents (odometer)
                j = 0
                while j < n:
                    index[j] += 1
                    if index[j] < per_count[j]:
                        break
                    index[j] = 0
                    j += 1
                if j == n:
                    break
    return q_out, label_out, within, counts
