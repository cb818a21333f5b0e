"""IK of a 7-joint arm over its redundancy: one end joint swept, the other six in closed form.

Freezing the first or the last joint of a 7R chain leaves a 6R chain whose
links are still MDH links (the frozen joint's transform joins the fixed
frames). When that 6R chain has three consecutive intersecting axes at one
end, :mod:`kinematics.analytic` solves it exactly with every branch: at the
far end directly (a spherical wrist), at the near end after reversing the
chain (the inverse of an MDH chain is again one, read backwards: see
:func:`reversed_links`). The Franka Panda is the second case with J7 frozen
(J1, J2, J3 meet in the shoulder); an S-R-S arm (KUKA iiwa) fits either way.
The structure is read from the MDH table, not named per robot.

For a target, the frozen joint takes a grid of values over its range plus
the reference configuration's own value; every 6R solution of every sample is
a solution of the 7R arm, exact up to rounding. For each branch of the 6R
solver the sample nearest the reference joints (weighted joint distance) is
kept, then its frozen value is refined on a finer grid around it twice. What
is returned is at most one solution per branch: the nearest point of that
branch's self-motion that the grids found, inside the limits where possible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from kinematics import analytic, kernel_cache, numeric_kernel  # noqa: F401  (kernel_cache before any @njit)
from kinematics import numeric as numeric_settings
from kinematics.chain import MdhChain, rot_x_transform

SWEEP_SAMPLES = 48  # frozen-joint values over its range (a 7.1 deg step on a Panda's J7)
REFINE_SAMPLES = 12  # per refinement pass, around the nearest sample so far
REFINE_PASSES = 2


@dataclass(frozen=True)
class InnerChain:
    """The 6R chain left when one joint of a 7R arm is frozen, in the analytic kernel's terms."""

    frozen: int  # index of the frozen joint in the 7R chain (0 or 6)
    reverse: bool  # solved from the flange back to the base
    joints: np.ndarray  # (6,) 7R joint index of each inner joint, in inner order
    sign: float  # q_7R = sign * q_inner for every inner joint
    geometry: tuple  # what analytic.arm_ik takes
    case: int  # analytic.PositionCase
    ranges: np.ndarray  # (3, 6): inner offsets, lower, upper [rad]


def _wrist_problem(alpha, a, d, names) -> str | None:
    """Why the 6R chain's last three axes (``names``, 7R numbering) are no solvable spherical
    wrist (the conditions :mod:`kinematics.analytic` solves), or None."""
    eps = analytic.GEOMETRY_EPS
    if abs(a[4]) > eps or abs(a[5]) > eps or abs(d[4]) > eps:
        return f"{names} do not meet in a point"
    if abs(math.sin(alpha[4])) < eps or abs(math.sin(alpha[5])) < eps:
        return f"two of {names} are parallel"
    return None


def reversed_links(alpha, a, d, offset):
    """MDH links of a chain read backwards: G^-1 for G = prod_k Rx(alpha_k) Tx(a_k) Rz(q_k +
    offset_k) Tz(d_k) with alpha_0 = a_0 = 0.

    Rz and Tz commute, so do Rx and Tx; G^-1 regroups as links with
    alpha'_r = -alpha_{n-r}, a'_r = -a_{n-r} (r >= 1), d'_r = -d_{n-1-r},
    and the joint variable q'_r = -q_{n-1-r} with offset'_r = -offset_{n-1-r}.
    """
    n = len(alpha)
    alpha_r = np.concatenate([[0.0], -np.asarray(alpha)[:0:-1]])
    a_r = np.concatenate([[0.0], -np.asarray(a)[:0:-1]])
    return alpha_r, a_r, -np.asarray(d)[::-1].copy(), -np.asarray(offset)[::-1].copy(), n


def inner_chain(chain: MdhChain, lower, upper, frozen: int, reverse: bool):
    """The 6R chain with joint ``frozen`` fixed, or the reason it has no closed form here."""
    keep = np.array([j for j in range(7) if j != frozen])
    alpha, a = chain.alpha[keep].copy(), chain.a[keep].copy()
    alpha[0] = a[0] = 0.0  # the first kept link's Rx Tx joins the fixed frame before it
    d, offset = chain.d[keep], chain.offset[keep]
    lo, up = np.asarray(lower)[keep], np.asarray(upper)[keep]
    joints, sign = keep, 1.0
    if reverse:
        alpha, a, d, offset, _ = reversed_links(alpha, a, d, offset)
        lo, up = -up[::-1], -lo[::-1]
        joints, sign = keep[::-1].copy(), -1.0
    names = ", ".join(f"J{j + 1}" for j in sorted(joints[3:]))
    problem = _wrist_problem(alpha, a, d, names)
    if problem is not None:
        return problem
    point = np.array([a[3], -math.sin(alpha[3]) * d[3], math.cos(alpha[3]) * d[3]])
    position = analytic.classify_position_chain(alpha, a, d, point)
    if position.case is analytic.PositionCase.DEGENERATE:
        return "the other three axes are degenerate (two coincide)"
    eye = np.eye(4)
    geometry = (np.cos(alpha), np.sin(alpha), a, d, position.point, eye, eye)
    return InnerChain(frozen, reverse, joints, sign, geometry, int(position.case),
                      np.vstack([offset, lo, up]))


def choose_inner_chain(chain: MdhChain, lower, upper) -> tuple[InnerChain | None, str]:
    """The first frozen end joint (last, then first) whose 6R rest has a closed form."""
    if len(chain.alpha) != 7:
        return None, f"the redundancy search is for 7-joint arms, this one has {len(chain.alpha)}"
    reasons = []
    for frozen in (6, 0):
        for reverse in (False, True):
            found = inner_chain(chain, lower, upper, frozen, reverse)
            if isinstance(found, InnerChain):
                end = "base" if reverse else "flange"
                return found, (f"J{frozen + 1} swept, the other six in closed form "
                               f"(three axes meet at the {end} end)")
            reasons.append(f"J{frozen + 1} frozen, {found}")
    return None, ("no frozen end joint leaves a closed-form 6R chain ("
                  + "; ".join(dict.fromkeys(reasons)) + ")")


def _rz_tz_inverse(theta, d):
    """(K, 4, 4) (Rz(theta) Tz(d))^-1 = Tz(-d) Rz(-theta)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros((len(theta), 4, 4))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, s, -s, c
    out[:, 2, 2] = out[:, 3, 3] = 1.0
    out[:, 2, 3] = -d
    return out


def _rigid_inverse(poses):
    out = np.zeros_like(poses)
    rot_t = np.swapaxes(poses[..., :3, :3], -1, -2)
    out[..., :3, :3] = rot_t
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rot_t, poses[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


# Any in-limit solution is nearer than any outside the limits.
OUTSIDE_COST = 1e6


@numba.njit(cache=True, error_model="numpy")
def nearest_per_label(q, labels, within, q_ref, weight, n_labels):
    """Per target (axis 0) and label: the index of the solution with the smallest weighted
    distance to q_ref (-1: none) and that distance (+OUTSIDE_COST outside the limits)."""
    n, m, dof = q.shape
    best = np.full((n, n_labels), -1, np.int64)
    cost = np.full((n, n_labels), np.inf)
    for p in range(n):
        for s in range(m):
            label = labels[p, s]
            if label < 0 or label >= n_labels:
                continue
            total = 0.0
            for j in range(dof):
                step = (q[p, s, j] - q_ref[j]) * weight[j]
                total += step * step
            value = math.sqrt(total) + (0.0 if within[p, s] else OUTSIDE_COST)
            if value < cost[p, label]:
                cost[p, label] = value
                best[p, label] = s
    return best, cost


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
        # The fixed transforms around the inner chain G (links with alpha_0 = a_0 = 0):
        # frozen last, G = X_0^-1 pre^-1 T post^-1 Z_6(q)^-1 X_6^-1; frozen first,
        # G = X_1^-1 Z_0(q)^-1 X_0^-1 pre^-1 T post^-1 (X_k = Rx(alpha_k) Tx(a_k)).
        pre_inv, post_inv = np.linalg.inv(chain.pre), np.linalg.inv(chain.post)
        x_inv = [np.linalg.inv(rot_x_transform(chain.alpha[k], chain.a[k])) for k in (0, 1, 6)]
        if f == 6:
            self._left, self._right, self._outer = x_inv[0] @ pre_inv, post_inv, x_inv[2]
        else:
            self._left, self._right, self._outer = x_inv[0] @ pre_inv, post_inv, x_inv[1]
        self._capacity = analytic.MAX_ARM_SOLUTIONS * _equivalents(inner.ranges)

    def _inner_targets(self, targets, frozen_q):
        """(N, 4, 4) world targets x (N, K) frozen values -> (N*K, 4, 4) inner-chain targets."""
        f = self.inner.frozen
        n, k = frozen_q.shape
        z_inv = _rz_tz_inverse((frozen_q + self.chain.offset[f]).ravel(),
                               self.chain.d[f]).reshape(n, k, 4, 4)
        middle = (self._left @ targets @ self._right)[:, None]  # (N, 1, 4, 4)
        inner = middle @ z_inv @ self._outer if f == 6 else self._outer @ (z_inv @ middle)
        inner = inner.reshape(n * k, 4, 4)
        return _rigid_inverse(inner) if self.inner.reverse else inner

    def _solve_samples(self, targets, frozen_q, q_ref, respect_limits):
        """Full 7R solutions for every (target, frozen value): q (N, K, m, 7), within, labels."""
        inner = self.inner
        n, k = frozen_q.shape
        ref_inner = inner.sign * q_ref[inner.joints] + inner.ranges[0]
        found = analytic.arm_ik(inner.geometry, inner.case,
                                np.ascontiguousarray(self._inner_targets(targets, frozen_q)),
                                ref_inner, -1, inner.ranges, respect_limits, self._capacity)
        q_inner, labels, within, _ = found
        m = q_inner.shape[1]
        q = np.empty((n * k, m, 7))
        q[:, :, inner.joints] = inner.sign * q_inner
        q[:, :, inner.frozen] = np.repeat(frozen_q.ravel(), m).reshape(n * k, m)
        shape = (n, k, m)
        return q.reshape(*shape, 7), within.reshape(shape), labels.reshape(shape)

    def _nearest_per_branch(self, q, within, labels, q_ref):
        n = q.shape[0]
        flat_q = q.reshape(n, -1, 7)
        best, cost = nearest_per_label(flat_q, labels.reshape(n, -1), within.reshape(n, -1),
                                       q_ref, self.weight, analytic.MAX_ARM_SOLUTIONS)
        return flat_q, best, cost

    def solve(self, targets, q_ref, respect_limits: bool = True):
        """(N, 4, 4) world targets -> q (N, 8, 7) NaN-padded, labels (N, 8) (-1 absent) and
        whether each is within the limits (N, 8).

        One solution per branch of the 6R solver, the nearest to ``q_ref`` (7,) found.
        """
        targets = np.asarray(targets, float).reshape(-1, 4, 4)
        q_ref = np.asarray(q_ref, float)
        n = len(targets)
        f = self.inner.frozen
        frozen = np.clip(np.append(self._grid, q_ref[f]), self.lower[f], self.upper[f])
        frozen_q = np.broadcast_to(frozen, (n, len(frozen)))
        q, within, labels = self._solve_samples(targets, frozen_q, q_ref, respect_limits)
        flat_q, best, best_cost = self._nearest_per_branch(q, within, labels, q_ref)
        chosen = np.take_along_axis(flat_q, np.maximum(best, 0)[..., None], axis=1)
        chosen[best < 0] = np.nan
        # Refine around the nearest branch's frozen value (the one ik will pick).
        half = self._step
        for _ in range(REFINE_PASSES):
            nearest = np.argmin(best_cost, axis=1)
            centre = chosen[np.arange(n), nearest, f]
            centre = np.where(np.isnan(centre), q_ref[f], centre)
            offsets = np.linspace(-half, half, REFINE_SAMPLES)
            frozen_q = np.clip(centre[:, None] + offsets, self.lower[f], self.upper[f])
            q2, within2, labels2 = self._solve_samples(targets, frozen_q, q_ref, respect_limits)
            flat2, best2, cost2 = self._nearest_per_branch(q2, within2, labels2, q_ref)
            better = cost2 < best_cost
            picked = np.take_along_axis(flat2, np.maximum(best2, 0)[..., None], axis=1)
            chosen = np.where(better[..., None], picked, chosen)
            best_cost = np.where(better, cost2, best_cost)
            half = 2 * half / (REFINE_SAMPLES - 1)
        present = np.isfinite(best_cost)
        chosen[~present] = np.nan
        labels_out = np.where(present, np.arange(analytic.MAX_ARM_SOLUTIONS), -1)
        return chosen, labels_out, present & (best_cost < OUTSIDE_COST)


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
    numeric_kernel.polish_all(numeric.geometry, targets, q, labels, -UNBOUNDED, UNBOUNDED, 6,
                              numeric_settings.TOLERANCE, numeric_settings.POLISH_ITERATIONS)
    within &= labels >= 0
    extra = numeric_kernel.solve_each(numeric.geometry, targets,
                                      np.ascontiguousarray(q_ref, dtype=float), numeric.lower,
                                      numeric.upper, 6, numeric_settings.TOLERANCE,
                                      LOCAL_ITERATIONS)[:, None]
    for p in np.flatnonzero(~within.any(axis=1) & np.isnan(extra[:, 0, 0])):
        outcome = numeric.solve(targets[p], q_ref)
        if outcome.q is not None:
            extra[p, 0] = outcome.q
    extra_labels = np.where(np.isnan(extra[:, :, 0]), -1, NUMERIC_LABEL)
    return np.concatenate([q, extra], axis=1), np.concatenate([labels, extra_labels], axis=1)
