"""Hand guiding in T1 in real PyBullet: a simulated hand pushes, the flange sensor reads it,
the admittance law moves the arm through the gate.

Expected values come from the law's own dynamics, derived by hand: a push F
settles at v = (|F| - deadband) / D unless capped at 250 mm/s; released, the
speed decays with tau = M / D, so the TCP comes to rest within v0 tau.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run_main
from hypothesis import given, seed, settings
from hypothesis import strategies as st

from errors import InputError
from motion.admittance import Admittance, AdmittanceParams
from motion.speed_cap import T1_JOINT_SHARE, T1_TCP_SPEED_M_S, OperatingMode
from outputs import make_output
from outputs.hand_guiding import MAX_HAND_FORCE_N, PERIOD_S, GuideStatus, guide
from outputs.pybullet.collision import CollisionChecker
from outputs.scene import Obstacle, Scene, Shape, default_scene

PARAMS = AdmittanceParams()
TAU_S = PARAMS.mass_kg / PARAMS.damping_n_s_m


@pytest.fixture
def sim(er50):
    output = make_output("sim", er50, check_collisions=False)
    yield output
    output.close()


def measured_speeds(sim, er50):
    """An on_sample that records the TCP of the joints the simulation measured, with the
    physics' time. Its 240 Hz steps fall 2 or 3 to a 10 ms sample, each sample's last
    step held at the sample's target, so the measured speed is read over 50 ms (12 steps,
    where the pattern repeats)."""
    tcp = []

    def on_sample(_sample):
        tcp.append([sim.sim_time, *er50.fk(sim.measured_q())[:3, 3]])
    return tcp, on_sample


def held_accelerations(q):
    """|second difference| / dt^2 per sample and joint, the last sample held twice (as a
    drive holding the last sample sees it: tests/test_controlled_stop.py)."""
    q = np.vstack([q, q[-1:], q[-1:]])
    return np.abs(np.diff(q, 2, axis=0)) / PERIOD_S ** 2


def second_differences_within_limits(er50, q) -> bool:
    step2 = np.abs(np.diff(q, n=2, axis=0))
    return bool(np.all(step2 <= er50.max_accel * PERIOD_S**2 * (1 + 1e-9) + 1e-12))


@pytest.mark.parametrize(("force_n", "steady_m_s"), [
    ([0.0, 60.0, 0.0], (60.0 - PARAMS.deadband_n) / PARAMS.damping_n_s_m),  # 137.5 mm/s
    ([-150.0, 0.0, 40.0], T1_TCP_SPEED_M_S),  # (155 - 5) / 400 = 375 mm/s: capped
])
def test_a_push_moves_the_tcp_its_way_bounded_and_it_stops_on_release(sim, er50, force_n,
                                                                       steady_m_s):
    sim.open()
    tcp, on_sample = measured_speeds(sim, er50)
    result = guide(sim, er50, OperatingMode.T1, lambda t: force_n, 0.6, on_sample=on_sample)
    assert result.status is GuideStatus.AT_REST, result.message
    pushed = [s for s in result.samples if s.pushed]
    moved = pushed[-1].tcp_m - er50.fk(er50.home)[:3, 3]
    direction = np.array(force_n) / np.linalg.norm(force_n)
    assert moved @ direction / np.linalg.norm(moved) > 0.999  # the force's way
    # Steady after 10 tau: the law's speed, never above the cap (commanded or measured).
    assert pushed[-1].speed_m_s == pytest.approx(steady_m_s, rel=0.01)
    assert result.max_speed_m_s <= T1_TCP_SPEED_M_S * (1 + 1e-9)
    steps = np.diff(np.array(tcp)[::5], axis=0)
    measured = np.linalg.norm(steps[:, 1:], axis=1) / steps[:, 0]
    assert measured.max() <= T1_TCP_SPEED_M_S * 1.02  # the sim's lag: 2 %
    # The sensor read the hand within its deadband's worth.
    assert np.linalg.norm(pushed[-1].force_n - force_n) < 1.0
    # Released: the speed falls without a jump, within the joints' limits, to rest
    # within the exponential's v0 tau (plus one period of the hand's last push).
    after = [s.speed_m_s for s in result.samples if not s.pushed]
    assert all(b <= a + 1e-9 for a, b in zip(after, after[1:], strict=False))
    assert result.stop_distance_m <= steady_m_s * (TAU_S + PERIOD_S) * 1.05
    assert result.stop_distance_m > 0.5 * steady_m_s * TAU_S  # decelerated, not cut off
    q = np.array([er50.home, *(s.q for s in result.samples)])
    assert second_differences_within_limits(er50, q)
    assert np.abs(sim.measured_q() - result.samples[-1].q).max() < math.radians(0.01)


def test_a_push_out_of_a_joint_range_stops_at_the_range(sim, er50):
    upper = er50.limits[0, 1]
    start = er50.home.copy()
    start[0] = upper - math.radians(8)  # 8 deg before joint_1's end
    sim.open(start_q=start)
    tcp = er50.fk(start)[:3, 3]
    tangent = np.cross([0.0, 0.0, 1.0], tcp)  # turning joint_1 positive
    force = 150.0 * tangent / np.linalg.norm(tangent)
    result = guide(sim, er50, OperatingMode.T1, lambda t: force, 1.5)
    assert result.status is GuideStatus.AT_RANGE, result.message
    assert "joint_1's range" in result.message
    final = result.samples[-1].q
    assert upper - 1e-6 <= final[0] <= upper  # at the range (within 0.0001 deg), not beyond
    assert np.all(final >= er50.limits[:, 0]) and np.all(final <= er50.limits[:, 1])
    q = np.array([start, *(s.q for s in result.samples)])
    assert np.all(q[:, 0] <= upper)
    assert second_differences_within_limits(er50, q)  # braked, not hit


@pytest.mark.parametrize("mode", [OperatingMode.AUTO, OperatingMode.T2])
def test_guiding_is_refused_outside_t1_before_anything_moves(sim, er50, mode):
    sim.open()
    with pytest.raises(InputError, match="T1 only"):
        guide(sim, er50, mode, lambda t: [50.0, 0.0, 0.0], 0.5)
    assert np.array_equal(sim.status().last_q, er50.home)


def test_the_law_refuses_bad_parameters(er50):
    with pytest.raises(InputError, match="mass_kg"):
        AdmittanceParams(mass_kg=0.0)
    with pytest.raises(InputError, match="T1's"):
        AdmittanceParams(max_speed_m_s=0.3)
    with pytest.raises(InputError, match="T1 only"):
        Admittance(er50, er50.home, OperatingMode.AUTO, PERIOD_S)


def test_the_guide_command_prints_the_poses_and_comes_to_rest():
    run = run_main("guide", "--force-n", 0, 80, 0, "--seconds", 0.3, "--json")
    assert run.code == 0, run.err
    summary = json.loads(run.out)
    assert summary["status"] == "at_rest"
    poses = summary["poses"]
    assert [p["t_s"] for p in poses[:3]] == [0.1, 0.2, 0.3]
    # Pushed along +y at home: y grows, x and z stay (J1 turns; the chord drifts < 1 mm).
    ys = [p["xyz_mm"][1] for p in poses]
    assert all(b >= a for a, b in zip(ys, ys[1:], strict=False)) and ys[-1] > 40
    start = np.array(poses[0]["xyz_mm"])
    assert np.abs(np.array(poses[-1]["xyz_mm"])[[0, 2]] - start[[0, 2]]).max() < 1.0
    assert summary["max_speed_mm_s"] <= 250.0
    assert summary["travel_mm"] == pytest.approx(ys[-1] - 0.0, abs=1.0)


@pytest.mark.parametrize(("argv", "fragments"), [
    (["--mode", "auto"], ("T1 only", "--mode t1")),
    (["--robot", "leg"], ("arm",)),
    (["--seconds", "0"], ("0 < seconds",)),
    (["--every-ms", "1"], ("--every-ms",)),
    (["--start-joints", "0", "0"], ("--start-joints",)),
    (["--force-n", "1", "2"], ("--force-n",)),
    (["--offset-mm", "1"], ("--offset-mm",)),
    (["--force-n", "1e30", "0", "0"], ("--force-n", "500 N")),
    (["--force-n", "400", "0", "-301"], ("--force-n", "500.6 N", "500 N")),
    (["--offset-mm", "1e12", "0", "0"], ("--offset-mm", "1000 mm")),
    (["--offset-mm", "0", "600", "-801"], ("--offset-mm", "1000 mm")),
    (["--seconds", "601"], ("--seconds", "600")),
])
def test_the_guide_command_refuses_in_one_line(argv, fragments):
    base = {"--force-n": ["0", "80", "0"], "--seconds": ["0.3"]}
    for flag, values in base.items():
        if flag not in argv:
            argv = [*argv, flag, *values]
    run_main("guide", *argv).assert_refused(*fragments)


@seed(23)
@settings(max_examples=15, deadline=None, database=None)  # the same draws on every machine
@given(fractions=st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6),
       pushes=st.lists(st.tuples(st.floats(-300, 300), st.floats(-300, 300),
                                 st.floats(-300, 300), st.integers(1, 40)),
                       min_size=1, max_size=4))
def test_the_law_keeps_every_limit_under_any_push(er50, fractions, pushes):
    """Random starts inside the ranges, random pushes (up to 520 N, each held 10..400 ms,
    then released): every sample inside the ranges, each joint within T1's share of its
    speed and its acceleration limit, the TCP within 250 mm/s, the orientation held."""
    low, high = er50.limits[:, 0], er50.limits[:, 1]
    q0 = low + np.array(fractions) * (high - low)
    law = Admittance(er50, q0, OperatingMode.T1, PERIOD_S)
    forces = [np.array(f[:3]) for f in pushes for _ in range(f[3])] + [np.zeros(3)] * 30
    q = np.array([q0, q0, *(law.step(f).q for f in forces)])
    assert np.all(q >= low) and np.all(q <= high)
    speed = np.abs(np.diff(q, axis=0)) / PERIOD_S
    assert np.all(speed <= T1_JOINT_SHARE * er50.max_speed * (1 + 1e-9) + 1e-12)
    assert second_differences_within_limits(er50, q)
    poses = er50.fk(q)
    chords = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) / PERIOD_S
    assert chords.max() <= T1_TCP_SPEED_M_S * (1 + 1e-9)
    turned = np.einsum("ij,kij->k", poses[0, :3, :3], poses[:, :3, :3])  # trace(R0^T R)
    assert np.degrees(np.arccos(np.clip((turned - 1) / 2, -1, 1))).max() < 0.5


def test_the_guide_command_saves_where_the_arm_rests_as_a_pose(tmp_path, er50):
    poses = tmp_path / "poses.json"
    argv = ["guide", "--force-n", 0, 0, -60, "--seconds", 0.2, "--json", "--save", "taught",
            "--poses-file", poses]
    run = run_main(*argv)
    assert run.code == 0, run.err
    summary = json.loads(run.out)
    assert summary["saved_pose"] == "taught"
    stored = json.loads(poses.read_text())["robots"][er50.name]["taught"]
    np.testing.assert_allclose(stored["joints_deg"], summary["final_joints_deg"], atol=1e-4)
    # Taken: refused before anything moves; --overwrite replaces it.
    run_main(*argv).assert_refused("already exists", "--overwrite")
    assert run_main(*argv, "--overwrite").code == 0
    run_main("guide", "--force-n", 0, 0, -60, "--seconds", 0.2,
             "--overwrite").assert_refused("go with --save")


def grown(scene: Scene, by_m: float) -> Scene:
    """The scene with the floor raised and every box grown by ``by_m`` on each face."""
    floor = None if scene.floor_z is None else scene.floor_z + by_m
    boxes = tuple(Obstacle(o.name, o.shape, o.pose, o.size + 2 * by_m) for o in scene.obstacles)
    return Scene(floor, boxes, f"{scene.source}, grown by {by_m * 1000:g} mm")


def a_box_beside_home(er50) -> Scene:
    """A 100 mm thick wall 250 mm along +y from the TCP at home."""
    pose = np.eye(4)
    pose[:3, 3] = er50.fk(er50.home)[:3, 3] + [0.0, 0.30, 0.0]
    wall = Obstacle("wall", Shape.BOX, pose, np.array([0.6, 0.1, 0.8]))
    return Scene(default_scene(er50).floor_z, (wall,), "test: a wall beside home")


@pytest.mark.parametrize(("where", "force_n", "seconds"), [
    ("floor", [0.0, 0.0, -300.0], 4.5),  # 900 mm down from home at 250 mm/s
    ("wall", [0.0, 300.0, 0.0], 1.5),
])
def test_a_push_into_an_obstacle_brakes_to_rest_before_it(er50, where, force_n, seconds):
    """Before, the push ran at 250 mm/s into the floor until the gate refused a sample
    and held: 250 mm/s to 0 in one sample. Now it brakes within the joints' limits and
    rests 5 to 10 mm before the contact, and the release finds it there."""
    scene = default_scene(er50) if where == "floor" else a_box_beside_home(er50)
    sim = make_output("sim", er50, scene=scene)
    try:
        sim.open()
        result = guide(sim, er50, OperatingMode.T1, lambda t: force_n, seconds)
    finally:
        sim.close()
    assert result.status is GuideStatus.AT_OBSTACLE, result.message
    assert "braked to rest before" in result.message and result.ok
    assert result.max_speed_m_s > 0.24  # it came at the cap
    q = np.array([er50.home, er50.home, *(s.q for s in result.samples)])
    assert np.all(held_accelerations(q) <= er50.max_accel * (1 + 1e-9))
    # Never within 4 mm of the obstacle (a checker of its own on the scene grown by 4 mm),
    # and at rest within 15 mm of it (not stopped short).
    with CollisionChecker(er50, sim.urdf_path, grown(scene, 0.004)) as near:
        assert near.first_collision(np.arange(len(q)) * PERIOD_S, q) is None
    with CollisionChecker(er50, sim.urdf_path, grown(scene, 0.015)) as close:
        assert close.contacts_at(q[-1])


def test_a_hand_harder_than_allowed_ends_in_a_controlled_stop(sim, er50):
    """A push that turns into a shove of 600 N while the arm runs at 250 mm/s: refused, the
    arm decelerated along its motion within every joint's max_decel, not held at once."""
    sim.open()
    result = guide(sim, er50, OperatingMode.T1,
                   lambda t: [0.0, 200.0, 0.0] if t < 0.5 else [0.0, 600.0, 0.0], 1.0)
    assert result.status is GuideStatus.REFUSED and not result.ok
    assert f"more than the {MAX_HAND_FORCE_N:g} N" in result.message
    stopping = [s for s in result.samples if s.stopping]
    assert result.controlled_stop is not None
    # joint_1 at 8.5 deg/s: held at once, 850 deg/s^2 against its 340; stopped, 3 samples
    assert len(stopping) == result.controlled_stop.samples >= 2
    assert "decelerated" in result.message
    q = np.array([er50.home, er50.home, *(s.q for s in result.samples)])
    running = np.abs(q[-len(stopping) - 1] - q[-len(stopping) - 2]) / PERIOD_S ** 2
    assert np.any(running > er50.max_decel)  # holding at the refusal would break a limit
    assert np.all(held_accelerations(q) <= er50.max_decel * (1 + 1e-9))
    assert np.abs(sim.measured_q() - q[-1]).max() < math.radians(0.05)


def test_joints_that_do_not_follow_fault_with_a_controlled_stop(sim, er50):
    """500 N a metre beside the TCP twists the wrist with 500 N m, beyond joint_4's and
    joint_6's drives (394 and 56.5 N m): the measured joints leave the samples."""
    sim.open()
    result = guide(sim, er50, OperatingMode.T1, lambda t: [500.0, 0.0, 0.0], 0.5,
                   offset_m=(0.0, 1.0, 0.0))
    assert result.status is GuideStatus.FAULT and not result.ok, result.message
    assert "a drive cannot hold" in result.message
    assert result.controlled_stop is not None
    q = np.array([er50.home, er50.home, *(s.q for s in result.samples)])
    assert np.all(held_accelerations(q) <= er50.max_decel * (1 + 1e-9))


def test_guide_refuses_a_hand_off_the_tool(sim, er50):
    sim.open()
    with pytest.raises(InputError, match="1000 mm"):
        guide(sim, er50, OperatingMode.T1, lambda t: [50.0, 0.0, 0.0], 0.5,
              offset_m=(0.0, 0.0, 1.5))
    assert np.array_equal(sim.status().last_q, er50.home)
