"""Checks of what a planner is given: rates, overrides, TCP speeds, joints and targets.

Bad values raise :class:`errors.InputError` saying what is allowed; start or
goal joints outside the joint ranges are a :class:`PlanResult` with status
INVALID (:func:`invalid_joints`).
"""

from __future__ import annotations

import math

import numpy as np

from errors import InputError
from motion.plan_result import PlanResult, PlanStatus
from motion.trajectory import MAX_DURATION_S, MAX_SAMPLES  # noqa: F401 (the planner's bounds)

DEFAULT_RATE_HZ = 100.0
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 1000.0
MIN_OVERRIDE = 0.01
MAX_TCP_SPEED_M_S = 5.0
MAX_TCP_ACCEL_M_S2 = 50.0
MAX_ORIENTATION_SPEED_RAD_S = math.radians(360.0)


def check_rate(rate_hz) -> float:
    rate = float(rate_hz)
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise InputError(f"rate {rate:g} Hz: allowed {MIN_RATE_HZ:g} <= rate <= {MAX_RATE_HZ:g} Hz")
    return rate


def check_override(speed_override) -> float:
    override = float(speed_override)
    if not MIN_OVERRIDE <= override <= 1.0:
        raise InputError(f"speed override {override * 100:g} %: allowed "
                         f"{MIN_OVERRIDE * 100:g} % to 100 %")
    return override


def check_speed(speed_m_s, what="speed") -> float:
    speed = float(speed_m_s)
    if not 0.0 < speed <= MAX_TCP_SPEED_M_S:
        raise InputError(f"{what} {speed * 1000:g} mm/s: allowed 0 < {what} <= "
                         f"{MAX_TCP_SPEED_M_S * 1000:g} mm/s")
    return speed


def check_orientation_speed(omega_rad_s) -> float:
    omega = float(omega_rad_s)
    if not 0.0 < omega <= MAX_ORIENTATION_SPEED_RAD_S:
        raise InputError(f"TCP orientation speed {math.degrees(omega):g} deg/s: allowed 0 < "
                         f"speed <= {math.degrees(MAX_ORIENTATION_SPEED_RAD_S):g} deg/s")
    return omega


def check_accel(accel_m_s2) -> float:
    accel = float(accel_m_s2)
    if not 0.0 < accel <= MAX_TCP_ACCEL_M_S2:
        raise InputError(f"TCP acceleration {accel:g} m/s^2: allowed 0 < acceleration <= "
                         f"{MAX_TCP_ACCEL_M_S2:g} m/s^2")
    return accel


def check_duration(duration_s) -> float:
    """A timed motion's duration [s]: finite, 0 < duration <= MAX_DURATION_S."""
    duration = float(duration_s)
    if not 0.0 < duration <= MAX_DURATION_S:  # also refuses NaN
        raise InputError(f"duration {duration:g} s: allowed 0 < duration <= "
                         f"{MAX_DURATION_S:g} s")
    return duration


def check_joints(model, q, what: str) -> np.ndarray:
    """(n,) finite joints [rad]; the message names a joint that is NaN or infinite."""
    q = np.asarray(q, dtype=float)
    if q.shape != (model.n,):
        raise InputError(f"{what}: {model.name} needs {model.n} finite joint values, "
                         f"got shape {q.shape}")
    bad = [f"{name} is {'NaN' if math.isnan(v) else 'infinite'}"
           for name, v in zip(model.joint_names, q, strict=True) if not math.isfinite(v)]
    if bad:
        raise InputError(f"{what}: {', '.join(bad)}; every joint needs a finite value")
    return q


def outside_ranges(model, q) -> list[str]:
    """'joint_3 = 40.000 deg (allowed 85 .. 250 deg)' for every joint outside its range."""
    slack = 1e-9
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    return [f"{name} = {_degrees_text(v)} deg (allowed {math.degrees(lo):g} .. "
            f"{math.degrees(hi):g} deg)"
            for name, v, lo, hi in zip(model.joint_names, q, lower, upper, strict=True)
            if v < lo - slack or v > hi + slack]


def _degrees_text(value_rad: float) -> str:
    degrees = math.degrees(value_rad)
    return f"{degrees:.3f}" if abs(degrees) < 1e6 else f"{degrees:.6g}"


def invalid_joints(model, q, what: str) -> PlanResult | None:
    """An INVALID result when the ``what`` ('start', 'goal') joints leave their ranges.

    Nothing was planned and no waypoint or sample failed: ``failed_index`` is None.
    """
    outside = outside_ranges(model, q)
    if not outside:
        return None
    return PlanResult(PlanStatus.INVALID, f"The {what} joints are outside the joint ranges: "
                      f"{'; '.join(outside)}.", None, 0.0, None)


def target_pose(model, target) -> np.ndarray:
    """A (4, 4) pose for an arm; a (3,) position for a leg (from (3,) or (4, 4))."""
    target = np.asarray(target, dtype=float)
    if not np.all(np.isfinite(target)):
        raise InputError("the target contains NaN or infinite values")
    if model.position_only:
        if target.shape == (4, 4):
            return target[:3, 3].copy()
        if target.shape == (3,):
            return target.copy()
        raise InputError(f"{model.name} takes a position (3,) or a pose (4, 4), got {target.shape}")
    if target.shape != (4, 4):
        raise InputError(f"{model.name} takes a (4, 4) pose as target, got shape {target.shape}")
    return target.copy()
