"""The seam sensor in recordings: each laser reading as sensor_msgs/PointCloud2 on
/laser/points (its hits in the sensor's frame ``laser``) and its root's offset as
geometry_msgs/Vector3Stamped on /seam/offset, from a tracked run on the real sim over
tests/seam_runs.py's bent seam; read back with readers we did not write and compared with
the run's ``SeamCorrection.readings``, one profile against the groove's known geometry."""

from __future__ import annotations

import math

import numpy as np
from recording_reader import read_mcap_ros2, read_rosbags, rosbags_types, stamp_ns
from seam_runs import START_MM, tracked_run

from recording import schemas
from recording.recorder import Recorder


def _cloud(message) -> np.ndarray:
    """x, y, z float32 of a PointCloud2, by its own fields' offsets."""
    offsets = {f.name: f.offset for f in message.fields}
    assert {f.datatype for f in message.fields} == {7} and message.height == 1  # FLOAT32
    raw = np.frombuffer(bytes(message.data), dtype=np.uint8).reshape(message.width,
                                                                     message.point_step)
    return np.column_stack([raw[:, offsets[a]:offsets[a] + 4].copy().view("<f4")[:, 0]
                            for a in "xyz"]).astype(float)


def _groove_depth_mm(reading, across_mm) -> np.ndarray:
    """By hand from the scene: the torch straight down moving along +y, so the sensor's
    lateral axis is (0, 1, 0) x (0, 0, -1) = -x; the rays hit the 90-degree V-groove, 5 mm
    deep, whose root runs from START_MM bent +5 mm in x over the first 75 mm in y, at
    ``height = min(|u|, 5)`` above the root for a point ``u`` off the root line (square to
    it: x offset times 75 / hypot(75, 5)); the profile's depth is along the rays (down)
    from the nominal line point, at the root's height: ``-height``."""
    c_mm = reading.line_point * 1000
    root_x = START_MM[0] + 5.0 * (c_mm[1] - START_MM[1]) / 75.0
    x = c_mm[0] - np.asarray(across_mm)
    u = np.abs(x - root_x) * 75.0 / math.hypot(75.0, 5.0)
    return -np.minimum(u, 5.0) + (c_mm[2] - START_MM[2])


def test_each_laser_reading_and_its_offset_are_recorded_as_the_tracker_read_them(
        tmp_path, er50):
    path = tmp_path / "seam.mcap"
    recorder = Recorder(path, er50.spec, output="sim")
    run = tracked_run(er50, speed_mm_s=30.0, noise_mm=0.0, latency_ms=0.0, length_mm=30.0,
                      observer=recorder)
    recorder.close("completed")
    readings = run.correction.readings
    assert run.result.ok and len(readings) > 50
    assert all(r.found for r in readings)
    types = rosbags_types(path)
    assert types["/laser/points"] == schemas.POINT_CLOUD2
    assert types["/seam/offset"] == schemas.VECTOR3_STAMPED
    for topics in (read_rosbags(path), read_mcap_ros2(path)):
        clouds, offsets = topics["/laser/points"], topics["/seam/offset"]
        assert len(clouds) == len(offsets) == len(readings)
        for (log_ns, cloud), (_, offset), reading in zip(clouds, offsets, readings):
            assert cloud.header.frame_id == offset.header.frame_id == "laser"
            assert stamp_ns(cloud.header.stamp) == stamp_ns(offset.header.stamp) == log_ns
            hit = ~np.isnan(reading.profile_m[:, 1])
            points = _cloud(cloud)
            np.testing.assert_allclose(points[:, 1:], reading.profile_m[hit], atol=1e-6)
            assert not points[:, 0].any()
            v = offset.vector
            np.testing.assert_allclose([v.x, v.y, v.z],
                                       [0.0, reading.lateral_m, -reading.height_m], atol=1e-12)
        stamps = [t for t, _ in clouds]
        assert np.all(np.diff(stamps) > 0)
    # one profile, the first, against the groove's geometry by hand (noise 0)
    first = _cloud(read_mcap_ros2(path)["/laser/points"][0][1]) * 1000
    assert len(first) == 41  # every ray hit the groove or the plates' tops
    np.testing.assert_allclose(first[:, 2], _groove_depth_mm(readings[0], first[:, 1]),
                               atol=0.02)
    assert first[:, 2].max() - first[:, 2].min() > 4.0  # the whole V across the fan


def test_a_lost_reading_is_recorded_as_a_nan_offset(tmp_path, er50):
    from outputs.seam_sensor import SensorConfig, reading_from_ranges, sensor_frame

    config = SensorConfig(rays=9)
    frame = sensor_frame(np.diag([1.0, -1.0, -1.0, 1.0]), [1.0, 0.0, 0.0], config)
    reading = reading_from_ranges(config, frame, 0.5, np.full(9, np.nan))
    assert not reading.found
    path = tmp_path / "lost.mcap"
    recorder = Recorder(path, er50.spec, output="sim")
    recorder.on_seam(reading, 1_700_000_000_000_000_000)
    recorder.close("completed")
    (_, cloud), = read_rosbags(path)["/laser/points"]
    (_, offset), = read_rosbags(path)["/seam/offset"]
    assert cloud.width == 0 and len(cloud.data) == 0
    assert all(math.isnan(a) for a in (offset.vector.x, offset.vector.y, offset.vector.z))
