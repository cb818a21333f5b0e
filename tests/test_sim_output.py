"""The PyBullet output: position control with joints read back, and collision refusal."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from outputs_helpers import VirtualClock, quintic_move, tool0_pose
from ros_fixtures import require, ros_missing

from errors import DataFileError
from kinematics.urdf_export import default_urdf_path
from outputs import GateReason, OutputError, OutputState, SafetyError, StreamStatus, make_output
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.collision import CHECK_STEP_M, CollisionChecker
from outputs.scene import SCENES_DIR, default_floor_z, default_scene, load_scene, parse_scene

WELD_CELL = SCENES_DIR / "weld_cell.yaml"


def stream_fast(output, trajectory):
    """Stream on a virtual clock: the physics steps the same, the test does not wait."""
    clock = VirtualClock()
    return output.stream(trajectory, clock=clock, sleep=clock.sleep)


@pytest.fixture
def sim(er50):
    output = make_output("sim", er50)  # default scene: the floor at z = 0
    yield output
    output.close()


def test_direct_mode_by_default_and_tracking_error_is_reported(sim, er50):
    sim.open()
    connection = pybullet.getConnectionInfo(sim._robot.client)
    assert connection["isConnected"] and connection["connectionMethod"] == pybullet.DIRECT
    goal = er50.home + np.radians([30, 15, -20, 45, -30, 60])
    trajectory = quintic_move(er50, er50.home, goal, speed_fraction=0.3)
    result = stream_fast(sim, trajectory)
    assert result.status is StreamStatus.COMPLETED, result.message
    # Real dynamics under gravity: the joints lag, measurably but not by much.
    assert 1e-5 < result.max_tracking_error_rad < math.radians(2.0)
    assert "Max tracking error" in result.message
    # Placed at t = 0 on open; the trajectory's first sample one period later.
    assert sim.sim_time == pytest.approx(trajectory.duration + 1 / trajectory.rate_hz,
                                         abs=1 / 240)
    measured = sim.measured_q()
    assert not np.array_equal(measured, goal)  # read back from the physics, not echoed
    assert np.abs(measured - goal).max() < math.radians(0.5)
    status = sim.status()
    assert status.state is OutputState.READY and status.tracking_error_rad is not None


def test_the_sim_holds_position_after_a_stream(sim, er50):
    goal = er50.home + 0.2
    assert stream_fast(sim, quintic_move(er50, er50.home, goal)).ok
    for _ in range(120):  # half a second more at the held target, gravity on
        sim.send(sim.gate.last_time + 1 / 240, goal)
    assert np.abs(sim.measured_q() - goal).max() < math.radians(0.05)


@pytest.mark.parametrize("robot", ["er50", "leg"])
def test_home_is_collision_free(robot, request):
    model = request.getfixturevalue(robot)
    scene = load_scene(WELD_CELL) if robot == "er50" else default_scene(model)
    with CollisionChecker(model, default_urdf_path(model.spec), scene) as checker:
        assert checker.contacts_at(model.home) == []


def test_the_weld_cell_table_is_in_the_way(er50):
    output = make_output("sim", er50, scene=WELD_CELL)
    try:
        result = stream_fast(output, quintic_move(er50, er50.home, er50.home + 0.2))
    finally:
        output.close()
    assert result.status is StreamStatus.REJECTED and "touches welding_table" in result.message


def test_the_none_output_refuses_a_collision_when_given_a_scene(er50):
    output = make_output("none", er50, scene=WELD_CELL)
    clock = VirtualClock()
    result = output.stream(quintic_move(er50, er50.home, er50.home + 0.2), clock=clock,
                           sleep=clock.sleep)
    output.close()
    assert result.status is StreamStatus.REJECTED and "touches welding_table" in result.message


def test_a_trajectory_into_the_floor_is_refused_with_sample_and_links(sim, er50):
    # J2 forward and the forearm folded down: the wrist goes through the floor.
    goal = np.radians([0, 60, 120, 0, 90, 0])
    trajectory = quintic_move(er50, er50.home, goal, speed_fraction=0.5)
    result = stream_fast(sim, trajectory)
    assert result.status is StreamStatus.REJECTED
    assert "touches floor" in result.message and "Nothing was sent" in result.message
    assert result.samples_sent == 0


def test_the_first_colliding_sample_is_reported(er50, tmp_path):
    trajectory = quintic_move(er50, er50.home, er50.home + np.radians([40, 0, 0, 0, 0, 0]))
    k = len(trajectory) * 2 // 3
    tcp = er50.fk(trajectory.q[k])[:3, 3] * 1000
    scene_file = tmp_path / "ball.yaml"
    scene_file.write_text("floor_z_mm: 0\nobstacles:\n  - {name: ball, shape: sphere, "
                          f"radius_mm: 30, xyz_mm: [{tcp[0]}, {tcp[1]}, {tcp[2]}]}}\n")
    with CollisionChecker(er50, default_urdf_path(er50.spec), load_scene(scene_file)) as checker:
        found = checker.first_collision(trajectory.times, trajectory.q)
        assert found is not None and found.link_b == "ball" and found.sample_index <= k
        assert found.link_a in ("link_5", "link_6")
        assert checker.contacts_at(trajectory.q[found.sample_index])
        assert not checker.contacts_at(trajectory.q[found.sample_index - 1])
    output = make_output("sim", er50, scene=scene_file)
    try:
        result = stream_fast(output, trajectory)
    finally:
        output.close()
    assert result.status is StreamStatus.REJECTED
    assert f"sample {found.sample_index} " in result.message and "touches ball" in result.message


class RecordingNone:
    """A ``none`` output with a scene that records what it delivers."""

    def __new__(cls, model, scene):
        output = make_output("none", model, scene=scene)
        output.delivered = []
        deliver = output._deliver

        def recorded(time_s, q, first):
            output.delivered.append(np.array(q))
            deliver(time_s, q, first)

        output._deliver = recorded
        return output


def test_a_check_ahead_starts_at_once_and_stops_before_the_colliding_sample(er50, tmp_path):
    """A jog's collision check runs ahead of its stream: the virtual clock lets the stream
    run as fast as it can, so the check has to hold it; nothing unchecked is ever sent."""
    from outputs.collision_ahead import CHUNK_SAMPLES, first_checked

    trajectory = quintic_move(er50, er50.home, er50.home + np.radians([40, 0, 0, 0, 0, 0]),
                              speed_fraction=0.2)
    k = len(trajectory) * 2 // 3
    assert k > first_checked(trajectory.times, trajectory.rate_hz) + 2 * CHUNK_SAMPLES
    tcp = er50.fk(trajectory.q[k])[:3, 3] * 1000
    scene_file = tmp_path / "ball.yaml"
    scene_file.write_text("floor_z_mm: 0\nobstacles:\n  - {name: ball, shape: sphere, "
                          f"radius_mm: 30, xyz_mm: [{tcp[0]}, {tcp[1]}, {tcp[2]}]}}\n")
    with CollisionChecker(er50, default_urdf_path(er50.spec), load_scene(scene_file)) as checker:
        found = checker.first_collision(trajectory.times, trajectory.q)
        output = RecordingNone(er50, scene_file)
        clock = VirtualClock()
        result = output.stream(trajectory, clock=clock, sleep=clock.sleep, check_ahead=True)
        output.close()
        assert result.status is StreamStatus.REJECTED
        assert f"sample {found.sample_index} " in result.message and "touches ball" in \
            result.message
        assert len(output.delivered) == found.sample_index  # up to the colliding sample
        np.testing.assert_array_equal(output.delivered, trajectory.q[:found.sample_index])
        # Checked before it starts, by default: nothing is sent.
        output = RecordingNone(er50, scene_file)
        result = output.stream(trajectory, clock=clock, sleep=clock.sleep)
        output.close()
        assert result.status is StreamStatus.REJECTED and output.delivered == []
        # A free trajectory streams whole with the check ahead.
        free = quintic_move(er50, er50.home, er50.home + np.radians([-40, 0, 0, 0, 0, 0]),
                            speed_fraction=0.2)
        output = RecordingNone(er50, scene_file)
        assert output.stream(free, clock=clock, sleep=clock.sleep, check_ahead=True).ok
        output.close()
        assert len(output.delivered) == len(free)


def test_self_collision_is_found_and_adjacent_links_are_not(er50):
    with CollisionChecker(er50, default_urdf_path(er50.spec), default_scene(er50)) as checker:
        # Parents and children touch at every joint by construction: never reported.
        names = checker.robot.link_names
        pairs = {(names[a], names[b]) for a, b in checker._self_pairs}
        assert ("link_2", "link_3") not in pairs and ("link_1", "link_2") not in pairs
        # Shoulder forward, forearm folded back into the pedestal.
        contacts = checker.contacts_at(np.radians([0, 70, 240, 0, 0, 0]))
    assert any({"base_link", "link_3"} == {a, b} for a, b, _ in contacts)


def test_a_leg_has_no_floor_by_default_and_streams(leg):
    output = make_output("sim", leg)
    try:
        result = stream_fast(output, quintic_move(leg, leg.home, leg.home * 0.5))
    finally:
        output.close()
    assert result.ok, result.message


def test_the_sim_starts_where_it_is_placed_and_measured(er50):
    there = er50.home + np.radians([25, 10, -15, 30, -20, 45])
    output = make_output("sim", er50)
    try:
        output.open(start_q=there)
        assert np.abs(output.measured_q() - there).max() < 1e-9  # read back from PyBullet
        assert np.array_equal(output.status().last_q, output.measured_q())
        from_home = stream_fast(output, quintic_move(er50, er50.home, there))
        assert from_home.status is StreamStatus.REJECTED and from_home.samples_sent == 0
        assert "the robot is at (25.000, -50.000" in from_home.message
        assert stream_fast(output, quintic_move(er50, there, er50.home)).ok
    finally:
        output.close()


def test_a_colliding_send_step_is_refused(er50, tmp_path):
    q_next = er50.home.copy()
    q_next[0] += math.radians(1.5)  # one 10 ms step of J1 at 150 deg/s
    tcp = er50.fk(q_next)[:3, 3] * 1000
    scene_file = tmp_path / "ball.yaml"
    scene_file.write_text("obstacles:\n  - {name: ball, shape: sphere, radius_mm: 30, "
                          f"xyz_mm: [{tcp[0]}, {tcp[1]}, {tcp[2]}]}}\n")
    output = make_output("sim", er50, scene=scene_file)
    try:
        output.open()
        with pytest.raises(SafetyError) as caught:
            output.send(output.gate.last_time + 0.01, q_next)
        assert caught.value.reason is GateReason.COLLISION and "touches ball" in str(caught.value)
        assert np.abs(output.measured_q() - er50.home).max() < 1e-9  # nothing was delivered
        assert output.status().state is OutputState.STOPPED
    finally:
        output.close()


def test_a_lost_physics_client_fails_the_stream_and_the_next_command_reopens(sim, er50):
    trajectory = quintic_move(er50, er50.home, er50.home + 0.2)

    def lose_physics(k, t, q):
        if k == 5:
            pybullet.disconnect(sim._robot.client)  # as when PyBullet's window is closed

    clock = VirtualClock()
    result = sim.stream(trajectory, on_sample=lose_physics, clock=clock, sleep=clock.sleep)
    assert result.status is StreamStatus.FAILED and "PyBullet failed" in result.message
    assert result.samples_sent == 6 and sim.status().state is OutputState.FAULT
    onwards = quintic_move(er50, result.last_q, er50.home)
    retry = stream_fast(sim, onwards)
    assert retry.ok, retry.message
    assert np.abs(sim.measured_q() - er50.home).max() < math.radians(0.5)


def test_a_stale_default_urdf_is_replaced_by_a_fresh_one(er50, tmp_path):
    from robot_model import load_robot

    text = (default_urdf_path(er50.spec).parent.parent / "config" / "robots" /
            "er50.yaml").read_text()
    long_tool = tmp_path / "er50.yaml"  # same stem as the committed urdf/er50.urdf
    long_tool.write_text(text.replace("tool: {xyz_m: [0, 0, 0]", "tool: {xyz_m: [0, 0, 0.3]"))
    model = load_robot(long_tool)
    output = make_output("sim", model)
    try:
        assert output.urdf_path != default_urdf_path(model.spec)
        output.open()
        assert "does not match er50.yaml" in output.status().message
        q = model.home + 0.1
        assert np.abs(tool0_pose(model, output.urdf_path, q)[:3, 3] -
                      model.fk(q)[:3, 3]).max() < 1e-6
    finally:
        output.close()
    wrong = make_output("sim", model, urdf=default_urdf_path(er50.spec))  # the 0 mm tool's
    result = stream_fast(wrong, quintic_move(model, model.home, model.home + 0.1))
    wrong.close()
    assert result.status is StreamStatus.FAILED and "does not describe" in result.message
    with pytest.raises(OutputError, match="300.000 mm"):
        wrong.open()


def test_probes_are_spaced_by_how_far_the_robot_moves(er50):
    with CollisionChecker(er50, default_urdf_path(er50.spec), default_scene(er50)) as checker:
        goal = er50.home + np.radians([10, 0, 0, 0, 0, 0])
        probes = checker.probes(er50.home, goal)
        # The old rule (0.5 deg per joint) made 20 probes: the TCP moved ~20 mm between them.
        assert len(probes) > 60
        points = np.vstack([er50.fk(er50.home)[None, :3, 3], er50.fk(probes)[:, :3, 3]])
        assert np.linalg.norm(np.diff(points, axis=0), axis=1).max() <= CHECK_STEP_M
        assert np.array_equal(probes[-1], goal)


def test_a_scene_file_without_a_floor_key_uses_the_robots_default(leg, er50, tmp_path):
    scene_file = tmp_path / "leg_scene.yaml"
    scene_file.write_text("obstacles: []\n")
    assert load_scene(scene_file, leg).floor_z is None and default_floor_z(leg) is None
    assert load_scene(scene_file, er50).floor_z == 0.0
    output = make_output("sim", leg, scene=scene_file)
    try:
        assert stream_fast(output, quintic_move(leg, leg.home, leg.home * 0.5)).ok
    finally:
        output.close()


def test_package_urls_resolve_for_the_sim_too(er50, tmp_path, monkeypatch):
    require(ros_missing())  # rospkg comes with ROS 1 (fails rather than skips in CI)
    package = tmp_path / "er50_description"
    (package / "urdf").mkdir(parents=True)
    (package / "package.xml").write_text(
        '<?xml version="1.0"?><package format="2"><name>er50_description</name>'
        "<version>0.1.0</version><description>test</description>"
        '<maintainer email="a@b.c">a</maintainer><license>MIT</license></package>')
    (package / "urdf" / "er50.urdf").write_text(default_urdf_path(er50.spec).read_text())
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path))
    output = make_output("sim", er50, urdf="package://er50_description/urdf/er50.urdf")
    try:
        assert output.urdf_path == package / "urdf" / "er50.urdf"
        assert stream_fast(output, quintic_move(er50, er50.home, er50.home + 0.1)).ok
    finally:
        output.close()


@pytest.mark.parametrize("raw, key", [
    ({"obstacles": [{"shape": "cone", "xyz_mm": [0, 0, 0]}]}, "obstacles[0].shape"),
    ({"obstacles": [{"shape": "box", "xyz_mm": [0, 0, 0], "size_mm": [1, 2]}]},
     "obstacles[0].size_mm"),
    ({"obstacles": [{"shape": "sphere", "xyz_mm": [0, 0, 0], "radius_mm": -5}]},
     "obstacles[0].radius_mm"),
    ({"floor_z_mm": "low"}, "floor_z_mm"),
    ({"walls": []}, "walls"),
])
def test_bad_scene_files_name_the_key(raw, key):
    with pytest.raises(DataFileError, match=f"key '{key.replace('[', '.').replace(']', '.')}"):
        parse_scene(raw, "scene.yaml")


def test_scene_units_are_mm_and_degrees():
    scene = parse_scene({"floor_z_mm": -250, "obstacles": [
        {"name": "t", "shape": "box", "size_mm": [1000, 500, 200], "xyz_mm": [1500, 0, 100],
         "rpy_deg": [0, 0, 90]}]}, "s.yaml")
    assert scene.floor_z == pytest.approx(-0.25)
    box = scene.obstacles[0]
    assert np.allclose(box.size, [1.0, 0.5, 0.2]) and np.allclose(box.pose[:3, 3], [1.5, 0, 0.1])
    assert np.allclose(box.pose[:3, 0], [0, 1, 0])


GUI_SCRIPT = """
import subprocess, sys
import numpy as np
from outputs import make_output
from outputs_helpers import quintic_move
from robot_model import load_robot
model = load_robot("er50")
output = make_output("sim", model, gui=True)
output.open()
windows = subprocess.run(["xdotool", "search", "--name", "Bullet"], capture_output=True,
                         text=True).stdout.split()
result = output.stream(quintic_move(model, model.home, model.home + 0.1))
output.close()
print("RESULT", result.status.value, len(windows))
"""


@pytest.mark.display
def test_gui_mode_opens_pybullets_window(xvfb_display):
    import subprocess
    import sys
    from pathlib import Path

    tests = Path(__file__).resolve().parent
    env = {**xvfb_display.env(), "PYTHONPATH": f"{tests.parent}{os.pathsep}{tests}"}
    done = subprocess.run([sys.executable, "-c", GUI_SCRIPT], cwd=tests.parent, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    # PyBullet's GUI mode prints its own lines (from its threads) to stdout: take ours.
    result = [line.split() for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    assert result, done.stdout[-2000:]
    _, status, windows = result[-1]
    assert status == "completed" and int(windows) >= 1
