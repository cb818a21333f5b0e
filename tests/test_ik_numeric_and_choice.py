"""Numeric fallback for robots without a closed form, and how ``ik`` chooses and explains."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_model import ACCURACY_M, ACCURACY_RAD, IKMethod, IKStatus, load_robot
from tests.robot_files import joint, toolbox_dh_robot_joints, write_robot


def _ur5_joints(tilt_deg=0.0):
    """UR5 from the toolbox's model; ``tilt_deg`` tilts J3's axis out of parallel with J2's."""
    import roboticstoolbox as rtb

    limits = [(-350, 350)] * 6
    joints = toolbox_dh_robot_joints(rtb.models.DH.UR5(), limits)
    joints[1]["alpha_deg"] += tilt_deg
    return joints


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    """UR5 (J2, J3, J4 parallel, no spherical wrist): closed form since issue 12."""
    path = write_robot(tmp_path_factory.mktemp("ur5"), "ur5", _ur5_joints(), convention="dh",
                       home_deg=[0, -90, 90, -90, -90, 0])
    return load_robot(path)


@pytest.fixture(scope="module")
def tilted_ur5(tmp_path_factory):
    """A UR5 whose J3 axis is tilted 15 deg: no three consecutive axes meet or are parallel,
    so no closed form; the numeric path serves it."""
    path = write_robot(tmp_path_factory.mktemp("tilted"), "tilted_ur5", _ur5_joints(15.0),
                       convention="dh", home_deg=[0, -90, 90, -90, -90, 0])
    return load_robot(path)


@pytest.fixture(scope="module")
def seven_dof(tmp_path_factory):
    """A 7-DOF arm, Panda-like geometry from the toolbox's MDH model, with a tool."""
    import roboticstoolbox as rtb

    panda = rtb.models.DH.Panda()
    joints = []
    for i, link in enumerate(panda.links):
        joints.append(joint(f"joint_{i + 1}", link.a, np.rad2deg(link.alpha), link.d,
                            np.rad2deg(link.qlim)))
    home = np.rad2deg(panda.qr)
    path = write_robot(tmp_path_factory.mktemp("panda"), "panda7", joints, convention="mdh",
                       tool=((0, 0, 0.107), (0, 0, -45)), home_deg=home)
    return load_robot(path)


def test_no_closed_form_falls_back_to_numeric_with_a_reason(ur5, tilted_ur5, seven_dof):
    assert ur5.ik_method is IKMethod.THREE_PARALLEL and "verified" in ur5.ik_reason
    assert tilted_ur5.ik_method is IKMethod.NUMERIC
    assert "no three consecutive axes" in tilted_ur5.ik_reason
    # A Panda-like arm is solved over its redundancy (tests/test_ik_redundant.py).
    assert seven_dof.ik_method is IKMethod.REDUNDANT
    assert "J7 swept" in seven_dof.ik_reason


@pytest.mark.parametrize("robot", ["ur5", "tilted_ur5", "seven_dof"])
def test_solutions_are_exact_and_within_limits(robot, request):
    model = request.getfixturevalue(robot)
    rng = np.random.default_rng(2)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    solved = 0
    for _ in range(15):
        q = rng.uniform(lower, upper)
        target = model.fk(q)
        result = model.ik(target, q_current=np.clip(q + rng.normal(0, 0.2, model.n), lower, upper))
        assert result.status.has_solution, result.message
        err_p, err_r = model.pose_errors(result.q, target)
        assert err_p[0] <= ACCURACY_M and err_r[0] <= ACCURACY_RAD
        assert np.all(result.q >= lower) and np.all(result.q <= upper)
        solved += 1
    assert solved == 15


def test_numeric_results_repeat_from_run_to_run(tilted_ur5):
    target = tilted_ur5.fk(np.deg2rad([20, -70, 80, -100, -80, 30]))
    first = tilted_ur5.ik(target).q
    second = tilted_ur5.ik(target).q
    np.testing.assert_array_equal(first, second)


def test_ik_picks_the_in_limit_solution_nearest_the_current_joints(er50):
    q = np.deg2rad([10, -30, 200, 20, 40, 30])
    target = er50.fk(q)
    result = er50.ik(target, q_current=q + 0.01)
    np.testing.assert_allclose(result.q, q, atol=1e-9)
    # From a flipped wrist the flipped solution is nearer, and is chosen.
    flipped = [s.q for s in result.solutions if s.within_limits and "flip" in s.configuration
               and "noflip" not in s.configuration]
    assert flipped
    chosen = er50.ik(target, q_current=flipped[0]).q
    np.testing.assert_allclose(chosen, flipped[0], atol=1e-9)
    assert result.solutions[result.best].within_limits
    distances = [s.distance for s in result.solutions if s.within_limits]
    assert result.solutions[result.best].distance == min(distances)


def test_joint_distance_weights_by_speed(er50):
    # 10 deg on J1 (170 deg/s) costs more than 10 deg on J6 (360 deg/s).
    step = math.radians(10)
    j1 = er50.joint_distance(er50.home + [step, 0, 0, 0, 0, 0], er50.home)
    j6 = er50.joint_distance(er50.home + [0, 0, 0, 0, 0, step], er50.home)
    assert j1 == pytest.approx(10 / 170) and j6 == pytest.approx(10 / 360)


def test_out_of_reach_says_by_how_much(er50):
    target = er50.fk(er50.home)
    target[:3, 3] = [4.0, 0.0, 0.603]  # wrist centre about 4 - 0.2195 - 0.22 - 1.917 m out
    result = er50.ik(target)
    assert result.status is IKStatus.UNREACHABLE and result.q is None
    assert "out of reach" in result.message and "mm" in result.message


def test_every_branch_blocked_names_the_joint(leg):
    # Foot straight out in front at hip height needs a hip pitch of about -90 deg: outside -0.5 rad.
    result = leg.ik(np.array([0.35, 0.0, -0.05]))
    assert result.status is IKStatus.JOINT_LIMITS and result.q is None
    assert "hip_pitch" in result.message


def test_wrist_singularity_is_named(er50):
    q = np.deg2rad([0, -60, 170, 0, 0.5, 0])
    result = er50.ik(er50.fk(q), q_current=q)
    assert result.status is IKStatus.NEAR_SINGULAR
    assert any("wrist" in name for name in result.singularities)
    assert result.q is not None and result.condition_number > 30


def test_home_is_well_conditioned(er50, leg):
    for model in (er50, leg):
        result = model.ik(model.fk(model.home) if not model.position_only
                          else model.fk(model.home)[:3, 3])
        assert result.status is IKStatus.OK, result.message
        assert result.manipulability > 0


@pytest.mark.parametrize("robot", ["er50", "leg", "seven_dof"])
def test_manipulability_is_yoshikawas_measure(robot, request):
    model = request.getfixturevalue(robot)
    rng = np.random.default_rng(4)
    for q in rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(10, model.n)):
        jacobian = model.task_jacobian(q)
        assert model.manipulability(q) == pytest.approx(
            math.sqrt(max(np.linalg.det(jacobian @ jacobian.T), 0.0)), rel=1e-9, abs=1e-15)
        assert model.condition_number(q) == pytest.approx(np.linalg.cond(jacobian), rel=1e-9)
