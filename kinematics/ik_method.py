"""Which IK a robot gets: a closed form its geometry admits, verified against FK, or numeric.

The choice is made once per model, at its first IK call (FK needs no IK, and the
self-check costs a compiled kernel call), and a closed form is never used
unverified: :func:`choose` first checks the structure the solver needs, then
solves FK of sampled configurations and demands each one back, exactly.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from kinematics import analytic

if TYPE_CHECKING:  # the redundancy sweep imports numba: only a 7-joint arm's choice does
    from kinematics.redundant import RedundantSolver

log = logging.getLogger(__name__)

ACCURACY_M = 1e-9
ACCURACY_RAD = 1e-9
SELF_CHECK_SAMPLES = 48
SELF_CHECK_SEED = 7


class IKMethod(enum.Enum):
    """How a model solves IK. The value is what JSON and logs show."""

    SPHERICAL_WRIST = "spherical_wrist"  # 6R arm, last three axes intersecting (closed form)
    SPHERICAL_BASE = "spherical_base"  # 6R arm, first three axes intersecting (closed form)
    THREE_PARALLEL = "three_parallel"  # 6R arm, axes 2, 3, 4 parallel: the UR class
    THREE_PARALLEL_REVERSED = "three_parallel_reversed"  # 6R arm, axes 3, 4, 5 parallel
    POSITION = "position"  # 3-joint position chain, e.g. a leg (closed form)
    REDUNDANT = "redundant"  # 7R arm: an end joint swept, six in closed form (redundant.py)
    NUMERIC = "numeric"  # multi-seed numeric search (kinematics/numeric.py)

    @property
    def closed_form(self) -> bool:
        """All branches of the model's own chain from a formula (:mod:`kinematics.analytic`):
        its branch labels and named singularities mean something."""
        return self not in (IKMethod.REDUNDANT, IKMethod.NUMERIC)

    @property
    def title(self) -> str:
        return _TITLES[self]

    @property
    def named_singularities(self) -> bool:
        """Whether the wrist, elbow and shoulder of :mod:`kinematics.explain` mean what they
        say: the wrist-centre classes; the others are told by the condition number."""
        return self in (IKMethod.SPHERICAL_WRIST, IKMethod.POSITION)


_TITLES = {
    IKMethod.SPHERICAL_WRIST: "spherical-wrist closed-form IK",
    IKMethod.SPHERICAL_BASE: "spherical-base closed-form IK",
    IKMethod.THREE_PARALLEL: "three-parallel-axes closed-form IK",
    IKMethod.THREE_PARALLEL_REVERSED: "three-parallel-axes (3, 4, 5) closed-form IK",
    IKMethod.POSITION: "position closed-form IK",
    IKMethod.REDUNDANT: "redundancy-sweep IK",
    IKMethod.NUMERIC: "numeric IK",
}


_OF_CLASS = {
    analytic.ChainClass.SPHERICAL_WRIST: IKMethod.SPHERICAL_WRIST,
    analytic.ChainClass.SPHERICAL_BASE: IKMethod.SPHERICAL_BASE,
    analytic.ChainClass.THREE_PARALLEL: IKMethod.THREE_PARALLEL,
    analytic.ChainClass.THREE_PARALLEL_REVERSED: IKMethod.THREE_PARALLEL_REVERSED,
    analytic.ChainClass.POSITION_3R: IKMethod.POSITION,
}


@dataclass(frozen=True)
class IKChoice:
    method: IKMethod
    reason: str  # the closed form's check, or what keeps it from applying
    redundant: RedundantSolver | None = None  # the sweep, for IKMethod.REDUNDANT


def choose(model, solve_closed_form) -> IKChoice:
    """The model's method. ``solve_closed_form(model, targets, q_ref, respect_limits, label)``
    is the batch closed form (:func:`kinematics.ik.closed_form_set`), passed in to check it."""
    problem = structure_problem(model)
    if problem is None:
        problem = _self_check(model, solve_closed_form)
    if problem is None:
        method = of_class(model._closed_form.kind)
        return IKChoice(method, f"closed form ({model._closed_form.kind.value}), verified "
                                "against FK at the first IK call")
    if not model.position_only and model.n == 7:
        from kinematics import redundant

        inner, why = redundant.choose_inner_chain(model._chain, model.limits[:, 0],
                                                  model.limits[:, 1])
        if inner is not None:
            solver = redundant.RedundantSolver(model._chain, inner, model.limits[:, 0],
                                               model.limits[:, 1], 1.0 / model.max_speed)
            failed = _redundant_self_check(model, solver)
            if failed is None:
                return IKChoice(IKMethod.REDUNDANT, f"{why}; verified against FK at the first "
                                "IK call", solver)
            why = f"{why}, but {failed}"
        problem = why
    log.info("%s: numeric IK because %s", model.name, problem)
    return IKChoice(IKMethod.NUMERIC, problem)


def of_class(kind: analytic.ChainClass) -> IKMethod:
    """The method of a closed-form class (what :func:`choose` names once it is verified)."""
    return _OF_CLASS[kind]


def structure_problem(model) -> str | None:
    """Why no closed form applies, or None when one does (``model._closed_form``)."""
    if model.position_only and model.n != 3:
        return f"a closed-form leg has 3 joints, this one has {model.n}"
    if not model.position_only and model.n != 6:
        return f"a closed-form arm has 6 joints, this one has {model.n}"
    if model._closed_form is None:
        return analytic.why_not(analytic.lines_of_mdh(model._chain))
    return None


def closed_form_of(model) -> analytic.PreparedChain | None:
    """The model's closed form from its joint axes (:mod:`kinematics.analytic.classes`);
    a spherical wrist its MDH table already writes (a4 = a5 = d5 = 0) is solved as written."""
    if model.position_only != (model.n == 3):
        return None
    chain = model._chain
    return analytic.prepare_lines(analytic.lines_of_mdh(chain), chain.offset, chain)


def _self_check(model, solve_closed_form) -> str | None:
    """Solve FK of sampled configurations; the original must come back, exactly."""
    rng = np.random.default_rng(SELF_CHECK_SEED)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(SELF_CHECK_SAMPLES, model.n))
    poses = model.fk(q)
    targets = poses[:, :3, 3] if model.position_only else poses
    found = solve_closed_form(model, targets, model.home, False, -1)
    for k in range(SELF_CHECK_SAMPLES):
        sols = found.q[k, : found.counts[k]]
        if len(sols) == 0 or np.min(np.max(np.abs(_wrap(sols - q[k])), axis=1)) > 1e-7:
            return f"the closed form missed a sampled configuration ({np.round(q[k], 4)})"
        err_p, err_r = model.pose_errors(sols, targets[k])
        if err_p.max() > ACCURACY_M or err_r.max() > ACCURACY_RAD:
            return f"the closed form is off by {err_p.max():.1e} m, {err_r.max():.1e} rad"
    return None


def _redundant_self_check(model, solver) -> str | None:
    """Sampled configurations must come back exactly when they are the reference: the sweep
    includes the reference's own frozen value, where the 6R closed form is exact."""
    rng = np.random.default_rng(SELF_CHECK_SEED)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(SELF_CHECK_SAMPLES, model.n))
    poses = model.fk(q)
    for k in range(SELF_CHECK_SAMPLES):
        found, labels, _ = solver.solve(poses[k], q[k])
        sols = found[0][labels[0] >= 0]
        if len(sols) == 0 or np.min(np.max(np.abs(sols - q[k]), axis=1)) > 1e-7:
            return f"the sweep missed a sampled configuration ({np.round(q[k], 4)})"
        err_p, err_r = model.pose_errors(sols, poses[k])
        if err_p.max() > ACCURACY_M or err_r.max() > ACCURACY_RAD:
            return f"the sweep is off by {err_p.max():.1e} m, {err_r.max():.1e} rad"
    return None


def _wrap(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi
