"""The kinematic model of one robot: FK and Jacobians from the Robotics Toolbox,
inverse kinematics with every branch, and explanations an operator can act on.

``load_robot("er50")`` reads ``config/robots/er50.yaml`` and returns a
:class:`RobotModel`. All values are SI (metres, radians); operator units are
converted at the edges by :mod:`units`.

IK is analytic (closed form, all branches, see :mod:`kinematics.analytic`)
whenever the geometry allows it and the solver passes a self-check against FK
at the first IK call; otherwise it is numeric (:mod:`kinematics.numeric`). Either way every
returned solution lies inside the joint ranges, counts each 2*pi-equivalent
that fits a range as a solution of its own, and reaches the target to
``ACCURACY_M`` / ``ACCURACY_RAD``.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numba
import numpy as np

from errors import InputError
from kinematics import analytic, joint_ranges, numeric
from kinematics.chain import MdhChain
from kinematics.spec import Convention, RobotKind, RobotSpec, load_spec

log = logging.getLogger(__name__)

ACCURACY_M = 1e-9
ACCURACY_RAD = 1e-9
SELF_CHECK_SAMPLES = 48
SELF_CHECK_SEED = 7

# Singularity warnings: the Jacobian's condition number (translation rows in m,
# rotation rows in rad) above which a configuration is called near-singular.
# MoveIt Servo slows down at 17 and stops at 30; the ER50 at home is about 6.
NEAR_SINGULAR_CONDITION = 30.0
# Named singularities of the analytic class, measured directly.
WRIST_SINGULAR_RAD = math.radians(5.0)  # |sin theta5| below sin(5 deg)
ELBOW_SINGULAR_RAD = math.radians(5.0)  # theta3 within 5 deg of straight / folded
SHOULDER_SINGULAR_M = 0.05  # wrist centre within 5 cm of the first axis


class IKStatus(enum.Enum):
    OK = "ok"
    NEAR_SINGULAR = "near_singular"  # a solution, but close to a singularity
    UNREACHABLE = "unreachable"  # outside the workspace, no solution at all
    JOINT_LIMITS = "joint_limits"  # solutions exist, every one outside a joint range
    NOT_FOUND = "not_found"  # the numeric search found nothing (not a proof)

    @property
    def has_solution(self) -> bool:
        return self in (IKStatus.OK, IKStatus.NEAR_SINGULAR)


@dataclass(frozen=True)
class Solution:
    """One IK solution with what an operator needs to choose it."""

    q: np.ndarray  # (n,) [rad]
    within_limits: bool
    blocked_by: tuple[str, ...]  # joints outside their range
    configuration: str  # e.g. "front / up / noflip"; "" for numeric robots
    distance: float  # weighted joint distance from the current joints [s]


@dataclass(frozen=True)
class IKResult:
    status: IKStatus
    message: str
    q: np.ndarray | None  # the chosen solution [rad], None when there is none
    solutions: tuple[Solution, ...] = ()
    best: int | None = None  # index into solutions
    manipulability: float | None = None
    condition_number: float | None = None
    singularities: tuple[str, ...] = field(default_factory=tuple)


def load_robot(name_or_path: str | Path) -> RobotModel:
    """A robot from ``config/robots/NAME.yaml`` or from a YAML file path."""
    return RobotModel(load_spec(name_or_path))


class RobotModel:
    def __init__(self, spec: RobotSpec):
        import roboticstoolbox as rtb  # slow import: only when a model is built
        from spatialmath import SE3

        self.spec = spec
        self.name = spec.name
        self.kind = spec.kind
        self.n = spec.n
        self.joint_names = tuple(j.name for j in spec.joints)
        self.limits = np.array([[j.lower, j.upper] for j in spec.joints])
        self.max_speed = np.array([j.max_speed for j in spec.joints])
        self.max_accel = np.array([j.max_accel for j in spec.joints])
        self.home = spec.home.copy()
        link_type = rtb.RevoluteMDH if spec.convention is Convention.MDH else rtb.RevoluteDH
        links = [
            link_type(a=j.a, alpha=j.alpha, d=j.d, offset=j.theta_offset, qlim=[j.lower, j.upper],
                      name=j.name)
            for j in spec.joints
        ]
        self.robot = rtb.DHRobot(links, name=spec.name, base=SE3(spec.base, check=False),
                                 tool=SE3(spec.tool, check=False))
        self.ets = self.robot.ets()
        self._jacobian = self.ets.jacob0  # see use_generated_jacobian
        self._chain = MdhChain.from_spec(spec)
        self._ranges = np.vstack([self._chain.offset, self.limits.T])  # for the kernels
        lower, upper = self.limits[:, 0], self.limits[:, 1]
        self._equivalents = joint_ranges.equivalents_bound(lower, upper)
        # Room for the generic case first: less to allocate and fill for a large batch.
        self._generic_equivalents = joint_ranges.equivalents_bound(lower, upper, on_limits=False)
        self._pre_inv = np.linalg.inv(self._chain.pre)
        self._post_inv = np.linalg.inv(self._chain.post)
        c = self._chain
        self._geometry = (np.cos(c.alpha), np.sin(c.alpha), c.a, c.d, self._position_chain.point,
                          self._pre_inv, self._post_inv)  # what the compiled kernels take
        self._numeric = numeric.NumericSettings()

    # The IK method is chosen at the first IK call, not on load: FK needs no IK, and the
    # closed form's self-check costs a compiled kernel call. It is never used unverified.
    @cached_property
    def _ik_choice(self) -> tuple[str, str]:
        return self._choose_ik_method()

    @property
    def ik_method(self) -> str:
        """'analytic' (closed form, verified against FK) or 'numeric'."""
        return self._ik_choice[0]

    @property
    def ik_reason(self) -> str:
        """Why that method: the closed form's check, or what keeps it from applying."""
        return self._ik_choice[1]

    # ------------------------------------------------------------------ FK
    @property
    def position_only(self) -> bool:
        return self.kind is RobotKind.LEG

    def fk(self, q) -> np.ndarray:
        """World -> TCP: q (n,) -> (4, 4); q (N, n) -> (N, 4, 4)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (self.n,) or q.ndim > 2:
            raise InputError(f"{self.name} needs {self.n} joint values per configuration, "
                             f"got shape {q.shape}")
        poses = self.ets.eval(q)
        return poses.reshape(-1, 4, 4) if q.ndim == 2 else poses  # eval drops N == 1

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian in the world frame, (6, n): rows vx vy vz wx wy wz."""
        return self._jacobian(np.asarray(q, dtype=float))

    def use_generated_jacobian(self, cache=None) -> None:
        """Use the kinematics lab's generated Jacobian instead of the toolbox's ``jacob0``.

        It is the same matrix (tests/test_lab_symbolic.py) and 2-3x faster per
        call (bench/lab_bench.py); deriving it takes seconds the first time for a
        robot file and is cached on disk after that, so call this off the GUI thread.
        """
        from lab import fast_jacobian

        self._jacobian = fast_jacobian(self, cache)

    def task_jacobian(self, q) -> np.ndarray:
        """The rows that a target constrains: all 6 for an arm, position for a leg."""
        jacobian = self.jacobian(q)
        return jacobian[:3] if self.position_only else jacobian

    def manipulability(self, q) -> float:
        """Yoshikawa's measure sqrt(det(J J^T)) of the task Jacobian."""
        return self._conditioning(q)[0]

    def condition_number(self, q) -> float:
        """sigma_max / sigma_min of the task Jacobian (translation rows in m, rotation in rad)."""
        return self._conditioning(q)[1]

    def _conditioning(self, q) -> tuple[float, float]:
        """Manipulability and condition number from one Jacobian and its singular values:
        sqrt(det(J J^T)) is the product of the singular values."""
        jacobian = self.task_jacobian(q)
        values = np.linalg.svd(jacobian, compute_uv=False)
        condition = float(values[0] / values[-1]) if values[-1] > 0 else math.inf
        # Fewer joints than task rows: J J^T is singular, det(J J^T) = 0.
        manipulability = float(np.prod(values)) if jacobian.shape[0] <= jacobian.shape[1] else 0.0
        return manipulability, condition

    # ------------------------------------------------------------------ IK
    def ik_all(self, target, respect_limits: bool = True) -> np.ndarray:
        """Every distinct solution: (k, n) for one target, (N, m, n) NaN-padded for a batch."""
        return self.ik_all_detailed(target, respect_limits).q

    def ik_all_detailed(self, target, respect_limits: bool = True, q_ref=None,
                        branch: int | None = None) -> IKSolutionSet:
        """Like :meth:`ik_all`, with branch labels and the in-limit flag of each solution.

        q_ref [rad] fills joints that a singular target leaves free (default: home).
        branch: keep only the solutions with this label (closed-form robots), as
        a path that holds its configuration needs; None keeps all.
        """
        targets, single = self._as_targets(target)
        ref = self.home if q_ref is None else np.asarray(q_ref, float)
        if self.ik_method == "analytic":
            label = -1 if branch is None else int(branch)
            return self._analytic_set(targets, single, ref, respect_limits, label)
        theta, labels = self._solve_numeric(targets, ref)
        capacity = theta.shape[1] * self._equivalents
        found = joint_ranges.expand_batch(theta, labels, self._ranges, respect_limits, capacity)
        return _solution_set(found, single)

    def _analytic_set(self, targets, single, q_ref, respect_limits, label) -> IKSolutionSet:
        return _solution_set(self._solve_analytic(targets, q_ref, respect_limits, label), single)

    def ik(self, target, q_current=None) -> IKResult:
        """The in-limit solution nearest ``q_current`` (default: home), explained."""
        q_now = self.home if q_current is None else self._check_joints(q_current, "current joints")
        found = self.ik_all_detailed(target, respect_limits=False, q_ref=q_now)
        found = self._verified(found, target)
        if found.count == 0:
            return self._explain_no_solution(target)
        distances = self.joint_distance(found.q, q_now)
        solutions = tuple(
            Solution(q=found.q[i], within_limits=bool(found.within[i]),
                     blocked_by=self._blocking_joints(found.q[i]),
                     configuration=self.configuration_name(int(found.labels[i])),
                     distance=float(distances[i]))
            for i in range(found.count)
        )
        valid = [i for i, s in enumerate(solutions) if s.within_limits]
        if not valid:
            blockers = sorted({name for s in solutions for name in s.blocked_by})
            return IKResult(IKStatus.JOINT_LIMITS,
                            f"The target is reachable, but all {len(solutions)} solutions put "
                            f"a joint outside its range ({', '.join(blockers)}).",
                            None, solutions)
        best = min(valid, key=lambda i: solutions[i].distance)
        q_best = solutions[best].q
        manipulability, condition = self._conditioning(q_best)
        names = self.singularities_near(q_best)
        near = condition > NEAR_SINGULAR_CONDITION or bool(names)
        status = IKStatus.NEAR_SINGULAR if near else IKStatus.OK
        message = (f"{len(valid)} of {len(solutions)} solutions are within the joint limits; "
                   f"the nearest is {solutions[best].configuration or 'chosen'}.")
        if near:
            what = " and ".join(names) if names else "a singularity"
            measure = f"condition number {condition:.0f}" if condition < 1e6 else "singular"
            message += (f" It is close to {what} ({measure}): "
                        "Cartesian motion near it is slow or impossible.")
        return IKResult(status, message, q_best, solutions, best, manipulability, condition,
                        tuple(names))

    def joint_distance(self, q, q_from) -> np.ndarray:
        """Weighted joint distance [s]: sqrt(sum((dq_j / max_speed_j)^2)).

        Each joint's travel counts by the time it takes at full speed, so a
        slow, heavy axis moving far weighs more than a fast wrist axis.
        """
        delta = (np.asarray(q, float) - np.asarray(q_from, float)) / self.max_speed
        return np.sqrt(np.sum(delta**2, axis=-1))

    # ------------------------------------------------------ explanations
    def configuration_name(self, label: int) -> str:
        if label < 0 or self.ik_method != "analytic":
            return ""
        if self.position_only:
            hip = "hip flipped" if label & analytic.SHOULDER_BACK else "hip normal"
            # sin(theta3 - straight) < 0: on the shipped leg the knee bends backwards (home)
            knee = "knee back" if label & analytic.ELBOW_DOWN else "knee forward"
            return f"{hip} / {knee}"
        shoulder = "back" if label & analytic.SHOULDER_BACK else "front"
        elbow = "down" if label & analytic.ELBOW_DOWN else "up"
        parts = [shoulder, elbow]
        if self.n == 6:
            parts.append("flip" if label & analytic.WRIST_FLIP else "noflip")
        return " / ".join(parts)

    def singularities_near(self, q) -> list[str]:
        """Named singularities of the analytic class that q is close to."""
        if self.ik_method != "analytic":
            return []
        theta = np.asarray(q, float) + self._chain.offset
        names = []
        chain = self._position_chain
        coeffs = analytic._distance_coefficients(chain.alpha, chain.a, chain.d, chain.point)
        if math.hypot(coeffs[1], coeffs[2]) > 0:
            straight = math.atan2(coeffs[2], coeffs[1])
            if abs(math.sin(theta[2] - straight)) < math.sin(ELBOW_SINGULAR_RAD):
                names.append("the knee singularity (leg straight or folded)" if self.position_only
                             else "the elbow singularity (arm stretched or folded)")
        origin, direction = self._chain.first_axis()
        offset = self.placed_point(q) - origin
        radial = offset - np.dot(offset, direction) * direction
        if np.linalg.norm(radial) < SHOULDER_SINGULAR_M:
            names.append("the hip-roll axis (foot on it)" if self.position_only
                         else "the shoulder singularity (wrist centre on the J1 axis)")
        if not self.position_only and self.n == 6:
            if abs(math.sin(theta[4])) < math.sin(WRIST_SINGULAR_RAD):
                names.append("the wrist singularity (J4 and J6 aligned)")
        return names

    def placed_point(self, q) -> np.ndarray:
        """World position of what the first three joints place: the wrist centre or the foot."""
        tcp = self.fk(q)
        return tcp[..., :3, 3] if self.position_only else self._wrist_centre(tcp)

    def _wrist_centre(self, tcp) -> np.ndarray:
        """The wrist centre [m] of world TCP pose(s): d6 back along the flange's z axis."""
        flange = tcp @ self._post_inv
        return flange[..., :3, 3] - self._chain.d[5] * flange[..., :3, 2]

    def _blocking_joints(self, q) -> tuple[str, ...]:
        slack = joint_ranges.LIMIT_SLACK_RAD
        outside = (q < self.limits[:, 0] - slack) | (q > self.limits[:, 1] + slack)
        return tuple(name for name, bad in zip(self.joint_names, outside) if bad)

    def _explain_no_solution(self, target) -> IKResult:
        if self.ik_method != "analytic":
            return IKResult(IKStatus.NOT_FOUND,
                            f"No solution found from {self._numeric.random_seeds + 3} starting "
                            "configurations; the target is probably out of reach.", None)
        margin = self._reach_margin(target)
        what = "foot" if self.position_only else "wrist centre"
        return IKResult(IKStatus.UNREACHABLE,
                        f"The target is out of reach: its {what} lies {margin * 1000:.1f} mm "
                        "outside the workspace.", None)

    def _reach_margin(self, target) -> float:
        """Distance [m] from the target's wrist centre (or foot) to the nearest one reachable.

        Found by least squares over the first three joints from several seeds,
        ignoring joint limits (those are explained separately).
        """
        from scipy.optimize import least_squares

        targets, _ = self._as_targets(target)
        wanted = targets[0] if self.position_only else self._wrist_centre(targets[0])
        q = self.home.copy()

        def residual(q3):
            q[:3] = q3
            return self.placed_point(q) - wanted

        rng = np.random.default_rng(SELF_CHECK_SEED)
        seeds = [self.home[:3]] + list(rng.uniform(-np.pi, np.pi, size=(8, 3)))
        return min(float(np.linalg.norm(least_squares(residual, s, xtol=1e-12).fun)) for s in seeds)

    # ------------------------------------------------------ internals
    def _check_joints(self, q, what: str) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise InputError(f"{what}: {self.name} has {self.n} joints, got {q.size} values")
        if not np.all(np.isfinite(q)):
            raise InputError(f"{what}: every joint value must be a finite number")
        return q

    def _as_targets(self, target) -> tuple[np.ndarray, bool]:
        """World targets as (N, 4, 4) poses or, for a leg, (N, 3) points; and whether one
        target was given."""
        target = np.asarray(target, dtype=float)
        if not np.isfinite(target).all():
            raise InputError("the target contains NaN or infinite values")
        if self.position_only and target.shape[-1:] == (3,) and target.ndim <= 2:
            return target.reshape(-1, 3), target.ndim == 1
        if target.shape[-2:] != (4, 4) or target.ndim > 3:
            expected = "a position (3,) or a pose (4, 4)" if self.position_only else "a (4, 4) pose"
            raise InputError(f"{self.name} takes {expected} as target, got shape {target.shape}")
        if self.position_only:
            return np.ascontiguousarray(target[..., :3, 3]).reshape(-1, 3), target.ndim == 2
        return target.reshape(-1, 4, 4), target.ndim == 2

    @cached_property
    def _position_chain(self) -> analytic.PositionChain:
        c = self._chain
        if self.position_only:
            point = c.post[:3, 3]
        else:
            point = c.wrist_centre_in_frame3
        return analytic.classify_position_chain(c.alpha, c.a, c.d, point)

    def _analytic_structure_problem(self) -> str | None:
        """Why the closed form does not apply, or None when it does."""
        c = self._chain
        eps = analytic.GEOMETRY_EPS
        if self.position_only:
            if self.n != 3:
                return f"a closed-form leg has 3 joints, this one has {self.n}"
        else:
            if self.n != 6:
                return f"a closed-form arm has 6 joints, this one has {self.n}"
            if abs(c.a[4]) > eps or abs(c.a[5]) > eps or abs(c.d[4]) > eps:
                return "the last three axes do not intersect (needs a4 = a5 = d5 = 0 in MDH)"
            if abs(math.sin(c.alpha[4])) < eps or abs(math.sin(c.alpha[5])) < eps:
                return "two wrist axes are parallel"
        if self._position_chain.case is analytic.PositionCase.DEGENERATE:
            return ("the first three axes are degenerate (J1 and J2 coincide, "
                    "or J3 does not move the point)")
        return None

    def _choose_ik_method(self) -> tuple[str, str]:
        problem = self._analytic_structure_problem()
        if problem is None:
            problem = self._analytic_self_check()
        if problem is None:
            return "analytic", "closed form, verified against FK at the first IK call"
        log.info("%s: numeric IK because %s", self.name, problem)
        return "numeric", problem

    def _analytic_self_check(self) -> str | None:
        """Solve FK of sampled configurations; the original must come back, exactly."""
        rng = np.random.default_rng(SELF_CHECK_SEED)
        q = rng.uniform(self.limits[:, 0], self.limits[:, 1], size=(SELF_CHECK_SAMPLES, self.n))
        poses = self.fk(q)
        targets = poses[:, :3, 3] if self.position_only else poses
        found = self._analytic_set(targets, False, self.home, False, -1)
        for k in range(SELF_CHECK_SAMPLES):
            sols = found.q[k, : found.counts[k]]
            if len(sols) == 0 or np.min(np.max(np.abs(_wrap(sols - q[k])), axis=1)) > 1e-7:
                return f"the closed form missed a sampled configuration ({np.round(q[k], 4)})"
            err_p, err_r = self.pose_errors(sols, targets[k])
            if err_p.max() > ACCURACY_M or err_r.max() > ACCURACY_RAD:
                return f"the closed form is off by {err_p.max():.1e} m, {err_r.max():.1e} rad"
        return None

    def pose_errors(self, q, target) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and orientation [rad] error of FK(q) against one target."""
        reached = self.fk(np.atleast_2d(q))
        target = np.asarray(target, float)
        if target.shape == (3,):
            return np.linalg.norm(reached[:, :3, 3] - target, axis=1), np.zeros(len(reached))
        err_p = np.linalg.norm(reached[:, :3, 3] - target[:3, 3], axis=1)
        if self.position_only:
            return err_p, np.zeros(len(reached))
        rel = np.einsum("kji,jl->kil", reached[:, :3, :3], target[:3, :3])
        cos_angle = np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)
        # arccos loses precision near 0: use the skew part for the angle there.
        skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                         rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
        err_r = np.arctan2(np.linalg.norm(skew, axis=1) / 2, cos_angle)
        return err_p, err_r

    def _verified(self, found: IKSolutionSet, target) -> IKSolutionSet:
        """Drop any solution whose FK misses the target (a guard; none is expected)."""
        if found.count == 0:
            return found
        err_p, err_r = self.pose_errors(found.q, target)
        keep = (err_p <= ACCURACY_M) & (err_r <= ACCURACY_RAD)
        if not keep.all():
            log.warning("%s: dropped %d IK solutions that missed the target", self.name,
                        int((~keep).sum()))
        return IKSolutionSet(found.q[keep], found.labels[keep], found.within[keep],
                             np.array(int(keep.sum())))

    def _solve_analytic(self, targets, q_ref, respect_limits: bool, branch: int):
        """The compiled closed form over a batch of world targets."""
        if self.position_only:
            serial, parallel = analytic.position_ik, analytic.position_ik_parallel
            raw = analytic.MAX_POSITION_SOLUTIONS
        else:
            serial, parallel = analytic.arm_ik, analytic.arm_ik_parallel
            raw = analytic.MAX_ARM_SOLUTIONS
        args = (self._geometry, int(self._position_chain.case), np.ascontiguousarray(targets),
                q_ref + self._chain.offset, branch, self._ranges, respect_limits)
        extra = () if len(targets) < analytic.PARALLEL_FROM else (4 * numba.get_num_threads(),)
        kernel = serial if not extra else parallel
        result = kernel(*args, raw * self._generic_equivalents, *extra)
        if result[3].min(initial=0) < 0:  # a solution on a one-turn range's limits: its twin too
            result = kernel(*args, raw * self._equivalents, *extra)
        return result

    def _solve_numeric(self, targets, q_ref):
        """World targets solved seed by seed (a Python loop per pose: numeric robots only)."""
        lower, upper = self.limits[:, 0], self.limits[:, 1]
        seeds = numeric.seeds_for(lower, upper, self.home, q_ref, self._numeric)
        per_pose = []
        for target in targets:
            if self.position_only:
                pose = np.eye(4)
                pose[:3, 3] = target
                target = pose
            found = numeric.search(self.ets, target, seeds, self.position_only, accept=1e-11)
            per_pose.append(found)
        width = max([len(f) for f in per_pose] + [1])
        theta = np.full((len(targets), width, self.n), np.nan)
        labels = np.full((len(targets), width), -1, dtype=np.int64)
        for k, found in enumerate(per_pose):
            for s, q in enumerate(found):
                theta[k, s] = q + self._chain.offset
                labels[k, s] = 0
        return theta, labels


@dataclass(frozen=True)
class IKSolutionSet:
    """Solutions with their branch labels and in-limit flags.

    For a batch: q (N, m, n) NaN-padded, labels (N, m) (-1 absent), within
    (N, m), counts (N,). For one target: q (k, n), labels (k,), within (k,),
    counts a scalar.
    """

    q: np.ndarray
    labels: np.ndarray
    within: np.ndarray
    counts: np.ndarray

    @property
    def count(self) -> int:
        return int(self.counts) if np.ndim(self.counts) == 0 else int(self.counts.sum())


def _solution_set(found, single: bool) -> IKSolutionSet:
    """A kernel's (q, labels, within, counts) as one target's set or a batch's."""
    q, labels, within, counts = found
    if single:
        k = int(counts[0])
        return IKSolutionSet(q[0, :k], labels[0, :k], within[0, :k], np.array(k))
    width = max(int(counts.max(initial=0)), 1)
    return IKSolutionSet(q[:, :width], labels[:, :width], within[:, :width], counts)


def _wrap(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi
