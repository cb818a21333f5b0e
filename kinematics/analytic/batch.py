"""Solve, check against FK, and expand into the joint ranges: one pose, or a batch.

Every class runs through one per-pose function (:func:`solve_pose`): the class's
solver on the chain it is solved on (reversed for the base-end classes: the
target inverted, the joints read backwards), then every 2*pi-equivalent inside
the ranges (:func:`kinematics.joint_ranges.expand_pose`). Solvers that take roots
of a quartic (:mod:`.roots`; any method loses digits near a double
root) also check each solution's FK on the original chain against the target
(1e-9 m, 1e-9 rad: a solution that misses is dropped, never returned); the
others are exact to rounding by construction, which the load-time self-check
confirms, and skip that cost (it is most of a pose's time). ``geometry`` is a prepared
chain's flat array (:mod:`kinematics.analytic.layout`); ``ranges`` (3, n) holds
the theta offsets, lower and upper limits [rad]. Angles in and out of the
solvers are the model's theta (q + offset).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)
from kinematics.analytic import layout as L
from kinematics.analytic.position import MAX_POSITION_SOLUTIONS, solve_position
from kinematics.analytic.three_parallel import solve_three_parallel
from kinematics.analytic.wrist import MAX_ARM_SOLUTIONS, solve_arm
from kinematics.joint_ranges import expand_pose, make_expansion_scratch

# A returned solution reaches its target within these (FK on the original chain).
CHECK_M = 1e-9
CHECK_RAD = 1e-9
MAX_RAW_SOLUTIONS = MAX_ARM_SOLUTIONS

# Batches from this size (a planned line of a few seconds, a workspace grid) use
# every core; smaller ones (a single pose, a jog) run on the calling thread, where
# starting the threads would cost more than it saves. A parallel region waits for
# its slowest thread: on a machine whose cores are busy with other work it gains
# little (bench/path_bench.py measures both cases).
PARALLEL_FROM = 512


@numba.njit(cache=True, error_model="numpy")
def make_scratch(n):
    """Working arrays for one pose at a time, allocated once per batch (or per chunk):
    (the solvers' arrays, the pose's theta and labels, the expansion's arrays). Each
    function gets only the group it uses: numba copies every array of a tuple argument
    at every call, and at a few microseconds a call that is measurable."""
    solver = (np.empty(16),  # theta3 candidates, X and Y of theta2, theta3's cos and sin
              np.empty((MAX_POSITION_SOLUTIONS, 3)), np.empty(MAX_POSITION_SOLUTIONS, np.int64),
              np.empty((MAX_POSITION_SOLUTIONS, 6)),  # position solutions, labels, cos/sin
              np.empty((3, 3, 3)), np.empty(3),  # R03 Rx(a3), W, rest of the wrist; centre
              np.empty((4, 4)), np.empty((4, 4)),  # the target in the chain's frame, a product
              np.empty((3, 3)), np.empty(8),  # three-parallel: R06, root pairs
              np.empty(6), np.empty((4, 4)),  # the solver's reference; the inverted target
              np.empty((MAX_RAW_SOLUTIONS, 6)))  # the solver's own angles
    expansion = make_expansion_scratch(n, MAX_RAW_SOLUTIONS)
    return (solver, np.empty((MAX_RAW_SOLUTIONS, 6)), np.empty(MAX_RAW_SOLUTIONS, np.int64),
            expansion)


@numba.njit(cache=True, error_model="numpy")
def _rigid_inverse(t, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = t[j, i]
        out[i, 3] = -(t[0, i] * t[0, 3] + t[1, i] * t[1, 3] + t[2, i] * t[2, 3])
        out[3, i] = 0.0
    out[3, 3] = 1.0


@numba.njit(cache=True, error_model="numpy")
def _flange(g, goal, flange, partial):
    """flange = PRE_INV @ goal @ POST_INV (rigid transforms; the last rows are 0 0 0 1)."""
    for i in range(3):
        for j in range(4):
            b = L.PRE_INV + 4 * i
            partial[i, j] = (g[b] * goal[0, j] + g[b + 1] * goal[1, j] + g[b + 2] * goal[2, j]
                             + g[b + 3] * goal[3, j])
    for i in range(3):
        for j in range(4):
            b = L.POST_INV + j
            flange[i, j] = (partial[i, 0] * g[b] + partial[i, 1] * g[b + 4]
                            + partial[i, 2] * g[b + 8] + partial[i, 3] * g[b + 12])
    flange[3, 0], flange[3, 1], flange[3, 2], flange[3, 3] = 0.0, 0.0, 0.0, 1.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def solve_chain(g, target, ref, branch, ranges, within_only, theta, labels, scratch):
    """Every solution (unexpanded) of one (4, 4) world target; returns the count.
    ``scratch``: the solvers' group of :func:`make_scratch`.

    ``theta`` (8, n) receives the original chain's theta in its joint order, ``labels`` (8,)
    the branch labels (-1 for one that ``branch`` >= 0 excludes). ``ref`` (n,) is the theta
    that a singular target leaves free joints at.
    """
    kind = int(g[L.KIND])
    n = int(g[L.NJ])
    reverse = g[L.REVERSED] > 0.5
    goal = target
    if reverse:
        goal = scratch[11]
        _rigid_inverse(target, goal)
    solver_ref = scratch[10]
    for k in range(n):
        solver_ref[k] = ref[int(g[L.PERM + k])] - g[L.SHIFT + k]
    direct = g[L.DIRECT] > 0.5
    raw = theta if direct else scratch[12]
    own_branch = branch >= 0 and not reverse and kind != L.KIND_PARALLEL
    if kind == L.KIND_POSITION:
        local = scratch[5]
        for i in range(3):
            b = L.PRE_INV + 4 * i
            local[i] = (g[b] * goal[0, 3] + g[b + 1] * goal[1, 3] + g[b + 2] * goal[2, 3]
                        + g[b + 3])
        work, pos, pos_labels, trig = scratch[0], scratch[1], scratch[2], scratch[3]
        m = solve_position(g, int(g[L.CASE]), local, solver_ref[0], branch, pos, pos_labels,
                           trig, work)
        for i in range(m):
            labels[i] = pos_labels[i]
            for k in range(3):
                raw[i, k] = pos[i, k]
        own_branch = False
    elif kind == L.KIND_SPHERICAL:
        flange = goal  # a table whose frames 0 and 6 are the world's and the flange's
        if g[L.PLAIN] < 0.5:
            flange = scratch[6]
            _flange(g, goal, flange, scratch[7])
        m = solve_arm(g, int(g[L.CASE]), flange, solver_ref, branch if own_branch else -1,
                      ranges, within_only, raw, labels, scratch[:6])
    else:
        m = solve_three_parallel(g, goal, solver_ref, raw, labels, scratch[8], scratch[9])
    for i in range(m):
        if branch >= 0 and not own_branch and labels[i] != branch:
            labels[i] = -1
        if not direct:
            for k in range(n):
                theta[i, int(g[L.PERM + k])] = raw[i, k] + g[L.SHIFT + k]
    return m


@numba.njit(cache=True, error_model="numpy")
def fk_misses(g, theta, target):
    """Whether the original chain's FK at ``theta`` misses ``target`` by more than the check."""
    n = int(g[L.NJ])
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px, py, pz = g[L.CP], g[L.CP + 1], g[L.CP + 2]
    for i in range(n):
        b = L.CH + 3 * i
        kx, ky, kz = g[b], g[b + 1], g[b + 2]
        t = theta[i] - g[L.OFFSET + i]
        c, s = math.cos(t), math.sin(t)
        v = 1.0 - c
        # rot(k, t), Rodrigues
        a00, a01, a02 = c + kx * kx * v, kx * ky * v - kz * s, kx * kz * v + ky * s
        a10, a11, a12 = ky * kx * v + kz * s, c + ky * ky * v, ky * kz * v - kx * s
        a20, a21, a22 = kz * kx * v - ky * s, kz * ky * v + kx * s, c + kz * kz * v
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
            r00 * a00 + r01 * a10 + r02 * a20, r00 * a01 + r01 * a11 + r02 * a21,
            r00 * a02 + r01 * a12 + r02 * a22, r10 * a00 + r11 * a10 + r12 * a20,
            r10 * a01 + r11 * a11 + r12 * a21, r10 * a02 + r11 * a12 + r12 * a22,
            r20 * a00 + r21 * a10 + r22 * a20, r20 * a01 + r21 * a11 + r22 * a21,
            r20 * a02 + r21 * a12 + r22 * a22)
        b = L.CP + 3 * (i + 1)
        px += r00 * g[b] + r01 * g[b + 1] + r02 * g[b + 2]
        py += r10 * g[b] + r11 * g[b + 1] + r12 * g[b + 2]
        pz += r20 * g[b] + r21 * g[b + 1] + r22 * g[b + 2]
    dx, dy, dz = px - target[0, 3], py - target[1, 3], pz - target[2, 3]
    if dx * dx + dy * dy + dz * dz > CHECK_M * CHECK_M:
        return True
    if int(g[L.KIND]) == L.KIND_POSITION:
        return False
    # |R R_M - R_target|_F ~ sqrt(2) * angle for small angles
    err = 0.0
    for i in range(3):
        ri0 = r00 if i == 0 else (r10 if i == 1 else r20)
        ri1 = r01 if i == 0 else (r11 if i == 1 else r21)
        ri2 = r02 if i == 0 else (r12 if i == 1 else r22)
        for j in range(3):
            value = (ri0 * g[L.CRM + j] + ri1 * g[L.CRM + 3 + j] + ri2 * g[L.CRM + 6 + j]
                     - target[i, j])
            err += value * value
    return err > 2.0 * CHECK_RAD * CHECK_RAD


@numba.njit(cache=True, error_model="numpy", inline="always")
def solve_pose(g, target, ref, branch, ranges, respect_limits, q, labels, within, scratch):
    """One target's distinct in-range solutions into q, labels, within, at most q's rows;
    returns their count, and leaves how many did not fit in ``scratch[3][4]`` ([within the
    limits, outside]: :func:`kinematics.joint_ranges.expand_pose`, nearest ``ref`` first)."""
    solver, theta, raw_labels, expansion = scratch
    n = ranges.shape[1]
    m = solve_chain(g, target, ref, branch, ranges, respect_limits, theta, raw_labels, solver)
    if g[L.VERIFY] > 0.5:
        for i in range(m):
            if raw_labels[i] >= 0 and fk_misses(g, theta[i], target):
                raw_labels[i] = -1
    return expand_pose(theta[:m, :n], raw_labels[:m], ref, ranges, respect_limits, q, labels,
                       within, expansion)


@numba.njit(cache=True, error_model="numpy")
def _solve_range(g, targets, ref, branch, ranges, respect_limits, start, stop, q, labels,
                 within, counts, left_out):
    scratch = make_scratch(ranges.shape[1])
    for k in range(start, stop):
        counts[k] = solve_pose(g, targets[k], ref, branch, ranges, respect_limits, q[k],
                               labels[k], within[k], scratch)
        left_out[k, 0] = scratch[3][4][0]
        left_out[k, 1] = scratch[3][4][1]


@numba.njit(cache=True, error_model="numpy")
def _outputs(n_pose, capacity, n):
    """Allocated outside the parallel function: there numba would turn each fill into a
    parallel region of its own, started on every call."""
    return (np.full((n_pose, capacity, n), np.nan), np.full((n_pose, capacity), -1, np.int64),
            np.zeros((n_pose, capacity), np.bool_), np.zeros(n_pose, np.int64),
            np.zeros((n_pose, 2), np.int64))


@numba.njit(cache=True, parallel=True, error_model="numpy")
def solve_batch(g, targets, ref, branch, ranges, respect_limits, capacity, chunks):
    """(N, 4, 4) world targets -> q (N, capacity, n) NaN-padded, labels, in-limit flags,
    counts (N,), and the counts left out for want of rows (N, 2). ``chunks`` > 1 spreads
    the poses over the cores; 1 runs on this thread (the code outside the prange starts no
    threads)."""
    n_pose, n = targets.shape[0], ranges.shape[1]
    q, labels, within, counts, left_out = _outputs(n_pose, capacity, n)
    if chunks <= 1:
        _solve_range(g, targets, ref, branch, ranges, respect_limits, 0, n_pose, q, labels,
                     within, counts, left_out)
    else:
        for c in numba.prange(chunks):
            _solve_range(g, targets, ref, branch, ranges, respect_limits,
                         c * n_pose // chunks, (c + 1) * n_pose // chunks, q, labels, within,
                         counts, left_out)
    return q, labels, within, counts, left_out


@numba.njit(cache=True, error_model="numpy")
def solve_raw(g, target, ref, q_out, labels_out):
    """Every branch of one target on a prepared chain, no limits: the compiled entry for
    callers with loops of their own (the 7-DOF sweep). Returns the count."""
    solver, theta, _, _ = make_scratch(int(g[L.NJ]))
    m = solve_chain(g, target, ref, -1, np.zeros((3, 1)), False, theta, labels_out, solver)
    count = 0
    for i in range(m):
        if fk_misses(g, theta[i], target):
            continue
        for k in range(int(g[L.NJ])):
            q_out[count, k] = theta[i, k]
        labels_out[count] = labels_out[i]
        count += 1
    return count


@numba.njit(cache=True, error_model="numpy")
def solve_single(g, target, ref, branch, ranges, respect_limits, capacity):
    """One (4, 4) world target, the fast path of a single call: (q (k, n), labels (k,),
    within (k,), status, left out (2,)) with status 0, or 1 for a target with NaN or
    infinite entries; left out: the solutions within the limits and outside that
    ``capacity`` rows had no room for (call again with more, up to the cap)."""
    n = ranges.shape[1]
    left_out = np.zeros(2, np.int64)
    for i in range(4):
        for j in range(4):
            if not math.isfinite(target[i, j]):
                return np.empty((0, n)), np.empty(0, np.int64), np.empty(0, np.bool_), 1, left_out
    q = np.empty((capacity, n))
    labels = np.empty(capacity, np.int64)
    within = np.empty(capacity, np.bool_)
    scratch = make_scratch(n)
    count = solve_pose(g, target, ref, branch, ranges, respect_limits, q, labels, within,
                       scratch)
    left_out[0] = scratch[3][4][0]
    left_out[1] = scratch[3][4][1]
    return q[:count], labels[:count], within[:count], 0, left_out


def pack_single(geometry, ranges, ref, capacity: int) -> np.ndarray:
    """One array for :func:`solve_packed`: the geometry, then ranges (3, n), ref (n,), capacity.
    numba unboxes every argument on every call; one array instead of four saves a third of
    a single call's dispatch."""
    return np.concatenate([geometry, np.ravel(ranges), ref, [float(capacity)]])


@numba.njit(cache=True, error_model="numpy")
def solve_packed(packed, target, respect_limits):
    """:func:`solve_single` for ``ik_all`` (q and the status only: 2 when rows were left out,
    for the caller's general path), the model's fixed arguments packed by :func:`pack_single`."""
    n = int(packed[L.NJ])
    ranges = packed[L.SIZE:L.SIZE + 3 * n].reshape((3, n))
    ref = packed[L.SIZE + 3 * n:L.SIZE + 4 * n]
    capacity = int(packed[L.SIZE + 4 * n])
    q, _, _, status, left_out = solve_single(packed, target, ref, -1, ranges, respect_limits,
                                             capacity)
    if status == 0 and left_out[0] + left_out[1] > 0:
        status = 2
    return q, status
