"""motion/cartesian_step.py against independent computations: the joints for a twist
against finite differences of the FK, the rotation error against scipy's rotation
vector, the flange's turn against the tool frame's definition."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion.cartesian_step import flange_to_world, joints_for_twist, rotation_error


def random_inside(er50, rng):
    low, high = er50.limits[:, 0], er50.limits[:, 1]
    return low + rng.uniform(0.1, 0.9, er50.n) * (high - low)


def test_the_joints_give_the_twist_by_the_fk(er50):
    rng = np.random.default_rng(23)
    for _ in range(20):
        q = random_inside(er50, rng)
        twist = np.concatenate([rng.normal(0, 0.2, 3), rng.normal(0, 0.3, 3)])
        step = joints_for_twist(er50.jacobian(q), twist)
        h = 1e-6  # the pose a microsecond along qd, by the FK alone
        a, b = er50.fk(q), er50.fk(q + h * step.qd)
        linear = (b[:3, 3] - a[:3, 3]) / h
        angular = Rotation.from_matrix(b[:3, :3] @ a[:3, :3].T).as_rotvec() / h
        if step.within(1e-4, 1e-4):  # away from a singularity: the twist itself
            np.testing.assert_allclose(linear, twist[:3], atol=2e-4)
            np.testing.assert_allclose(angular, twist[3:], atol=2e-4)
        # the residual is what the FK's motion misses of the twist
        assert np.linalg.norm(linear - twist[:3]) == pytest.approx(step.linear_residual_m_s,
                                                                  abs=1e-4)
        assert np.linalg.norm(angular - twist[3:]) == pytest.approx(
            step.angular_residual_rad_s, abs=1e-4)


def test_at_a_singularity_the_step_is_bounded_and_says_what_it_misses(er50):
    """joint_5 straight lines up the wrist's axes: the twist along the Jacobian's lost
    direction (its SVD's smallest left singular vector) is not given, and the joints stay
    within the damping's bound 1 / (2 lambda) = 50 rad/s a unit twist."""
    q = er50.home.copy()
    q[4] = 0.0
    jacobian = np.asarray(er50.jacobian(q))
    u, sigma, _ = np.linalg.svd(jacobian)
    assert sigma[-1] < 1e-9  # singular indeed
    step = joints_for_twist(jacobian, u[:, -1])
    assert np.linalg.norm(step.qd) <= 50.0
    missed = np.hypot(step.linear_residual_m_s, step.angular_residual_rad_s)
    assert missed == pytest.approx(1.0, abs=1e-6) and not step.within(0.5, 0.5)


def test_the_rotation_error_is_the_rotation_vector_for_small_turns():
    rng = np.random.default_rng(5)
    for _ in range(50):
        current = Rotation.random(random_state=rng)
        turn = rng.normal(0, 1, 3)
        turn *= np.radians(rng.uniform(0.01, 3.0)) / np.linalg.norm(turn)
        target = Rotation.from_rotvec(turn) * current
        error = rotation_error(target.as_matrix(), current.as_matrix())
        # sin(angle) along the axis: within angle^3 / 6 of the rotation vector
        assert np.linalg.norm(error - turn) <= np.linalg.norm(turn) ** 3 / 6 * 1.01 + 1e-15


def test_the_flange_turn_takes_the_tools_rotation_off(er50):
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = random_inside(er50, rng)
        # world <- tcp = world <- flange @ flange <- tcp (the tool)
        np.testing.assert_allclose(flange_to_world(er50, q) @ er50.spec.tool[:3, :3],
                                   er50.fk(q)[:3, :3], atol=1e-12)
