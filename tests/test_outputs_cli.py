"""``replay --output sim|ros`` end to end: real processes, as an operator runs them."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from outputs_helpers import quintic_move
from ros_fixtures import Recorder, free_port

from cli.output_options import execute
from errors import InputError

PROJECT = Path(__file__).resolve().parent.parent
WELD_SEAM = PROJECT / "config" / "paths" / "er50_weld_seam.csv"
# 250 mm/s keeps the replay near 5 s of real time.
REPLAY = [sys.executable, "main.py", "replay", str(WELD_SEAM), "--robot", "er50",
          "--speed", "250", "--json"]


def run(args, env=None, timeout=120):
    done = subprocess.run(args, cwd=PROJECT, capture_output=True, text=True, timeout=timeout,
                          env=env)
    return done, (json.loads(done.stdout) if done.stdout.strip().startswith("{") else None)


def test_replay_on_the_sim_reports_tracking_error():
    # pace fast: the tracking error is the physics' at each sample's time, at any pace
    done, summary = run([*REPLAY, "--output", "sim", "--sim-pace", "fast", "--scene",
                         "weld_cell"])
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # PyBullet's own chatter does not reach the operator
    execution = summary["execution"]
    assert execution["status"] == "completed" and execution["samples_sent"] == summary["samples"]
    assert 0 < execution["max_tracking_error_deg"] < 2.0


def cli_args(output, **options):
    return argparse.Namespace(**{"output": output, "scene": None, "sim_gui": False,
                                 "ros_topic": None, "urdf": None, "mode": "auto", **options})


def test_ctrl_c_is_the_operators_stop(er50):
    """execute() maps SIGINT to output.stop(): the stream ends holding, no traceback."""
    trajectory = quintic_move(er50, er50.home, er50.home + 0.5, speed_fraction=0.2)

    def press_ctrl_c(k, t, q):
        if k == 10:  # while streaming, whatever the machine's speed
            os.kill(os.getpid(), signal.SIGINT)

    # Python's own handler, as in a terminal: a runner started from a background shell
    # inherits SIGINT ignored (and Python then installs no handler), which must not decide this.
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        summary = execute(cli_args("sim"), er50, trajectory, on_sample=press_ctrl_c)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert summary["status"] == "stopped" and "holding" in summary["message"]
    assert 10 < summary["samples_sent"] <= 12  # the handler runs within a sample or two


def test_the_output_starts_where_the_trajectory_was_planned_from(er50):
    there = er50.home + np.radians([20, 10, -10, 30, 10, 30])
    trajectory = quintic_move(er50, there, er50.home)
    summary = execute(cli_args("sim", sim_pace="fast"), er50, trajectory)  # not about time
    assert summary["status"] == "completed", summary["message"]
    assert summary["samples_sent"] == len(trajectory)


@pytest.mark.parametrize("output, option, flag", [
    ("ros", {"sim_gui": True}, "--sim-gui applies to --output sim, not --output ros"),
    ("sim", {"ros_topic": "/x"}, "--ros-topic applies to --output ros, not --output sim"),
    ("none", {"scene": "weld_cell"},
     "--scene applies to --output sim, ros or ros2, not --output none"),
    ("none", {"urdf": "urdf/er50.urdf"}, "--urdf applies to --output sim, ros or ros2"),
    ("sim", {"ros2_controller": "arm"}, "--ros2-controller applies to --output ros2, not "
     "--output sim"),
    ("ros2", {"ros2_topic": "/x"}, "--ros2-topic applies to --ros2-mode state"),
    ("ros2", {"ros2_mode": "state", "ros2_controller": "arm"},
     "--ros2-controller applies to --ros2-mode controller"),
])
def test_an_option_for_another_output_is_an_error(er50, output, option, flag):
    with pytest.raises(InputError, match=flag):
        execute(cli_args(output, **option), er50, quintic_move(er50, er50.home, er50.home + 0.1))


def test_an_option_for_another_output_exits_2_on_the_command_line(tmp_path):
    done, _ = run([sys.executable, "main.py", "replay", str(short_seam(tmp_path)), "--speed",
                   "250", "--output", "ros", "--sim-gui"])
    assert done.returncode == 2
    assert done.stderr.strip() == "error: --sim-gui applies to --output sim, not --output ros"


def short_seam(directory) -> Path:
    """Two waypoints of the weld seam, 200 mm apart: a replay of about a second."""
    path = directory / "short_seam.csv"
    path.write_text("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n"
                    "1400, -100, 600, 180, 0, 180\n1400, 100, 600, 180, 0, 180\n")
    return path


@pytest.mark.ros
def test_replay_on_ros_reaches_a_subscriber(ros_master, tmp_path):
    recording = Recorder(ros_master, tmp_path / "js.jsonl", "joint_states", "/joint_states")
    replay = [sys.executable, "main.py", "replay", str(short_seam(tmp_path)), "--speed", "250",
              "--json", "--output", "ros"]
    try:
        done, summary = run(replay, env=ros_master.env)
        messages = recording.wait_for(summary["samples"] if summary else 1)
    finally:
        recording.stop()
    assert done.returncode == 0, done.stderr
    assert summary["execution"]["status"] == "completed", summary["execution"]["message"]
    # The output connects to the subscribers the master knows before its first sample.
    assert len(messages) == summary["samples"]
    assert [m["seq"] for m in messages] == sorted(m["seq"] for m in messages)


def test_replay_on_ros_without_a_master_says_so_quickly(tmp_path):
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    started = time.monotonic()
    done, summary = run([sys.executable, "main.py", "replay", str(short_seam(tmp_path)),
                         "--speed", "250", "--json", "--output", "ros"], env=env)
    execution = summary["execution"]
    assert execution["status"] == "failed" and "no ROS master answers" in execution["message"]
    assert execution["samples_sent"] == 0
    assert time.monotonic() - started < 30  # planning included; the master check itself < 2 s


def test_output_none_checks_the_trajectory_with_the_safety_gate(er50):
    from trajectory_planner import Trajectory

    args = cli_args("none")
    good = quintic_move(er50, er50.home, er50.home + 0.1)
    summary = execute(args, er50, good)
    assert summary["executed"] is False and summary["status"] == "checked"
    jumped = good.q.copy()
    jumped[len(jumped) // 2:, 0] += 0.3  # a 0.3 rad step of joint_1 in one sample
    bad = Trajectory(good.times, jumped, good.qd, good.joint_names, good.rate_hz)
    summary = execute(args, er50, bad)
    assert summary["executed"] is False and summary["status"] == "rejected"
    assert "joint_1" in summary["message"]
