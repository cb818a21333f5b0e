"""``--record`` on the ros2 output: the stand-in controller's /joint_states go into the file.

A real ROS 2 graph as in tests/test_ros2_output.py: the stand-in
joint_trajectory_controller in its own process, on this session's domain.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from recording_reader import read_rosbags, stamp_ns
from test_outputs_cli import PROJECT, short_seam

pytestmark = pytest.mark.ros2


def test_replay_on_ros2_records_the_reported_joint_states(er50, controller, tmp_path):
    path = tmp_path / "ros2.mcap"
    done = subprocess.run([sys.executable, "main.py", "replay", str(short_seam(tmp_path)),
                           "--speed", "250", "--json", "--output", "ros2", "--record",
                           str(path)], cwd=PROJECT, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["recording"]["status"] == "complete"
    topics = read_rosbags(path)
    commands = topics["/joint_commands"]
    (_, plan), = topics["/planned_trajectory"]
    assert len(commands) == len(plan.points) == summary["execution"]["samples_sent"]
    q = np.array([m.position for _, m in commands])
    assert np.abs(q - np.array([p.positions for p in plan.points])).max() <= 1e-9
    readings = topics["/joint_states"]  # the stand-in's reports at 100 Hz during the stream
    assert len(readings) > len(commands) // 4
    reported = np.array([m.position for _, m in readings])
    # The reports follow the commanded path: each one on it (the stand-in interpolates between
    # the samples: within half a sample's step of one), a delivery's time behind the pacing at
    # most (the controller starts the trajectory when it arrives; on a loaded machine that is
    # tens of ms after the first command was logged, so a reading is compared with the path,
    # not with the same instant).
    gaps = np.abs(reported[:, None, :] - q[None, :, :]).max(axis=2)
    nearest = gaps.argmin(axis=1)
    off = gaps[np.arange(len(reported)), nearest]
    half_step = np.abs(np.diff(q, axis=0)).max() / 2  # between two samples, at most this far
    assert np.degrees(off.max() - half_step) < 0.05
    command_t = np.array([t for t, _ in commands])[nearest]
    lag_s = (np.array([t for t, _ in readings]) - command_t) * 1e-9
    assert lag_s.max() < 0.5
    assert np.all(np.diff([t for t, _ in readings]) >= 0)
    # Logged when they arrived, after the controller stamped them (the header keeps its stamp).
    assert all(t > stamp_ns(m.header.stamp) for t, m in readings)
