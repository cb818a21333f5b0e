"""Closed-form IK: exact, every branch, every 2*pi-equivalent, on robots of the class.

Independent references: the toolbox's FK (``ETS.eval``) for every round trip,
the toolbox's own analytic Puma 560 solver (``Puma560.ikine_a``, in
roboticstoolbox-python 1.5.0, roboticstoolbox/models/DH/Puma560.py), and
values derived by hand from the ER50's MDH table.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinematics.analytic import PositionCase
from robot_model import ACCURACY_M, ACCURACY_RAD, IKMethod, load_robot
from tests.robot_files import joint, toolbox_dh_robot_joints, write_robot

SETTINGS = settings(derandomize=True, max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def wrapped_distance(solutions, q):
    """Smallest max-joint difference between q and any solution, modulo 2*pi."""
    delta = (np.asarray(solutions) - q + np.pi) % (2 * np.pi) - np.pi
    return float(np.min(np.max(np.abs(delta), axis=1)))


def assert_round_trip(model, q, target=None):
    target = model.fk(q) if target is None else target
    target = target[:3, 3] if model.position_only else target
    solutions = model.ik_all(target)
    assert len(solutions) > 0
    # The configuration that produced the target is among the solutions, exactly.
    assert np.min(np.max(np.abs(solutions - q), axis=1)) < 1e-7
    err_p, err_r = model.pose_errors(solutions, target)
    assert err_p.max() <= ACCURACY_M and err_r.max() <= ACCURACY_RAD
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    assert np.all(solutions >= lower - 1e-12) and np.all(solutions <= upper + 1e-12)
    return solutions


def random_configuration(model, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(model.limits[:, 0], model.limits[:, 1])


# ---------------------------------------------------------------- hand-derived values

def test_er50_l_pose_by_hand(er50):
    # theta2 = -90 deg: upper arm vertical (0.9 m above the J2 axis at x = 0.22, z = 0.603);
    # theta3 = 180 deg: forearm horizontal, raised by -a3 = 0.160 m, reaching d4 + d6 = 1.2235 m.
    # Flange: x = 0.22 + 1.004 + 0.2195 = 1.4435, z = 0.603 + 0.9 + 0.160 = 1.663, z-axis along +x.
    pose = er50.fk(np.deg2rad([0, -90, 180, 0, 0, 0]))
    np.testing.assert_allclose(pose[:3, 3], [1.4435, 0.0, 1.663], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)


def test_er50_zero_pose_by_hand(er50):
    # q = 0: upper arm forward (x = 0.22 + 0.9), forearm up (z = 0.603 + 0.160 ... see NOTES):
    # flange at (0.22 + 0.9 - 0.16, 0, 0.603 + 1.004 + 0.2195) with identity rotation.
    pose = er50.fk(np.zeros(6))
    np.testing.assert_allclose(pose[:3, 3], [0.96, 0.0, 1.8265], atol=1e-12)
    np.testing.assert_allclose(pose[:3, :3], np.eye(3), atol=1e-12)


def test_leg_zero_pose_hangs_straight_down(leg):
    np.testing.assert_allclose(leg.fk(np.zeros(3))[:3, 3], [0, 0, -0.4], atol=1e-12)
    # Hip roll about world X moves the foot sideways, hip pitch about Y swings it backwards.
    np.testing.assert_allclose(leg.fk([math.pi / 2, 0, 0])[:3, 3], [0, 0.4, 0], atol=1e-12)
    np.testing.assert_allclose(leg.fk([0, math.pi / 2, 0])[:3, 3], [-0.4, 0, 0], atol=1e-12)
    # The knee moves the foot (the source article's table did not): knee -90 deg.
    np.testing.assert_allclose(leg.fk([0, 0, -math.pi / 2])[:3, 3], [0.2, 0, -0.2], atol=1e-12)


def test_shipped_robots_are_analytic(er50, leg):
    assert er50.ik_method is IKMethod.SPHERICAL_WRIST and leg.ik_method is IKMethod.POSITION


# ---------------------------------------------------------------- round trips

@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_er50_round_trip(er50, seed):
    assert_round_trip(er50, random_configuration(er50, seed))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_leg_round_trip(leg, seed):
    assert_round_trip(leg, random_configuration(leg, seed))


def test_er50_has_up_to_eight_branches(er50):
    q = np.deg2rad([10, -30, 200, 20, 40, 30])  # wrist centre close to J1: reachable from behind
    solutions = er50.ik_all_detailed(er50.fk(q), respect_limits=False)
    assert len(set(solutions.labels.tolist())) == 8  # every shoulder/elbow/wrist combination


def test_batch_matches_single_calls(er50):
    rng = np.random.default_rng(3)
    q = rng.uniform(er50.limits[:, 0], er50.limits[:, 1], size=(300, 6))
    # Home has J4 = J6 = 0: its flipped wrist puts J4 and J6 on their +-180 deg limits, where
    # each has two equivalents; the batch must make room for them (a second pass).
    q[17] = er50.home
    batch = er50.ik_all(er50.fk(q))
    assert batch.ndim == 3 and batch.shape[0] == 300
    assert np.sum(~np.isnan(batch[17, :, 0])) == 5  # noflip, and 2 x 2 twins of the flip
    for k in (0, 17, 299):
        single = er50.ik_all(er50.fk(q[k]))
        rows = batch[k][~np.isnan(batch[k, :, 0])]
        np.testing.assert_allclose(np.sort(rows, axis=0), np.sort(single, axis=0), atol=1e-12)


def test_leg_batch_of_positions(leg):
    rng = np.random.default_rng(5)
    q = rng.uniform(leg.limits[:, 0], leg.limits[:, 1], size=(50, 3))
    batch = leg.ik_all(leg.fk(q)[:, :3, 3])
    assert batch.shape[0] == 50 and batch.shape[2] == 3
    for k in range(50):
        assert wrapped_distance(batch[k][~np.isnan(batch[k, :, 0])], q[k]) < 1e-7


# ---------------------------------------------------------------- other robots of the class

def test_puma560_matches_the_toolbox_analytic_solver(tmp_path):
    """The toolbox's Puma560.ikine_a (its own closed form) is an independent reference."""
    import roboticstoolbox as rtb

    puma = rtb.models.DH.Puma560()
    path = write_robot(tmp_path, "puma", toolbox_dh_robot_joints(puma), convention="dh")
    model = load_robot(path)
    assert model.ik_method is IKMethod.SPHERICAL_WRIST
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(20):
        q = rng.uniform(puma.qlim[0], puma.qlim[1])
        target = puma.fkine(q)
        np.testing.assert_allclose(model.fk(q), target.A, atol=1e-12)
        ours = model.ik_all(target.A, respect_limits=False)
        for config in ("lun", "luf", "ldn", "ldf", "run", "ruf", "rdn", "rdf"):
            theirs = puma.ikine_a(target, config=config)
            if theirs.success:
                assert wrapped_distance(ours, theirs.q) < 1e-6, config
                checked += 1
    assert checked > 80


def random_industrial_arm(rng, convention):
    """A 6R arm with a spherical wrist and J2 parallel to J3, random dimensions and ranges."""
    a1, a2, a3 = rng.uniform(0.05, 0.4), rng.uniform(0.4, 1.2), rng.uniform(-0.2, 0.2)
    d1, d4, d6 = rng.uniform(0.3, 0.8), rng.uniform(0.4, 1.2), rng.uniform(0.05, 0.3)
    d2 = rng.choice([0.0, rng.uniform(-0.2, 0.2)])  # shoulder offset, as on a Puma
    offsets = rng.choice([0.0, 90.0, -90.0, 30.0], size=6)
    wide = [(-350, 350), (85, 250), (-170, 170), (-266, 266), (-120, 200), (-10, 300)]
    limits = [wide[i] for i in rng.integers(0, len(wide), size=6)]
    if convention == "mdh":
        params = [(0, 0, d1), (a1, -90, d2), (a2, 0, 0), (a3, 90, d4), (0, -90, 0), (0, 90, d6)]
    else:
        params = [(a1, -90, d1), (a2, 0, d2), (a3, 90, 0), (0, -90, d4), (0, 90, 0), (0, 0, d6)]
    return [joint(f"joint_{i + 1}", a, alpha, d, limits[i], offsets[i])
            for i, (a, alpha, d) in enumerate(params)]


@settings(derandomize=True, max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), convention=st.sampled_from(["dh", "mdh"]))
def test_random_industrial_arms_round_trip(tmp_path_factory, seed, convention):
    rng = np.random.default_rng(seed)
    joints = random_industrial_arm(rng, convention)
    base = (rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
    tool = (rng.uniform(-0.2, 0.2, 3), rng.uniform(-180, 180, 3))
    home = [float(np.mean(j["limits_deg"])) for j in joints]
    path = write_robot(tmp_path_factory.mktemp("arm"), "arm", joints, convention, base=base,
                       tool=tool, home_deg=home)
    model = load_robot(path)
    assert model.ik_method is IKMethod.SPHERICAL_WRIST, model.ik_reason
    for k in range(10):
        assert_round_trip(model, random_configuration(model, seed + k))


@settings(derandomize=True, max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_general_spherical_wrist_arm_uses_the_quartic(tmp_path_factory, seed):
    """J2 not parallel to J3 and a1 != 0: theta3 from the degree-2 trigonometric polynomial."""
    rng = np.random.default_rng(seed)
    twist = rng.uniform(20, 70)
    params = [(0, 0, 0.5), (0.2, -90, 0.1), (0.7, twist, 0.05), (0.1, 90, 0.8), (0, -90, 0),
              (0, 90, 0.15)]
    joints = [joint(f"j{i}", a, al, d, (-350, 350)) for i, (a, al, d) in enumerate(params)]
    model = load_robot(write_robot(tmp_path_factory.mktemp("quartic"), "quartic", joints))
    assert model._position_chain.case is PositionCase.GENERAL
    assert model.ik_method is IKMethod.SPHERICAL_WRIST, model.ik_reason
    for k in range(10):
        assert_round_trip(model, random_configuration(model, seed + k))


@settings(derandomize=True, max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_random_legs_round_trip(tmp_path_factory, seed):
    rng = np.random.default_rng(seed)
    thigh, shank, hip_offset = rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.5), rng.uniform(0, 0.1)
    joints = [joint("hip_roll", 0, 0, 0, (-90, 90)),
              joint("hip_pitch", hip_offset, -90, rng.uniform(-0.05, 0.05), (-60, 120)),
              joint("knee", thigh, 0, 0, (-160, -5))]
    path = write_robot(tmp_path_factory.mktemp("leg"), "leg", joints, kind="leg",
                       base=((0, 0, 0), (0, 90, 0)), tool=((shank, 0, 0), (0, 0, 0)))
    model = load_robot(path)
    assert model.ik_method is IKMethod.POSITION, model.ik_reason
    for k in range(10):
        assert_round_trip(model, random_configuration(model, seed + k))


# ---------------------------------------------------------------- joint ranges

def test_wide_range_counts_each_equivalent(tmp_path):
    """A +-350 deg joint: both 2*pi-equivalents of an angle are solutions of their own."""
    joints = random_industrial_arm(np.random.default_rng(1), "mdh")
    for j in joints:
        j["limits_deg"] = [-170, 170]
        j["theta_offset_deg"] = 0.0
    joints[5]["limits_deg"] = [-350, 350]
    model = load_robot(write_robot(tmp_path, "wide", joints, home_deg=[0, 0, 0, 0, 30, 0]))
    q = np.deg2rad([10, 20, 30, 40, 50, 60])
    solutions = model.ik_all(model.fk(q))
    twins = solutions[np.all(np.abs(solutions[:, :5] - q[:5]) < 1e-7, axis=1)]
    np.testing.assert_allclose(np.sort(np.rad2deg(twins[:, 5])), [-300, 60], atol=1e-6)


def test_range_not_centred_on_zero_keeps_solutions(er50):
    """J3 is 85..250 deg: a solution at 240 deg must not be wrapped to -120 and lost."""
    q = np.deg2rad([0, -20, 240, 0, 30, 0])
    solutions = assert_round_trip(er50, q)
    assert np.any(np.abs(np.rad2deg(solutions[:, 2]) - 240) < 1e-6)


# ---------------------------------------------------------------- singular configurations

def er50_straight_elbow_deg():
    # Arm stretched: the forearm (a3 = -0.160, d4 = 1.004) in line with the upper arm.
    return 90 + math.degrees(math.atan2(0.160, 1.004))


def test_stretched_arm_on_the_workspace_boundary(er50):
    assert er50_straight_elbow_deg() == pytest.approx(99.06, abs=0.01)  # NOTES.md
    q = np.deg2rad([20, -30, er50_straight_elbow_deg(), 10, 50, -20])
    solutions = assert_round_trip(er50, q)
    assert len(solutions) >= 1


def test_wrist_singular_keeps_the_current_j4(er50):
    q = np.deg2rad([10, -40, 160, 35, 0, 20])  # theta5 = 0: J4 and J6 aligned, only J4 + J6 fixed
    result = er50.ik(er50.fk(q), q_current=q)
    assert result.q is not None
    np.testing.assert_allclose(result.q, q, atol=1e-9)  # J4 taken from the current joints


def test_shoulder_singular_keeps_the_current_j1(er50):
    # Find theta3 that puts the wrist centre on the J1 axis (below the shoulder, upper arm
    # tilted forward 54 deg, forearm folded back).
    from scipy.optimize import brentq

    def radial(theta3_deg):
        return er50.placed_point(np.deg2rad([0, 54, theta3_deg, 0, 30, 0]))[0]

    theta3 = brentq(radial, 150, 220)
    q = np.deg2rad([40, 54, theta3, 10, 30, 0])
    assert np.linalg.norm(er50.placed_point(q)[:2]) < 1e-9
    result = er50.ik(er50.fk(q), q_current=q)
    np.testing.assert_allclose(result.q, q, atol=1e-7)
    assert any("shoulder" in name for name in result.singularities)


@pytest.mark.parametrize("robot", ["er50", "leg"])
def test_one_branch_is_the_subset_with_that_label(robot, request):
    model = request.getfixturevalue(robot)
    rng = np.random.default_rng(9)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(200, model.n))
    poses = model.fk(q)
    targets = poses[:, :3, 3] if model.position_only else poses
    every = model.ik_all_detailed(targets, respect_limits=False)
    for label in range(8 if not model.position_only else 4):
        only = model.ik_all_detailed(targets, respect_limits=False, branch=label)
        for k in range(0, 200, 7):
            expected = every.q[k][every.labels[k] == label]
            got = only.q[k][: only.counts[k]]
            assert np.all(only.labels[k][: only.counts[k]] == label)
            np.testing.assert_allclose(np.sort(got, axis=0), np.sort(expected, axis=0), atol=1e-12)


def test_leg_home_is_knee_back(leg):
    # At home (hip pitch 0.6 rad, knee -1.2 rad) the thigh goes back and down, the shank forward
    # and down: the knee lies behind the line from hip to foot.
    knee = leg.robot.fkine_all(leg.home).A[3][:3, 3]
    foot = leg.fk(leg.home)[:3, 3]
    assert knee[0] < foot[0] * (knee[2] / foot[2])  # behind the hip-foot line at the knee's height
    result = leg.ik(foot)
    assert result.solutions[result.best].configuration == "hip normal / knee back"
