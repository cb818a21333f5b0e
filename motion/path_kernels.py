"""Compiled per-sample loops of the Cartesian planner.

Both loops carry a state from one sample to the next (the previous joints, the
reachable path speed), so they cannot be vectorised; numba keeps a 1000-sample
path well under a millisecond.

numba is imported only by a process that has it already (its IK kernels loaded it): a
process whose closed form runs in C (the window, ``ik_in_c``) runs each loop's Python twin
(``_track_branch_in_python``, ``_reachable_speed_in_python``), the same comparisons and
IEEE arithmetic in the same order where the result depends on it (numba's ``min``/``max``
follow Python's: tests/test_lean_window.py compares them), a few times slower and without
numba's 60-110 MB. Each call decides; the compiled loops, once made, serve.
"""

from __future__ import annotations

import functools
import math
import sys
import threading

import numpy as np

# Stop codes of :func:`track_branch`.
TRACK_OK = 0
TRACK_NO_SOLUTION = 1  # no IK solution at all: outside the workspace
TRACK_LABEL_LOST = 2  # solutions exist, none in the start's configuration
TRACK_OUTSIDE_LIMITS = 3  # the configuration exists, a joint is outside its range
TRACK_JUMP = 4  # the nearest solution is further than a joint may move in one step


class _Loop:
    """One loop: numba's dispatcher of it once this process compiles (see the module's
    text), else its Python twin (the function itself when it has none). Attributes are the
    dispatcher's (numba imported then), as :mod:`motion.warm_kernels` and the tests read
    them."""

    def __init__(self, function, in_python=None):
        functools.update_wrapper(self, function)
        self.py_func = function
        self._in_python = function if in_python is None else in_python

    def __call__(self, *args):
        if "numba" not in sys.modules and not _compiled:
            return self._in_python(*args)
        return _compiled_loops()[self.py_func.__name__](*args)

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(_compiled_loops()[self.py_func.__name__], name)


# name -> numba dispatcher, filled once: each loop @numba.njit(cache=True), as it was
# decorated before (the same cache entries; kernel_cache keys their directory by this file).
_compiled: dict = {}
_compiling = threading.Lock()


def _compiled_loops() -> dict:
    """Compile every loop with numba (cached on disk): the callee first, bound as this
    module's global so that the compiled caller calls it compiled."""
    with _compiling:
        if not _compiled:
            import numba

            from kinematics import kernel_cache  # noqa: F401  (before any njit: its directory)

            module = sys.modules[__name__]
            made = {}
            for name in ("_accel_bounds", "track_branch", "reachable_speed"):
                made[name] = numba.njit(cache=True)(getattr(module, name).py_func)
                setattr(module, name, made[name])
            _compiled.update(made)
    return _compiled


def _track_branch_in_python(q, labels, within, label, q_start, step_limit, weight):
    """:func:`track_branch` without numba, the same result: a sample whose label has one
    candidate takes it whatever the previous joints (the loop's nearest of one, when its
    joints are finite: a NaN distance is never taken), so only samples with two or more
    (a range holding a configuration twice) need the previous choice, and get it here in
    Python floats by the loop's operations in its order (the sum over joints from 0.0, the
    first nearest on a tie). The stops (the loop's first) are then found by numpy, the same
    comparisons: no candidate, outside the limits, then a jump."""
    n_samples, _, n = q.shape
    chosen = np.full((n_samples, n), np.nan)
    match = labels == label if label >= 0 else np.zeros(labels.shape, dtype=bool)
    counts = match.sum(axis=1)
    slot = np.argmax(match, axis=1)  # the first candidate: the one when it is alone
    rows = np.arange(n_samples)
    picked = q[rows, slot]
    taken = (counts > 1) | ((counts == 1) & np.isfinite(picked).all(axis=1))
    end = int(np.argmin(taken)) if not taken.all() else n_samples  # the first sample lost
    weights = weight.tolist()
    for k in np.flatnonzero(counts[:end] > 1).tolist():
        previous = (picked[k - 1] if k else q_start).tolist()
        best, best_distance = -1, math.inf
        for s in np.flatnonzero(match[k]).tolist():
            row = q[k, s].tolist()
            distance = 0.0
            for j in range(n):
                delta = (row[j] - previous[j]) * weights[j]
                distance += delta * delta
            if distance < best_distance:
                best, best_distance = s, distance
        if best < 0:  # every distance NaN
            end = k
            break
        slot[k], picked[k] = best, q[k, best]
    before = np.vstack([q_start[None], picked[:-1]])
    bad = ~within[rows, slot] | (np.abs(picked - before) > step_limit).any(axis=1)
    bad[end:] = False
    if bad.any() and int(np.argmax(bad)) < end:
        k = int(np.argmax(bad))
        chosen[:k + 1] = picked[:k + 1]  # row k: the offending candidate
        return chosen, k, TRACK_OUTSIDE_LIMITS if not within[k, slot[k]] else TRACK_JUMP
    chosen[:end] = picked[:end]
    if end < n_samples:
        found = bool((labels[end] >= 0).any())
        return chosen, end, TRACK_LABEL_LOST if found else TRACK_NO_SOLUTION
    return chosen, n_samples, TRACK_OK


@functools.partial(_Loop, in_python=_track_branch_in_python)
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


@_Loop
def _accel_bounds(qp, qpp, u, a_path, amax):
    """Bounds on s'' at one node for s'^2 = u: |q'' u + q' s''| <= amax, |s''| <= a_path
    (arrays, or in Python lists: its py_func serves :func:`_reachable_speed_in_python`)."""
    low = -a_path
    high = a_path
    for j in range(len(qp)):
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


def _reachable_speed_in_python(ds, qp, qpp, u_limit, a_path, amax):
    """:func:`reachable_speed` in Python floats (lists: see :func:`_track_branch_in_python`),
    the same operations in the same order, so the same result."""
    nodes = u_limit.shape[0]
    steps, limits, amax = ds.tolist(), u_limit.tolist(), amax.tolist()
    qp, qpp, a_path = qp.tolist(), qpp.tolist(), float(a_path)

    def bounds(i, u):
        return _accel_bounds.py_func(qp[i], qpp[i], u, a_path, amax)

    forward = [0.0] * nodes
    for i in range(nodes - 1):
        high = bounds(i, forward[i])[1]
        forward[i + 1] = min(limits[i + 1], max(forward[i] + 2.0 * steps[i] * max(high, 0.0), 0.0))
    u = forward.copy()
    u[nodes - 1] = 0.0
    for i in range(nodes - 2, -1, -1):
        low = bounds(i + 1, u[i + 1])[0]
        u[i] = min(u[i], max(u[i + 1] - 2.0 * steps[i] * min(low, 0.0), 0.0))
    return np.array(u)


@functools.partial(_Loop, in_python=_reachable_speed_in_python)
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
