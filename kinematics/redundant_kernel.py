"""The compiled loop of the redundancy sweep (:mod:`kinematics.redundant`).

For each target, the frozen end joint takes a grid of values; at each, the 6R rest is
solved in closed form (:func:`kinematics.analytic.batch.solve_pose`) and, per branch,
the full solution nearest the reference joints is kept; then finer grids around each
in-limit branch's nearest value and around windows of the limits the grid may have
stepped over, and once more around the nearest ones.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import analytic, kernel_cache  # noqa: F401  (kernel_cache before any @njit)
from kinematics.analytic import batch as analytic_batch

REFINE_SAMPLES = 12  # per refinement pass, around the nearest sample so far
REFINE_PASSES = 2  # per branch within the limits, then one more around the nearest ones
# The last pass refines the branches this close to the nearest (near the end of a branch's
# self-motion a small change of the frozen joint moves the others a lot).
LAST_PASS_WITHIN = 1.05
# A target with nothing within the limits on the grid is searched again this much finer.
FINE_FACTOR = 8
# Any in-limit solution is nearer than any outside the limits.
OUTSIDE_COST = 1e6


@numba.njit(cache=True, error_model="numpy")
def _inner_target(target, value, frozen, fixed, out):
    """The inner chain's target for one world target and one frozen value, into out."""
    left, right, outer, d_f, offset_f = fixed
    middle = left @ target @ right
    c, s = math.cos(value + offset_f), math.sin(value + offset_f)
    z_inv = np.eye(4)  # (Rz(theta) Tz(d))^-1 = Tz(-d) Rz(-theta)
    z_inv[0, 0], z_inv[0, 1], z_inv[1, 0], z_inv[1, 1] = c, s, -s, c
    z_inv[2, 3] = -d_f
    out[:, :] = middle @ z_inv @ outer if frozen == 6 else outer @ z_inv @ middle


@numba.njit(cache=True, error_model="numpy")
def _sweep_values(geometry, ranges, capacity, respect_limits, joints, frozen, fixed, target,
                  values, ref_inner, q_ref, weight, best_q, best_cost, samples):
    """Solve the inner chain at each frozen value; keep per label the nearest full solution.

    ``samples`` (3, K, 8), or (3, 0, 8) for none: per value and label, the nearest in-limit
    solution's distance, the nearest outside's, and the smallest excess over a limit [rad]
    (0 within, inf for no solution; outside solutions come only without ``respect_limits``).
    """
    inner_targets = np.empty((values.shape[0], 4, 4))
    for k in range(values.shape[0]):
        _inner_target(target, values[k], frozen, fixed, inner_targets[k])
    q_inner = np.empty((values.shape[0], capacity, 6))
    labels = np.empty((values.shape[0], capacity), np.int64)
    within = np.empty((values.shape[0], capacity), np.bool_)
    scratch = analytic_batch.make_scratch(6)
    full = np.empty(7)
    record = samples.shape[1] > 0
    if record:
        samples[:, :, :] = np.inf
    for k in range(values.shape[0]):
        # With limits, the closed form skips the wrists of out-of-range arm solutions.
        count = analytic_batch.solve_pose(geometry, inner_targets[k], ref_inner, -1, ranges,
                                          respect_limits, q_inner[k], labels[k], within[k],
                                          scratch)
        for s in range(count):
            label = labels[k, s]
            for j in range(6):
                full[joints[j]] = q_inner[k, s, j]
            full[frozen] = values[k]
            total = 0.0
            for j in range(7):
                step = (full[j] - q_ref[j]) * weight[j]
                total += step * step
            distance = math.sqrt(total)
            value = distance + (0.0 if within[k, s] else OUTSIDE_COST)
            if value < best_cost[label]:
                best_cost[label] = value
                best_q[label, :] = full
            if record:
                excess = 0.0
                for j in range(6):
                    excess = max(excess, ranges[1, j] - q_inner[k, s, j],
                                 q_inner[k, s, j] - ranges[2, j])
                which = 0 if within[k, s] else 1
                samples[which, k, label] = min(samples[which, k, label], distance)
                samples[2, k, label] = min(samples[2, k, label],
                                           0.0 if within[k, s] else excess)


@numba.njit(cache=True, error_model="numpy")
def _window_centres(grid, samples, nearest_cost, runs, windows, window_labels):
    """Frozen values worth a closer look that a branch's own best misses.

    ``runs``: the best sample of each run of in-limit samples of a branch (a second window
    of its limits). ``windows`` and their ``window_labels``: samples where a branch's
    excess over its limits is a local minimum a window could hide next to (the excess
    would reach 0 within a step at its neighbours' rate) and which, or a neighbour, is
    nearer than the nearest in-limit solution so far. Returns how many of each it wrote.
    """
    n_runs = n_windows = 0
    count = grid.shape[0]
    for label in range(samples.shape[2]):
        k = 0
        while k < count:
            if samples[0, k, label] < np.inf:
                best = k
                while k < count and samples[0, k, label] < np.inf:
                    if samples[0, k, label] < samples[0, best, label]:
                        best = k
                    k += 1
                runs[n_runs] = grid[best]
                n_runs += 1
                continue
            excess = samples[2, k, label]
            near = samples[1, max(k - 1, 0):k + 2, label].min()
            if 0.0 < excess < np.inf and near < nearest_cost:
                before = samples[2, k - 1, label] if k > 0 else np.inf
                after = samples[2, k + 1, label] if k + 1 < count else np.inf
                rate = 0.0
                if before < np.inf:
                    rate = max(rate, before - excess)
                if after < np.inf:
                    rate = max(rate, after - excess)
                if excess <= before and excess <= after and excess < rate:
                    windows[n_windows] = grid[k]
                    window_labels[n_windows] = label
                    n_windows += 1
            k += 1
    return n_runs, n_windows


@numba.njit(cache=True, error_model="numpy")
def _chase_window(geometry, ranges, capacity, respect_limits, joints, frozen, fixed, target,
                  centre, label, half, ref_inner, q_ref, weight, lower_f, upper_f, best_q,
                  best_cost, samples):
    """Narrow in on a branch's smallest excess over its limits around ``centre`` until a
    sample lies within them (it then counts as that branch's, if nearer) or the passes
    run out; ``samples`` (3, REFINE_SAMPLES, 8)."""
    values = np.empty(REFINE_SAMPLES)
    for _ in range(REFINE_PASSES + 2):
        for k in range(REFINE_SAMPLES):
            value = centre - half + 2.0 * half * k / (REFINE_SAMPLES - 1)
            values[k] = min(max(value, lower_f), upper_f)
        _sweep_values(geometry, ranges, capacity, respect_limits, joints, frozen, fixed,
                      target, values, ref_inner, q_ref, weight, best_q, best_cost, samples)
        smallest = np.inf
        for k in range(REFINE_SAMPLES):
            if samples[0, k, label] < np.inf:
                return
            if samples[2, k, label] < smallest:
                smallest = samples[2, k, label]
                centre = values[k]
        if smallest == np.inf:
            return
        half = 2.0 * half / (REFINE_SAMPLES - 1)


@numba.njit(cache=True, error_model="numpy")
def sweep(geometry, ranges, capacity, respect_limits, joints, frozen, fixed, targets, grid, step,
          ref_inner, q_ref, weight, lower_f, upper_f):
    """Per target: the coarse grid of frozen values (ascending; FINE_FACTOR times finer
    when it has nothing within the limits), then the windows of the limits it may have
    stepped over (:func:`_window_centres`, :func:`_chase_window`), then REFINE_PASSES
    finer grids around each in-limit branch's nearest solution so far (the first also
    around the best of each in-limit run), and one more around the nearest ones.
    Returns q (N, 8, 7) NaN where a label has no solution and
    the cost (N, 8): weighted distance to q_ref, + OUTSIDE_COST outside the limits."""
    n_labels = analytic.MAX_ARM_SOLUTIONS
    q = np.full((targets.shape[0], n_labels, 7), np.nan)
    cost = np.full((targets.shape[0], n_labels), np.inf)
    fine = np.linspace(lower_f, upper_f, FINE_FACTOR * grid.shape[0])
    coarse_samples = np.empty((3, grid.shape[0], n_labels))
    fine_samples = np.empty((3, fine.shape[0], n_labels))
    no_samples = np.empty((3, 0, n_labels))
    chase_samples = np.empty((3, REFINE_SAMPLES, n_labels))
    centres = np.empty(n_labels * (fine.shape[0] + 1))
    windows = np.empty(n_labels * fine.shape[0])
    window_labels = np.empty(n_labels * fine.shape[0], np.int64)
    values = np.empty(centres.shape[0] * REFINE_SAMPLES)
    for p in range(targets.shape[0]):
        _sweep_values(geometry, ranges, capacity, respect_limits, joints, frozen, fixed,
                      targets[p], grid, ref_inner, q_ref, weight, q[p], cost[p],
                      coarse_samples)
        searched, samples, searched_step = grid, coarse_samples, step
        if not cost[p].min() < OUTSIDE_COST:
            # Nothing within the limits, or the 6R rest reaches the target only in a window
            # of frozen values narrower than the grid's step: the range again, finer.
            _sweep_values(geometry, ranges, capacity, respect_limits, joints, frozen, fixed,
                          targets[p], fine, ref_inner, q_ref, weight, q[p], cost[p],
                          fine_samples)
            searched, samples, searched_step = fine, fine_samples, fine[1] - fine[0]
        n_runs, n_windows = _window_centres(searched, samples, cost[p].min(), centres, windows,
                                            window_labels)
        for w in range(n_windows):
            _chase_window(geometry, ranges, capacity, respect_limits, joints, frozen, fixed,
                          targets[p], windows[w], window_labels[w], searched_step, ref_inner,
                          q_ref, weight, lower_f, upper_f, q[p], cost[p], chase_samples)
        half = searched_step
        for refinement in range(REFINE_PASSES + 1):
            # Each in-limit branch's own best value is a centre (branches sharing one share
            # it): a branch whose in-limit window is narrower than the grid step keeps its
            # coarse sample otherwise. The last pass refines the nearest branches only.
            n_centres = n_runs if refinement == 0 else 0  # the runs' bests, first pass only
            nearest = np.argmin(cost[p])
            for label in range(n_labels):
                if not cost[p, label] < OUTSIDE_COST:
                    continue
                if refinement == REFINE_PASSES and cost[p, label] > LAST_PASS_WITHIN * \
                        cost[p, nearest]:
                    continue
                centres[n_centres] = q[p, label, frozen]
                n_centres += 1
            if n_centres == 0:
                centres[0] = q[p, nearest, frozen] if np.isfinite(cost[p, nearest]) \
                    else q_ref[frozen]
                n_centres = 1
            n_values = 0
            for c in range(n_centres):
                known = False
                for other in range(c):
                    if abs(centres[other] - centres[c]) < 1e-3 * half:
                        known = True
                if known:
                    continue
                for k in range(REFINE_SAMPLES):
                    value = centres[c] - half + 2.0 * half * k / (REFINE_SAMPLES - 1)
                    values[n_values] = min(max(value, lower_f), upper_f)
                    n_values += 1
            _sweep_values(geometry, ranges, capacity, respect_limits, joints, frozen, fixed,
                          targets[p], values[:n_values], ref_inner, q_ref, weight, q[p],
                          cost[p], no_samples)
            half = 2.0 * half / (REFINE_SAMPLES - 1)
    return q, cost
