"""The planner against independent references.

Straightness and orientation are measured with the toolbox's DHRobot.fkine
(its own DH code path, not the ETS the model uses for FK); limits,
continuity and rest are measured on the sampled joints by finite
differences, as a controller streaming them would see them.
"""

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from errors import ControllerError, InputError
from motion import path_kernels
from motion.branch_tracking import follow, label_of
from motion.movel import Line, nominal_duration
from motion.time_law import StandstillError, law_from_grid
from robot_model import IKMethod, load_robot
from trajectory_planner import (
    PlanStatus,
    Trajectory,
    concatenate,
    plan_movej,
    plan_movel,
    plan_path,
    plan_timed_path,
)
from units import pose_from_operator

TOL = 1e-9
PUMA_YAML = """
name: puma-like
kind: arm
convention: dh
joints:
  - {name: j1, a_m: 0.0,    alpha_deg: 90,  d_m: 0.6718, limits_deg: [-160, 160], max_speed_deg_s: 120, max_accel_deg_s2: 300}
  - {name: j2, a_m: 0.4318, alpha_deg: 0,   d_m: 0.0,    limits_deg: [-225, 45],  max_speed_deg_s: 120, max_accel_deg_s2: 300}
  - {name: j3, a_m: 0.0203, alpha_deg: -90, d_m: 0.15005, limits_deg: [-45, 225], max_speed_deg_s: 120, max_accel_deg_s2: 300}
  - {name: j4, a_m: 0.0,    alpha_deg: 90,  d_m: 0.4318, limits_deg: [-110, 170], max_speed_deg_s: 200, max_accel_deg_s2: 500}
  - {name: j5, a_m: 0.0,    alpha_deg: -90, d_m: 0.0,    limits_deg: [-100, 100], max_speed_deg_s: 200, max_accel_deg_s2: 500}
  - {name: j6, a_m: 0.0,    alpha_deg: 0,   d_m: 0.0,    limits_deg: [-266, 266], max_speed_deg_s: 300, max_accel_deg_s2: 600}
tool: {xyz_m: [0, 0, 0.1], rpy_deg: [0, 0, 0]}
home_deg: [0, -45, 135, 0, 45, 0]
"""  # noqa: E501  (a table reads best one joint per line)


@pytest.fixture(scope="module")
def puma(tmp_path_factory):
    path = tmp_path_factory.mktemp("robots") / "puma_like.yaml"
    path.write_text(PUMA_YAML)
    model = load_robot(path)
    assert model.ik_method is IKMethod.SPHERICAL_WRIST
    return model


def fkine(model, q) -> np.ndarray:
    """(N, 4, 4) poses from the toolbox's DHRobot (independent of the ETS used by model.fk)."""
    return np.array([model.robot.fkine(row).A for row in np.atleast_2d(q)])


def assert_well_formed(model, trajectory: Trajectory, override=1.0):
    """Fixed rate, strictly increasing times, at rest at the end, within every limit."""
    dt = 1.0 / trajectory.rate_hz
    q = trajectory.q
    assert trajectory.times[0] == 0.0
    assert np.allclose(np.diff(trajectory.times), dt, rtol=0, atol=1e-12)
    assert np.all(np.diff(trajectory.times) > 0)
    assert np.all(trajectory.qd[-1] == 0.0)
    assert np.all(q >= model.limits[:, 0] - TOL) and np.all(q <= model.limits[:, 1] + TOL)
    vmax = model.max_speed * override * (1 + 1e-9)
    amax = model.max_accel * override**2 * (1 + 1e-9)
    assert np.all(np.abs(trajectory.qd) <= vmax)
    if len(q) > 1:
        step = np.diff(q, axis=0) / dt  # continuity: no step larger than the speed allows
        assert np.all(np.abs(step) <= vmax)
        velocity = np.vstack([np.zeros((1, model.n)), step, np.zeros((1, model.n))])
        assert np.all(np.abs(np.diff(velocity, axis=0)) / dt <= amax)
        assert np.all(np.abs(np.diff(trajectory.qd, axis=0)) / dt <= amax)


TOL_M = 1e-5  # 0.01 mm
TOL_RAD = math.radians(0.01)


def assert_on_segment(model, trajectory, start, end, tol_m=TOL_M, tol_rad=TOL_RAD):
    """Every sample's TCP on the segment (<= 0.01 mm), orientation on the SLERP (<= 0.01 deg)."""
    reached = fkine(model, trajectory.q)
    p0, p1 = start[:3, 3], end[:3, 3]
    length = np.linalg.norm(p1 - p0)
    offset = reached[:, :3, 3] - p0
    if length > 0:
        direction = (p1 - p0) / length
        along = offset @ direction
        across = np.linalg.norm(offset - np.outer(along, direction), axis=1)
        assert np.max(across) <= tol_m
        assert np.all(along >= -tol_m) and np.all(along <= length + tol_m)
        progress = np.clip(along / length, 0, 1)
    else:
        assert np.max(np.linalg.norm(offset, axis=1)) <= tol_m
        progress = None
    rotvec = Rotation.from_matrix(start[:3, :3].T @ end[:3, :3]).as_rotvec()
    if progress is not None:
        expected = start[:3, :3] @ Rotation.from_rotvec(progress[:, None] * rotvec).as_matrix()
        error = Rotation.from_matrix(np.swapaxes(expected, 1, 2) @ reached[:, :3, :3])
        assert np.max(error.magnitude()) <= tol_rad
    # The planned TCP positions are the ones reached.
    assert np.max(np.linalg.norm(trajectory.tcp - reached[:, :3, 3], axis=1)) <= tol_m


def labels_along(model, q):
    """Branch label of each sample, found by solving its own FK."""
    found = model.ik_all_detailed(model.fk(q), respect_limits=False, q_ref=q[0])
    labels = []
    for k in range(len(q)):
        solutions = found.q[k, : found.counts[k]]
        labels.append(int(found.labels[k, np.argmin(np.max(np.abs(solutions - q[k]), axis=1))]))
    return labels


# ------------------------------------------------------------------ MoveJ
def test_movej_single_joint_duration_is_the_hand_derived_triangle(er50):
    # J1: 1 rad at 170 deg/s and 340 deg/s^2. Ramping to full speed would take 0.5 s and
    # 0.742 rad > 0.5 rad, so the profile is a triangle: T = 2 sqrt(1 rad / a) = 0.8210 s,
    # rounded up to whole 10 ms periods: 0.83 s.
    q_goal = er50.home.copy()
    q_goal[0] += 1.0
    result = plan_movej(er50, er50.home, q_goal)
    assert result.ok and result.fraction == 1.0
    expected = 2 * math.sqrt(1.0 / math.radians(340))
    assert result.trajectory.duration == pytest.approx(math.ceil(expected / 0.01) * 0.01)
    assert np.allclose(result.trajectory.q[-1], q_goal, atol=1e-12)


def test_movej_keeps_j3_inside_its_range_and_never_wraps(er50):
    # J3 runs 85..250 deg: from 95 to 245 deg it must go up through 170, never down via 0 / 360.
    q_start = np.deg2rad([0, 0, 95, 0, 30, 0])
    q_goal = np.deg2rad([0, 0, 245, 0, 30, 0])
    trajectory = plan_movej(er50, q_start, q_goal).trajectory
    j3 = np.rad2deg(trajectory.q[:, 2])
    assert np.all(np.diff(j3) >= -1e-12)
    assert j3.min() >= 95 - 1e-9 and j3.max() <= 245 + 1e-9
    assert_well_formed(er50, trajectory)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 1.0))
def test_movej_random_pairs_synchronised_within_limits(er50, seed, override):
    model = er50
    rng = np.random.default_rng(seed)
    q_start, q_goal = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(2, model.n))
    result = plan_movej(model, q_start, q_goal, speed_override=override, rate_hz=250.0)
    assert result.ok
    trajectory = result.trajectory
    assert_well_formed(model, trajectory, override)
    # Synchronised: every joint is at the same fraction of its travel at every sample.
    fraction = (trajectory.q - q_start) / (q_goal - q_start)
    assert np.allclose(fraction, fraction[:, :1], atol=1e-9)
    assert np.allclose(trajectory.q[-1], q_goal, atol=1e-12)


def test_movej_rejects_goal_outside_the_ranges(er50):
    q_goal = np.deg2rad([0, 0, 60, 0, 0, 0])  # J3 below 85 deg
    result = plan_movej(er50, er50.home, q_goal)
    assert result.status is PlanStatus.INVALID and result.trajectory is None
    assert "joint_3 = 60.000 deg (allowed 85 .. 250 deg)" in result.message


@pytest.mark.parametrize("kwargs", [{"speed_override": 0.0}, {"speed_override": 1.5},
                                    {"rate_hz": 0.0}, {"rate_hz": 1e5}])
def test_movej_bad_settings_raise(er50, kwargs):
    with pytest.raises(InputError):
        plan_movej(er50, er50.home, er50.home, **kwargs)


def test_movej_to_where_it_is_is_one_sample_at_rest(er50):
    trajectory = plan_movej(er50, er50.home, er50.home).trajectory
    assert len(trajectory) == 1 and np.all(trajectory.qd == 0)


# ------------------------------------------------------------------ MoveL
SEAM_START = pose_from_operator([1400, -400, 600], [180, 0, 180])
SEAM_END = pose_from_operator([1400, 400, 650], [180, 20, 170])


def seam_start_joints(model):
    return model.ik(SEAM_START).q


def test_movel_is_straight_slerped_and_within_limits(er50):
    result = plan_movel(er50, seam_start_joints(er50), SEAM_END, 0.1)
    assert result.ok and not result.slowed
    assert_on_segment(er50, result.trajectory, SEAM_START, SEAM_END)
    assert_well_formed(er50, result.trajectory)
    err_p, err_r = er50.pose_errors(result.trajectory.q[-1], SEAM_END)
    assert err_p[0] < 1e-9 and err_r[0] < 1e-9


def test_movel_tcp_speed_and_ramps(er50):
    speed = 0.1
    trajectory = plan_movel(er50, seam_start_joints(er50), SEAM_END, speed).trajectory
    tcp_speed = np.linalg.norm(np.diff(fkine(er50, trajectory.q)[:, :3, 3], axis=0),
                               axis=1) * trajectory.rate_hz
    assert tcp_speed.max() <= speed * (1 + 1e-6)
    # Cruise reaches the commanded speed, less the stretch onto whole 10 ms periods.
    assert tcp_speed.max() >= speed * (1 - 1e-3)
    # Ramps: the default reaches full speed in 0.25 s, so the TCP acceleration is 0.4 m/s^2.
    accel = np.abs(np.diff(tcp_speed)) * trajectory.rate_hz
    assert accel.max() <= speed / 0.25 * (1 + 1e-3)
    assert tcp_speed[0] < speed / 10 and tcp_speed[-1] < speed / 10


def test_movel_keeps_the_start_configuration(er50):
    q_start = seam_start_joints(er50)
    trajectory = plan_movel(er50, q_start, SEAM_END, 0.2).trajectory
    start_label = labels_along(er50, q_start[None, :])[0]
    assert set(labels_along(er50, trajectory.q)) == {start_label}


def test_movel_override_plays_the_same_path_slower(er50):
    q_start = seam_start_joints(er50)
    full = plan_movel(er50, q_start, SEAM_END, 0.1).trajectory
    half = plan_movel(er50, q_start, SEAM_END, 0.1, speed_override=0.5).trajectory
    assert half.duration == pytest.approx(2 * full.duration, abs=0.02)
    assert_on_segment(er50, half, SEAM_START, SEAM_END)
    assert_well_formed(er50, half, 0.5)


# A fast line that needs more than J3's speed at the commanded TCP speed of 1 m/s.
FAST_START = np.deg2rad([59.4, 12.7, 111.2, 162.7, -79.5, 3.7])
FAST_END = np.deg2rad([52.7, 30.0, 103.8, 159.6, -94.7, -8.4])


def test_movel_slows_the_tcp_locally_instead_of_exceeding_a_joint_speed(er50):
    start, end = er50.fk(FAST_START), er50.fk(FAST_END)
    result = plan_movel(er50, FAST_START, end, 1.0)
    assert result.ok and result.slowed
    assert "slowed" in result.message
    assert_on_segment(er50, result.trajectory, start, end)
    assert_well_formed(er50, result.trajectory)
    tcp_speed = np.linalg.norm(np.diff(result.trajectory.tcp, axis=0), axis=1) * 100
    assert tcp_speed.max() <= 1.0 + 1e-6
    # The note's percentage is the slowest sampled TCP speed against the commanded
    # trapezoid (1 m/s, reached in 0.25 s: 4 m/s^2), measured here on the samples' FK.
    tcp = fkine(er50, result.trajectory.q)[:, :3, 3]
    length = np.linalg.norm(end[:3, 3] - start[:3, 3])
    along = np.clip((tcp - start[:3, 3]) @ (end[:3, 3] - start[:3, 3]) / length, 0, length)
    sampled = (along[2:] - along[:-2]) / 0.02
    commanded = np.minimum(1.0, np.sqrt(2 * 4.0 * np.minimum(along, length - along)))[1:-1]
    inner = commanded > 0
    slowest = float(np.min(sampled[inner] / commanded[inner]))
    note = re.search(r"slowed to (\d+) % of the commanded speed near", result.message)
    assert note and int(note[1]) == pytest.approx(slowest * 100, abs=1.0)


def test_movel_stops_at_a_singularity_with_the_fraction(er50):
    q_start = np.deg2rad([157.0, 40.5, 174.3, -80.3, -78.1, 169.2])
    q_goal = np.deg2rad([154.2, 89.0, 148.8, -89.0, -31.2, 180.0])
    start, end = er50.fk(q_start), er50.fk(q_goal)
    result = plan_movel(er50, q_start, end, 1.0)
    assert result.status is PlanStatus.SINGULAR
    assert "shoulder singularity" in result.message
    assert 0.0 < result.fraction < 1.0
    # failed_index: the last sample of the returned trajectory (not of an internal grid).
    assert result.failed_index == len(result.trajectory) - 1
    assert_on_segment(er50, result.trajectory, start, end)
    assert_well_formed(er50, result.trajectory)
    # The feasible part ends where the fraction says.
    reached = er50.fk(result.trajectory.q[-1])[:3, 3]
    expected = start[:3, 3] + result.fraction * (end[:3, 3] - start[:3, 3])
    assert np.linalg.norm(reached - expected) < 1e-9


def test_movel_out_of_the_workspace_stops_with_the_feasible_part(er50):
    end = SEAM_START.copy()
    end[0, 3] = 3.0  # 3 m forward: the wrist centre reaches 1.917 m from J2
    result = plan_movel(er50, seam_start_joints(er50), end, 0.2)
    assert result.status is PlanStatus.UNREACHABLE and "leaves the workspace" in result.message
    assert 0.0 < result.fraction < 1.0
    assert_on_segment(er50, result.trajectory, SEAM_START, end)
    assert_well_formed(er50, result.trajectory)


def test_movel_stops_at_a_joint_limit_naming_it(er50):
    start = er50.fk(er50.home)
    end = start.copy()
    end[:3, 3] += [-1.5, 0.0, -0.9]  # down and in towards the base: joint_2 runs into -90 deg
    result = plan_movel(er50, er50.home, end, 0.2)
    assert result.status is PlanStatus.JOINT_LIMITS
    assert "joint_2 = -90.0" in result.message and "(allowed -90 .. 90 deg)" in result.message
    assert 0.0 < result.fraction < 1.0
    assert_on_segment(er50, result.trajectory, start, end)
    assert_well_formed(er50, result.trajectory)


WELL_CONDITIONED = 100.0


def well_conditioned_line(model, q_start, start, end, samples=200) -> bool:
    """Whether the straight line start -> end stays in q_start's configuration, inside the
    joint ranges without a joint wrapping to its 2*pi twin (steps below 0.2 rad), with
    Jacobian condition number < WELL_CONDITIONED at every one of ``samples`` points (the
    joints followed by nearest solution, checked by FK)."""
    line = Line.between(start, end)
    s = np.linspace(0.0, 1.0, samples)
    label = label_of(model, q_start, start)
    q, _, code = follow(model, line.targets(s), q_start, label, np.full(model.n, 0.2))
    if code != path_kernels.TRACK_OK or label_of(model, q[-1], end) != label:
        return False
    if np.max(np.abs(model.fk(q)[:, :3, 3] - line.position(s))) > 1e-9:
        return False
    return all(model.condition_number(row) < WELL_CONDITIONED for row in q)


@settings(derandomize=True, max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.05, 0.5, 1.5]))
def test_movel_random_lines_are_straight_and_within_limits_or_stop(er50, seed, speed):
    model = er50
    rng = np.random.default_rng(seed)
    q_start = rng.uniform(model.limits[:, 0], model.limits[:, 1])
    q_goal = np.clip(q_start + rng.normal(0, 0.3, model.n), model.limits[:, 0],
                     model.limits[:, 1])
    start, end = model.fk(q_start), model.fk(q_goal)
    result = plan_movel(model, q_start, end, speed)
    if well_conditioned_line(model, q_start, start, end):
        # Same configuration at both ends, inside the ranges and far from every
        # singularity all along: nothing may stop this line.
        assert result.ok, result.message
    if result.ok:
        assert result.fraction == 1.0 and result.failed_index is None
        assert model.pose_errors(result.trajectory.q[-1], end)[0][0] < 1e-9
    else:
        assert 0.0 <= result.fraction < 1.0 and result.failed_index is not None
        assert result.message
    if result.trajectory is not None:
        assert_on_segment(model, result.trajectory, start, end)
        assert_well_formed(model, result.trajectory)


def wrist_singular_start(model):
    """Home with J5 at 0.01 deg: the wrist all but singular (J4 and J6 nearly aligned)."""
    q = model.home.copy()
    q[4] = math.radians(0.01)
    return q


def tool_move(pose, xyz_m=(0.0, 0.0, 0.0), rotvec_rad=(0.0, 0.0, 0.0)):
    """pose moved by xyz [m] and turned by rotvec [rad], both in the tool frame."""
    moved = pose.copy()
    moved[:3, 3] += pose[:3, :3] @ np.asarray(xyz_m)
    moved[:3, :3] = pose[:3, :3] @ Rotation.from_rotvec(rotvec_rad).as_matrix()
    return moved


def test_tiny_turn_at_the_wrist_singularity_is_planned_not_crashed(er50):
    # Reported: a 5e-5 rad turn about tool x at J5 = 0.01 deg sampled to 2 nodes, both at
    # rest, and built a 1e302 s time law ("Maximum allowed size exceeded").
    q_start = wrist_singular_start(er50)
    start = er50.fk(q_start)
    end = tool_move(start, rotvec_rad=(5e-5, 0.0, 0.0))
    result = plan_movel(er50, q_start, end, 0.1)
    assert result.status in (PlanStatus.OK, PlanStatus.SINGULAR, PlanStatus.SPEED_LIMITS)
    if result.trajectory is not None:
        assert result.trajectory.duration < 60.0
        assert_on_segment(er50, result.trajectory, start, end)
        assert_well_formed(er50, result.trajectory)
    if result.ok:
        assert er50.pose_errors(result.trajectory.q[-1], end)[0][0] < 1e-9


@pytest.mark.parametrize("xyz_mm, rotvec_deg", [
    ((0.1, 0.0, 0.0), (0, 0, 0)), ((0.0, 1.0, 0.0), (0, 0, 0)), ((0.0, 0.0, -0.5), (0, 0, 0)),
    ((0.0, 0.0, 0.0), (0.01, 0, 0)), ((0.0, 0.0, 0.0), (0, 0.05, 0)),
    ((0.0, 0.0, 0.0), (0, 0, 0.1)), ((0.2, 0.2, 0.0), (0.02, 0.02, 0)),
])
def test_jog_sized_lines_near_the_wrist_singularity(er50, xyz_mm, rotvec_deg):
    q_start = wrist_singular_start(er50)
    start = er50.fk(q_start)
    end = tool_move(start, np.array(xyz_mm) / 1000, np.deg2rad(rotvec_deg))
    result = plan_movel(er50, q_start, end, 0.25)
    assert result.status in (PlanStatus.OK, PlanStatus.SINGULAR, PlanStatus.SPEED_LIMITS,
                             PlanStatus.JOINT_JUMP, PlanStatus.BRANCH_FLIP), result.message
    assert result.message
    if result.trajectory is not None:
        assert result.trajectory.duration < 60.0
        assert_on_segment(er50, result.trajectory, start, end)
        assert_well_formed(er50, result.trajectory)


def test_law_from_grid_refuses_to_stand_still_inside_the_path():
    s = np.linspace(0.0, 1.0, 5)
    with pytest.raises(StandstillError, match="s = 0.500000"):
        law_from_grid(s, np.array([0.0, 1.0, 0.0, 1.0, 0.0]))
    with pytest.raises(StandstillError):
        law_from_grid(np.array([0.0, 1.0]), np.zeros(2))  # two resting nodes: no way across
    law = law_from_grid(s, np.array([0.0, 1.0, 1.0, 1.0, 0.0]))
    assert math.isfinite(law.duration) and law.duration > 0


def test_movel_on_the_leg_is_a_straight_foot_line(leg):
    start = leg.fk(leg.home)[:3, 3]
    end = start + np.array([0.08, 0.03, 0.05])
    result = plan_movel(leg, leg.home, end, 0.2)
    assert result.ok
    reached = fkine(leg, result.trajectory.q)[:, :3, 3]
    direction = (end - start) / np.linalg.norm(end - start)
    offset = reached - start
    assert np.max(np.linalg.norm(offset - np.outer(offset @ direction, direction), axis=1)) < 1e-5
    assert np.linalg.norm(reached[-1] - end) < 1e-9
    assert_well_formed(leg, result.trajectory)


def test_movel_on_a_puma_like_arm_from_a_robot_file(puma):
    q_start = puma.home
    start = puma.fk(q_start)
    end = start.copy()
    end[:3, 3] += [0.1, 0.0, -0.08]
    end[:3, :3] = end[:3, :3] @ Rotation.from_euler("z", 30, degrees=True).as_matrix()
    result = plan_movel(puma, q_start, end, 0.25)
    assert result.ok, result.message
    assert_on_segment(puma, result.trajectory, start, end)
    assert_well_formed(puma, result.trajectory)


@settings(derandomize=True, max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_movej_on_the_puma_like_arm_respects_its_wide_ranges(puma, seed):
    # J6 of this arm spans -266..266 deg (more than a turn): no wrap either way.
    model = puma
    rng = np.random.default_rng(seed)
    q_start, q_goal = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(2, model.n))
    result = plan_movej(model, q_start, q_goal)
    assert_well_formed(model, result.trajectory)
    fraction = (result.trajectory.q - q_start) / (q_goal - q_start)
    assert np.allclose(fraction, fraction[:, :1], atol=1e-9)


# ------------------------------------------------------------------ paths
def test_path_movej_then_linear_segments_stopping_at_each(er50):
    corner = pose_from_operator([1400, 0, 600], [180, 0, 180])
    waypoints = [SEAM_START, corner, SEAM_END]
    result = plan_path(er50, er50.home, waypoints, 0.1)
    assert result.ok
    trajectory = result.trajectory
    assert_well_formed(er50, trajectory)
    reached = er50.fk(trajectory.q)
    # Each waypoint is reached, at rest (a joint sample with zero velocity).
    for waypoint in waypoints:
        distance = np.linalg.norm(reached[:, :3, 3] - waypoint[:3, 3], axis=1)
        k = int(np.argmin(distance))
        assert distance[k] < 1e-9 and np.all(trajectory.qd[k] == 0)
    # After the joint move, the TCP stays on the two segments.
    first = int(np.argmin(np.linalg.norm(reached[:, :3, 3] - SEAM_START[:3, 3], axis=1)))
    second = int(np.argmin(np.linalg.norm(reached[:, :3, 3] - corner[:3, 3], axis=1)))
    head = Trajectory(trajectory.times[first:second + 1], trajectory.q[first:second + 1],
                      trajectory.qd[first:second + 1], trajectory.joint_names, 100.0,
                      trajectory.tcp[first:second + 1])
    tail = Trajectory(trajectory.times[second:], trajectory.q[second:], trajectory.qd[second:],
                      trajectory.joint_names, 100.0, trajectory.tcp[second:])
    assert_on_segment(er50, head, SEAM_START, corner)
    assert_on_segment(er50, tail, corner, SEAM_END)


def test_path_runs_in_the_nearest_configuration_that_carries_it(er50):
    waypoints = [SEAM_START, SEAM_END]
    result = plan_path(er50, er50.home, waypoints, 0.1)
    assert result.ok
    # Brute force: every in-limit solution at the first waypoint, planned on its own.
    first = er50.ik_all_detailed(SEAM_START, respect_limits=True)
    carrying = []
    for q in first.q:
        own = plan_path(er50, q, waypoints, 0.1)
        if own.ok and np.allclose(own.trajectory.q[0], q, atol=1e-12):
            carrying.append(q)
    assert carrying
    expected = min(carrying, key=lambda q: float(er50.joint_distance(q, er50.home)))
    reached = er50.fk(result.trajectory.q)[:, :3, 3]
    k = int(np.argmin(np.linalg.norm(reached - SEAM_START[:3, 3], axis=1)))
    assert np.allclose(result.trajectory.q[k], expected, atol=1e-9)


def test_path_that_no_configuration_carries_names_what_stops_each(er50):
    # Torch down with tool x forward: the wrist must turn J4 or J6 through +-180 deg.
    waypoints = [pose_from_operator([1400, -400, 600], [180, 0, 0]),
                 pose_from_operator([1400, 0, 600], [180, 10, 0]),
                 pose_from_operator([1400, 400, 600], [180, 0, 0])]
    result = plan_path(er50, er50.home, waypoints, 0.1)
    assert result.status is PlanStatus.JOINT_LIMITS
    assert result.failed_index == 2 and result.fraction == pytest.approx(0.5)
    assert "No configuration carries the whole path" in result.message
    assert "front / up / noflip stops before waypoint 3" in result.message
    assert "joint_6 reaches its limit of 180 deg" in result.message
    assert "front / up / flip stops before waypoint 2" in result.message
    assert_well_formed(er50, result.trajectory)


def test_path_has_no_blend_radius_parameter(er50):
    # Blending is not built (docs/interfaces: a stretch goal): the parameter is not offered.
    with pytest.raises(TypeError):
        plan_path(er50, er50.home, [SEAM_START, SEAM_END], 0.1, blend_radius_m=0.01)


def test_path_with_a_repeated_waypoint_stays_there_and_goes_on(er50):
    # Two identical waypoints in a row: the segment between them is one sample at rest.
    first = pose_from_operator([1400, 0, 600], [180, 0, 0])
    last = pose_from_operator([1400, 100, 600], [180, 0, 0])
    result = plan_path(er50, er50.home, [first, first, last], 0.1)
    assert result.ok, result.message
    assert np.allclose(er50.fk(result.trajectory.q[-1]), last, atol=1e-9)
    assert_well_formed(er50, result.trajectory)


def test_concatenate_runs_times_on_and_rejects_a_gap(er50):
    a = plan_movej(er50, er50.home, er50.home + 0.1).trajectory
    b = plan_movej(er50, er50.home + 0.1, er50.home).trajectory
    both = concatenate([a, b])
    assert len(both) == len(a) + len(b) - 1
    assert np.allclose(np.diff(both.times), 0.01)
    with pytest.raises(ControllerError, match="part 2 starts"):
        concatenate([a, a])


def test_concatenate_after_a_one_sample_part(er50):
    a = plan_movej(er50, er50.home, er50.home + 0.1).trajectory
    rest = plan_movej(er50, er50.home + 0.1, er50.home + 0.1).trajectory
    b = plan_movej(er50, er50.home + 0.1, er50.home).trajectory
    assert len(rest) == 1
    joined = concatenate([a, rest, b])
    assert len(joined) == len(a) + len(b) - 1
    assert np.array_equal(joined.q, concatenate([a, b]).q)
    with pytest.raises(ControllerError, match="part 3 starts"):
        concatenate([a, rest, a])


class SteppedIK:
    """A real model whose batch IK answers joint 1 + ``step`` [rad] beyond x = ``x_step`` [m].

    Everything else is the model's own; the step stands for an IK solution that
    is discontinuous along a line by less than the jump threshold, which no
    slowing down can smooth.
    """

    def __init__(self, model, x_step, step):
        self._model, self._x_step, self._step = model, x_step, step

    def __getattr__(self, name):
        return getattr(self._model, name)

    def ik_all_detailed(self, target, respect_limits=True, q_ref=None, branch=None):
        found = self._model.ik_all_detailed(target, respect_limits, q_ref, branch)
        target = np.asarray(target)
        if target.ndim != 2:  # one target: the start's own configuration
            return found
        q = found.q.copy()
        q[target[:, 0] > self._x_step, :, 0] += self._step
        return dataclasses.replace(found, q=q)


def mm_in(message) -> np.ndarray:
    """The first '(x, y, z) mm' of a message [mm]."""
    return np.array([float(v) for v in re.search(r"\(([^)]*)\) mm", message)[1].split(",")])


# A joint step of 0.015 rad within one period of 0.01 s is a sampled acceleration of
# 0.015 / 0.01^2 = 150 rad/s^2 = 143 % of the leg's 6000 deg/s^2, at every slowdown (the
# period stays), while its speed 1.5 rad/s and the step itself stay below the limit of
# 600 deg/s and the jump threshold (10 x 600 deg/s x 0.01 s = 60 deg).
STEP_RAD = 0.015


def test_movel_that_slowing_cannot_bring_within_the_limits_says_so(leg):
    start = leg.fk(leg.home)[:3, 3]
    stepped = SteppedIK(leg, start[0] + 0.05, STEP_RAD)
    expected = STEP_RAD / 0.01**2 / leg.max_accel[0]
    assert 1.1 < expected < 1.5 and STEP_RAD / 0.01 < leg.max_speed[0]
    result = plan_movel(stepped, leg.home, start + [0.1, 0.0, 0.0], 0.2)
    assert result.status is PlanStatus.SPEED_LIMITS
    assert result.trajectory is None and result.fraction == 0.0
    assert f"{expected * 100:.0f} % of its acceleration limit" in result.message
    assert np.allclose(mm_in(result.message), start * 1000 + [50.0, 0.0, 0.0], atol=1.0)


def test_path_that_slowing_cannot_bring_within_the_limits_says_so(leg):
    start = leg.fk(leg.home)[:3, 3]
    stepped = SteppedIK(leg, start[0] + 0.05, STEP_RAD)
    result = plan_path(stepped, leg.home, [start, start + [0.1, 0.0, 0.0]], 0.2)
    assert result.status is PlanStatus.SPEED_LIMITS
    assert result.failed_index == 1 and result.fraction == 0.0
    assert "stops before waypoint 2" in result.message
    assert "of its acceleration limit" in result.message


def test_timed_path_with_a_step_in_the_targets_is_speed_limits(leg):
    # The foot is asked to jump 5 mm at 0.5 s: playing the motion slower leaves that jump
    # within one period, so its sampled acceleration never shrinks.
    start = leg.fk(leg.home)[:3, 3]

    def target_at(times):
        return start + np.outer(times >= 0.5, [0.005, 0.0, 0.0])

    result = plan_timed_path(leg, leg.home, target_at, 1.0)
    assert result.status is PlanStatus.SPEED_LIMITS
    assert result.trajectory is None and result.fraction == 0.0
    assert result.message.startswith("At 0.50 s, at ")
    assert "of its acceleration limit" in result.message
    assert np.allclose(mm_in(result.message), start * 1000, atol=5.0 + 1e-6)


@pytest.mark.parametrize("jump_m", [0.01, 0.05])
def test_a_larger_step_gives_up_at_once_instead_of_multiplying_samples(leg, jump_m):
    # Each retiming round multiplies the samples by the excess; a round that does not
    # reduce the excess stops the retiming (before this, 10 mm exhausted the memory).
    start = leg.fk(leg.home)[:3, 3]

    def target_at(times):
        return start + np.outer(times >= 0.5, [jump_m, 0.0, 0.0])

    result = plan_timed_path(leg, leg.home, target_at, 1.0)
    assert result.status in (PlanStatus.SPEED_LIMITS, PlanStatus.JOINT_JUMP)
    assert result.trajectory is None


# ------------------------------------------------------------------ timed paths, INVALID
def line_at(start, end, duration_s):
    """target_at for a straight line start -> end (positions [m]) in duration_s, smooth s(t)."""
    def target_at(times):
        tau = np.clip(np.asarray(times) / duration_s, 0.0, 1.0)
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5  # rest to rest, zero acceleration at the ends
        return start + np.outer(s, end - start)
    return target_at


@pytest.mark.parametrize("duration_s", [0.0, -1.0, math.nan, math.inf, 1e9])
def test_timed_path_refuses_a_bad_duration(leg, duration_s):
    start = leg.fk(leg.home)[:3, 3]
    with pytest.raises(InputError, match="duration .* allowed 0 < duration <= 3600 s"):
        plan_timed_path(leg, leg.home, line_at(start, start, 1.0), duration_s)


def test_timed_path_stop_is_explained_like_movel(leg):
    start = leg.fk(leg.home)[:3, 3]
    far = start + np.array([5.0, 0.0, 0.0])  # 5 m forward: far outside a leg's reach
    result = plan_timed_path(leg, leg.home, line_at(start, far, 2.0), 2.0)
    assert result.status is PlanStatus.UNREACHABLE and result.trajectory is None
    assert re.match(r"The motion stops at \d+\.\d\d s: at \(.*\) mm the path leaves the "
                    r"workspace\.$", result.message), result.message
    assert 0.0 < result.fraction < 1.0 and result.failed_index == 0


def test_timed_path_names_the_singularity_it_crosses(er50):
    # The line of test_movel_stops_at_a_singularity_with_the_fraction, as a timed motion.
    q_start = np.deg2rad([157.0, 40.5, 174.3, -80.3, -78.1, 169.2])
    q_goal = np.deg2rad([154.2, 89.0, 148.8, -89.0, -31.2, 180.0])
    line = Line.between(er50.fk(q_start), er50.fk(q_goal))  # SLERP orientation, as MoveL's

    def target_at(times):
        tau = np.clip(np.asarray(times) / 4.0, 0.0, 1.0)
        return line.targets(10 * tau**3 - 15 * tau**4 + 6 * tau**5)

    result = plan_timed_path(er50, q_start, target_at, 4.0)
    assert result.status is PlanStatus.SINGULAR, result.message
    assert "shoulder singularity" in result.message


def test_invalid_start_joints_name_no_failed_waypoint_or_sample(er50, leg):
    q_bad = np.deg2rad([0, 0, 60, 0, 0, 0])  # J3 below 85 deg
    start = leg.fk(leg.home)[:3, 3]
    results = [plan_movej(er50, q_bad, er50.home), plan_movej(er50, er50.home, q_bad),
               plan_movel(er50, q_bad, SEAM_START, 0.1),
               plan_path(er50, q_bad, [SEAM_START, SEAM_END], 0.1),
               plan_timed_path(leg, leg.home + [10.0, 0, 0], line_at(start, start, 1.0), 1.0)]
    for result in results:
        assert result.status is PlanStatus.INVALID and result.failed_index is None


def test_check_joints_names_the_joint_that_is_nan(er50):
    q = er50.home.copy()
    q[2] = math.nan
    with pytest.raises(InputError, match="joint_3 is NaN"):
        plan_movej(er50, q, er50.home)


def test_path_fraction_counts_a_turn_on_the_spot(er50):
    # Three segments: a 100 mm line, a 90 deg turn about tool z without moving, then a
    # line that leaves the workspace. The turn takes time, so it has a share of the path.
    a = pose_from_operator([1400, 0, 600], [180, 0, 180])
    b = pose_from_operator([1400, 100, 600], [180, 0, 180])
    c = pose_from_operator([1400, 100, 600], [180, 0, 90])
    d = pose_from_operator([3400, 100, 600], [180, 0, 90])
    result = plan_path(er50, er50.home, [a, b, c, d], 0.1)
    assert result.status is PlanStatus.UNREACHABLE and result.failed_index == 3
    lines = [Line.between(p, q) for p, q in ((a, b), (b, c), (c, d))]
    weights = [nominal_duration(line, 0.1, None, 1.0) for line in lines]
    assert weights[1] > 0.9  # 90 deg at 90 deg/s, plus the ramps
    reached = er50.fk(result.trajectory.q[-1])[0, 3]
    share = (reached - c[0, 3]) / (d[0, 3] - c[0, 3])
    expected = (weights[0] + weights[1] + share * weights[2]) / sum(weights)
    assert result.fraction == pytest.approx(expected, abs=1e-6)
    assert result.fraction > (0.1 + share * 2.0) / 2.1  # more than the lengths alone say
