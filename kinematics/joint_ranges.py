"""Joint ranges that are not centred on zero or span more than one turn.

An analytic solver returns each joint angle modulo 2*pi. A joint whose range
is 85..250 deg or -350..350 deg must see every 2*pi-equivalent that lies in its
range as a solution of its own, and must never lose one by wrapping to
[-pi, pi) first (the toolbox's solvers do, and reject valid solutions).

Every joint is revolute (robot files have no other kind) and FK reads its angle only
through cos and sin: adding 2*pi to any one joint leaves the pose unchanged, so every
joint's equivalents are solutions. Ranges of a real robot (+-360 deg on all six joints of
a UR5: 8 * 2**6 = 512 per pose; +-450 deg wrists) multiply into many; the nearest one to a
reference needs none of them listed (per joint, the rounded number of turns towards the
reference, clamped into the range), and the listing stops at MAX_LISTED_SOLUTIONS, saying
how many it left out.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)
from kinematics.range_rules import (  # noqa: F401  (read here by callers, as before)
    DUPLICATE_RAD,
    LIMIT_SLACK_RAD,
    MAX_LISTED_SOLUTIONS,
    TURNS_PER_RAD,
    TWO_PI,
    equivalents_bound,
)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _joint_candidates(q, lower, upper, out, row):
    """2*pi-equivalents of q inside [lower, upper], into out[row]; returns the count.

    At most out.shape[1] of them: the robot file's ranges are bounded
    (kinematics/spec.py: MAX_LIMIT_DEG, at most 4 per joint) below the scratch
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
def _joint_options(theta, offset, lower, upper, ref, respect_limits, per_joint, per_count,
                   nearest):
    """Fill the per-joint candidate lists of one solution and, per joint, the index of the
    candidate nearest ``ref`` [rad, model angles]; returns (usable, inside, combinations)."""
    inside = True
    combinations = 1
    for j in range(theta.shape[0]):
        q = theta[j] - offset[j]
        c = _joint_candidates(q, lower[j], upper[j], per_joint, j)
        nearest[j] = 0
        if c == 0:
            inside = False
            if respect_limits:
                return False, False, 0
            per_joint[j, 0] = _nearest_to_range(q, lower[j], upper[j])
            c = 1
        else:  # |q + k 2pi - ref| is convex in k: the rounded turn, clamped to the list
            k_low = math.ceil((lower[j] - LIMIT_SLACK_RAD - q) * TURNS_PER_RAD)
            best = round((ref[j] - q) * TURNS_PER_RAD) - k_low
            nearest[j] = min(max(best, 0), c - 1)
        per_count[j] = c
        combinations *= c
    return True, inside, combinations


@numba.njit(cache=True, error_model="numpy", inline="always")
def _same_turns(a, b):
    """Whether two solutions are one configuration modulo whole turns of each joint."""
    for j in range(a.shape[0]):
        d = a[j] - b[j]
        d -= round(d * TURNS_PER_RAD) * TWO_PI
        if abs(d) >= DUPLICATE_RAD:
            return False
    return True


@numba.njit(cache=True, error_model="numpy", inline="always")
def expand_pose(theta, labels, ref, ranges, respect_limits, q_out, label_out, within, scratch):
    """Write one pose's distinct in-range solutions, at most q_out.shape[0]; returns their
    count, and how many did not fit into scratch[4] ([within the limits, outside]).

    theta: (m, n) model angles with their branch labels (m,); ref (n,) the reference theta;
    ranges: (3, n) theta offsets, lower and upper limits [rad]. With ``respect_limits``
    False, a joint with no equivalent in range takes the one nearest its range and the
    solution is marked not within limits. The rows come in one order (the listing rule
    that the cap, MAX_LISTED_SOLUTIONS, cuts): first, per distinct solution, its
    2*pi-equivalent nearest ``ref`` joint by joint (so the nearest one over every
    equivalent is always listed, whatever was cut); then the other equivalents, solution
    by solution. Solutions equal modulo whole turns are one (their equivalents are the
    same). ``scratch`` holds working arrays (n, 8) float, (n,) int, (n,) int, (n,) float,
    (2,) int and (at least m,) bool.
    """
    offset, lower, upper = ranges[0], ranges[1], ranges[2]
    n = theta.shape[1]
    per_joint, per_count, nearest_index, ref_q, left_out, kept, odometer = scratch
    left_out[0] = 0
    left_out[1] = 0
    capacity = q_out.shape[0]
    count = 0
    for j in range(n):
        ref_q[j] = ref[j] - offset[j]
    # Pass 1: one row per distinct solution, its nearest equivalent.
    for s in range(theta.shape[0]):
        kept[s] = False
        if labels[s] < 0:
            continue
        duplicate = False
        for t in range(s):
            if kept[t] and _same_turns(theta[s], theta[t]):
                duplicate = True
                break
        if duplicate:
            continue
        usable, inside, combinations = _joint_options(theta[s], offset, lower, upper, ref_q,
                                                      respect_limits, per_joint, per_count,
                                                      nearest_index)
        if not usable:
            continue
        kept[s] = True
        if count == capacity:
            left_out[0 if inside else 1] += 1
            continue
        for j in range(n):
            q_out[count, j] = per_joint[j, nearest_index[j]]
        label_out[count] = labels[s]
        within[count] = inside
        count += 1
    # Pass 2: the other equivalents, an odometer over the joints' candidates.
    for s in range(theta.shape[0]):
        if not kept[s]:
            continue
        _, inside, combinations = _joint_options(theta[s], offset, lower, upper, ref_q,
                                                 respect_limits, per_joint, per_count,
                                                 nearest_index)
        rest = combinations - 1
        if rest == 0:
            continue
        if count == capacity:
            left_out[0 if inside else 1] += rest
            continue
        for j in range(n):
            odometer[j] = 0
        written = 0
        while count < capacity:
            same = True
            for j in range(n):
                if odometer[j] != nearest_index[j]:
                    same = False
                    break
            if not same:
                for j in range(n):
                    q_out[count, j] = per_joint[j, odometer[j]]
                label_out[count] = labels[s]
                within[count] = inside
                count += 1
                written += 1
            j = 0
            while j < n:
                odometer[j] += 1
                if odometer[j] < per_count[j]:
                    break
                odometer[j] = 0
                j += 1
            if j == n:
                break
        left_out[0 if inside else 1] += rest - written
    return count


@numba.njit(cache=True, error_model="numpy")
def expand_batch(theta, labels, ref, ranges, respect_limits, capacity):
    """:func:`expand_pose` over a batch (N, m, n) with one reference theta (n,): outputs
    padded to ``capacity`` rows, and per pose the counts left out (N, 2)."""
    n_pose, m, n = theta.shape
    q = np.full((n_pose, capacity, n), np.nan)
    out_labels = np.full((n_pose, capacity), -1, np.int64)
    within = np.zeros((n_pose, capacity), np.bool_)
    counts = np.zeros(n_pose, np.int64)
    left_out = np.zeros((n_pose, 2), np.int64)
    scratch = make_expansion_scratch(n, m)
    for p in range(n_pose):
        counts[p] = expand_pose(theta[p], labels[p], ref, ranges, respect_limits, q[p],
                                out_labels[p], within[p], scratch)
        left_out[p, 0] = scratch[4][0]
        left_out[p, 1] = scratch[4][1]
    return q, out_labels, within, counts, left_out


@numba.njit(cache=True, error_model="numpy")
def make_expansion_scratch(n, m):
    """:func:`expand_pose`'s working arrays for n joints and up to m solutions a pose: the
    candidates per joint, their counts, the nearest's index, the reference, the counts left
    out, which solutions are kept, the odometer."""
    return (np.empty((n, 8)), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n),
            np.zeros(2, np.int64), np.zeros(max(m, 1), np.bool_), np.empty(n, np.int64))
