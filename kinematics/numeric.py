"""Multi-seed, limit-respecting numeric IK for robots no closed form fits.

The seeds (the current joints, home, mid-range, then seeded random
configurations inside the ranges) run in one compiled loop
(:func:`kinematics.numeric_kernel.solve_seeds`) that stops at the first seed
reaching the target within ``TOLERANCE``, far inside the project's 1e-9 m /
1e-9 rad bound. Every step stays inside the joint ranges, so what is found is
within limits by construction. The search is bounded by a total iteration
budget (``ITERATION_BUDGET``: about 20 ms on this project's machine for a
7-joint arm), and repeats from run to run: the random seeds are drawn once per
model from a fixed seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.chain import MdhChain

RANDOM_SEEDS = 200
SEED = 20261212
TOLERANCE = 1e-12  # on the error norm, m and rad together
SEED_ITERATIONS = 100
ITERATION_BUDGET = 20_000
POLISH_ITERATIONS = 8


@dataclass(frozen=True)
class NumericSettings:
    random_seeds: int = RANDOM_SEEDS
    seed: int = SEED
    seed_iterations: int = SEED_ITERATIONS
    budget: int = ITERATION_BUDGET


@dataclass(frozen=True)
class NumericOutcome:
    q: np.ndarray | None  # (n,) [rad], None when no seed converged
    seeds_tried: int
    iterations: int
    out_of_time: bool  # the iteration budget ended the search


class NumericSolver:
    """Seeded LM searches on one robot's chain, inside its joint ranges."""

    def __init__(self, chain: MdhChain, lower, upper, home, position_only: bool,
                 settings: NumericSettings | None = None):
        self.settings = settings or NumericSettings()
        self.lower = np.ascontiguousarray(lower, dtype=float)
        self.upper = np.ascontiguousarray(upper, dtype=float)
        self.rows = 3 if position_only else 6
        self.geometry = (np.cos(chain.alpha), np.sin(chain.alpha), chain.a.copy(),
                         chain.d.copy(), chain.offset.copy(), chain.pre.copy(),
                         chain.post.copy())
        rng = np.random.default_rng(self.settings.seed)
        fixed = [np.asarray(home, float), (self.lower + self.upper) / 2.0]
        random = rng.uniform(self.lower, self.upper,
                             size=(self.settings.random_seeds, len(self.lower)))
        self._seeds = np.vstack(fixed + [random])

    @property
    def start_count(self) -> int:
        """Starting configurations a search may try (the current joints, then the rest)."""
        return len(self._seeds) + 1

    def solve(self, target, q_current) -> NumericOutcome:
        """One solution of a (4, 4) world target (a position: its translation) or none."""
        from kinematics import ik_kernels, numeric_kernel  # numba: only a search imports it

        current = np.clip(np.asarray(q_current, float), self.lower, self.upper)
        seeds = np.vstack([current[None], self._seeds])
        s = self.settings
        q, status, tried, used, _ = ik_kernels.solve_seeds(
            self.geometry, np.ascontiguousarray(target, dtype=float), seeds, self.lower,
            self.upper, self.rows, TOLERANCE, s.seed_iterations, s.budget)
        found = status == numeric_kernel.STATUS_FOUND
        return NumericOutcome(q if found else None, int(tried), int(used),
                              status == numeric_kernel.STATUS_BUDGET)

    def polish(self, q, target) -> np.ndarray | None:
        """q refined by LM (Gauss-Newton near the target) to ``TOLERANCE``, within the ranges."""
        from kinematics import ik_kernels, numeric_kernel

        seed = np.clip(np.asarray(q, float), self.lower, self.upper)[None]
        q, status, _, _, _ = ik_kernels.solve_seeds(
            self.geometry, np.ascontiguousarray(target, dtype=float), seed, self.lower,
            self.upper, self.rows, TOLERANCE, POLISH_ITERATIONS, POLISH_ITERATIONS)
        return q if status == numeric_kernel.STATUS_FOUND else None
