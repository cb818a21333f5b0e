"""Curved seams in scene files (outputs/seams.py): parsed in SI, refused with the key, and
built in PyBullet as a groove whose surface rays hit where the cross-section says.

Hand-derived profiles: a groove of opening angle a and depth d has its flanks at
height |y| / tan(a/2) above the root for |y| <= d tan(a/2) (y across the seam), then
(a V-groove) the plates' top at height d out to ``width_mm`` further."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from errors import DataFileError
from outputs.pybullet import bullet
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.seam_bodies import create_seam
from outputs.pybullet.urdf_source import urdf_for
from outputs.scene import parse_scene
from robot_model import load_robot


def seam_scene(**seam):
    return parse_scene({"seams": [{"groove": "v_groove", **seam}]}, "test")


@pytest.fixture
def client():
    client = bullet.connect()
    yield client
    bullet.disconnect(client)


def heights_across(client, x_m, ys_m, top_m=0.1):
    """The surface's height [m] under a vertical ray at each (x, y); NaN where none hits."""
    hits = pybullet.rayTestBatch([[x_m, y, top_m] for y in ys_m],
                                 [[x_m, y, -top_m] for y in ys_m], physicsClientId=client)
    return np.array([h[3][2] if h[0] >= 0 else math.nan for h in hits])


def test_a_seam_is_parsed_in_si_with_its_defaults():
    scene = seam_scene(name="s", points_mm=[[1000, 0, 500], [1150, 5, 500], [1300, 0, 500]])
    (seam,) = scene.seams
    assert seam.name == "s" and seam.groove.value == "v_groove"
    np.testing.assert_allclose(seam.points[1], [1.15, 0.005, 0.5])
    assert seam.opening == pytest.approx(math.pi / 2)
    assert (seam.depth, seam.width) == pytest.approx((0.005, 0.020))
    np.testing.assert_allclose(seam.opening_dir, [0, 0, 1])
    assert seam.length == pytest.approx(2 * math.hypot(0.150, 0.005))
    assert parse_scene({}, "t").seams == ()


@pytest.mark.parametrize("seam, key", [
    ({"points_mm": [[0, 0, 0], [1, 0, 0]], "colour": 1}, "seams[0].colour"),
    ({"groove": "u_groove", "points_mm": [[0, 0, 0], [1, 0, 0]]}, "seams[0].groove"),
    ({"points_mm": [[0, 0, 0]]}, "seams[0].points_mm"),
    ({"points_mm": [[0, 0, 0], [0, 0, 0]]}, "seams[0].points_mm"),
    ({"points_mm": [[0, 0, 0], [1, 0, "x"]]}, "seams[0].points_mm[1][2]"),
    ({"points_mm": [[0, 0, 0], [1, 0, 0]], "opening_deg": 180}, "seams[0].opening_deg"),
    ({"points_mm": [[0, 0, 0], [1, 0, 0]], "depth_mm": 0}, "seams[0].depth_mm"),
    ({"points_mm": [[0, 0, 0], [0, 0, 1]]}, "seams[0].opening_dir"),
    ({"groove": "fillet", "points_mm": [[0, 0, 0], [1, 0, 0]], "width_mm": 3},
     "seams[0].width_mm"),
])
def test_a_bad_seam_is_refused_naming_its_key(seam, key):
    with pytest.raises(DataFileError, match=re.escape(f"key '{key}'")):
        parse_scene({"seams": [{"groove": "v_groove", **seam}]}, "test")


@pytest.mark.parametrize("groove, opening_deg", [("v_groove", 90), ("v_groove", 60),
                                                 ("fillet", 90)])
def test_rays_hit_the_groove_where_its_cross_section_is(client, groove, opening_deg):
    seam = {"groove": groove, "points_mm": [[0, 0, 0], [300, 0, 0]], "depth_mm": 5,
            "opening_deg": opening_deg}
    create_seam(client, parse_scene({"seams": [seam]}, "t").seams[0])
    half = 0.005 * math.tan(math.radians(opening_deg) / 2)
    ys = np.linspace(-0.024, 0.024, 25)
    expected = np.where(np.abs(ys) <= half, np.abs(ys) / math.tan(math.radians(opening_deg) / 2),
                        0.005)
    width = 0.0 if groove == "fillet" else 0.020  # a fillet has only its flanks
    expected[np.abs(ys) > half + width + 1e-9] = math.nan
    np.testing.assert_allclose(heights_across(client, 0.1, ys), expected, atol=1e-6)


def test_a_bent_seam_has_its_root_where_the_polyline_is(client):
    scene = seam_scene(points_mm=[[0, 0, 0], [150, 5, 0], [300, 0, 0]])
    create_seam(client, scene.seams[0])
    for x_mm in (30, 75, 140, 210, 270):  # away from the mitre at 150 mm
        y_root = 5e-3 * (1 - abs(x_mm - 150) / 150)
        ys = y_root + np.array([-0.002, 0.0, 0.002])
        # 2 mm along y is 2 cos(t) mm across a segment turned by t = atan(5/150); the quads
        # between a square section and a mitre are not quite planar: within 5 um
        slope = math.cos(math.atan(5 / 150))
        np.testing.assert_allclose(heights_across(client, x_mm / 1000, ys),
                                   [0.002 * slope, 0, 0.002 * slope], atol=5e-6)
        foot, along = scene.seams[0].root_nearest([x_mm / 1000, y_root, 0.003])
        np.testing.assert_allclose(foot, [x_mm / 1000, y_root, 0], atol=1e-12)


def test_the_robot_is_never_in_contact_with_a_seam(client):
    model = load_robot("er50", toolbox=False)
    robot = bullet.load_robot_body(client, urdf_for(model).path, model.joint_names)
    bullet.set_joints(robot, model.home)
    tcp = model.fk(model.home)[:3, 3] * 1000
    # a groove deep and wide enough to swallow the wrist: two of them, one filtered
    seam = seam_scene(points_mm=[(tcp - [300, 0, 0]).tolist(), (tcp + [300, 0, 0]).tolist()],
                      depth_mm=400, width_mm=300).seams[0]
    filtered, unfiltered = create_seam(client, seam, robot), create_seam(client, seam)
    pybullet.performCollisionDetection(physicsClientId=client)
    assert pybullet.getContactPoints(robot.body, unfiltered, physicsClientId=client)
    assert not pybullet.getContactPoints(robot.body, filtered, physicsClientId=client)
