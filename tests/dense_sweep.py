"""A 7-joint arm's redundancy sweep over a dense grid: the reference for the nearest
solution (tests/test_ik_redundant.py, bench/ik_nearest_bench.py)."""

from __future__ import annotations

import copy

import numpy as np


def dense_sweep(model, samples=3000):
    """The same closed form over a dense grid of the swept joint (a 0.11 deg step on the
    Panda's J7, against the solver's 10.7 deg grid and its refinements)."""
    solver = copy.copy(model._ik_choice.redundant)
    f = solver.inner.frozen
    solver._grid = np.linspace(solver.lower[f], solver.upper[f], samples)
    solver._step = solver._grid[1] - solver._grid[0]
    return solver


def dense_nearest(dense, model, target, q_current) -> float:
    """The weighted distance from ``q_current`` to the dense sweep's nearest in-limit
    solution (inf: none)."""
    found, _, within = dense.solve(target, q_current)
    return min([model.joint_distance(q, q_current) for q, ok in
                zip(found[0], within[0], strict=True) if ok] or [np.inf])
