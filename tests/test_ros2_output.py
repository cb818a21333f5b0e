"""The ros2 output against a real ROS 2 graph: a stand-in controller and independent recorders.

Nothing is mocked: the output under test starts its rclpy node in the ROS 2
venv; ``tests/ros2_peers.py`` runs the stand-in joint_trajectory_controllers
(JointTrajectory in, /joint_states out at 100 Hz: a lenient one, and a strict one
with the released controller's validation, which rejects the empty trajectory)
and the recorders, each in a process of its own, on this session's domain.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from outputs_helpers import quintic_move
from ros2_fixtures import PEERS, session_domain, start_controller, start_recorder

from errors import OutputError
from motion.stopping import StopKind, deceleration
from motion.trajectory import JointPath
from outputs import OutputState, StreamStatus, make_output
from outputs.ros2.environment import node_environment, ros2_python
from outputs.ros2.output import DISCOVERY_TIMEOUT_S, START_TOLERANCE_RAD
from trajectory_planner import Trajectory

pytestmark = pytest.mark.ros2
TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"
PERIOD_S = 0.01  # the stand-in's /joint_states period (100 Hz)
TRAJECTORY_FRAME = b"P"  # outputs.ros2.protocol.TRAJECTORY


@pytest.fixture
def sent(ros2_domain, tmp_path):
    """An independent subscriber of the controller's trajectory topic."""
    peer = start_recorder(tmp_path, "joint_trajectory", TRAJECTORY_TOPIC)
    yield peer
    peer.stop()


@pytest.fixture
def output(er50, ros2_domain):
    out = make_output("ros2", er50)
    yield out
    out.close()


class _MidMotion:
    """Set once the stream has sent 0.6 s of samples (60 at 100 Hz), however long it took to
    start on a loaded machine: a stop or kill from another thread then lands mid-motion."""

    SAMPLE = 60

    def __init__(self):
        self._event = threading.Event()

    def on_sample(self, k, t, q):
        if k >= self.SAMPLE:
            self._event.set()

    def end(self):  # the stream returned: never leave the other thread waiting
        self._event.set()

    def wait(self):
        self._event.wait(60)


def _slow_move(model, start):
    goal = start + np.array([0.6, 0.3, -0.3, 0.6, 0.3, 0.6])
    return quintic_move(model, start, goal, speed_fraction=0.2)


def assert_knots_of(model, trajectory, points) -> None:
    """The points are samples of the plan, bit for bit and in order (its first and last among
    them), and the controller's cubic interpolation through them passes every sample within
    0.01 mm at the TCP (the toolbox's FK)."""
    times = trajectory.times - trajectory.times[0]
    sent_t = np.array([pt["t"] for pt in points])
    index = np.searchsorted(times, sent_t - 1e-9)
    assert index[0] == 0 and index[-1] == len(times) - 1 and np.all(np.diff(index) > 0)
    np.testing.assert_allclose(sent_t, times[index], rtol=0, atol=1e-9)
    assert np.array_equal([pt["q"] for pt in points], trajectory.q[index])
    assert np.array_equal([pt["qd"] for pt in points], trajectory.qd[index])
    spline = JointPath(sent_t, trajectory.q[index], trajectory.qd[index]).at(times)
    tcp = np.array([model.robot.fkine(q).t for q in trajectory.q])
    tcp_spline = np.array([model.robot.fkine(q).t for q in spline])
    assert np.linalg.norm(tcp_spline - tcp, axis=1).max() <= 1e-5


def test_the_plan_s_knots_reach_the_controller_and_reproduce_it_within_0_01_mm(
        er50, controller, sent, output):
    output.open()
    assert output.wait_for_subscribers(2)  # the controller and the recorder
    trajectory = quintic_move(er50, er50.home, er50.home + 0.3)
    result = output.stream(trajectory)
    assert result.status is StreamStatus.COMPLETED, result.message
    [message] = sent.wait_for(1)
    assert message["names"] == list(er50.joint_names)
    points = message["points"]
    assert len(points) < len(trajectory)
    assert_knots_of(er50, trajectory, points)
    assert [m["points"] for m in controller.messages()] == [points]  # what the controller got
    # The summary's tracking error compares the reports with the command.
    assert result.max_tracking_error_rad is not None
    assert 0 <= result.max_tracking_error_rad < np.radians(2)
    time.sleep(3 * PERIOD_S)
    np.testing.assert_allclose(output.measured_q(), trajectory.q[-1], rtol=0, atol=1e-12)


def test_the_start_is_measured_from_joint_states_and_a_trajectory_elsewhere_is_refused(
        er50, ros2_domain, sent, tmp_path):
    robot_at = er50.home + np.array([0.1, -0.05, 0.05, 0.2, -0.1, 0.3])
    peer = start_controller(tmp_path, er50, robot_at)
    output = make_output("ros2", er50)
    try:
        with pytest.raises(OutputError, match="reports the robot at"):
            output.open(start_q=er50.home)  # declared elsewhere than where it is
        output.open()
        assert output.wait_for_subscribers(2)
        np.testing.assert_allclose(output.status().last_q, robot_at, rtol=0, atol=1e-12)
        result = output.stream(quintic_move(er50, er50.home, er50.home + 0.2))
        assert result.status is StreamStatus.REJECTED
        assert "/joint_states reports the robot at" in result.message
        assert f"at most {np.degrees(START_TOLERANCE_RAD):.3f} deg" in result.message
        assert "Nothing was sent" in result.message
        # Within the tolerance of the report: accepted and held from its first point.
        near = robot_at + START_TOLERANCE_RAD / 2
        result = output.stream(quintic_move(er50, near, near + 0.1))
        assert result.ok, result.message
        messages = sent.wait_for(1)
        assert len(messages) == 1 and len(messages[0]["points"]) > 1
    finally:
        output.close()
        peer.stop()


def test_no_joint_states_is_a_clear_error_not_a_hang_and_the_domain_is_honoured(
        er50, ros2_domain, tmp_path):
    # A controller on another domain is not seen.
    other_domain, lock = session_domain()  # free: no other session uses it
    env = dict(os.environ, ROS_DOMAIN_ID=str(other_domain))
    other = subprocess.Popen([str(ros2_python()), str(PEERS), "controller",
                              "joint_trajectory_controller", ",".join(er50.joint_names),
                              ",".join(map(str, er50.home)), str(tmp_path / "other.jsonl")],
                             env=node_environment(env), stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "ready"
        output = make_output("ros2", er50)
        started = time.monotonic()
        with pytest.raises(OutputError, match=r"no node publishes /joint_states on ROS_DOMAIN_ID="
                           rf"{ros2_domain} \(none discovered within 3.5 s"):
            output.open()
        assert time.monotonic() - started < DISCOVERY_TIMEOUT_S + 8  # and the node's start
        assert output.status().state is OutputState.FAULT
        output.close()
    finally:
        other.kill()
        other.wait()
        other.stdin.close()
        other.stdout.close()
        lock.close()


def _a_stop(message: dict) -> list[dict]:
    """A stop the released controller accepts: points at strictly increasing times, the last
    at rest."""
    points = message["points"]
    assert points, "an empty trajectory (the released controller rejects it)"
    times = [p["t"] for p in points]
    assert all(b > a for a, b in zip(times, times[1:]))
    assert all(v == 0.0 for v in points[-1]["qd"])
    return points


@pytest.mark.parametrize("kind", [StopKind.PAUSE, StopKind.STOP])
def test_a_stop_decelerates_along_the_path_and_the_strict_controller_comes_to_rest(
        er50, strict_controller, sent, output, ros2_domain, tmp_path, kind):
    """The stop is the node's stopping segment, accepted by a controller as strict as the
    released one; the robot reported by /joint_states decelerates within the joints' limits
    and is at rest within the segment's planned time + 0.2 s."""
    controller = strict_controller
    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    try:
        output.open()
        assert output.wait_for_subscribers(2)
        # The recorder is a late joiner: it hears the controller once discovery is done.
        assert states.wait_for(1, timeout_s=10), "the recorder heard no /joint_states in 10 s"
        trajectory = _slow_move(er50, er50.home)
        stopped_at = {}
        moving = _MidMotion()

        def stop_later():
            moving.wait()
            stopped_at["t"] = time.monotonic()
            output.stop(kind)

        stopper = threading.Thread(target=stop_later)
        stopper.start()
        result = output.stream(trajectory, on_sample=moving.on_sample)
        moving.end()
        stopper.join()
        assert result.status is StreamStatus.STOPPED, result.message
        received = controller.wait_for(2)
        assert [m["accepted"] for m in received] == [True, True], received[-1]["reason"]
        assert_knots_of(er50, trajectory, received[0]["points"])
        stop = _a_stop(received[1])
        assert len(stop) > 1 and result.stop is not None  # from mid-motion: a deceleration
        assert result.stop.kind is kind and result.stop.duration_s == pytest.approx(
            stop[-1]["t"] - stop[0]["t"], abs=1e-9)  # from its first point, on the plan
        _starts_on(received[0], received[1], atol_rad=1e-4)  # (the plan's knots: 0.01 mm)
        assert received[1]["received_mono"] - stopped_at["t"] <= 0.1
        _decelerates_to_rest(states, received[1], deceleration(er50, kind))
        held = _holds_after(states, received[1])
        # The output holds where the controller reports the robot, and moves on from there.
        np.testing.assert_allclose(result.last_q, held, rtol=0, atol=1e-12)
        np.testing.assert_allclose(output.status().last_q, held, rtol=0, atol=1e-12)
        again = output.stream(quintic_move(er50, np.array(held), er50.home))
        assert again.ok, again.message
    finally:
        states.stop()


def test_the_controller_killed_mid_motion_fails_within_2s_only_the_stop_is_sent_and_the_next_works(
        er50, ros2_domain, sent, output, tmp_path):
    peer = start_controller(tmp_path, er50, er50.home)
    try:
        output.open()
        assert output.wait_for_subscribers(2)
        trajectory = _slow_move(er50, er50.home)
        killed_at = {}
        moving = _MidMotion()

        def kill_later():
            moving.wait()
            killed_at["t"] = time.monotonic()
            peer.kill()

        killer = threading.Thread(target=kill_later)
        killer.start()
        result = output.stream(trajectory, on_sample=moving.on_sample)
        ended = time.monotonic()
        moving.end()
        killer.join()
        assert result.status is StreamStatus.FAILED, result.message
        assert "no /joint_states" in result.message
        assert ended - killed_at["t"] <= 2.0
        assert result.samples_sent < len(trajectory)
        assert output.status().state is OutputState.FAULT
        # Once, a stop (were only the reports lost); nothing more after the failure, a stop
        # included.
        messages = sent.wait_for(2)
        assert len(messages) == 2
        assert_knots_of(er50, trajectory, messages[0]["points"])
        _a_stop(messages[1])
        output.stop()
        time.sleep(0.3)
        assert len(sent.messages()) == 2
        held = output.measured_q()
    finally:
        if peer.process.poll() is None:
            peer.kill()
    back = start_controller(tmp_path, er50, held)  # the robot where it stopped
    try:
        home = quintic_move(er50, held, er50.home)
        result = output.stream(home)
        assert result.ok, result.message
        [again] = back.wait_for(1)
        assert_knots_of(er50, home, again["points"])
    finally:
        back.stop()


def test_state_mode_publishes_every_sample_in_order(er50, ros2_domain, tmp_path):
    """10,000 samples at 1 kHz (10 s) to an independent subscriber: none lost, in order."""
    count, rate = 10_000, 1000.0
    times = np.arange(count) / rate
    period = times[-1]
    amplitude = np.array([0.3, 0.2, -0.2, 0.4, 0.3, 0.5])
    wave = (1 - np.cos(2 * np.pi * times / period)) / 2
    q = er50.home + wave[:, None] * amplitude
    qd = (np.pi / period * np.sin(2 * np.pi * times / period))[:, None] * amplitude
    trajectory = Trajectory(times, q, qd, tuple(er50.joint_names), rate, er50.fk(q)[:, :3, 3])
    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    output = make_output("ros2", er50, mode="state")
    try:
        output.open(start_q=er50.home)
        assert output.wait_for_subscribers(1, timeout_s=10)
        result = output.stream(trajectory)
        assert result.ok, result.message
        messages = states.wait_for(count, timeout_s=10)
        dropped = output.counts()["dropped"]
        assert (len(messages), dropped) == (count, 0), "received, dropped late by the node"
        np.testing.assert_allclose([m["position"] for m in messages], q, rtol=0, atol=1e-12)
        np.testing.assert_allclose([m["velocity"] for m in messages], qd, rtol=0, atol=1e-12)
        assert messages[0]["names"] == list(er50.joint_names)
        stamps = [m["stamp"] for m in messages]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))
    finally:
        output.close()
        states.stop()


def test_replay_on_ros2_reaches_the_controller_from_the_command_line(er50, controller, tmp_path):
    from test_outputs_cli import run, short_seam

    done, summary = run([sys.executable, "main.py", "replay", str(short_seam(tmp_path)),
                         "--speed", "250", "--json", "--output", "ros2"])
    assert done.returncode == 0, done.stderr
    execution = summary["execution"]
    assert execution["status"] == "completed", execution["message"]
    assert execution["max_tracking_error_deg"] is not None
    [message] = controller.wait_for(1)
    assert summary["samples"] == execution["samples_sent"]
    assert 2 <= len(message["points"]) < summary["samples"]  # the plan's knots
    assert message["points"][-1]["qd"] == [0.0] * len(er50.joint_names)


def test_the_window_moves_the_robot_through_ros2(er50, controller):
    """The window's state with --output ros2: it opens the output and a move reaches the
    controller, which reports the robot at the goal."""
    from gui_testing import WAIT_S, finish, type_fk_of

    from er50_gui.controllers.operator_state import OperatorState

    state = OperatorState("er50", "ros2")
    state.start()
    try:
        assert state.wait_idle(WAIT_S) and state.runner.output_name == "ros2", \
            state.log.entries[-1].text
        q_goal = er50.home + np.radians([8, 5, -5, 0, 5, 10])
        type_fk_of(state, q_goal)
        state.target.solve()
        # ros2 drives a robot: the window starts in T1, an automatic move needs the hold
        from motion.speed_cap import OperatingMode

        assert state.runner.mode is OperatingMode.T1
        assert not state.target.move() and "hold the enabling key" in state.log.status_line
        state.runner.enable(True)
        assert state.target.move()
        finish(state)
        [message] = controller.wait_for(1)
        np.testing.assert_allclose(message["points"][-1]["q"], q_goal, rtol=0, atol=1e-9)
        time.sleep(3 * PERIOD_S)
        np.testing.assert_allclose(state.runner.output.measured_q(), q_goal, rtol=0, atol=1e-9)
    finally:
        state.close()


def _starts_on(running: dict, stop: dict, atol_rad: float) -> None:
    """The stop's first point is where the running trajectory (as the controller splines
    it: scipy's cubic Hermite through its points) has the robot then, in position and
    velocity: a stop that arrives any time before it is followed without a kink. Seen: the
    first point already decelerated, a stop arriving late in its lead time splined there
    within a few ms, at 2x the deceleration limit."""
    from scipy.interpolate import CubicHermiteSpline

    points = running["points"]
    spline = CubicHermiteSpline([p["t"] for p in points], [p["q"] for p in points],
                                [p["qd"] for p in points])
    first = stop["points"][0]
    t = (stop["stamp_ns"] - running["stamp_ns"]) * 1e-9 + first["t"]
    assert points[0]["t"] < t < points[-1]["t"]
    np.testing.assert_allclose(first["q"], spline(t), rtol=0, atol=atol_rad)
    np.testing.assert_allclose(first["qd"], spline(t, 1), rtol=0, atol=100 * atol_rad)


def _decelerates_to_rest(states, stop: dict, decel) -> None:
    """What the robot did after the stopping segment ``stop`` arrived (the controller's
    /joint_states, by their stamps): no joint beyond its deceleration limit (a share over it
    allowed for the controller's spline between 10 ms points, from its state at arrival),
    and at rest within the segment's planned time + 0.2 s."""
    points = stop["points"]
    arrived = stop["received_stamp_ns"]
    reports = states.wait_for(int((points[-1]["t"] + 0.5) / PERIOD_S), timeout_s=10,
                              where=lambda m: arrived <= m["stamp_ns"])
    q = np.array([m["position"] for m in reports])
    stamps = np.array([m["stamp_ns"] for m in reports]) * 1e-9
    periods = np.diff(stamps)
    steady = (periods > 0.8 * PERIOD_S) & (periods < 1.2 * PERIOD_S)  # a late tick aside
    velocity = np.diff(q, axis=0) / periods[:, None]
    # between two velocities: the time between the middles of their intervals
    accel = np.diff(velocity, axis=0) / ((periods[1:] + periods[:-1]) / 2)[:, None]
    both = steady[1:] & steady[:-1]
    share = np.where(both[:, None], np.abs(accel) / decel, 0.0)
    worst = float(share.max())
    k = int(np.unravel_index(np.argmax(share), share.shape)[0])
    assert worst <= 1.25, (f"{worst:.2f}x the deceleration limit at "
                           f"{stamps[k + 1] - arrived * 1e-9:+.3f} s from the stop's arrival")
    at_rest = q[stamps > arrived * 1e-9 + points[-1]["t"] + 0.2]
    assert len(at_rest) > 5 and np.ptp(at_rest, axis=0).max() <= 1e-9


def test_ctrl_c_during_a_replay_stops_the_strict_controller_along_the_path(
        er50, strict_controller, ros2_domain, tmp_path):
    """Seen: SIGINT 3 s into a replay on ros2 and the arm went on to the path's end (the empty
    trajectory a real controller rejects). Now the controller decelerates and rests."""
    from test_outputs_cli import PROJECT, short_seam

    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    process = subprocess.Popen(
        [sys.executable, "main.py", "replay", str(short_seam(tmp_path)), "--speed", "60",
         "--json", "--output", "ros2"], cwd=PROJECT, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    try:
        first = strict_controller.wait_for(1, timeout_s=60)
        assert first and first[0]["accepted"], first
        duration = first[0]["points"][-1]["t"]
        time.sleep(min(1.0, duration / 2))  # mid-motion (the replay takes about 3 s)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=60)
        summary = json.loads(out)
        assert summary["execution"]["status"] == "stopped", err
        received = strict_controller.wait_for(2, timeout_s=5)
        assert [m["accepted"] for m in received] == [True, True], received[-1]["reason"]
        _a_stop(received[1])  # (a MoveL this slow may hold at once: within the limits)
        assert summary["execution"]["stop"]["kind"] == "stop"
        _decelerates_to_rest(states, received[1], deceleration(er50, StopKind.STOP))
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
        states.stop()


def _holds_after(states, stop: dict) -> list:
    """Every state the controller stamped once the stopping segment ``stop`` ran out holds
    (stamps, not arrival at the recorder: a loaded recorder may lag, never reorder)."""
    points = stop["points"]
    # its points count from its stamp (ahead of its arrival), else from its arrival
    start_ns = max(stop["received_stamp_ns"], stop.get("stamp_ns") or 0)
    after_stop = start_ns + int((points[-1]["t"] if points else 0.0) * 1e9 +
                                2 * PERIOD_S * 1e9)
    later = [m["position"] for m in states.wait_for(
        20, timeout_s=10, where=lambda m: m["stamp_ns"] > after_stop)]
    assert len(later) >= 20, f"only {len(later)} states stamped after the stop in 10 s"
    assert all(q == later[0] for q in later), "the controller still moves"
    return later[0]


def test_a_stop_from_a_signal_handler_during_the_hand_over_stops_the_controller(
        er50, controller, output):
    """Ctrl-C as the CLI maps it: stop() from a SIGINT handler on the streaming thread itself,
    while the trajectory is being handed to the node (before it answers it published)."""
    output.open()
    assert output.wait_for_subscribers(1)
    trajectory = _slow_move(er50, er50.home)
    previous = signal.signal(signal.SIGINT, lambda signum, frame: output.stop())
    write = output._write

    def interrupted_write(data: bytes) -> None:  # SIGINT as the trajectory's frame goes out
        if data[:1] == TRAJECTORY_FRAME:
            os.kill(os.getpid(), signal.SIGINT)
        write(data)

    output._write = interrupted_write
    try:
        result = output.stream(trajectory)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert result.status is StreamStatus.STOPPED, result.message
    assert result.samples_sent <= 1  # the stop came during the hand-over (the first sample)
    received = controller.wait_for(2)
    assert len(received) == 2
    assert_knots_of(er50, trajectory, received[0]["points"])
    _a_stop(received[1])


def test_an_error_in_the_sample_callback_stops_the_controller(er50, controller, output):
    output.open()
    assert output.wait_for_subscribers(1)
    trajectory = _slow_move(er50, er50.home)

    def fail(index, t, q):
        if index == 20:
            raise RuntimeError("the caller's callback failed")

    with pytest.raises(RuntimeError, match="callback failed"):
        output.stream(trajectory, on_sample=fail)
    received = controller.wait_for(2)
    assert len(received) == 2
    assert_knots_of(er50, trajectory, received[0]["points"])
    _a_stop(received[1])


CONTROLLING = """
import sys
import numpy as np
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/tests"]
from outputs_helpers import quintic_move
from outputs import make_output
from robot_model import load_robot
model = load_robot("er50")
output = make_output("ros2", model)
output.open()
goal = model.home + np.array([0.6, 0.3, -0.3, 0.6, 0.3, 0.6])
trajectory = quintic_move(model, model.home, goal, speed_fraction=0.2)
def moving(index, t, q):
    if index == 10:
        print("moving", flush=True)
output.stream(trajectory, on_sample=moving)
"""


def test_the_controlling_process_killed_mid_motion_stops_the_controller(
        er50, strict_controller, ros2_domain, tmp_path):
    """kill -9 of the process that streams: its node sees the end of its input and publishes
    the stopping segment itself; the strict controller accepts it, stops and holds."""
    controller = strict_controller
    from outputs.ros2.environment import PROJECT_DIR

    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    process = subprocess.Popen([sys.executable, "-c", CONTROLLING, str(PROJECT_DIR)],
                               cwd=PROJECT_DIR, stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True)
    try:
        assert process.stdout.readline().strip() == "moving"
        time.sleep(1.0)  # the slow move's start is behind it (its stamp is 0.1 s ahead)
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        received = controller.wait_for(2, timeout_s=5.0)
        assert len(received) == 2, "no stop reached the controller"
        assert received[1]["accepted"], received[1]["reason"]
        assert len(_a_stop(received[1])) > 1  # from mid-motion: a deceleration
        _holds_after(states, received[1])
    finally:
        if process.poll() is None:
            process.kill()
        process.wait()
        process.stdout.close()
        states.stop()


@pytest.mark.parametrize("option, value", [
    ("--ros2-controller", "arm/1x"), ("--ros2-controller", "arm//x"),
    ("--ros2-controller", "armé"), ("--ros2-controller", "arm/"),
    ("--ros2-topic", "/joint_states/"), ("--ros2-topic", "1joint_states")])
def test_an_invalid_ros2_name_is_one_line_and_exit_2_before_anything_starts(option, value,
                                                                             tmp_path):
    from cli_run import run_main
    from test_outputs_cli import short_seam

    args = ["replay", str(short_seam(tmp_path)), "--speed", "250", "--output", "ros2", option,
            value]
    if option == "--ros2-topic":
        args += ["--ros2-mode", "state"]
    run_main(*args).assert_refused("is not a valid ROS 2 name")


@pytest.mark.parametrize("name", ["er50//ik", "er50/1ik", "ikü", "er50_ik/"])
def test_an_invalid_ik_server_name_is_one_line_and_exit_2(name):
    from cli_run import run_main

    run_main("ros2-ik-server", "--robot", "er50", "--name", name, "--max-requests",
             "1").assert_refused("is not a valid ROS 2 name")


@pytest.mark.parametrize("name", ["joint_trajectory_controller", "/arm/joint_states", "_a/b_1"])
def test_valid_ros2_names_are_accepted(name):
    from outputs.ros2.output import valid_name

    assert valid_name(name, "topic") == name


def test_a_refused_second_stream_leaves_the_running_ones_stop_and_loss_detection(
        er50, ros2_domain, sent, output, tmp_path):
    peer = start_controller(tmp_path, er50, er50.home)
    try:
        output.open()
        assert output.wait_for_subscribers(2)
        trajectory = _slow_move(er50, er50.home)
        results = []
        runner = threading.Thread(target=lambda: results.append(output.stream(trajectory)))
        runner.start()
        assert sent.wait_for(1)  # the first one runs
        with pytest.raises(OutputError, match="already streaming"):
            output.stream(trajectory)
        killed_at = time.monotonic()
        peer.kill()
        runner.join()
        [result] = results
        assert result.status is StreamStatus.FAILED, result.message
        assert "no /joint_states" in result.message
        assert result.samples_sent < len(trajectory)
        assert time.monotonic() - killed_at <= 2.0
    finally:
        if peer.process.poll() is None:
            peer.kill()


def test_a_trajectory_is_not_started_from_a_stale_report(er50, ros2_domain, sent, output,
                                                         tmp_path):
    peer = start_controller(tmp_path, er50, er50.home)
    try:
        output.open()
        assert output.wait_for_subscribers(2)
        peer.kill()  # the reports stop; the last one says where the robot was
        time.sleep(0.8)
        result = output.stream(quintic_move(er50, er50.home, er50.home + 0.1))
        assert result.status is StreamStatus.REJECTED, result.message
        assert "the last /joint_states report is" in result.message
        assert "at most 0.5 s" in result.message
        time.sleep(0.2)
        assert sent.messages() == []  # nothing was published
    finally:
        if peer.process.poll() is None:
            peer.kill()


def test_a_trajectory_the_controller_silently_drops_is_failed_not_completed(
        er50, ros2_domain, output, tmp_path):
    peer = start_controller(tmp_path, er50, er50.home, drops=True)
    try:
        output.open()
        assert output.wait_for_subscribers(1)
        result = output.stream(quintic_move(er50, er50.home, er50.home + 0.1))
        assert result.status is StreamStatus.FAILED, result.message
        # sent again with a new stamp, still nothing: said as soon as the second is late
        assert "did not start the trajectory" in result.message, result.message
        np.testing.assert_allclose(result.last_q, er50.home, rtol=0, atol=1e-12)
    finally:
        peer.stop()


def test_a_program_runs_on_a_strict_controller_that_starts_100_ms_late(er50, ros2_domain,
                                                                       tmp_path):
    """Seen: `run fillet.weld --output ros2` stopped between motions ("Line 11: Refused ...
    0.066-0.250 deg apart"): a motion counted as ended within 5e-3 rad of its last point,
    the next one's start needed 1e-3 rad. One tolerance now: a motion ends where the next
    may start."""
    from ros2_fixtures import start_strict_controller
    from test_outputs_cli import PROJECT

    from robot_model import load_robot

    controller = start_strict_controller(tmp_path, er50, er50.home, delay_s=0.1)
    try:
        for attempt in range(2):
            done = subprocess.run(
                [sys.executable, "main.py", "run", "config/programs/fillet.weld", "--json",
                 "--output", "ros2"], cwd=PROJECT, capture_output=True, text=True,
                timeout=300)
            summary = json.loads(done.stdout)
            assert summary["status"] == "completed", (attempt, summary["message"])
            received = controller.messages()
            assert received and all(m["accepted"] for m in received)
            if attempt == 0:  # home again for the next run, through the same controller
                home = _move_home(load_robot("er50"), received[-1]["points"][-1]["q"])
                assert home.ok, home.message
    finally:
        controller.stop()


def _move_home(model, q_now):
    """A MoveJ home on the ros2 output, from where the controller holds the robot."""
    out = make_output("ros2", model)
    try:
        out.open()
        return out.stream(quintic_move(model, np.array(q_now), model.home))
    finally:
        out.close()


def test_joint_states_published_best_effort_are_heard(er50, ros2_domain, tmp_path):
    """Seen: /joint_states subscribed reliable-only, so a best-effort publisher (sensor-data
    QoS, common for simulators and drivers) never matched and open() failed."""
    from ros2_fixtures import start_strict_controller

    controller = start_strict_controller(tmp_path, er50, er50.home, qos="best_effort")
    out = make_output("ros2", er50)
    try:
        out.open()
        result = out.stream(quintic_move(er50, er50.home, er50.home + 0.05))
        assert result.ok, result.message
        assert [m["accepted"] for m in controller.wait_for(1)] == [True]
    finally:
        out.close()
        controller.stop()


def test_a_stop_during_a_pause_s_deceleration_slows_it_quicker(er50, strict_controller,
                                                               ros2_domain, tmp_path, output):
    """Pause, then STOP while the pause's segment still runs (the stream itself has ended):
    the node slows that segment at the stop's limits; the result says it was a STOP."""
    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    try:
        output.open()
        assert states.wait_for(1, timeout_s=10), "the recorder heard no /joint_states in 10 s"
        trajectory = quintic_move(er50, er50.home, er50.home + np.array(  # within the
            [1.2, 0.4, -0.4, 1.2, 0.6, 1.2]), speed_fraction=0.6)  # limits: 0.72 of them
        moving = _MidMotion()

        def pause_then_stop():
            moving.wait()
            output.stop(StopKind.PAUSE)
            # the pause's segment published; then the STOP while it runs out
            deadline = time.monotonic() + 10
            while len(strict_controller.messages()) < 2 and time.monotonic() < deadline:
                time.sleep(0.005)
            output.stop(StopKind.STOP)

        worker = threading.Thread(target=pause_then_stop)
        worker.start()
        result = output.stream(trajectory, on_sample=moving.on_sample)
        moving.end()
        worker.join()
        received = strict_controller.wait_for(3)
        assert [m["accepted"] for m in received] == [True, True, True]
        pause, stop = _a_stop(received[1]), _a_stop(received[2])
        assert result.status is StreamStatus.STOPPED and result.stop.kind is StopKind.STOP
        assert stop[-1]["t"] < pause[-1]["t"]  # it rests sooner than the pause would have
        _decelerates_to_rest(states, received[2], deceleration(er50, StopKind.STOP))
    finally:
        states.stop()


def test_a_program_s_io_is_published_on_ros2_in_program_order(er50, controller, tmp_path):
    """`run --output ros2`: the outputs and the arc on /io/NAME and /io/arc (the topics of
    ROS 1), each topic in program order, and a waitdi answered by another node's /io/part."""
    from ros2_fixtures import Peer
    from test_outputs_cli import PROJECT

    from units import pose_to_operator

    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    pose = "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + 30, xyz[2], *rpy)) + "]"
    program = tmp_path / "io.weld"
    program.write_text("set do=clamp value=1\narc on schedule=4\n"
                       "waitdi di=part value=1 timeout=10\n"
                       f"movel p={pose} speed=200\narc off\nset do=clamp value=0\n")
    listener = Peer(tmp_path / "heard.jsonl", "io_listener")
    try:
        done = subprocess.run([sys.executable, "main.py", "run", str(program), "--output",
                               "ros2", "--json"], cwd=PROJECT, capture_output=True, text=True,
                              timeout=120)
        summary = json.loads(done.stdout)
        assert summary["status"] == "completed", summary["message"]
        assert done.returncode == 0, done.stderr
        assert [e["kind"] for e in summary["events"]] == ["set", "arc", "waitdi", "arc", "set"]
        heard = listener.wait_for(4, timeout_s=5)
    finally:
        listener.stop()
    by_topic = {}
    for message in heard:
        by_topic.setdefault(message["topic"], []).append(message["data"])
    assert by_topic == {"/io/clamp": [1, 0], "/io/arc": [4, 0]}


def test_a_trigger_s_output_arrives_on_ros2_between_its_sample_and_the_next(er50, controller,
                                                                           tmp_path):
    """`run --output ros2 --trace`: a trigger 30 mm along a MoveL is published once its
    sample is delivered and heard before the next one (the topic's publisher made before
    the motion, so the first value waits for no discovery)."""
    from path_event_runs import trigger_program, trigger_sample_times
    from ros2_fixtures import Peer
    from test_outputs_cli import PROJECT

    program, trace = trigger_program(er50, tmp_path), tmp_path / "trace.csv"
    listener = Peer(tmp_path / "heard.jsonl", "io_listener")
    try:
        done = subprocess.run([sys.executable, "main.py", "run", str(program), "--output",
                               "ros2", "--trace", str(trace), "--json"], cwd=PROJECT,
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        (clamp,) = listener.wait_for(1, timeout_s=5)
    finally:
        listener.stop()
    before, due, after, kept = trigger_sample_times(er50, trace)
    print(f"clamp: {1e3 * (clamp['mono'] - due):.1f} ms after its sample's delivery "
          f"(the next {1e3 * (after - due):.1f} ms after it)")
    assert before < due <= kept < after
    assert due < clamp["mono"] < after + 0.010


def test_the_window_s_output_child_killed_mid_motion_stops_the_controller(
        er50, strict_controller, ros2_domain, tmp_path):
    """The window runs its output in a child process (``isolated``): kill -9 of that child
    ends the ROS 2 node's input, and the node publishes the stopping segment itself; the
    strict controller accepts it and holds from the segment's planned end on."""
    controller = strict_controller
    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    output = make_output("ros2", er50, isolated=True)
    try:
        output.open()
        moving = _MidMotion()
        results = []
        streamer = threading.Thread(target=lambda: results.append(
            output.stream(_slow_move(er50, er50.home), on_sample=moving.on_sample)))
        streamer.start()
        moving.wait()
        os.kill(output.pid, signal.SIGKILL)
        streamer.join(timeout=30)
        moving.end()
        assert results and results[0].status is StreamStatus.FAILED
        received = controller.wait_for(2, timeout_s=5.0)
        assert len(received) == 2, "no stop reached the controller"
        assert received[1]["accepted"], received[1]["reason"]
        assert len(_a_stop(received[1])) > 1  # from mid-motion: a deceleration
        _holds_after(states, received[1])
    finally:
        output.close()
        states.stop()


def test_the_arc_is_put_out_when_the_run_is_killed_with_it_on(er50, controller, tmp_path):
    """kill -9 of `run --output ros2` while the arc burns: the I/O node sees its input end
    and publishes /io/arc 0 before it leaves (the robot's node stops the motion likewise)."""
    from ros2_fixtures import Peer
    from test_outputs_cli import PROJECT

    program = tmp_path / "burning.weld"
    program.write_text("arc on schedule=4\nwait 60\narc off\n")
    listener = Peer(tmp_path / "heard.jsonl", "io_listener")
    run = subprocess.Popen([sys.executable, "main.py", "run", str(program), "--output",
                            "ros2"], cwd=PROJECT, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    try:
        lit = listener.wait_for(1, timeout_s=30, where=lambda m: m["topic"] == "/io/arc")
        assert [m["data"] for m in lit] == [4], lit
        os.kill(run.pid, signal.SIGKILL)
        run.wait()
        heard = listener.wait_for(2, timeout_s=5, where=lambda m: m["topic"] == "/io/arc")
        assert [m["data"] for m in heard] == [4, 0]
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
        listener.stop()
