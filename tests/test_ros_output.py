"""The ROS output against real ROS 1 processes: master, subscriber, robot_state_publisher.

Nothing is mocked: the fixtures start a rosmaster on a free loopback port,
the recorder is a subscriber in another process writing every message it
receives, and TF comes from robot_state_publisher started by our launch file.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from outputs_helpers import quintic_move, with_joints
from ros_fixtures import DisplayLaunch, Recorder, display_missing, free_port, require
from scipy.spatial.transform import Rotation

from errors import InputError
from outputs import OutputError, OutputState, SafetyError, StreamStatus, make_output
from ros_interface import urdf_joint_names

PROJECT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def ros_output(er50, ros_master):
    output = make_output("ros", er50, master_uri=ros_master.uri)
    output.open(start_q=er50.home)
    yield output
    output.close()


@pytest.fixture
def recorder(ros_master, tmp_path):
    recording = Recorder(ros_master, tmp_path / "joint_states.jsonl", "joint_states",
                         "/joint_states")
    yield recording
    recording.stop()


def held(output, model):
    """Where the output holds the robot now (every new command starts there)."""
    last = output.status().last_q
    return model.home if last is None else last


def slow_move_from_home(output, model):
    """Back home first, then a 1.9 s collision-free move from there (time to freeze the node)."""
    start = held(output, model)
    if not np.array_equal(start, model.home):
        assert output.stream(quintic_move(model, start, model.home)).ok
    goal = model.home + np.array([0.6, 0.3, -0.3, 0.6, 0.3, 0.6])
    return quintic_move(model, model.home, goal, speed_fraction=0.2)


def connected(output, recording):
    assert output.wait_for_subscribers(1), "the recorder never connected"
    return recording


def assert_all_safe(model, messages):
    """An independent check of what reached the subscriber: finite, in limits, no jump."""
    q = np.array([m["position"] for m in messages]).reshape(-1, model.n)
    assert np.isfinite(q).all()
    assert (q >= model.limits[:, 0] - 1e-9).all() and (q <= model.limits[:, 1] + 1e-9).all()
    if len(q) > 1:
        assert (np.abs(np.diff(q, axis=0)) <= model.max_speed * 0.01 * 1.05 + 1e-9).all()


def test_every_sample_reaches_a_real_subscriber_in_order(er50, ros_output, recorder):
    connected(ros_output, recorder)
    start = held(ros_output, er50)
    trajectory = quintic_move(er50, start, start + np.radians([10, 5, -5, 20, 10, 30]))
    result = ros_output.stream(trajectory)
    assert result.status is StreamStatus.COMPLETED, result.message
    messages = recorder.wait_for(len(trajectory))
    assert len(messages) == len(trajectory)
    assert [m["names"] for m in messages] == [list(urdf_joint_names(ros_output.urdf_path))] * len(
        messages)
    assert np.array_equal([m["position"] for m in messages], trajectory.q)  # exact doubles
    seqs = [m["seq"] for m in messages]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    stamps = np.array([m["stamp"] for m in messages])
    assert (np.diff(stamps) > 0).all()
    assert stamps[-1] - stamps[0] == pytest.approx(trajectory.duration, abs=0.05)  # real time
    assert abs(stamps[-1] - time.time()) < 5  # wall-clock header stamps


@pytest.mark.parametrize("kind", ["jump", "nan", "out_of_limits"])
def test_a_corrupted_trajectory_sends_nothing_unsafe(er50, ros_output, recorder, kind):
    connected(ros_output, recorder)
    start = held(ros_output, er50)
    trajectory = quintic_move(er50, start, start + 0.1, speed_fraction=0.5)
    q = trajectory.q.copy()
    k = len(q) // 2
    if kind == "jump":
        q[k:, 0] += math.radians(8)
    elif kind == "nan":
        q[k, 4] = np.nan
    else:
        q[k:, 2] = math.radians(251)
    bad = with_joints(trajectory, q)
    result = ros_output.stream(bad)
    assert result.status is StreamStatus.REJECTED and f"sample {k} " in result.message

    # Sample by sample (how a jog or the GUI sends): the good ones go out, the bad one does not.
    t0 = ros_output.gate.last_time + 0.01 if ros_output.gate.last_time is not None else 0.0
    for i in range(k):
        ros_output.send(t0 + bad.times[i], bad.q[i])
    with pytest.raises(SafetyError):
        ros_output.send(t0 + bad.times[k], bad.q[k])
    time.sleep(0.3)
    messages = recorder.wait_for(k)
    assert len(messages) == k  # nothing from the rejected stream, nothing after the bad sample
    assert_all_safe(er50, messages)
    assert np.array_equal(messages[-1]["position"], bad.q[k - 1])
    assert ros_output.status().state is OutputState.STOPPED


def test_the_topic_is_configurable(er50, ros_master, tmp_path):
    recording = Recorder(ros_master, tmp_path / "other.jsonl", "joint_states",
                         "/cell_2/joint_states")
    output = make_output("ros", er50, master_uri=ros_master.uri, topic="/cell_2/joint_states")
    try:
        output.open(start_q=er50.home)
        connected(output, recording)
        output.send(output.gate.last_time + 0.01, er50.home)
        assert len(recording.wait_for(1)) == 1
    finally:
        output.close()
        recording.stop()


def test_robot_state_publisher_tf_matches_the_model_fk(er50, ros_master, ros_output, tmp_path):
    require(display_missing())
    launch = DisplayLaunch(ros_master, "er50")
    tf = Recorder(ros_master, tmp_path / "tf.jsonl", "tf")
    try:
        start = held(ros_output, er50)
        goal = np.clip(start + np.radians([25, -10, 15, -40, 20, 70]), *er50.limits.T)
        trajectory = quintic_move(er50, start, goal)
        deadline = time.monotonic() + 20
        frames = {}
        while time.monotonic() < deadline:  # until robot_state_publisher is up and answering
            assert ros_output.stream(trajectory).ok
            frames = latest_frames(tf.messages())
            if "tool0" in frames and "link_6" in frames:
                break
            trajectory = quintic_move(er50, trajectory.q[-1], trajectory.q[0])
        # robot_state_publisher throttles to 50 Hz: repeat the final position once, later.
        final = ros_output.status().last_q
        time.sleep(0.1)
        ros_output.send(ros_output.gate.last_time + 0.1, final)
        time.sleep(0.5)
        frames = latest_frames(tf.messages())
    finally:
        tf.stop()
        launch.stop()
    chain = np.eye(4)
    child = "tool0"
    while child != "base_link":
        parent, transform = frames[child]
        chain = transform @ chain
        child = parent
    expected = er50.fk(final)
    assert np.abs(chain[:3, 3] - expected[:3, 3]).max() < 1e-6
    assert np.abs(chain[:3, :3] - expected[:3, :3]).max() < 1e-6


def latest_frames(messages) -> dict:
    frames = {}
    for m in messages:
        transform = np.eye(4)
        transform[:3, :3] = Rotation.from_quat(m["xyzw"]).as_matrix()
        transform[:3, 3] = m["xyz"]
        frames[m["child"]] = (m["parent"], transform)
    return frames


def test_no_master_is_a_clear_error_within_2_s(er50):
    uri = f"http://127.0.0.1:{free_port()}"
    output = make_output("ros", er50, master_uri=uri)
    started = time.monotonic()
    with pytest.raises(OutputError, match=f"no ROS master answers at {uri}"):
        output.open()
    assert time.monotonic() - started < 2.0
    started = time.monotonic()
    result = output.stream(quintic_move(er50, er50.home, er50.home + 0.05))
    assert time.monotonic() - started < 2.0
    assert result.status is StreamStatus.FAILED and "roscore" in result.message
    assert output.status().state is OutputState.FAULT


def test_master_lost_mid_stream_fails_within_2_s_and_the_next_command_works(
        er50, own_ros_master, tmp_path):
    recording = Recorder(own_ros_master, tmp_path / "before.jsonl", "joint_states",
                         "/joint_states")
    output = make_output("ros", er50, master_uri=own_ros_master.uri)
    try:
        output.open(start_q=er50.home)
        connected(output, recording)
        goal = er50.home + np.array([0.6, 0.3, -0.3, 0.6, 0.3, 0.6])  # clear of everything
        trajectory = quintic_move(er50, er50.home, goal, speed_fraction=0.2)
        killed = []

        def kill_master():
            time.sleep(0.8)
            killed.append(time.monotonic())
            own_ros_master.stop()

        threading.Thread(target=kill_master).start()
        result = output.stream(trajectory)
        ended = time.monotonic()
        assert result.status is StreamStatus.FAILED
        assert "ROS master" in result.message and "stopped after" in result.message
        assert ended - killed[0] < 2.0
        assert 0 < result.samples_sent < len(trajectory)
        time.sleep(0.3)
        received = recording.messages()
        assert len(received) <= result.samples_sent  # nothing published after the stop
        assert_all_safe(er50, received)
        recording.stop()

        own_ros_master.start()  # the same port: the next command must work
        recording = Recorder(own_ros_master, tmp_path / "after.jsonl", "joint_states",
                             "/joint_states")
        onwards = quintic_move(er50, result.last_q, er50.home)
        retry = output.stream(onwards)
        assert retry.status is StreamStatus.COMPLETED, retry.message
        assert output.wait_for_subscribers(1)
        again = quintic_move(er50, er50.home, er50.home + 0.05)
        assert output.stream(again).ok
        assert len(recording.wait_for(len(again))) >= len(again)
    finally:
        output.close()
        recording.stop()


def test_package_urls_resolve_through_rospkg(er50, tmp_path, monkeypatch):
    package = tmp_path / "er50_description"
    (package / "urdf").mkdir(parents=True)
    (package / "package.xml").write_text(
        '<?xml version="1.0"?><package format="2"><name>er50_description</name>'
        "<version>0.1.0</version><description>test</description>"
        '<maintainer email="a@b.c">a</maintainer><license>MIT</license></package>')
    (package / "urdf" / "er50.urdf").write_text(
        (PROJECT / "urdf" / "er50.urdf").read_text())
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path))
    output = make_output("ros", er50, urdf="package://er50_description/urdf/er50.urdf")
    assert output.urdf_path == package / "urdf" / "er50.urdf"
    with pytest.raises(InputError, match="ROS package 'nowhere' not found"):
        make_output("ros", er50, urdf="package://nowhere/robot.urdf")


def test_without_a_declared_start_nothing_is_published(er50, ros_master, recorder):
    output = make_output("ros", er50, master_uri=ros_master.uri)
    try:
        output.open()  # nothing says where the robot is
        connected(output, recorder)
        assert "position is unknown" in output.status().message
        result = output.stream(quintic_move(er50, er50.home, er50.home + 0.05))
        assert result.status is StreamStatus.REJECTED and "position is unknown" in result.message
        with pytest.raises(SafetyError, match="position is unknown"):
            output.send(0.01, er50.home)
        time.sleep(0.3)
        assert recorder.messages() == []
    finally:
        output.close()


def test_a_trajectory_into_the_floor_is_refused_on_ros_too(er50, ros_output, recorder):
    connected(ros_output, recorder)
    start = held(ros_output, er50)
    result = ros_output.stream(quintic_move(er50, start, np.radians([0, 60, 120, 0, 90, 0])))
    assert result.status is StreamStatus.REJECTED and "touches floor" in result.message
    time.sleep(0.3)
    assert recorder.messages() == []


def test_a_stop_is_not_delayed_by_samples_queued_for_a_blocked_node(er50, ros_output, recorder):
    """The node is frozen (SIGSTOP) while samples queue; stop, then let it run again."""
    connected(ros_output, recorder)
    trajectory = slow_move_from_home(ros_output, er50)
    recorder.wait_for(1)
    time.sleep(0.3)
    before = len(recorder.messages())
    pid = ros_output.node_pid
    stopped_at = []

    def freeze_then_stop(k, t, q):
        if k == 20:
            os.kill(pid, signal.SIGSTOP)
        elif k == 45:  # 25 samples (250 ms) queued behind the frozen node
            stopped_at.append(time.time())
            ros_output.stop()

    try:
        result = ros_output.stream(trajectory, on_sample=freeze_then_stop)
    finally:
        os.kill(pid, signal.SIGCONT)
    # 46 planned samples, then the stop's deceleration (also behind the frozen node)
    assert result.status is StreamStatus.STOPPED
    assert result.samples_sent == 46 + result.stop.samples
    time.sleep(0.5)
    stamps = np.array([m["stamp"] for m in recorder.messages()[before:]])
    assert 10 <= len(stamps) <= 21  # what went out before the freeze, nothing queued after it
    assert (stamps <= stopped_at[0] + 1 / trajectory.rate_hz + 0.05).all()


def test_samples_late_behind_a_blocked_node_are_dropped_not_burst(er50, ros_output, recorder):
    connected(ros_output, recorder)
    trajectory = slow_move_from_home(ros_output, er50)
    recorder.wait_for(1)
    time.sleep(0.3)
    before = len(recorder.messages())
    pid = ros_output.node_pid
    dropped_before = ros_output.dropped()

    def freeze(k, t, q):
        if k == 20:
            os.kill(pid, signal.SIGSTOP)
        elif k == 45:
            os.kill(pid, signal.SIGCONT)

    try:
        result = ros_output.stream(trajectory, on_sample=freeze)
    finally:
        os.kill(pid, signal.SIGCONT)
    assert result.ok, result.message
    recorder.wait_for(before + len(trajectory) - 30)
    time.sleep(0.3)
    messages = recorder.messages()[before:]
    dropped = ros_output.dropped() - dropped_before
    assert dropped >= 15  # the samples queued while frozen were late by more than 50 ms
    assert len(messages) == len(trajectory) - dropped
    assert f"The ROS node dropped {dropped} samples" in result.message
    stamps = np.array([m["stamp"] for m in messages])
    assert (np.diff(stamps) > 0.002).sum() >= len(stamps) - 8  # no burst of queued samples


def test_a_urdf_of_another_robot_is_refused(er50):
    with pytest.raises(InputError, match="names the joints hip_roll"):
        make_output("ros", er50, urdf=PROJECT / "urdf" / "leg.urdf")


def test_the_velocities_the_trajectory_has_reach_the_subscriber(er50, ros_output, recorder):
    connected(ros_output, recorder)
    start = held(ros_output, er50)
    trajectory = quintic_move(er50, start, start + np.radians([10, 5, -5, 20, 10, 30]))
    assert np.abs(trajectory.qd).max() > 0.1  # a move, not a pose held
    assert ros_output.stream(trajectory).ok
    messages = recorder.wait_for(len(trajectory))
    assert np.array_equal([m["velocity"] for m in messages], trajectory.qd)  # exact doubles
    ros_output.send(ros_output.gate.last_time + 0.01, trajectory.q[-1])  # a single sample
    assert recorder.wait_for(len(trajectory) + 1)[-1]["velocity"] == []  # none: not invented


def _listening_addresses(pid: int) -> set[str]:
    """Local IPv4/IPv6 addresses (hex, as /proc/net/tcp writes them) the process listens on."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        target = os.readlink(fd)
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    addresses = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # LISTEN
                addresses.add(fields[1].rsplit(":", 1)[0])
    return addresses


def test_the_node_listens_on_loopback_unless_ros_ip_is_set(er50, ros_master, monkeypatch):
    monkeypatch.delenv("ROS_IP", raising=False)
    monkeypatch.delenv("ROS_HOSTNAME", raising=False)
    output = make_output("ros", er50, master_uri=ros_master.uri)
    output.open(start_q=er50.home)
    try:
        addresses = _listening_addresses(output.node_pid)
    finally:
        output.close()
    assert addresses, "the node listens on no TCP port"
    assert addresses == {"0100007F"}  # 127.0.0.1 only: no 0.0.0.0 (00000000), no ::
