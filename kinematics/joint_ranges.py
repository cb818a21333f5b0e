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

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)

TWO_PI = 2.0 * math.pi
TURNS_PER_RAD = 1.0 / TWO_PI  # a product is cheaper than a division; the slack covers the ulp
# A value this far past a limit is rounding, not a violation; it is clipped.
LIMIT_SLACK_RAD = 1e-9
# Solutions closer than this (max over joints) are one configuration.
DUPLICATE_RAD = 1e-6


def equivalents_bound(lower, upper, on_limits: bool = True) -> int:
    """How many 2*pi-equivalents of one solution can lie in the ranges at most.

    A range exactly one turn wide (J4 of the ER50, -180..180 deg) holds two
    equivalents only for an angle on its limits; ``on_limits`` False leaves
    that case out, which bounds the generic solution.
    """
    slack = 2 * LIMIT_SLACK_RAD if on_limits else -2 * LIMIT_SLACK_RAD
    widths = np.asarray(upper) - np.asarray(lower) + slack
    return int(np.prod(np.floor(widths / TWO_PI) + 1))


@numba.njit(cache=True, error_model="numpy", inline="always")
def _joint_candidates(q, lower, upper, out, row):
    """2*pi-equivalents of q inside [lower, upper], into out[row]; returns the count.

    At most out.shape[1] of them: the robot file's ranges are bounded
    (kinematics/spec.py: MAX_LIMIT_DEG, MAX_EQUIVALENTS) well below the scratch
    width, and the clamp keeps a range wider than that from writing past it.
    """
    k_low = math.ceil((lower - LIMIT_SLACK_RAD - q) * TURNS_PER_RAD)
    k_high = min(math.floor((upper + LIMIT_SLACK_RAD - q) * TURNS_PER_RAD),
                 k_low + out.shape[1] - 1)
    count = 0
    for k in range(k_low, k_high + 1):
        value = q + k * TWO_PI
        out[row, count] = min(max(value, lower), upper)
        count += 1
    return count


@numba.njit(cache=True, error_model="numpy", inline="always")
def fits_range(value, ranges, j):
    """Whether model angle ``value`` of joint ``j`` has a 2*pi-equivalent in its range."""
    q = value - ranges[0, j]
    k_low = math.ceil((ranges[1, j] - LIMIT_SLACK_RAD - q) * TURNS_PER_RAD)
    return k_low <= math.floor((ranges[2, j] + LIMIT_SLACK_RAD - q) * TURNS_PER_RAD)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _nearest_to_range(q, lower, upper):
    """The 2*pi-equivalent of q nearest to [lower, upper] (for a q with none inside)."""
    below = q + math.ceil((lower - q) / TWO_PI) * TWO_PI  # first one above lower
    above = below - TWO_PI  # last one below lower
    if below - upper < lower - above:
        return below
    return above


@numba.njit(cache=True, error_model="numpy", inline="always")
def _joint_options(theta, offset, lower, upper, respect_limits, per_joint, per_count):
    """Fill the per-joint candidate lists of one solution; returns (usable, inside)."""
    inside = True
    for j in range(theta.shape[0]):
        q = theta[j] - offset[j]
        c = _joint_candidates(q, lower[j], upper[j], per_joint, j)
        if c == 0:
            inside = False
            if respect_limits:
                return False, False
            per_joint[j, 0] = _nearest_to_range(q, lower[j], upper[j])
            c = 1
        per_count[j] = c
    return True, inside


@numba.njit(cache=True, error_model="numpy", inline="always")
def expand_pose(theta, labels, ranges, respect_limits, q_out, label_out, within, scratch):
    """Write one pose's distinct in-range solutions; returns their count.

    theta: (m, n) model angles with their branch labels (m,); ranges: (3, n)
    theta offsets, lower and upper limits [rad]. With ``respect_limits``
    False, a joint with no equivalent in range takes the one nearest its range
    and the solution is marked not within limits. ``scratch`` holds working
    arrays (n, 8) float, (n,) int, (n,) int and (n,) float. Returns -1 when
    q_out has too few rows.
    """
    offset, lower, upper = ranges[0], ranges[1], ranges[2]
    n = theta.shape[1]
    per_joint, per_count, index, candidate = scratch
    count = 0
    for s in range(theta.shape[0]):
        if labels[s] < 0:
            continue
        usable, inside = _joint_options(theta[s], offset, lower, upper, respect_limits,
                                        per_joint, per_count)
        if not usable:
            continue
        for j in range(n):  # element loops: a slice assignment costs a view per call
            index[j] = 0
        while True:
            for j in range(n):
                candidate[j] = per_joint[j, index[j]]
            duplicate = False
            for other in range(count):
                worst = 0.0
                for j in range(n):
                    worst = max(worst, abs(q_out[other, j] - candidate[j]))
                if worst < DUPLICATE_RAD:
                    duplicate = True
                    break
            if not duplicate:
                if count == q_out.shape[0]:
                    return -1  # more than the caller made room for (see equivalents_bound)
                for j in range(n):
                    q_out[count, j] = candidate[j]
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


@numba.njit(cache=True, error_model="numpy")
def expand_batch(theta, labels, ranges, respect_limits, capacity):
    """:func:`expand_pose` over a batch (N, m, n); outputs padded to ``capacity`` rows."""
    n_pose, _, n = theta.shape
    q = np.full((n_pose, capacity, n), np.nan)
    out_labels = np.full((n_pose, capacity), -1, np.int64)
    within = np.zeros((n_pose, capacity), np.bool_)
    counts = np.zeros(n_pose, np.int64)
    scratch = (np.empty((n, 8)), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n))
    for p in range(n_pose):
        counts[p] = expand_pose(theta[p], labels[p], ranges, respect_limits, q[p], out_labels[p],
                                within[p], scratch)
    return q, out_labels, within, counts
