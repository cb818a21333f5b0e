"""The 3R positioning chain as data: its first three links, the point they place, and how
its theta3 equation reduces (:class:`PositionCase`). Plain numpy, no kernel: the method
choice and the explanations read it without importing numba; the compiled solver is
:mod:`.position`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from kinematics.analytic.numbers import GEOMETRY_EPS


class PositionCase(enum.IntEnum):
    """How the theta3 equation of the 3R positioning problem reduces."""

    DEGENERATE = 0  # J1 and J2 coincide, or theta3 does not move the point
    INTERSECTING_J1_J2 = 1  # a1 = 0: distance fixes theta3
    PARALLEL_J1_J2 = 2  # sin(alpha1) = 0: height fixes theta3
    PARALLEL_J2_J3 = 3  # sin(alpha2) = 0: quadratic in one sinusoid
    GENERAL = 4  # degree-2 trigonometric polynomial


@dataclass(frozen=True)
class PositionChain:
    """The first three MDH links and the point they place, in frame 3."""

    alpha: np.ndarray  # (3,) alpha_{i-1} [rad]
    a: np.ndarray  # (3,) a_{i-1} [m]
    d: np.ndarray  # (3,) [m]
    point: np.ndarray  # (3,) the placed point in frame 3 [m]
    case: PositionCase


def classify_position_chain(alpha, a, d, point) -> PositionChain:
    alpha = np.asarray(alpha, float)[:3]
    a = np.asarray(a, float)[:3]
    d = np.asarray(d, float)[:3]
    point = np.asarray(point, float)
    s1 = math.sin(alpha[1])
    s2 = math.sin(alpha[2])
    coeffs = _distance_coefficients(alpha, a, d, point)
    height = _height_coefficients(alpha, a, d, point)
    if abs(a[1]) < GEOMETRY_EPS and abs(s1) < GEOMETRY_EPS:
        case = PositionCase.DEGENERATE
    elif abs(a[1]) < GEOMETRY_EPS:
        case = PositionCase.INTERSECTING_J1_J2
        if math.hypot(coeffs[1], coeffs[2]) < GEOMETRY_EPS:
            case = PositionCase.DEGENERATE
    elif abs(s1) < GEOMETRY_EPS:
        case = PositionCase.PARALLEL_J1_J2
        if math.hypot(height[1], height[2]) < GEOMETRY_EPS:
            case = PositionCase.DEGENERATE
    elif abs(s2) < GEOMETRY_EPS:
        case = PositionCase.PARALLEL_J2_J3
        if math.hypot(coeffs[1], coeffs[2]) < GEOMETRY_EPS:
            case = PositionCase.DEGENERATE
    else:
        case = PositionCase.GENERAL
    return PositionChain(alpha, a, d, point, case)


def _distance_coefficients(alpha, a, d, point):
    """|v|^2 = S0 + S1 cos(theta3) + S2 sin(theta3), v the point seen from frame 2."""
    u = point + np.array([0.0, 0.0, d[2]])
    sa2, ca2 = math.sin(alpha[2]), math.cos(alpha[2])
    fz = np.array([ca2 * u[2], sa2 * u[1], sa2 * u[0]])
    s = np.array([a[2] ** 2 + u @ u + d[1] ** 2, 2 * a[2] * u[0], -2 * a[2] * u[1]])
    return s + 2 * d[1] * fz


def _height_coefficients(alpha, a, d, point):
    """v_z = Z0 + Z1 cos(theta3) + Z2 sin(theta3)."""
    u = point + np.array([0.0, 0.0, d[2]])
    sa2, ca2 = math.sin(alpha[2]), math.cos(alpha[2])
    return np.array([ca2 * u[2] + d[1], sa2 * u[1], sa2 * u[0]])
