"""What an operator is told about a configuration or a target that IK cannot serve.

One near-singularity rule (:func:`near_singularity`) for every caller: the IK
result, the window's selection, MoveL and the branch tracking of a path.
Branch names, the named singularities of the closed-form classes, and why a
target has no in-limit solution live here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kinematics import analytic, range_rules
from kinematics.analytic.position_chain import _distance_coefficients
from kinematics.ik_method import IKMethod
from kinematics.ik_result import IKResult, IKStatus, Solution

# The Jacobian's condition number (translation rows in m, rotation rows in rad) above
# which a configuration is called near-singular. MoveIt Servo slows down at 17 and
# stops at 30; the ER50 at home is about 6.
NEAR_SINGULAR_CONDITION = 30.0
# Named singularities of the closed-form classes, measured directly.
WRIST_SINGULAR_RAD = math.radians(5.0)  # |sin theta5| below sin(5 deg)
ELBOW_SINGULAR_RAD = math.radians(5.0)  # theta3 within 5 deg of straight / folded
SHOULDER_SINGULAR_M = 0.05  # wrist centre within 5 cm of the first axis
REACH_SEED = 7


@dataclass(frozen=True)
class Nearness:
    """How close one configuration is to a singularity."""

    names: tuple[str, ...]  # the named singularities it is close to (closed-form classes)
    condition: float  # of the task Jacobian

    @property
    def near(self) -> bool:
        return bool(self.names) or self.condition > NEAR_SINGULAR_CONDITION

    @property
    def what(self) -> str:
        """The singularities by name, or "a singularity" when only the condition tells."""
        return " and ".join(self.names) if self.names else "a singularity"

    @property
    def first(self) -> str:
        """The first named singularity, or "a singularity"."""
        return self.names[0] if self.names else "a singularity"


def near_singularity(model, q, condition: float | None = None) -> Nearness:
    """The one rule: near when a named singularity is close or the condition number exceeds
    :data:`NEAR_SINGULAR_CONDITION`. ``condition`` when the caller has it already."""
    if condition is None:
        condition = model.condition_number(q)
    return Nearness(tuple(singularities_near(model, q)), float(condition))


def near_singularities(model, q, condition) -> tuple[np.ndarray, list[tuple[str, ...]]]:
    """The same rule over many configurations: q (K, n), condition (K,) -> near (K,), names."""
    flags = _named_flags(model, np.asarray(q, float).reshape(-1, model.n))
    names = [tuple(n for n, hit in zip(_names(model), row, strict=True) if hit) for row in flags]
    near = flags.any(axis=1) | (np.asarray(condition, float) > NEAR_SINGULAR_CONDITION)
    return near, names


def configuration_name(model, label: int) -> str:
    """A branch label in words, e.g. "front / up / noflip"; "" without a closed form."""
    if label < 0 or not model.ik_method.closed_form:
        return ""
    return branch_words(model, label)


def branch_words(model, label: int) -> str:
    """A closed form's branch label (>= 0) in words, without asking which method the model
    chose (the C export generates them before its self-check: kinematics/c_export)."""
    if model.position_only:
        hip = "hip flipped" if label & analytic.SHOULDER_BACK else "hip normal"
        # sin(theta3 - straight) < 0: on the shipped leg the knee bends backwards (home)
        knee = "knee back" if label & analytic.ELBOW_DOWN else "knee forward"
        return f"{hip} / {knee}"
    shoulder = "back" if label & analytic.SHOULDER_BACK else "front"
    elbow = "down" if label & analytic.ELBOW_DOWN else "up"
    parts = [shoulder, elbow]
    if model.n == 6:
        parts.append("flip" if label & analytic.WRIST_FLIP else "noflip")
    return " / ".join(parts)


def singularities_near(model, q) -> list[str]:
    """Named singularities of the closed-form class that q is close to."""
    flags = _named_flags(model, np.asarray(q, float).reshape(1, model.n))[0]
    return [name for name, hit in zip(_names(model), flags, strict=True) if hit]


def _names(model) -> tuple[str, str, str]:
    """The elbow (knee), shoulder (hip) and wrist singularity, as _named_flags orders them."""
    if model.position_only:
        return ("the knee singularity (leg straight or folded)", "the hip-roll axis (foot on it)",
                "")
    return ("the elbow singularity (arm stretched or folded)",
            "the shoulder singularity (wrist centre on the J1 axis)",
            "the wrist singularity (J4 and J6 aligned)")


def _named_flags(model, q) -> np.ndarray:
    """(K, 3) bools: q (K, n) close to the elbow, shoulder, wrist singularity (the wrist-centre
    classes; the other closed forms' singular sets are told by the condition number alone)."""
    flags = np.zeros((len(q), 3), dtype=bool)
    if not model.ik_method.named_singularities:
        return flags
    theta = q + model._chain.offset
    chain = model._position_chain
    coeffs = _distance_coefficients(chain.alpha, chain.a, chain.d, chain.point)
    if math.hypot(coeffs[1], coeffs[2]) > 0:
        straight = math.atan2(coeffs[2], coeffs[1])
        flags[:, 0] = np.abs(np.sin(theta[:, 2] - straight)) < math.sin(ELBOW_SINGULAR_RAD)
    origin, direction = model._chain.first_axis()
    offset = model.placed_point(q) - origin
    radial = offset - (offset @ direction)[:, None] * direction
    flags[:, 1] = np.linalg.norm(radial, axis=1) < SHOULDER_SINGULAR_M
    if not model.position_only and model.n == 6:
        flags[:, 2] = np.abs(np.sin(theta[:, 4])) < math.sin(WRIST_SINGULAR_RAD)
    return flags


def blocking_joints(model, q) -> tuple[str, ...]:
    """The joints of q outside their range (beyond the kernels' slack)."""
    slack = range_rules.LIMIT_SLACK_RAD
    outside = (q < model.limits[:, 0] - slack) | (q > model.limits[:, 1] + slack)
    return tuple(name for name, bad in zip(model.joint_names, outside) if bad)


def chosen_message(valid: int, total: int, configuration: str, nearness: Nearness) -> str:
    message = (f"{valid} of {total} solutions are within the joint limits; "
               f"the nearest is {configuration or 'chosen'}.")
    if nearness.near:
        condition = nearness.condition
        measure = f"condition number {condition:.0f}" if condition < 1e6 else "singular"
        message += (f" It is close to {nearness.what} ({measure}): "
                    "Cartesian motion near it is slow or impossible.")
    return message


def all_blocked(solutions: tuple[Solution, ...]) -> IKResult:
    """Solutions exist, and every one puts a joint outside its range."""
    blockers = {name for s in solutions for name in s.blocked_by}
    return IKResult(IKStatus.JOINT_LIMITS, blocked_message(len(solutions), blockers), None,
                    solutions)


def blocked_message(total: int, blockers) -> str:
    return (f"The target is reachable, but all {total} solutions put "
            f"a joint outside its range ({', '.join(sorted(blockers))}).")


def unreachable_message(margin_m: float | None, position_only: bool) -> str:
    """Out of reach, by how much when ``margin_m`` [m] is known (a batch leaves it out)."""
    what = "foot" if position_only else "wrist centre"
    if margin_m is None:
        return f"The target is out of reach: its {what} lies outside the workspace."
    return (f"The target is out of reach: its {what} lies {margin_m * 1000:.1f} mm "
            "outside the workspace.")


def beyond_every_branch_message(model) -> str:
    """Out of reach for a closed form without a wrist centre to measure from."""
    return f"The target is out of reach: no branch of the {model.ik_method.title} reaches it."


def not_found_message(model) -> str:
    swept = "over the redundancy nor " if model.ik_method is IKMethod.REDUNDANT else ""
    return (f"No solution found {swept}from up to {model._numeric.start_count} "
            "starting configurations; the target is probably out of reach.")


def no_solution(model, targets) -> IKResult:
    """No solution at all: how far out of reach (closed form), or what was searched."""
    if not model.ik_method.closed_form:
        return IKResult(IKStatus.NOT_FOUND, not_found_message(model), None)
    if not model.ik_method.named_singularities:
        return IKResult(IKStatus.UNREACHABLE, beyond_every_branch_message(model), None)
    return IKResult(IKStatus.UNREACHABLE,
                    unreachable_message(reach_margin(model, targets), model.position_only), None)


def reach_margin(model, targets) -> float:
    """Distance [m] from the first target's wrist centre (or foot) to the nearest one reachable.

    Found by least squares over the first three joints from several seeds,
    ignoring joint limits (those are explained separately).
    """
    from scipy.optimize import least_squares  # only when something is out of reach

    wanted = targets[0] if model.position_only else model.wrist_centre(targets[0])
    q = model.home.copy()

    def residual(q3):
        q[:3] = q3
        return model.placed_point(q) - wanted

    rng = np.random.default_rng(REACH_SEED)
    seeds = [model.home[:3]] + list(rng.uniform(-np.pi, np.pi, size=(8, 3)))
    return min(float(np.linalg.norm(least_squares(residual, s, xtol=1e-12).fun)) for s in seeds)
