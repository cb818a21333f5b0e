"""The kinematic model of one robot: its tables, FK, Jacobians and conditioning.

FK and Jacobians come from the Robotics Toolbox (a Jacobian function can be
passed in instead, e.g. the kinematics lab's generated one). IK is
:mod:`kinematics.ik` with the method :mod:`kinematics.ik_method` chooses at
the first IK call; the explanations are :mod:`kinematics.explain`. The
methods of the same names here are the thin public calls into them. All values
are SI (metres, radians).
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from errors import InputError
from kinematics import analytic, explain, ik, ik_method, numeric, range_rules
from kinematics.chain import MdhChain
from kinematics.ik_method import IKChoice, IKMethod
from kinematics.ik_result import IKBatchResult, IKResult, IKSolutionSet
from kinematics.spec import Convention, RobotKind, RobotSpec


class RobotModel:
    """``toolbox=False``: FK and Jacobians from the numpy product of the chain
    (:meth:`MdhChain.frames`), so that a one-shot CLI command does not import the
    toolbox (seconds); ``robot`` and ``ets`` are then built on first use (a
    numeric robot's IK). The window's model is one too, with ``ik_in_c``.

    ``ik_in_c``: a closed form runs in the robot's C export, compiled into a shared library
    (:mod:`kinematics.c_export.library`), so that the process never imports numba (the
    CLI's one-shot ``solve``); the numba kernels serve when it cannot be built (``ik_code``
    says why)."""

    def __init__(self, spec: RobotSpec, toolbox: bool = True, *, ik_in_c: bool = False):
        self.spec = spec
        self.name = spec.name
        self.kind = spec.kind
        self.n = spec.n
        self.joint_names = spec.joint_names
        self.limits = spec.limits
        self.max_speed = np.array([j.max_speed for j in spec.joints])
        self.max_accel = np.array([j.max_accel for j in spec.joints])
        self.max_decel = np.array([j.max_decel for j in spec.joints])
        self.home = spec.home.copy()
        self._chain = MdhChain.from_spec(spec)
        # For the kernels, C-ordered (the ahead-of-time ones take no other layout).
        self._ranges = np.ascontiguousarray(np.vstack([self._chain.offset, self.limits.T]))
        lower, upper = self.limits[:, 0], self.limits[:, 1]
        self._equivalents = range_rules.equivalents_bound(lower, upper)
        # Room for the generic case first: less to allocate and fill for a large batch.
        self._generic_equivalents = range_rules.equivalents_bound(lower, upper, on_limits=False)
        self._ik_in_c = ik_in_c
        self._post_inv = np.linalg.inv(self._chain.post)
        c = self._chain
        self._numeric = numeric.NumericSolver(c, lower, upper, self.home, self.position_only)
        if toolbox:
            self._jacobian = self.ets.jacob0  # see use_jacobian
            self._fk = self.ets.eval
        else:
            self._jacobian = self._chain.jacobian
            self._fk = self._chain.fk

    @cached_property
    def robot(self):
        """The toolbox's DHRobot of this robot file."""
        import roboticstoolbox as rtb  # slow import: only when a model needs it
        from spatialmath import SE3

        spec = self.spec
        link_type = rtb.RevoluteMDH if spec.convention is Convention.MDH else rtb.RevoluteDH
        links = [
            link_type(a=j.a, alpha=j.alpha, d=j.d, offset=j.theta_offset, qlim=[j.lower, j.upper],
                      name=j.name)
            for j in spec.joints
        ]
        return rtb.DHRobot(links, name=spec.name, base=SE3(spec.base, check=False),
                           tool=SE3(spec.tool, check=False))

    @cached_property
    def ets(self):
        """The toolbox's ETS of ``robot`` (C++ FK, Jacobians and ik_LM)."""
        return self.robot.ets()

    # The IK method is chosen at the first IK call, not on load: FK needs no IK, and the
    # closed form's self-check costs a compiled kernel call. It is never used unverified.
    @cached_property
    def _ik_choice(self) -> IKChoice:
        return ik_method.choose(self, ik.closed_form_set)

    @property
    def ik_method(self) -> IKMethod:
        """The closed-form class (verified against FK) or numeric."""
        return self._ik_choice.method

    @property
    def ik_reason(self) -> str:
        """Why that method: the closed form's check, or what keeps it from applying."""
        return self._ik_choice.reason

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
        poses = self._fk(q)
        return poses.reshape(-1, 4, 4) if q.ndim == 2 else poses  # eval drops N == 1

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian in the world frame, (6, n): rows vx vy vz wx wy wz."""
        return self._jacobian(np.asarray(q, dtype=float))

    def use_jacobian(self, jacobian) -> None:
        """Compute Jacobians with ``jacobian(q) -> (6, n)`` instead of the toolbox's ``jacob0``.

        The window passes the kinematics lab's generated Jacobian (``lab.fast_jacobian``):
        the same matrix (tests/test_lab_symbolic.py), 2-3x faster per call
        (bench/lab_bench.py). kinematics/ never imports the lab itself.
        """
        self._jacobian = jacobian

    def task_jacobian(self, q) -> np.ndarray:
        """The rows that a target constrains: all 6 for an arm, position for a leg."""
        jacobian = self.jacobian(q)
        return jacobian[:3] if self.position_only else jacobian

    def manipulability(self, q) -> float:
        """Yoshikawa's measure sqrt(det(J J^T)) of the task Jacobian."""
        return self.conditioning(q)[0]

    def condition_number(self, q) -> float:
        """sigma_max / sigma_min of the task Jacobian (translation rows in m, rotation in rad)."""
        return self.conditioning(q)[1]

    def conditioning(self, q) -> tuple[float, float]:
        """Manipulability and condition number from one Jacobian and its singular values:
        sqrt(det(J J^T)) is the product of the singular values."""
        jacobian = self.task_jacobian(q)
        values = np.linalg.svd(jacobian, compute_uv=False)
        condition = float(values[0] / values[-1]) if values[-1] > 0 else math.inf
        # Fewer joints than task rows: J J^T is singular, det(J J^T) = 0.
        manipulability = float(np.prod(values)) if jacobian.shape[0] <= jacobian.shape[1] else 0.0
        return manipulability, condition

    def conditioning_batch(self, q) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`conditioning` of q (K, n) at once, from the chain's numpy Jacobians."""
        jacobian = self._chain.jacobian(np.asarray(q, dtype=float))
        if self.position_only:
            jacobian = jacobian[:, :3]
        values = np.linalg.svd(jacobian, compute_uv=False)
        with np.errstate(divide="ignore"):
            condition = np.where(values[:, -1] > 0, values[:, 0] / values[:, -1], np.inf)
        if jacobian.shape[1] <= jacobian.shape[2]:
            manipulability = np.prod(values, axis=1)
        else:
            manipulability = np.zeros(len(values))
        return manipulability, condition

    def placed_point(self, q) -> np.ndarray:
        """World position of what the first three joints place: the wrist centre or the foot."""
        tcp = self.fk(q)
        return tcp[..., :3, 3] if self.position_only else self.wrist_centre(tcp)

    def wrist_centre(self, tcp) -> np.ndarray:
        """The wrist centre [m] of world TCP pose(s): d6 back along the flange's z axis."""
        flange = tcp @ self._post_inv
        return flange[..., :3, 3] - self._chain.d[5] * flange[..., :3, 2]

    def pose_errors(self, q, target) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and orientation [rad] error of FK(q) against one target, or of each
        configuration against its own: q (K, n), target (4, 4) | (3,) | (K, 4, 4) | (K, 3)."""
        reached = self.fk(np.atleast_2d(q))
        target = np.asarray(target, float)
        if target.shape[-1:] == (3,) and target.ndim <= 2:  # positions
            return np.linalg.norm(reached[:, :3, 3] - target, axis=1), np.zeros(len(reached))
        target = np.broadcast_to(target, reached.shape)
        err_p = np.linalg.norm(reached[:, :3, 3] - target[:, :3, 3], axis=1)
        if self.position_only:
            return err_p, np.zeros(len(reached))
        rel = np.einsum("kji,kjl->kil", reached[:, :3, :3], target[:, :3, :3])
        cos_angle = np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)
        # arccos loses precision near 0: use the skew part for the angle there.
        skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                         rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
        err_r = np.arctan2(np.linalg.norm(skew, axis=1) / 2, cos_angle)
        return err_p, err_r

    def joint_distance(self, q, q_from) -> np.ndarray:
        """Weighted joint distance [s]: sqrt(sum((dq_j / max_speed_j)^2)).

        Each joint's travel counts by the time it takes at full speed, so a
        slow, heavy axis moving far weighs more than a fast wrist axis.
        """
        delta = (np.asarray(q, float) - np.asarray(q_from, float)) / self.max_speed
        return np.sqrt(np.sum(delta**2, axis=-1))

    # ------------------------------------------------------------------ IK
    def ik_all(self, target, respect_limits: bool = True) -> np.ndarray:
        """Every distinct solution: (k, n) for one target, (N, m, n) NaN-padded for a batch."""
        return ik.all_solutions(self, target, respect_limits)

    def ik_all_detailed(self, target, respect_limits: bool = True, q_ref=None,
                        branch: int | None = None) -> IKSolutionSet:
        """Like :meth:`ik_all`, with branch labels and the in-limit flag of each solution.

        q_ref [rad] fills joints that a singular target leaves free (default: home).
        branch: keep only the solutions with this label (closed-form robots), as
        a path that holds its configuration needs; None keeps all.
        """
        return ik.solution_set_of(self, target, respect_limits, q_ref, branch)

    def ik(self, target, q_current=None) -> IKResult:
        """The in-limit solution nearest ``q_current`` (default: home), explained."""
        return ik.nearest(self, target, q_current)

    def ik_batch(self, targets, q_current=None) -> IKBatchResult:
        """:meth:`ik` of N targets (N, 4, 4) or, for a leg, (N, 3) at once, vectorised."""
        return ik.nearest_batch(self, targets, q_current)

    # ------------------------------------------------------ explanations
    def configuration_name(self, label: int) -> str:
        return explain.configuration_name(self, label)

    def singularities_near(self, q) -> list[str]:
        """Named singularities of the closed-form class that q is close to."""
        return explain.singularities_near(self, q)

    # ------------------------------------------------------ inputs
    def check_joints(self, q, what: str) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise InputError(f"{what}: {self.name} has {self.n} joints, got {q.size} values")
        if not np.all(np.isfinite(q)):
            raise InputError(f"{what}: every joint value must be a finite number")
        return q

    def as_targets(self, target) -> tuple[np.ndarray, bool]:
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
    def _single_call(self):
        """The closed form's single-call arguments (:func:`kinematics.ik.single_call`)."""
        return ik.single_call(self)

    @cached_property
    def _closed_form(self) -> analytic.PreparedChain | None:
        """The closed form the joint axes admit (checked against FK before use), or None."""
        return ik_method.closed_form_of(self)

    @cached_property
    def ik_code(self):
        """What runs the closed form (:class:`kinematics.c_export.library.IKCode`): the C
        library (``ik_in_c``) or the numba kernels, and why."""
        from kinematics.c_export import library

        if not self._ik_in_c:
            return library.IKCode(library.Backend.NUMBA, "the numba kernels (no ik_in_c)")
        if ik_method.structure_problem(self) is not None:
            return library.IKCode(library.Backend.NUMBA, "no closed form to export to C")
        return library.for_model(self)

    @property
    def _c_library(self):
        """The C library that runs the closed form, or None (the numba kernels)."""
        return self.ik_code.library if self._ik_in_c else None

    @cached_property
    def _position_chain(self) -> analytic.PositionChain:
        c = self._chain
        point = c.post[:3, 3] if self.position_only else c.wrist_centre_in_frame3
        return analytic.classify_position_chain(c.alpha, c.a, c.d, point)
