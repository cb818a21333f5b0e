"""Conversions between operator units and the SI units used inside.

Inside the project everything is metres and radians. Operators see millimetres
and degrees: on the CLI, in the GUI and in CSV/JSON files. Every such edge
converts through this module, so the convention lives in one place.

Orientation is RPY as in ROS and URDF: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``
(fixed-axis X-Y-Z rotations, equivalently intrinsic Z-Y'-X'').
"""

from __future__ import annotations

import math
import re

import numpy as np
from spatialmath.base import rpy2r, tr2rpy

from errors import InputError

MM_PER_M = 1000.0
# Operator coordinates beyond this are typing errors, not targets (and would
# overflow in squares): a cell is well inside +-100 m.
MAX_COORDINATE_MM = 100_000.0
# RPY angles beyond a few turns carry no meaning a pose needs.
MAX_ANGLE_DEG = 3600.0
# What an operator may type as a number: ASCII digits, optional sign, fraction and
# exponent. Python's float() also takes '1_000', non-ASCII digits and 'nan'.
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
DECIMAL_SYNTAX = "ASCII digits with an optional sign, point and exponent, e.g. -12.5 or 1e-3"


def parse_decimal(text: str) -> float:
    """A finite decimal number as an operator types it; ValueError saying what is allowed."""
    stripped = text.strip()
    if stripped.lstrip("+-").lower() in ("nan", "inf", "infinity"):
        raise ValueError(f"{text!r} is not a finite number")
    if not _DECIMAL.fullmatch(stripped):
        raise ValueError(f"{text!r} is not a number ({DECIMAL_SYNTAX})")
    value = float(stripped)
    if not math.isfinite(value):  # 1e999
        raise ValueError(f"{text!r} is not a finite number")
    return value


def check_operator_pose(xyz_mm, rpy_deg=None) -> None:
    """InputError unless |x|, |y|, |z| <= MAX_COORDINATE_MM and |angle| <= MAX_ANGLE_DEG."""
    named = [(axis, v, MAX_COORDINATE_MM, "mm") for axis, v in zip("xyz", xyz_mm, strict=True)]
    if rpy_deg is not None:
        named += [(axis, v, MAX_ANGLE_DEG, "deg")
                  for axis, v in zip(("roll", "pitch", "yaw"), rpy_deg, strict=True)]
    for axis, value, bound, unit in named:
        if not -bound <= value <= bound:  # also refuses NaN
            raise InputError(f"{axis} {value:g} {unit}: allowed -{bound:g} <= {axis} <= "
                             f"{bound:g} {unit}")


def mm_to_m(value):
    return np.asarray(value, dtype=float) / MM_PER_M


def m_to_mm(value):
    return np.asarray(value, dtype=float) * MM_PER_M


def deg_to_rad(value):
    return np.deg2rad(np.asarray(value, dtype=float))


def rad_to_deg(value):
    return np.rad2deg(np.asarray(value, dtype=float))


def rpy_to_matrix(rpy_rad) -> np.ndarray:
    """Rotation matrix from (roll, pitch, yaw) [rad], R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rpy2r(np.asarray(rpy_rad, dtype=float), order="zyx")


def matrix_to_rpy(rotation) -> np.ndarray:
    """(roll, pitch, yaw) [rad] of a rotation matrix, pitch in [-pi/2, pi/2]."""
    return tr2rpy(np.asarray(rotation, dtype=float), order="zyx")


def transform_from_xyz_rpy(xyz_m, rpy_rad) -> np.ndarray:
    """Homogeneous (4, 4) transform from a position [m] and RPY [rad]."""
    transform = np.eye(4)
    transform[:3, :3] = rpy_to_matrix(rpy_rad)
    transform[:3, 3] = np.asarray(xyz_m, dtype=float)
    return transform


def pose_from_operator(xyz_mm, rpy_deg=None) -> np.ndarray:
    """Target from operator units: (4, 4) when RPY is given, else a (3,) position [m].

    Coordinates and angles are bounded (:func:`check_operator_pose`)."""
    check_operator_pose(np.asarray(xyz_mm, dtype=float),
                        None if rpy_deg is None else np.asarray(rpy_deg, dtype=float))
    xyz_m = mm_to_m(xyz_mm)
    if rpy_deg is None:
        return xyz_m
    return transform_from_xyz_rpy(xyz_m, deg_to_rad(rpy_deg))


def pose_to_operator(transform) -> tuple[np.ndarray, np.ndarray]:
    """(xyz_mm, rpy_deg) of a (4, 4) transform."""
    transform = np.asarray(transform, dtype=float)
    return m_to_mm(transform[:3, 3]), rad_to_deg(matrix_to_rpy(transform[:3, :3]))
