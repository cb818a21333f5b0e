"""Closed forms beyond the spherical wrist: the UR class, the reversed one, the spherical base.

Independent references: EAIK 1.2.2 (``eaik.IK_DH.DhRobot``, subproblem decomposition by
Ostermeier et al., pybind11 C++; a test dependency only) for the FULL solution sets of random
arms of each class with random DH parameters, offsets, bases and tools, compared as sets
modulo 2*pi both ways; the toolbox's FK (``ETS.eval``) for every round trip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from eaik.IK_DH import DhRobot
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import analytic
from kinematics.analytic import ChainClass
from kinematics.chain import MdhChain
from kinematics.spec import load_spec
from robot_model import IKMethod, IKStatus, RobotModel, load_robot
from tests.robot_files import (
    joint,
    offset_wrist_joints,
    random_arm,
    ur5_joints,
    write_random_arm,
    write_robot,
)

SETTINGS = settings(derandomize=True, max_examples=12, deadline=None)
SAME_RAD = 1e-7


def wrapped_gap(x, rows) -> float:
    if len(rows) == 0:
        return math.inf
    delta = (np.asarray(rows) - x + np.pi) % (2 * np.pi) - np.pi
    return float(np.min(np.max(np.abs(delta), axis=1)))




def prepared(path):
    spec = load_spec(path)
    chain = MdhChain.from_spec(spec)
    return spec, chain, analytic.prepare_lines(analytic.lines_of_mdh(chain), chain.offset, chain)


class EaikReference:
    """EAIK on the bare DH table; our world targets mapped into its frames."""

    def __init__(self, spec, dh, model):
        alpha, a, d = dh
        self.robot = DhRobot(np.deg2rad(alpha), np.array(a), np.array(d))
        self.offset = np.array([j.theta_offset for j in spec.joints])
        self.base_inv = np.linalg.inv(spec.base)
        self.tool_inv = np.linalg.inv(spec.tool)
        # EAIK's last frame against the DH table's: a constant transform, checked at random q.
        bare = model.fk(-self.offset)
        self.end = np.linalg.inv(self.robot.fwdKin(np.zeros(6))) @ (self.base_inv @ bare
                                                                      @ self.tool_inv)
        q = np.random.default_rng(0).uniform(-3, 3, 6)
        np.testing.assert_allclose(
            self.robot.fwdKin(q + self.offset) @ self.end,
            self.base_inv @ model.fk(q) @ self.tool_inv, atol=1e-12)
        self.end_inv = np.linalg.inv(self.end)

    def solutions(self, target, model) -> np.ndarray:
        """Every solution EAIK finds that reaches the target (the toolbox's FK within 1e-6,
        EAIK's own accuracy near double roots), as joint values q. Its ``is_LS`` flag is not
        that test: it marks solutions that reach the target to 2e-11 as least-squares ones."""
        found = self.robot.IK(self.base_inv @ target @ self.tool_inv @ self.end_inv)
        q = np.asarray(found.Q).reshape(-1, 6) - self.offset
        if len(q) == 0:
            return q
        err_p, err_r = model.pose_errors(q, target)
        return q[(err_p < 1e-6) & (err_r < 1e-6)]


def fk_model(path):
    """The toolbox's FK of the robot file (the model's IK is not used here)."""
    return RobotModel(load_spec(path))


@pytest.mark.parametrize("kind", [ChainClass.THREE_PARALLEL, ChainClass.THREE_PARALLEL_REVERSED,
                                  ChainClass.SPHERICAL_BASE])
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_full_solution_sets_match_eaik(tmp_path_factory, kind, seed):
    rng = np.random.default_rng(seed)
    path, dh = write_random_arm(tmp_path_factory.mktemp("arm"), rng, kind)
    spec, chain, closed = prepared(path)
    assert closed is not None and closed.kind is kind
    model = fk_model(path)
    reference = EaikReference(spec, dh, model)
    offset = chain.offset
    compared = 0
    for _ in range(8):
        q = rng.uniform(-math.pi, math.pi, 6)
        target = model.fk(q)
        theta, count = analytic.solve_prepared(closed, target)
        ours = theta[:count] - offset
        theirs = reference.solutions(target, model)
        assert wrapped_gap(q, ours) < SAME_RAD  # the configuration that made the target
        for x in theirs:
            assert wrapped_gap(x, ours) < SAME_RAD, "EAIK found a solution we missed"
        for x in ours:
            assert wrapped_gap(x, theirs) < SAME_RAD, "a solution EAIK does not have"
        err_p, err_r = model.pose_errors(ours, target)  # the toolbox's FK
        assert err_p.max() <= 1e-9 and err_r.max() <= 1e-9
        compared += len(theirs)
    assert compared >= 8


def ur5_file(directory, limits=(-180, 180)):
    return write_robot(directory, "ur5", ur5_joints(limits), convention="dh",
                       home_deg=[0, -90, 90, 0, 90, 0])


def test_classes_of_known_arms(tmp_path):
    assert prepared(ur5_file(tmp_path, (-180, 180)))[2].kind is ChainClass.THREE_PARALLEL
    assert prepared("er50")[2].kind is ChainClass.SPHERICAL_WRIST
    # Only the first two axes intersecting: no closed form (a 1-D search in IK-Geo).
    joints = [joint(f"j{i}", a, al, d) for i, (a, al, d) in enumerate(
        [(0, 90, 0.3), (0.4, 30, 0.1), (0.3, -60, 0.05), (0.05, 90, 0.3), (0.04, -90, 0.1),
         (0, 0, 0.1)])]
    lines = analytic.lines_of_mdh(MdhChain.from_spec(load_spec(write_robot(tmp_path, "two",
                                                                           joints, "dh"))))
    assert analytic.classify_lines(lines) is None
    assert "no three consecutive axes" in analytic.why_not(lines)


def test_poe_face_for_other_callers(tmp_path):
    """classify(H, P) and prepare(H, P) on the UR5 written as joint axes and offsets."""
    path = ur5_file(tmp_path, (-180, 180))
    spec, chain, _ = prepared(path)
    H, P, R = analytic.classes.poe_of_lines(analytic.lines_of_mdh(chain))
    assert analytic.classify(H.T, P.T) is ChainClass.THREE_PARALLEL
    closed = analytic.prepare(H.T, P.T, R)
    model = fk_model(path)
    q = np.array([0.3, -1.2, 1.1, 0.4, -0.8, 2.0])
    theta, count = analytic.solve_prepared(closed, model.fk(q))
    assert count == 8 and wrapped_gap(q, theta[:count]) < 1e-9


@pytest.mark.parametrize("singular_deg", [
    [20, -70, 60, 10, 0, 30],  # theta5 = 0: axis 6 parallel to axes 2..4, theta4 + theta6 fixed
    [20, -70, 0, 10, 50, 30],  # elbow stretched: the two elbow solutions coincide
])
def test_ur5_singular_targets_give_finite_exact_solutions(tmp_path, singular_deg):
    path = ur5_file(tmp_path, (-180, 180))
    _, _, closed = prepared(path)
    model = fk_model(path)
    q = np.deg2rad(singular_deg)
    target = model.fk(q)
    theta, count = analytic.solve_prepared(closed, target, ref=q)
    assert count >= 1 and np.isfinite(theta[:count]).all()
    assert wrapped_gap(q, theta[:count]) < 1e-6
    err_p, err_r = model.pose_errors(theta[:count], target)
    assert err_p.max() <= 1e-9 and err_r.max() <= 1e-9


# ---------------------------------------------------------------- through the model

METHOD_OF = {ChainClass.THREE_PARALLEL: IKMethod.THREE_PARALLEL,
             ChainClass.THREE_PARALLEL_REVERSED: IKMethod.THREE_PARALLEL_REVERSED,
             ChainClass.SPHERICAL_BASE: IKMethod.SPHERICAL_BASE}


def assert_model_round_trip(model, q):
    """FK -> IK -> FK with the toolbox's FK: the original among the solutions, every solution
    exact and inside the ranges, the single call and the batch the same."""
    target = model.fk(q)
    solutions = model.ik_all(target)
    assert wrapped_gap(q, solutions) < 1e-7
    err_p, err_r = model.pose_errors(solutions, target)
    assert err_p.max() <= 1e-9 and err_r.max() <= 1e-9
    assert np.all(solutions >= model.limits[:, 0] - 1e-12)
    assert np.all(solutions <= model.limits[:, 1] + 1e-12)
    batch = model.ik_all(target[None])[0]
    rows = batch[~np.isnan(batch[:, 0])]
    np.testing.assert_allclose(np.sort(rows, axis=0), np.sort(solutions, axis=0), atol=1e-12)


@pytest.mark.parametrize("kind", list(METHOD_OF))
@settings(derandomize=True, max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_models_of_each_class_round_trip(tmp_path_factory, kind, seed):
    rng = np.random.default_rng(seed)
    path, _ = write_random_arm(tmp_path_factory.mktemp("arm"), rng, kind)
    model = load_robot(path)
    assert model.ik_method is METHOD_OF[kind], model.ik_reason
    for _ in range(6):
        assert_model_round_trip(model, rng.uniform(model.limits[:, 0], model.limits[:, 1]))


@pytest.mark.parametrize("joints", [ur5_joints, offset_wrist_joints])
def test_ur5_and_an_offset_wrist_arm_are_closed_form(tmp_path, joints):
    model = load_robot(write_robot(tmp_path, "arm", joints((-350, 350)), convention="dh",
                                   home_deg=[0, -90, 90, 0, 90, 0]))
    assert model.ik_method is IKMethod.THREE_PARALLEL
    quartic = joints is offset_wrist_joints  # axes 5, 6 not meeting: theta1 from a quartic
    assert model._closed_form.geometry[analytic.layout.RANK] == (2 if quartic else 1)
    rng = np.random.default_rng(4)
    for _ in range(20):
        assert_model_round_trip(model, rng.uniform(model.limits[:, 0], model.limits[:, 1]))
    # +-350 deg ranges: each solution's 2*pi-equivalents are solutions of their own.
    q = np.deg2rad([10, -60, 70, 20, 50, 30])
    twins = model.ik_all(model.fk(q))
    assert np.sum(np.all(np.abs(((twins - q + np.pi) % (2 * np.pi)) - np.pi) < 1e-7,
                         axis=1)) == 64


def test_ur5_wrist_singular_target_is_explained(tmp_path):
    model = load_robot(ur5_file(tmp_path))
    q = np.deg2rad([20, -70, 60, 10, 0, 30])  # theta5 = 0: J6 parallel to J2..J4
    result = model.ik(model.fk(q), q_current=q)
    assert result.status is IKStatus.NEAR_SINGULAR and np.isfinite(result.q).all()
    np.testing.assert_allclose(result.q, q, atol=1e-9)  # J6 kept from the current joints
    assert "singular" in result.message
    beyond = model.fk(q)
    beyond[:3, 3] *= 10.0
    unreachable = model.ik(beyond)
    assert unreachable.status is IKStatus.UNREACHABLE and "no branch" in unreachable.message


def singular_configurations(model, rng, count):
    """In-range q on the UR class's singularities: theta5 = 0 or pi (axis 6 parallel to
    axes 2..4, a self-motion), the elbow stretched or folded (theta3 = 0 or pi), or both;
    theta = q + the file's offset, each q picked among its in-range 2*pi-equivalents."""
    offset = np.array([j.theta_offset for j in model.spec.joints])
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    for k in range(count):
        q = rng.uniform(lower, upper)
        for joint_index in ((4,), (2,), (2, 4))[k % 3]:
            theta = float(rng.choice([0.0, math.pi]))
            turns = np.arange(-3, 4) * 2 * math.pi + theta - offset[joint_index]
            fits = turns[(turns >= lower[joint_index]) & (turns <= upper[joint_index])]
            q[joint_index] = float(rng.choice(fits))
        yield q


def assert_current_kept(model, q):
    """ik with q_current = q on a singular target: q itself, flagged, exact (toolbox FK)."""
    target = model.fk(q)
    result = model.ik(target, q_current=q)
    assert result.q is not None, result.message
    assert np.max(np.abs(result.q - q)) < 1e-6, (q, result.q, result.status)
    assert result.status is IKStatus.NEAR_SINGULAR, result.message
    err_p, err_r = model.pose_errors(result.q, target)
    assert err_p <= 1e-9 and err_r <= 1e-9


@pytest.mark.parametrize("limits", [(-180, 180), (-100, 500)])
@pytest.mark.parametrize("joints", [ur5_joints, offset_wrist_joints])
def test_singular_targets_keep_the_current_configuration(tmp_path, joints, limits):
    """theta5 = 0, +-pi and the stretched elbow: near such a target theta1, theta5 (and
    theta3) are double roots, good to ~sqrt(eps) before the polish, and with a5 != 0 the
    rank-2 path had no free theta6 (it returned a far point of the self-motion)."""
    model = load_robot(write_robot(tmp_path, "arm", joints(limits), convention="dh",
                                   home_deg=[0, -90, 90, 0, 90, 0]))
    assert model.ik_method is IKMethod.THREE_PARALLEL
    rng = np.random.default_rng(5)
    for q in singular_configurations(model, rng, 12):
        assert_current_kept(model, q)
    if limits == (-180, 180):  # theta5 = -pi, the range's end
        assert_current_kept(model, np.array([0.35, -1.2, 1.0, 0.2, -math.pi, 0.5]))


@settings(derandomize=True, max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_singular_targets_of_random_ur_class_arms(tmp_path_factory, seed):
    """Random UR-class arms (half with an offset wrist), offsets, base and tool, with wide
    ranges off centre."""
    rng = np.random.default_rng(seed)
    alpha, a, d = random_arm(rng, ChainClass.THREE_PARALLEL)
    offsets = rng.choice([0.0, 90.0, -90.0, 30.0], size=6)
    low = rng.uniform(-180, -60, 6)  # 600 deg wide, within the files' +-540
    joints = [joint(f"joint_{i + 1}", a[i], alpha[i], d[i], (low[i], low[i] + 600), offsets[i])
              for i in range(6)]
    base = (rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
    tool = (rng.uniform(-0.2, 0.2, 3), rng.uniform(-180, 180, 3))
    model = load_robot(write_robot(tmp_path_factory.mktemp("arm"), "arm", joints,
                                   convention="dh", base=base, tool=tool,
                                   home_deg=low + 300))
    assert model.ik_method is IKMethod.THREE_PARALLEL, model.ik_reason
    for q in singular_configurations(model, rng, 6):
        assert_current_kept(model, q)
