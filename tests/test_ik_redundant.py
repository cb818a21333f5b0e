"""7-joint arms: IK over the redundancy (one end joint swept, six in closed form) and the
compiled numeric search for chains no structure fits. FK references are the toolbox's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import analytic, redundant_kernel
from kinematics.chain import MdhChain
from kinematics.ik_method import ACCURACY_M, ACCURACY_RAD, IKMethod
from kinematics.joint_ranges import equivalents_bound
from robot_model import load_robot
from tests.dense_sweep import dense_nearest, dense_sweep
from tests.robot_files import joint, toolbox_dh_robot_joints, write_robot

TARGETS = 200
# the bench measures 2,000 (docs/benchmarks.md); the solver gives 100 % on these
REQUIRED_SUCCESS = 0.99


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="module")
def lwr4(tmp_path_factory):
    """KUKA LWR-IV (S-R-S, standard DH) from the toolbox's model, with its tool."""
    import roboticstoolbox as rtb

    robot = rtb.models.DH.LWR4()
    path = write_robot(tmp_path_factory.mktemp("lwr4"), "lwr4", toolbox_dh_robot_joints(robot),
                       convention="dh", tool=((0, 0, 0.1), (-45, 0, 0)),
                       home_deg=[0, 30, 0, -60, 0, 60, 0])
    return load_robot(path)


@pytest.fixture(scope="module")
def er50_on_a_turntable(tmp_path_factory):
    """A rotary axis in front of an ER50-like arm: only freezing J1 leaves a closed form (a
    spherical wrist at the flange end), the other code path of the sweep."""
    joints = [joint("turntable", 0, 0, 0.2, (-170, 170)),
              joint("j1", 0.5, 90, 0.3, (-170, 170)), joint("j2", 0.22, -90, 0, (-90, 90)),
              joint("j3", 0.9, 0, 0, (85, 250)), joint("j4", -0.16, 90, 1.004, (-180, 180)),
              joint("j5", 0, -90, 0, (-115, 115)), joint("j6", 0, 90, 0.2195, (-180, 180))]
    path = write_robot(tmp_path_factory.mktemp("turntable"), "turntable", joints,
                       tool=((0.05, 0, 0.1), (0, 30, 0)), home_deg=[0, 0, -60, 170, 0, 60, 0])
    return load_robot(path)


@pytest.fixture(scope="module")
def ur5_on_a_turntable(tmp_path_factory):
    """The toolbox's UR5 behind a rotary axis: with J7 frozen, three parallel axes (the UR
    class of kinematics.analytic) rather than three meeting ones."""
    import roboticstoolbox as rtb

    ur5 = toolbox_dh_robot_joints(rtb.models.DH.UR5(), [(-350, 350)] * 6)
    joints = [joint("turntable", 0.3, 0, 0.2, (-170, 170))] + ur5
    for i, item in enumerate(joints):
        item["name"] = f"j{i}"
    path = write_robot(tmp_path_factory.mktemp("ur7"), "ur7", joints, convention="dh",
                       home_deg=[0, 0, -90, 90, -90, -90, 0])
    return load_robot(path)


@pytest.fixture(scope="module")
def no_structure(tmp_path_factory):
    """A 7R chain with generic offsets and twists: no three consecutive axes meet."""
    rng = np.random.default_rng(12)
    joints = [joint(f"j{i + 1}", rng.uniform(0.05, 0.3),
                    rng.choice([-90, 90]) + rng.uniform(-20, 20), rng.uniform(0.05, 0.3),
                    (-170, 170)) for i in range(7)]
    joints[0]["alpha_deg"] = 0.0
    path = write_robot(tmp_path_factory.mktemp("generic"), "generic7", joints, home_deg=[0] * 7)
    return load_robot(path)


def toolbox_errors(model, q, target):
    """Position [m] and rotation [rad] error of the toolbox's FK (ETS) at q against target."""
    reached = model.ets.eval(q)
    err_p = float(np.linalg.norm(reached[:3, 3] - target[:3, 3]))
    rel = reached[:3, :3].T @ target[:3, :3]
    err_r = math.atan2(np.linalg.norm([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0],
                                       rel[1, 0] - rel[0, 1]]) / 2, (np.trace(rel) - 1) / 2)
    return err_p, err_r


def within(model, q):
    return bool(np.all(q >= model.limits[:, 0]) and np.all(q <= model.limits[:, 1]))


# ------------------------------------------------------------------ structure
def test_the_frozen_joint_is_read_from_the_chain(panda, lwr4, er50_on_a_turntable,
                                                 ur5_on_a_turntable, no_structure):
    assert panda.ik_method is IKMethod.REDUNDANT
    assert "J7 swept" in panda.ik_reason and "spherical base" in panda.ik_reason
    assert lwr4.ik_method is IKMethod.REDUNDANT and "J7 swept" in lwr4.ik_reason
    assert er50_on_a_turntable.ik_method is IKMethod.REDUNDANT
    assert "J1 swept" in er50_on_a_turntable.ik_reason
    assert "spherical wrist" in er50_on_a_turntable.ik_reason
    assert ur5_on_a_turntable.ik_method is IKMethod.REDUNDANT
    assert "three parallel" in ur5_on_a_turntable.ik_reason
    assert no_structure.ik_method is IKMethod.NUMERIC
    assert "no frozen end joint" in no_structure.ik_reason


def test_the_panda_file_is_frankas_table():
    chain = MdhChain.from_spec(load_robot("panda").spec)
    np.testing.assert_allclose(chain.a, [0, 0, 0, 0.0825, -0.0825, 0, 0.088])
    np.testing.assert_allclose(chain.d, [0.333, 0, 0.316, 0, 0.384, 0, 0])
    np.testing.assert_allclose(np.rad2deg(chain.alpha), [0, -90, 90, 90, -90, 90, 90])
    np.testing.assert_allclose(chain.post[:3, 3], [0, 0, 0.107])


def test_the_panda_file_agrees_with_the_toolbox_panda(panda):
    """The toolbox's own Panda (MDH; its flange offset in d7, where ours is the tool; its
    hand as tool, removed here) at random q."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    theirs = rtb.models.DH.Panda()
    theirs.tool = SE3()
    rng = np.random.default_rng(3)
    for q in rng.uniform(panda.limits[:, 0], panda.limits[:, 1], size=(20, 7)):
        np.testing.assert_allclose(panda.fk(q), theirs.fkine(q).A, atol=1e-12)


# ------------------------------------------------------------------ success and accuracy
@pytest.mark.parametrize("robot", ["panda", "lwr4", "er50_on_a_turntable",
                                   "ur5_on_a_turntable"])
def test_random_reachable_targets_are_solved_within_limits_to_1e_9(robot, request):
    model = request.getfixturevalue(robot)
    rng = np.random.default_rng(2026)
    q_true = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(TARGETS, 7))
    targets = model.fk(q_true)
    found = model.ik_all_detailed(targets, respect_limits=True, q_ref=model.home)
    solved = 0
    for k in range(TARGETS):
        solutions = found.q[k, : found.counts[k]]
        for q in solutions:
            assert within(model, q)
            err_p, err_r = toolbox_errors(model, q, targets[k])
            assert err_p <= ACCURACY_M and err_r <= ACCURACY_RAD
        solved += len(solutions) > 0
    assert solved / TARGETS >= REQUIRED_SUCCESS, solved


@pytest.mark.parametrize("robot", ["panda", "er50_on_a_turntable", "ur5_on_a_turntable"])
def test_the_frozen_rest_with_limits_is_its_in_range_part(robot, request):
    """The 6R chain left by the frozen joint (re-derived from its axes, other theta offsets):
    the closed form with limits returns what it returns without, filtered by the ranges,
    and the configuration the target came from is among them. ik-redundant measured 4
    solutions without limits and 0 with, one in range, on the turntable arm before the fix."""
    model = request.getfixturevalue(robot)
    inner = model._ik_choice.redundant.inner
    f = inner.frozen
    fixed = (inner.left, inner.right, inner.outer, model._chain.d[f], model._chain.offset[f])
    capacity = analytic.MAX_ARM_SOLUTIONS * equivalents_bound(inner.ranges[1], inner.ranges[2])
    rng = np.random.default_rng(7)
    for q in rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(20, 7)):
        target = np.empty((4, 4))
        redundant_kernel._inner_target(model.fk(q), q[f], f, fixed, target)
        found = [analytic.solve_single(inner.geometry, target, inner.ranges[0].copy(), -1,
                                       inner.ranges, limits, capacity) for limits in (True, False)]
        (q_with, labels_with, *_), (q_all, labels_all, within_all, *_) = found
        order = np.lexsort(np.column_stack([labels_with, q_with]).T[::-1])
        expected = np.column_stack([labels_all, q_all])[within_all]
        expected = expected[np.lexsort(expected.T[::-1])]
        np.testing.assert_allclose(np.column_stack([labels_with, q_with])[order], expected,
                                   atol=1e-12)
        assert np.min(np.max(np.abs(q_with - q[inner.joints]), axis=1)) < 1e-7


def test_the_numeric_fallback_solves_a_chain_with_no_structure(no_structure):
    model = no_structure
    rng = np.random.default_rng(7)
    q_true = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(60, 7))
    solved = 0
    for q_goal in q_true:
        target = model.fk(q_goal)
        result = model.ik(target)
        if result.q is None:
            continue
        assert within(model, result.q)
        err_p, err_r = toolbox_errors(model, result.q, target)
        assert err_p <= ACCURACY_M and err_r <= ACCURACY_RAD
        solved += 1
    assert solved >= 57, solved  # 95 %; the search is bounded in iterations, not exhaustive
    # Deterministic: the same call gives the same joints.
    target = model.fk(q_true[0])
    np.testing.assert_array_equal(model.ik(target).q, model.ik(target).q)


def test_an_unreachable_target_ends_in_bounded_time(no_structure, panda):
    for model in (no_structure, panda):
        target = model.fk(model.home)
        target[:3, 3] = [3.0, 0.0, 0.5]  # metres beyond either arm's reach
        result = model.ik(target)
        assert result.q is None and not result.status.has_solution
        assert "starting configurations" in result.message or "out of reach" in result.message


# ------------------------------------------------------------------ nearest to current
def test_the_current_pose_returns_the_current_joints(panda):
    rng = np.random.default_rng(11)
    for q in rng.uniform(panda.limits[:, 0], panda.limits[:, 1], size=(20, 7)):
        result = panda.ik(panda.fk(q), q_current=q)
        np.testing.assert_allclose(result.q, q, atol=1e-9)


def test_a_target_near_the_current_pose_returns_joints_near_the_current_ones(panda):
    rng = np.random.default_rng(12)
    lower, upper = panda.limits[:, 0] + 0.1, panda.limits[:, 1] - 0.1
    for q in rng.uniform(lower, upper, size=(20, 7)):
        step = rng.normal(0.0, 1.0, 7)
        q_goal = q + 0.01 * step / np.linalg.norm(step)  # 0.01 rad away in joint space
        result = panda.ik(panda.fk(q_goal), q_current=q)
        # Not necessarily q_goal (the arm can reach it along its self-motion), but as near as
        # q_goal is, up to the refinement grid.
        assert result.solutions[result.best].distance <= panda.joint_distance(q_goal, q) + 1e-3
        assert np.max(np.abs(result.q - q)) < 0.05


def test_ik_is_as_near_as_a_dense_sweep(panda):
    """Nearest to the current joints: no farther than the best of a 3,000-sample sweep (and
    than the configuration that made the target), random targets and current joints, half
    of them near. Each branch is refined around its own best sample: refining only the
    nearest branch left others 0.35 s (weighted) too far."""
    dense = dense_sweep(panda)
    rng = np.random.default_rng(1)
    lower, upper = panda.limits[:, 0], panda.limits[:, 1]
    excess = []
    for k in range(60):
        q_goal, q_current = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if k % 2:
            q_current = np.clip(q_goal + rng.normal(0, 0.3, 7), lower, upper)
        target = panda.fk(q_goal)
        result = panda.ik(target, q_current=q_current)
        assert result.q is not None, result.message
        best = min(dense_nearest(dense, panda, target, q_current),
                   panda.joint_distance(q_goal, q_current))
        excess.append(panda.joint_distance(result.q, q_current) - best)
    assert max(excess) < 0.01, sorted(excess)[-5:]


def test_windows_of_the_limits_between_grid_samples_are_found(panda):
    """Far current joints, where a branch is within its limits only in windows of the
    swept joint narrower than the grid's 10.7 deg step, or the 6R rest reaches the target
    only in one: the window is searched for, not left to the local search. Before, 12 of
    these 400 targets were more than 1 % farther than the dense sweep's best; now 3."""
    dense = dense_sweep(panda)
    rng = np.random.default_rng(1)
    lower, upper = panda.limits[:, 0], panda.limits[:, 1]
    farther = []
    for k in range(400):
        q_current, q_goal = rng.uniform(lower, upper), rng.uniform(lower, upper)
        target = panda.fk(q_goal)
        result = panda.ik(target, q_current=q_current)
        best = dense_nearest(dense, panda, target, q_current)
        if panda.joint_distance(result.q, q_current) > 1.01 * best:
            farther.append(k)
    assert len(farther) <= 4, farther


@settings(derandomize=True, max_examples=40, deadline=None)
@given(fractions=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
       nudge=st.lists(st.floats(-0.2, 0.2), min_size=7, max_size=7))
def test_round_trip_fk_ik_fk(panda, fractions, nudge):
    lower, upper = panda.limits[:, 0], panda.limits[:, 1]
    q = lower + np.array(fractions) * (upper - lower)
    q_current = np.clip(q + np.array(nudge), lower, upper)
    target = panda.fk(q)
    result = panda.ik(target, q_current=q_current)
    assert result.status.has_solution, result.message
    assert within(panda, result.q)
    err_p, err_r = toolbox_errors(panda, result.q, target)
    assert err_p <= ACCURACY_M and err_r <= ACCURACY_RAD


# ------------------------------------------------------------------ paths
def test_a_line_is_followed_from_sample_to_sample(panda):
    """MoveL on the Panda: each sample's joints come from the previous sample's (no jumps,
    no cap on the sample count), the TCP on the line, every sample within limits."""
    from motion.movel import plan_movel
    from motion.plan_result import PlanStatus

    goal = panda.fk(panda.home)
    goal[:3, 3] += [0.1, 0.15, -0.1]  # 206 mm, a few thousand samples at 0.2 m/s
    result = plan_movel(panda, panda.home, goal, 0.2)
    assert result.status is PlanStatus.OK, result.message
    q = result.trajectory.q
    assert np.all(q >= panda.limits[:, 0]) and np.all(q <= panda.limits[:, 1])
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.02
    start = panda.fk(panda.home)[:3, 3]
    direction = (goal[:3, 3] - start) / np.linalg.norm(goal[:3, 3] - start)
    offsets = panda.fk(q)[:, :3, 3] - start
    off_line = offsets - np.outer(offsets @ direction, direction)
    assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-6
    err_p, err_r = toolbox_errors(panda, q[-1], goal)
    assert err_p <= ACCURACY_M and err_r <= ACCURACY_RAD
