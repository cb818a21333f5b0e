"""IK of a 7-joint arm over its redundancy: one end joint swept, the other six in closed form.

Freezing the first or the last joint of a 7R chain leaves a 6R chain (the
frozen joint's transform joins the target). When :mod:`kinematics.analytic`
has a closed form for that chain (three consecutive axes meeting at either
end, or three parallel ones: ``analytic.prepare_lines`` tells), it solves it
exactly with every branch. The Franka Panda is a spherical base with J7
frozen (J1, J2, J3 meet in the shoulder); an S-R-S arm (KUKA LWR) too; an
arm on a turntable is a spherical wrist with J1 frozen. The structure is
read from the chain's axes, not named per robot.

For a target, the frozen joint takes a grid of values over its range plus
the reference configuration's own value; every 6R solution of every sample is
a solution of the 7R arm, exact up to rounding. For each branch of the 6R
solver the sample nearest the reference joints (weighted joint distance) is
kept. Windows of a branch's limits narrower than the grid's step are looked for
where its excess over the limits has a local minimum (which needs the solutions
outside the limits: ``ik`` and ``ik_batch`` ask for them, ``ik_all`` within the
limits does not), and the whole range again, finer, when no sample is within the
limits (the 6R rest may reach the target only in a narrow window). Then the
frozen value is refined on a finer grid around each in-limit branch's own nearest
one, twice, and once more around the nearest ones; all of it in one compiled loop
(:func:`kinematics.redundant_kernel.sweep`). What is returned is at most one
solution per branch, inside the limits where possible, plus what a local LM search
from the reference joints finds (:func:`solve_batch`): near the edge of a branch's
self-motion the other joints change like the square root of the swept one, and a
grid cannot get as near the reference as that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics import analytic, ik_kernels
from kinematics import numeric as numeric_settings
from kinematics.chain import MdhChain, rot_x_transform
from kinematics.redundant_kernel import OUTSIDE_COST

SWEEP_SAMPLES = 32  # frozen-joint values over its range (a 10.7 deg step on a Panda J7)


@dataclass(frozen=True)
class InnerChain:
    """The 6R chain left when one end joint of a 7R arm is frozen, prepared for the closed
    form (:func:`kinematics.analytic.prepare_lines`)."""

    frozen: int  # index of the frozen joint in the 7R chain (0 or 6)
    kind: analytic.ChainClass
    joints: np.ndarray  # (6,) the other joints' 7R indices, in order
    geometry: np.ndarray  # the flat geometry the compiled closed form reads
    ranges: np.ndarray  # (3, 6): their offsets, lower, upper [rad]
    # The 6R target for a world target T and a frozen value q: frozen last,
    # left . T . right . Z(q)^-1 . outer; frozen first, outer . Z(q)^-1 . left . T . right
    # (Z(q) = Rz(q + offset) Tz(d) of the frozen joint; the fixed frames and Rx Tx around).
    left: np.ndarray
    right: np.ndarray
    outer: np.ndarray


def inner_chain(chain: MdhChain, lower, upper, frozen: int) -> InnerChain | str:
    """The 6R chain with end joint ``frozen`` fixed, or the reason it has no closed form."""
    keep = np.array([j for j in range(7) if j != frozen])
    eye = np.eye(4)
    alpha, a = chain.alpha[keep].copy(), chain.a[keep].copy()
    first = np.linalg.inv(rot_x_transform(alpha[0], a[0]))
    alpha[0] = a[0] = 0.0  # the first kept link's Rx Tx joins the fixed part (X below)
    six = MdhChain(alpha, a, chain.d[keep], chain.offset[keep], eye, eye)
    x_inv = np.linalg.inv(rot_x_transform(chain.alpha[frozen], chain.a[frozen]))
    if frozen == 6:  # six = X_0^-1 pre^-1 T post^-1 Z_6^-1 X_6^-1
        left, right, outer = first @ np.linalg.inv(chain.pre), np.linalg.inv(chain.post), x_inv
    else:  # six = X_1^-1 Z_0^-1 X_0^-1 pre^-1 T post^-1
        left, right, outer = x_inv @ np.linalg.inv(chain.pre), np.linalg.inv(chain.post), first
    lines = analytic.lines_of_mdh(six)
    prepared = analytic.prepare_lines(lines, six.offset)
    if prepared is None:
        return analytic.why_not(lines)
    ranges = np.vstack([six.offset, np.asarray(lower)[keep], np.asarray(upper)[keep]])
    return InnerChain(frozen, prepared.kind, keep, prepared.geometry, ranges, left, right,
                      outer)


def choose_inner_chain(chain: MdhChain, lower, upper) -> tuple[InnerChain | None, str]:
    """The first frozen end joint (last, then first) whose 6R rest has a closed form."""
    if len(chain.alpha) != 7:
        return None, f"the redundancy search is for 7-joint arms, this one has {len(chain.alpha)}"
    reasons = []
    for frozen in (6, 0):
        found = inner_chain(chain, lower, upper, frozen)
        if isinstance(found, InnerChain):
            names = ", ".join(f"J{j + 1}" for j in found.joints)
            return found, (f"J{frozen + 1} swept, the other six ({names}) in closed form, "
                           f"class: {found.kind.value}")
        reasons.append(f"J{frozen + 1} frozen: {found}")
    return None, "no frozen end joint leaves a closed-form 6R chain (" + "; ".join(reasons) + ")"


class RedundantSolver:
    """Every branch of a 7R arm's IK, over a swept end joint (see the module docstring)."""

    def __init__(self, chain: MdhChain, inner: InnerChain, lower, upper, weight):
        """weight: 1 / max speed [s/rad] per joint, as :meth:`RobotModel.joint_distance`."""
        self.chain = chain
        self.inner = inner
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.weight = np.asarray(weight, float)  # 1 / max speed [s/rad] per joint
        f = inner.frozen
        self._grid = np.linspace(self.lower[f], self.upper[f], SWEEP_SAMPLES)
        self._step = self._grid[1] - self._grid[0]
        self._capacity = analytic.MAX_ARM_SOLUTIONS * _equivalents(inner.ranges)

    def solve(self, targets, q_ref, respect_limits: bool = True):
        """(N, 4, 4) world targets -> q (N, 8, 7) NaN-padded, labels (N, 8) (-1 absent) and
        whether each is within the limits (N, 8).

        One solution per branch of the 6R solver, the nearest to ``q_ref`` (7,) found.
        """
        targets = np.ascontiguousarray(targets, dtype=float).reshape(-1, 4, 4)
        q_ref = np.ascontiguousarray(q_ref, dtype=float)
        inner, f = self.inner, self.inner.frozen
        ref_inner = q_ref[inner.joints] + inner.ranges[0]
        grid = np.sort(np.append(self._grid, min(max(q_ref[f], self.lower[f]), self.upper[f])))
        fixed = (inner.left, inner.right, inner.outer, self.chain.d[f], self.chain.offset[f])
        q, cost = ik_kernels.sweep(inner.geometry, inner.ranges, self._capacity,
                                   respect_limits, inner.joints, f, fixed, targets, grid,
                                   self._step, ref_inner, q_ref, self.weight, self.lower[f],
                                   self.upper[f])
        present = np.isfinite(cost)
        labels = np.where(present, np.arange(analytic.MAX_ARM_SOLUTIONS), -1)
        return q, labels, present & (cost < OUTSIDE_COST)


def _equivalents(ranges) -> int:
    from kinematics.joint_ranges import equivalents_bound

    return equivalents_bound(ranges[1], ranges[2])


# The label of a solution the numeric search found (the 6R branches are 0..7): the local
# search from the reference joints, or the multi-seed fallback.
NUMERIC_LABEL = analytic.MAX_ARM_SOLUTIONS
UNBOUNDED = np.full(7, np.inf)
# LM steps of the local search from the reference joints (it converges in a few when the
# target is near the reference's pose, and is dropped when it does not).
LOCAL_ITERATIONS = 30


def solve_batch(solver: RedundantSolver, numeric, targets, q_ref, respect_limits: bool):
    """Candidates for each target: q (N, 9, 7) NaN-padded, labels (N, 9).

    The sweep's nearest solution per branch, polished on the full chain; and a local LM
    search from ``q_ref``, which finds the solution next to the reference where the grid
    would miss it (a reference near the edge of the self-motion, where the other joints
    change like a square root of the swept one). Where neither gives a solution within
    limits, the multi-seed search runs. ``numeric`` is the robot's
    :class:`kinematics.numeric.NumericSolver`.
    """
    targets = np.ascontiguousarray(targets, dtype=float).reshape(-1, 4, 4)
    q, labels, within = solver.solve(targets, q_ref, respect_limits)
    q = np.ascontiguousarray(q)
    labels = np.ascontiguousarray(labels)
    # The closed form is exact to rounding; Gauss-Newton on the full chain takes what
    # rounding left below the tolerance (unbounded here: the sweep kept the ranges).
    ik_kernels.polish_all(numeric.geometry, targets, q, labels, -UNBOUNDED, UNBOUNDED, 6,
                          numeric_settings.TOLERANCE, numeric_settings.POLISH_ITERATIONS)
    within &= labels >= 0
    extra = ik_kernels.solve_each(numeric.geometry, targets,
                                  np.ascontiguousarray(q_ref, dtype=float), numeric.lower,
                                  numeric.upper, 6, numeric_settings.TOLERANCE,
                                  LOCAL_ITERATIONS)[:, None]
    for p in np.flatnonzero(~within.any(axis=1) & np.isnan(extra[:, 0, 0])):
        outcome = numeric.solve(targets[p], q_ref)
        if outcome.q is not None:
            extra[p, 0] = outcome.q
    extra_labels = np.where(np.isnan(extra[:, :, 0]), -1, NUMERIC_LABEL)
    return np.concatenate([q, extra], axis=1), np.concatenate([labels, extra_labels], axis=1)


def follow_path(solver: RedundantSolver, numeric, targets, q_start):
    """Joints along a sampled path (N, 4, 4) from ``q_start``: each sample by LM from the
    previous one, so the arm moves as little as each step needs (nearest-to-current along
    the path); where that does not converge, the sweep's nearest solution to the previous
    joints, then on. Returns q (N, 7), NaN from the first sample with no solution."""
    targets = np.ascontiguousarray(targets, dtype=float).reshape(-1, 4, 4)
    q = np.full((len(targets), 7), np.nan)
    previous = np.ascontiguousarray(q_start, dtype=float)
    start = 0
    while start < len(targets):
        done, stop = ik_kernels.solve_sequence(
            numeric.geometry, targets[start:], previous, numeric.lower, numeric.upper, 6,
            numeric_settings.TOLERANCE, LOCAL_ITERATIONS)
        q[start:start + stop] = done[:stop]
        start += stop
        if start == len(targets):
            break
        if stop:
            previous = q[start - 1]
        found, labels, within = solver.solve(targets[start], previous, True)
        cost = np.where(within[0], np.sqrt(np.sum(((found[0] - previous) * solver.weight) ** 2,
                                                  axis=1)), np.inf)
        if not np.isfinite(cost).any():
            break  # no solution within limits: the path ends here
        q[start] = found[0, int(np.argmin(cost))]
        previous = q[start]
        start += 1
    return q
