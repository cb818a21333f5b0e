"""units.py's RPY conversions against spatialmath's rpy2r / tr2rpy (the independent reference
they replace on the CLI's import path: spatialmath-python 1.1.x, order "zyx")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from spatialmath.base import rpy2r, tr2rpy

from units import (
    matrix_to_rpy,
    operator_pose_outside,
    pose_from_operator,
    poses_from_operator,
    rpy_to_matrix,
)

angle = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)


@settings(derandomize=True, max_examples=300, deadline=None)
@given(angle, angle, angle)
def test_rpy_to_matrix_is_spatialmaths(roll, pitch, yaw):
    np.testing.assert_allclose(rpy_to_matrix([roll, pitch, yaw]),
                               rpy2r([roll, pitch, yaw], order="zyx"), rtol=0, atol=1e-15)


@settings(derandomize=True, max_examples=300, deadline=None)
@given(angle, angle, angle)
def test_matrix_to_rpy_is_spatialmaths(roll, pitch, yaw):
    rotation = rpy2r([roll, pitch, yaw], order="zyx")
    np.testing.assert_array_equal(matrix_to_rpy(rotation), tr2rpy(rotation, order="zyx"))


@pytest.mark.parametrize("pitch_deg", [90.0, -90.0, 89.9999999, -89.99999999999])
@pytest.mark.parametrize("roll_deg, yaw_deg", [(0, 0), (30, 40), (-170, 120), (180, -180)])
def test_gimbal_lock_is_spatialmaths(pitch_deg, roll_deg, yaw_deg):
    rotation = rpy2r(np.deg2rad([roll_deg, pitch_deg, yaw_deg]), order="zyx")
    np.testing.assert_array_equal(matrix_to_rpy(rotation), tr2rpy(rotation, order="zyx"))
    # (tr2rpy itself loses about 1e-9 just short of the lock; the same here)
    np.testing.assert_allclose(rpy_to_matrix(matrix_to_rpy(rotation)), rotation, atol=1e-8)


def test_a_transform_gives_its_rotation():
    transform = np.eye(4)
    transform[:3, :3] = rpy_to_matrix([0.1, 0.2, 0.3])
    transform[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(matrix_to_rpy(transform), [0.1, 0.2, 0.3], atol=1e-15)


def test_many_poses_at_once_are_each_one():
    rng = np.random.default_rng(4)
    xyz, rpy = rng.uniform(-2000, 2000, (50, 3)), rng.uniform(-400, 400, (50, 3))
    many = poses_from_operator(xyz, rpy)
    for k in range(50):
        np.testing.assert_allclose(many[k], pose_from_operator(xyz[k], rpy[k]), rtol=0,
                                   atol=1e-15)
    np.testing.assert_array_equal(poses_from_operator(xyz), xyz / 1000.0)
    xyz[3, 1], rpy[7, 2], xyz[9, 0] = 1e6, -4000, np.nan
    assert np.flatnonzero(operator_pose_outside(xyz, rpy)).tolist() == [3, 7, 9]
    assert np.flatnonzero(operator_pose_outside(xyz)).tolist() == [3, 9]
