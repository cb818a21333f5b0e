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

from errors import InputError
from quoting import quoted

MM_PER_M = 1000.0
MS_PER_S = 1000.0
# Operator coordinates beyond this are typing errors, not targets (and would
# overflow in squares): a cell is well inside +-100 m.
MAX_COORDINATE_MM = 100_000.0
# RPY angles beyond a few turns carry no meaning a pose needs.
MAX_ANGLE_DEG = 3600.0
# What an operator may type as a number: ASCII digits, optional sign, fraction and
# exponent. Python's float() also takes '1_000', non-ASCII digits and 'nan'.
DECIMAL_PATTERN = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_DECIMAL = re.compile(DECIMAL_PATTERN)
DECIMAL_SYNTAX = "ASCII digits with an optional sign, point and exponent, e.g. -12.5 or 1e-3"


def parse_decimal(text: str) -> float:
    """A finite decimal number as an operator types it; ValueError saying what is allowed."""
    stripped = text.strip()
    if stripped.lstrip("+-").lower() in ("nan", "inf", "infinity"):
        raise ValueError(f"{quoted(text)} is not a finite number")
    if not _DECIMAL.fullmatch(stripped):
        raise ValueError(f"{quoted(text)} is not a number ({DECIMAL_SYNTAX})")
    value = float(stripped)
    if not math.isfinite(value):  # 1e999
        raise ValueError(f"{quoted(text)} is not a finite number")
    return value


def check_operator_pose(xyz_mm, rpy_deg=None) -> None:
    """InputError unless |x|, |y|, |z| <= MAX_COORDINATE_MM and |angle| <= MAX_ANGLE_DEG."""
    if (len(xyz_mm) == 3 and all(-MAX_COORDINATE_MM <= v <= MAX_COORDINATE_MM for v in xyz_mm)
            and (rpy_deg is None or (len(rpy_deg) == 3 and all(
                -MAX_ANGLE_DEG <= v <= MAX_ANGLE_DEG for v in rpy_deg)))):
        return  # the usual case in one pass; otherwise the first value outside is named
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


def ms_to_s(value):
    return np.asarray(value, dtype=float) / MS_PER_S


def s_to_ms(value):
    return np.asarray(value, dtype=float) * MS_PER_S


def deg_to_rad(value):
    return np.deg2rad(np.asarray(value, dtype=float))


def rad_to_deg(value):
    return np.rad2deg(np.asarray(value, dtype=float))


# The two conversions follow spatialmath's rpy2r / tr2rpy (order "zyx"), and
# tests/test_units.py holds them to it (to the last bit for tr2rpy, 1e-15 for rpy2r's
# products): importing spatialmath.base costs a CLI command a third of a second.
_GIMBAL_TOLERANCE = 20 * np.finfo(float).eps  # tr2rpy's default tol=20 (in eps)


def rpy_to_matrix(rpy_rad) -> np.ndarray:
    """Rotation matrix from (roll, pitch, yaw) [rad], R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array(_rpy_rows(*(float(v) for v in np.asarray(rpy_rad, dtype=float).reshape(3))))


def _rpy_rows(roll: float, pitch: float, yaw: float) -> list[list[float]]:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    # Rz Ry Rx written out, as Python floats (one array instead of three and two
    # products: the serve loop)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def matrix_to_rpy(rotation) -> np.ndarray:
    """(roll, pitch, yaw) [rad] of a rotation matrix, pitch in [-pi/2, pi/2].

    At pitch = +-90 deg (gimbal lock) roll is 0 and yaw takes the whole turn about z."""
    r = np.asarray(rotation, dtype=float)[:3, :3]
    rpy = np.zeros(3)
    if abs(abs(r[2, 0]) - 1) < _GIMBAL_TOLERANCE:
        if r[2, 0] < 0:
            rpy[2] = -math.atan2(r[0, 1], r[0, 2])
        else:
            rpy[2] = math.atan2(-r[0, 1], -r[0, 2])
        rpy[1] = -math.asin(min(max(r[2, 0], -1.0), 1.0))
        return rpy
    rpy[0] = math.atan2(r[2, 1], r[2, 2])
    rpy[2] = math.atan2(r[1, 0], r[0, 0])
    # pitch from the largest of four entries, for precision (as tr2rpy does)
    k = int(np.argmax(np.abs([r[0, 0], r[1, 0], r[2, 1], r[2, 2]])))
    if k == 0:
        rpy[1] = -math.atan(r[2, 0] * math.cos(rpy[2]) / r[0, 0])
    elif k == 1:
        rpy[1] = -math.atan(r[2, 0] * math.sin(rpy[2]) / r[1, 0])
    elif k == 2:
        rpy[1] = -math.atan(r[2, 0] * math.sin(rpy[0]) / r[2, 1])
    else:
        rpy[1] = -math.atan(r[2, 0] * math.cos(rpy[0]) / r[2, 2])
    return rpy


def quaternion_to_matrix(wxyz) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion [w, x, y, z] (Hamilton, as RAPID's [q1..q4])."""
    w, x, y, z = (float(v) for v in wxyz)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def transform_from_xyz_rpy(xyz_m, rpy_rad) -> np.ndarray:
    """Homogeneous (4, 4) transform from a position [m] and RPY [rad]."""
    transform = np.eye(4)
    transform[:3, :3] = rpy_to_matrix(rpy_rad)
    transform[:3, 3] = np.asarray(xyz_m, dtype=float)
    return transform


def pose_from_operator(xyz_mm, rpy_deg=None) -> np.ndarray:
    """Target from operator units: (4, 4) when RPY is given, else a (3,) position [m].

    Coordinates and angles are bounded (:func:`check_operator_pose`)."""
    xyz = np.asarray(xyz_mm, dtype=float)
    if rpy_deg is None:
        check_operator_pose(xyz.tolist())
        return xyz / MM_PER_M
    # Python floats, one array at the end (the serve loop): the same numbers, to the bit,
    # as mm_to_m and transform_from_xyz_rpy(.., deg_to_rad(..)), x / 1000 and x * (pi / 180).
    xyz, rpy = xyz.tolist(), np.asarray(rpy_deg, dtype=float).tolist()
    check_operator_pose(xyz, rpy)
    x, y, z = (v / MM_PER_M for v in xyz)
    r0, r1, r2 = _rpy_rows(*(math.radians(v) for v in rpy))
    return np.array([*r0, x, *r1, y, *r2, z, 0.0, 0.0, 0.0, 1.0]).reshape(4, 4)


def poses_from_operator(xyz_mm, rpy_deg=None) -> np.ndarray:
    """:func:`pose_from_operator` of many rows at once: (N, 3) [mm] and (N, 3) [deg] ->
    (N, 4, 4), or (N, 3) [m] without RPY. Every row must be within the bounds
    (:func:`operator_pose_outside` finds those that are not)."""
    xyz_m = mm_to_m(np.asarray(xyz_mm, dtype=float).reshape(-1, 3))
    if rpy_deg is None:
        return xyz_m
    roll, pitch, yaw = deg_to_rad(np.asarray(rpy_deg, dtype=float).reshape(-1, 3)).T
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    poses = np.zeros((len(xyz_m), 4, 4))
    # Rz(yaw) Ry(pitch) Rx(roll) written out
    poses[:, 0, 0], poses[:, 0, 1], poses[:, 0, 2] = cy * cp, cy * sp * sr - sy * cr, \
        cy * sp * cr + sy * sr
    poses[:, 1, 0], poses[:, 1, 1], poses[:, 1, 2] = sy * cp, sy * sp * sr + cy * cr, \
        sy * sp * cr - cy * sr
    poses[:, 2, 0], poses[:, 2, 1], poses[:, 2, 2] = -sp, cp * sr, cp * cr
    poses[:, :3, 3] = xyz_m
    poses[:, 3, 3] = 1.0
    return poses


def operator_pose_outside(xyz_mm, rpy_deg=None) -> np.ndarray:
    """(N,) True where a row breaks the bounds of :func:`check_operator_pose` (or is NaN)."""
    inside = np.all(np.abs(np.asarray(xyz_mm, dtype=float)) <= MAX_COORDINATE_MM, axis=1)
    if rpy_deg is not None:
        inside &= np.all(np.abs(np.asarray(rpy_deg, dtype=float)) <= MAX_ANGLE_DEG, axis=1)
    return ~inside


def pose_to_operator(transform) -> tuple[np.ndarray, np.ndarray]:
    """(xyz_mm, rpy_deg) of a (4, 4) transform."""
    transform = np.asarray(transform, dtype=float)
    return m_to_mm(transform[:3, 3]), rad_to_deg(matrix_to_rpy(transform[:3, :3]))
