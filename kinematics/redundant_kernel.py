"""The compiled loop of the redundancy sweep (:mod:`kinematics.redundant`).

For each target, the frozen end joint takes a grid of values; at each, the 6R rest is
solved in closed form (:func:`kinematics.analytic.batch.solve_pose`) and, per branch,
the full solution nearest the reference joints is kept; then finer grids around each
in-limit branch's nearest value, and once more around the nearest of all.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import analytic, kernel_cache  # noqa: F401  (kernel_cache before any @njit)
from kinematics.analytic import batch as analytic_batch

REFINE_SAMPLES = 12  # per refinement pass, around the nearest sample so far
REFINE_PASSES = 2  # per branch within the limits, then one more around the nearest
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
                  values, ref_inner, q_ref, weight, best_q, best_cost):
    """Solve the inner chain at each frozen value; keep per label the nearest full solution."""
    inner_targets = np.empty((values.shape[0], 4, 4))
    for k in range(values.shape[0]):
        _inner_target(target, values[k], frozen, fixed, inner_targets[k])
    q_inner = np.empty((values.shape[0], capacity, 6))
    labels = np.empty((values.shape[0], capacity), np.int64)
    within = np.empty((values.shape[0], capacity), np.bool_)
    scratch = analytic_batch.make_scratch(6)
    full = np.empty(7)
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
            value = math.sqrt(total) + (0.0 if within[k, s] else OUTSIDE_COST)
            if value < best_cost[label]:
                best_cost[label] = value
                best_q[label, :] = full


@numba.njit(cache=True, error_model="numpy")
def sweep(geometry, ranges, capacity, respect_limits, joints, frozen, fixed, targets, grid, step,
          ref_inner, q_ref, weight, lower_f, upper_f):
    """Per target: the coarse grid of frozen values, then REFINE_PASSES finer grids around
    each in-limit branch's nearest solution so far, and one more around the nearest.
    Returns q (N, 8, 7) NaN where a label has no solution and
    the cost (N, 8): weighted distance to q_ref, + OUTSIDE_COST outside the limits."""
    n_labels = analytic.MAX_ARM_SOLUTIONS
    q = np.full((targets.shape[0], n_labels, 7), np.nan)
    cost = np.full((targets.shape[0], n_labels), np.inf)
    centres = np.empty(n_labels)
    values = np.empty(n_labels * REFINE_SAMPLES)
    for p in range(targets.shape[0]):
        _sweep_values(geometry, ranges, capacity, respect_limits, joints, frozen, fixed,
                      targets[p], grid, ref_inner, q_ref, weight, q[p], cost[p])
        half = step
        for refinement in range(REFINE_PASSES + 1):
            # Each in-limit branch's own best value is a centre (branches sharing one share
            # it): a branch whose in-limit window is narrower than the grid step keeps its
            # coarse sample otherwise. The last pass refines the nearest branch only.
            n_centres = 0
            nearest = np.argmin(cost[p])
            for label in range(n_labels):
                if not cost[p, label] < OUTSIDE_COST:
                    continue
                if refinement == REFINE_PASSES and label != nearest:
                    continue
                centre = q[p, label, frozen]
                known = False
                for c in range(n_centres):
                    if abs(centres[c] - centre) < 1e-3 * half:
                        known = True
                if not known:
                    centres[n_centres] = centre
                    n_centres += 1
            if n_centres == 0:
                centres[0] = q[p, nearest, frozen] if np.isfinite(cost[p, nearest]) \
                    else q_ref[frozen]
                n_centres = 1
            for c in range(n_centres):
                for k in range(REFINE_SAMPLES):
                    value = centres[c] - half + 2.0 * half * k / (REFINE_SAMPLES - 1)
                    values[c * REFINE_SAMPLES + k] = min(max(value, lower_f), upper_f)
            _sweep_values(geometry, ranges, capacity, respect_limits, joints, frozen, fixed,
                          targets[p], values[:n_centres * REFINE_SAMPLES], ref_inner, q_ref,
                          weight, q[p], cost[p])
            half = 2.0 * half / (REFINE_SAMPLES - 1)
    return q, cost
