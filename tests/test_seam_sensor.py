"""The laser-line sensor (outputs/seam_sensor.py, outputs/pybullet/laser_line.py) against
grooves of known geometry built in PyBullet: the root's offsets derived by hand.

A V-groove along world x with its root on the x axis (z = 0), opening up; the TCP
at (x0, y_t, z_t) with the torch pointing down (z_tool = -Z), travelling along +X:
the sensor's line point is c = (x0 + L, y_t, z_t), its lateral axis X × (-Z) = +Y
and its "up" +Z, so the root (x0 + L, 0, 0) is -y_t across and -z_t up from c."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from errors import DataFileError
from outputs.pybullet import bullet
from outputs.pybullet.collision import create_obstacle
from outputs.pybullet.laser_line import LaserLine
from outputs.pybullet.seam_bodies import create_seam
from outputs.scene import parse_scene
from outputs.seam_sensor import (
    DelayLine,
    ReadingStatus,
    SensorConfig,
    parse_sensor,
    root_of_profile,
)
from units import transform_from_xyz_rpy

DOWN = np.diag([1.0, -1.0, -1.0])  # the torch's z along -Z, its x along +X


def tcp(x, y, z, roll=0.0):
    """The TCP at (x, y, z) [m], pointing down, turned by ``roll`` [rad] about the travel."""
    pose = transform_from_xyz_rpy([x, y, z], [roll, 0, 0])
    pose[:3, :3] = pose[:3, :3] @ DOWN
    return pose


@pytest.fixture
def world():
    client = bullet.connect()
    scene = parse_scene({"seams": [
        {"groove": "v_groove", "points_mm": [[0, 0, 0], [200, 0, 0]]},
        # a gap from 200 to 260 mm, then a bent seam: 5 mm off at x = 410 mm
        {"groove": "v_groove", "points_mm": [[260, 0, 0], [410, 5, 0], [560, 0, 0]]}],
        "obstacles": [{"shape": "box", "size_mm": [100, 100, 10], "xyz_mm": [650, 0, -5]}]},
        "t")
    for seam in scene.seams:
        create_seam(client, seam)
    create_obstacle(client, scene.obstacles[0], visual=False)  # a flat plate: no groove
    yield client, scene
    bullet.disconnect(client)


def test_the_root_of_a_v_profile_is_where_its_flanks_cross():
    across = np.linspace(-0.015, 0.015, 31)
    # root at y = 1.3 mm, 4 mm deep; flanks 1:1 up to the plates 5 mm above the root
    depth = 0.004 - np.minimum(np.abs(across - 0.0013), 0.005)
    lateral, below = root_of_profile(across, depth, 0.001)
    assert (lateral, below) == pytest.approx((0.0013, 0.004), abs=1e-12)
    assert root_of_profile(across, np.full(31, 0.002), 0.001) is None  # flat
    assert root_of_profile(across, np.where(across < 0, depth, np.nan), 0.001) is None


@pytest.mark.parametrize("y_mm, z_mm, roll_deg", [(0, 0, 0), (2, 1, 0), (-3.5, 2, 0),
                                                  (1, 0, 12)])
def test_offsets_of_a_straight_groove_are_the_hand_derived_ones(world, y_mm, z_mm, roll_deg):
    client, _ = world
    config = SensorConfig(lookahead=0.03)
    sensor = LaserLine(client, config)
    pose = tcp(0.1, y_mm / 1000, z_mm / 1000, math.radians(roll_deg))
    reading = sensor.measure(0.5, pose, [1, 0, 0])
    assert reading.status is ReadingStatus.FOUND, reading.message
    np.testing.assert_allclose(reading.root, [0.13, 0, 0], atol=1e-6)
    # the sensor's axes turn with the torch about X: lateral (0, cos r, sin r), up
    # -z_tool = (0, -sin r, cos r)
    r = math.radians(roll_deg)
    offset = np.array([0.0, -y_mm, -z_mm]) / 1000
    assert reading.lateral_m == pytest.approx(offset @ [0, math.cos(r), math.sin(r)], abs=1e-6)
    assert reading.height_m == pytest.approx(offset @ [0, -math.sin(r), math.cos(r)], abs=1e-6)
    assert reading.time_s == 0.5 and "found the seam" in reading.message


def test_a_fillet_between_a_plate_and_a_wall_is_found_at_its_corner():
    # opening towards (0, -1, 1): a wall rising along +Z at y = 0 and a plate along -Y at
    # z = 0, the corner on the x axis; the torch on the bisector (rolled 45 deg about X)
    client = bullet.connect()
    try:
        seam = parse_scene({"seams": [{"groove": "fillet", "points_mm": [[0, 0, 0],
                                                                         [200, 0, 0]],
                                       "opening_dir": [0, -1, 1]}]}, "t").seams[0]
        create_seam(client, seam)
        sensor = LaserLine(client, SensorConfig(lookahead=0.03))
        # the TCP 2 mm out along the bisector: the corner 2 mm farther than the line (height -2)
        out = 0.002 * np.array([0, -1, 1]) / math.sqrt(2)
        reading = sensor.measure(0, tcp(0.1, *out[1:], math.radians(45)), [1, 0, 0])
        assert reading.found, reading.message
        np.testing.assert_allclose(reading.root, [0.13, 0, 0], atol=1e-6)
        assert (reading.lateral_m, reading.height_m) == pytest.approx((0, -0.002), abs=1e-6)
    finally:
        bullet.disconnect(client)


def test_a_bent_seam_is_seen_where_it_is_ahead(world):
    client, scene = world
    sensor = LaserLine(client, SensorConfig(lookahead=0.03))
    for x_mm in (280, 330, 360, 430, 500):
        reading = sensor.measure(0.0, tcp(x_mm / 1000, 0.0, 0.02), [1, 0, 0])
        seen = x_mm + 30
        y_true = 5.0 * (1 - abs(seen - 410) / 150)
        assert reading.found, reading.message
        # the mesh's quads between a square section and the mitre are twisted a little:
        # the flanks are not quite planar, within 0.03 mm of the polyline's groove
        np.testing.assert_allclose(reading.root * 1000, [seen, y_true, 0], atol=0.03)
        assert reading.lateral_m * 1000 == pytest.approx(y_true, abs=0.03)


def test_a_torch_moving_along_its_axis_has_no_line_ahead(world):
    client, _ = world
    reading = LaserLine(client, SensorConfig()).measure(0.5, tcp(0.1, 0, 0.01), [0, 0, -1])
    assert reading.status is ReadingStatus.LOST and "along its own axis" in reading.message


@pytest.mark.parametrize("x_mm, why", [(200, "rays hit"), (640, "no groove")])
def test_no_seam_ahead_is_lost_with_the_reason(world, x_mm, why):
    client, _ = world
    reading = LaserLine(client, SensorConfig()).measure(1.25, tcp(x_mm / 1000, 0, 0.02),
                                                         [1, 0, 0])
    assert reading.status is ReadingStatus.LOST and reading.root is None
    assert why in reading.message and "t = 1.250 s" in reading.message


def test_noise_is_gaussian_seeded_and_averaged_by_the_fit(world):
    client, _ = world
    config = SensorConfig(noise=1e-4, seed=7)

    def laterals():
        sensor = LaserLine(client, config)
        return np.array([sensor.measure(0, tcp(0.1, 0, 0.01), [1, 0, 0]).lateral_m
                         for _ in range(200)])

    first = laterals()
    np.testing.assert_array_equal(first, laterals())  # the same seed, the same readings
    # 0.1 mm on each of ~10 flank rays a side: the crossing's spread is well under it
    assert 5e-6 < first.std() < 1e-4 and abs(first.mean()) < 2e-5


def test_readings_come_out_of_the_delay_line_after_the_latency(world):
    client, _ = world
    sensor = LaserLine(client, SensorConfig())
    line = DelayLine(0.03)
    for k in range(5):
        line.push(k * 0.01, sensor.measure(k * 0.01, tcp(0.1, 0, 0.01), [1, 0, 0]))
    assert line.ready(0.029) == []
    assert [r.time_s for r in line.ready(0.05)] == [0.0, 0.01, 0.02]
    assert [r.time_s for r in line.ready(1.0)] == [0.03, 0.04]


def test_a_sensor_in_operator_units_and_its_bad_keys():
    def error(key, problem):
        return DataFileError(f"cell file c: key 'sensors.{key}' {problem}")

    config = parse_sensor("laser", {"lookahead_mm": 40, "noise_mm": 0.1, "latency_ms": 30,
                                    "rays": 21, "seed": 3}, error)
    assert (config.lookahead, config.noise, config.latency, config.rays, config.seed) == \
        pytest.approx((0.04, 1e-4, 0.03, 21, 3))
    for raw, key in [({"zoom": 1}, "laser.zoom"), ({"rays": 3}, "laser.rays"),
                     ({"lookahead_mm": 0}, "laser.lookahead_mm"),
                     ({"noise_mm": -1}, "laser.noise_mm")]:
        with pytest.raises(DataFileError, match=re.escape(f"'sensors.{key}'")):
            parse_sensor("laser", raw, error)
