"""The PyBullet output: position control with joints read back, and collision refusal."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from outputs_helpers import VirtualClock, quintic_move

from errors import DataFileError
from kinematics.urdf_export import default_urdf_path
from outputs import OutputState, StreamStatus, make_output
from outputs.collision import CollisionChecker
from outputs.scene import SCENES_DIR, default_scene, load_scene, parse_scene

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
    assert sim.gui is False
    goal = er50.home + np.radians([30, 15, -20, 45, -30, 60])
    trajectory = quintic_move(er50, er50.home, goal, speed_fraction=0.3)
    result = stream_fast(sim, trajectory)
    assert result.status is StreamStatus.COMPLETED, result.message
    # Real dynamics under gravity: the joints lag, measurably but not by much.
    assert 1e-5 < result.max_tracking_error_rad < math.radians(2.0)
    assert "Max tracking error" in result.message
    assert sim.sim_time == pytest.approx(trajectory.duration, abs=1 / 240)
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
print(result.status.value, len(windows))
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
    status, windows = done.stdout.split()
    assert status == "completed" and int(windows) >= 1
