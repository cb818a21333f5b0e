"""Scene files for touch sensing: a part's true pose (``actual``) and ``weldable``."""

from __future__ import annotations

import re

import numpy as np
import pytest

from errors import DataFileError
from outputs import make_output
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.collision import CollisionChecker
from outputs.scene import parse_scene

PLATE = {"name": "plate", "shape": "box", "size_mm": [300, 200, 10], "xyz_mm": [1400, 0, 505],
         "actual": {"xyz_mm": [1403, -4, 507], "rpy_deg": [0, 0, 2]}, "weldable": True}


def test_actual_and_weldable_are_read_in_si():
    plate, = parse_scene({"obstacles": [PLATE]}, "t").obstacles
    assert plate.weldable
    np.testing.assert_allclose(plate.pose[:3, 3], [1.4, 0, 0.505])
    # By hand: Rz(2 deg) at (1.403, -0.004, 0.507) m.
    c, s = np.cos(np.radians(2)), np.sin(np.radians(2))
    np.testing.assert_allclose(plate.true_pose[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]],
                               atol=1e-15)
    np.testing.assert_allclose(plate.true_pose[:3, 3], [1.403, -0.004, 0.507], atol=1e-15)
    plain, = parse_scene({"obstacles": [{**PLATE, "actual": None, "weldable": False}]},
                         "t").obstacles
    assert plain.actual is None and not plain.weldable and plain.true_pose is plain.pose


@pytest.mark.parametrize("change, key", [
    ({"weldable": "yes"}, "obstacles[0].weldable"),
    ({"actual": [1, 2, 3]}, "obstacles[0].actual"),
    ({"actual": {"xyz": [1, 2, 3]}}, "obstacles[0].actual.xyz"),
    ({"actual": {"xyz_mm": [1, 2]}}, "obstacles[0].actual.xyz_mm"),
    ({"actual": {"rpy_deg": [0, 0, "x"]}}, "obstacles[0].actual.rpy_deg[2]"),
])
def test_bad_actual_or_weldable_names_the_key(change, key):
    with pytest.raises(DataFileError, match=re.escape(f"scene file t: key '{key}'")):
        parse_scene({"obstacles": [{**PLATE, **change}]}, "t")


def test_the_sim_builds_the_true_pose_and_the_checker_the_nominal(er50, tmp_path):
    scene = parse_scene({"obstacles": [PLATE]}, "t")
    sim = make_output("sim", er50, scene=scene)
    try:
        sim.open()
        body = sim._bodies["plate"]
        position, orientation = pybullet.getBasePositionAndOrientation(
            body, physicsClientId=sim._robot.client)
        np.testing.assert_allclose(position, [1.403, -0.004, 0.507], atol=1e-7)
        yaw = pybullet.getEulerFromQuaternion(orientation)[2]
        assert yaw == pytest.approx(np.radians(2), abs=1e-7)
        with CollisionChecker(er50, sim.urdf_path, scene) as checker:
            body = checker._obstacles[-1][0]
            position, _ = pybullet.getBasePositionAndOrientation(
                body, physicsClientId=checker.client)
        np.testing.assert_allclose(position, [1.4, 0, 0.505], atol=1e-7)
    finally:
        sim.close()


SEAM = {"groove": "fillet", "points_mm": [[1300, 0, 500], [1500, 0, 500]]}
POST = {"name": "post", "shape": "sphere", "radius_mm": 50, "xyz_mm": [0, 1500, 500]}
UNNAMED = {k: v for k, v in POST.items() if k != "name"}  # named obstacle_<its number>


@pytest.mark.parametrize("raw, key, problem", [
    ({"obstacles": [PLATE, {**POST, "name": "plate"}]}, "obstacles[1].name",
     "is 'plate', the name of obstacles[0] too; allowed a name of its own for each obstacle"),
    ({"obstacles": [{**POST, "name": "obstacle_2"}, UNNAMED]},
     "obstacles[1].name", "is 'obstacle_2', the name of obstacles[0] too"),
    ({"obstacles": [{**POST, "name": 7}]}, "obstacles[0].name", "must be a name (a string)"),
    ({"obstacles": [{**POST, "name": ""}]}, "obstacles[0].name", "must be a name"),
    ({"seams": [{**SEAM, "name": "s"}, {**SEAM, "name": "s"}]}, "seams[1].name",
     "is 's', the name of seams[0] too; allowed a name of its own for each seam"),
    ({"seams": [{**SEAM, "name": [1, 2]}]}, "seams[0].name", "must be a name (a string)"),
])
def test_names_are_strings_and_each_once(raw, key, problem):
    """Parts and seams are keyed by name (the sim's bodies, a shift's corrected part, the
    wire's contact): a name twice, or one that is not a string, is one line naming the key."""
    with pytest.raises(DataFileError, match=re.escape(f"scene file t: key '{key}' {problem}")):
        parse_scene(raw, "t")
    scene = parse_scene({"obstacles": [PLATE, POST], "seams": [SEAM, SEAM]}, "t")
    assert [o.name for o in scene.obstacles] == ["plate", "post"]
    assert [s.name for s in scene.seams] == ["seam_1", "seam_2"]
