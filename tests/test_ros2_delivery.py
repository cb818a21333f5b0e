"""Delivery of long plans to a controller as strict as the released joint_trajectory_controller
(issue 19): few points (the plan's knots), pieces that end at rest, sent ahead, confirmed.

The knots are checked against scipy's cubic Hermite spline and the toolbox's FK (neither
written here); the ROS 2 tests run the strict stand-in of tests/ros2_peers.py, which
subscribes with the system-default QoS (best effort under Fast DDS) and samples each
message as Trajectory::sample does.
"""

from __future__ import annotations

import os
import struct
import subprocess
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from outputs_helpers import quintic_move
from ros2_fixtures import start_recorder, start_strict_controller
from scipy.interpolate import CubicHermiteSpline

from motion.hermite_knots import TCP_TOLERANCE_M, lever_arms, select_knots
from motion.stopping import StopKind, deceleration
from outputs import StreamStatus, make_output
from outputs.ros2 import delivery
from outputs.ros2 import protocol as p
from outputs.ros2.environment import PROJECT_DIR, node_environment, ros2_python
from programs.weld_path import load_path_csv
from trajectory_planner import plan_path

SEAM = PROJECT_DIR / "config" / "paths" / "er50_weld_seam.csv"


def _tcp(model, q) -> np.ndarray:
    return np.array([model.robot.fkine(row).t for row in q])


def _spline_through(times, q, qd, knots, at) -> np.ndarray:
    return CubicHermiteSpline(times[knots], q[knots], qd[knots])(at)


def _seam(model, speed_m_s: float, rate_hz: float):
    waypoints = load_path_csv(SEAM, model, reference_pose=model.fk(model.home))
    plan = plan_path(model, model.home, waypoints, speed_m_s, rate_hz=rate_hz)
    assert plan.ok, plan.message
    return plan.trajectory


# ------------------------------------------------------------------ knots, no ROS
@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1), st.sampled_from([50.0, 100.0, 250.0]),
       st.floats(0.05, 1.0))
def test_the_knots_reproduce_any_move_within_0_01_mm_at_the_tcp(er50, seed, rate_hz, speed):
    """Random rest-to-rest moves: the spline through the knots (scipy's) passes every sample
    of the plan within 0.01 mm at the TCP (the toolbox's FK)."""
    rng = np.random.default_rng(seed)
    lo, hi = er50.limits[:, 0], er50.limits[:, 1]
    start = er50.home
    goal = np.clip(start + rng.uniform(-1.0, 1.0, len(start)), lo + 0.1, hi - 0.1)
    move = quintic_move(er50, start, goal, rate_hz=rate_hz, speed_fraction=speed)
    times = move.times - move.times[0]
    knots = select_knots(times, move.q, move.qd, lever_arms(er50.spec))
    assert knots[0] == 0 and knots[-1] == len(times) - 1 and np.all(np.diff(knots) > 0)
    spline = _spline_through(times, move.q, move.qd, knots, times)
    assert np.linalg.norm(_tcp(er50, spline) - _tcp(er50, move.q), axis=1).max() \
        <= TCP_TOLERANCE_M


def test_a_weld_seam_of_19158_samples_is_a_few_dozen_knots_within_0_01_mm(er50):
    seam = _seam(er50, 0.005, 100.0)
    assert len(seam) > 19_000
    times = seam.times - seam.times[0]
    knots = select_knots(times, seam.q, seam.qd, lever_arms(er50.spec))
    assert len(knots) < 200
    every = np.arange(0, len(times), 7)  # FK of every 7th sample keeps the test quick
    spline = _spline_through(times, seam.q, seam.qd, knots, times[every])
    assert np.linalg.norm(_tcp(er50, spline) - _tcp(er50, seam.q[every]), axis=1).max() \
        <= TCP_TOLERANCE_M


def test_a_plan_of_nearly_the_hour_at_100_hz_is_one_small_message_within_0_01_mm(er50):
    """The issue: trajectories of any length the planner allows (an hour at 100 Hz). The seam
    at 0.3 mm/s: 3,168 s, 316,826 samples; measured 23 knots (one message of 23 points, a
    few KiB, where every sample would be ~40 MB), the spline within 0.0035 mm at the TCP."""
    seam = _seam(er50, 0.0003, 100.0)
    assert len(seam) > 300_000 and seam.duration > 3000.0
    times = seam.times - seam.times[0]
    knots = select_knots(times, seam.q, seam.qd, lever_arms(er50.spec))
    pieces = delivery.split(times, seam.q, seam.qd, knots, deceleration(er50, StopKind.STOP))
    assert all(len(piece.times) <= delivery.MAX_POINTS + 64 for piece in pieces)
    assert pieces[-1].times[-1] == times[-1]
    every = np.arange(0, len(times), 97)  # FK of every 97th sample keeps the test quick
    spline = _spline_through(times, seam.q, seam.qd, knots, times[every])
    assert np.linalg.norm(_tcp(er50, spline) - _tcp(er50, seam.q[every]), axis=1).max() \
        <= TCP_TOLERANCE_M


def test_the_lever_arms_bound_the_tcp_s_motion_for_a_joint_s_turn(er50):
    """Turning one joint by 1e-4 rad moves the TCP by at most its lever arm times that."""
    arms = lever_arms(er50.spec)
    rng = np.random.default_rng(3)
    for q in rng.uniform(er50.limits[:, 0], er50.limits[:, 1], (50, len(arms))):
        base = er50.robot.fkine(q).t
        for j, arm in enumerate(arms):
            turned = q.copy()
            turned[j] += 1e-4
            assert np.linalg.norm(er50.robot.fkine(turned).t - base) <= arm * 1e-4 * (1 + 1e-6)


@pytest.mark.parametrize("speed_m_s, rate_hz", [(0.1, 1000.0), (0.005, 100.0)])
def test_pieces_end_at_rest_agree_where_they_overlap_and_are_sent_ahead(er50, speed_m_s,
                                                                         rate_hz):
    """(At 5 mm/s and 100 Hz the plan is slow enough to hold at once at a piece's end: the
    tail is then one point at rest, never the last knot with its velocity.)"""
    seam = _seam(er50, speed_m_s, rate_hz)
    times = seam.times - seam.times[0]
    knots = select_knots(times, seam.q, seam.qd, lever_arms(er50.spec))
    decel = deceleration(er50, StopKind.STOP)
    pieces = delivery.split(times, seam.q, seam.qd, knots, decel, max_points=16)
    assert len(pieces) >= 3
    knot_times = times[knots]
    period = float(times[1] - times[0])
    for k, piece in enumerate(pieces):
        assert np.all(np.diff(piece.times) > 0)
        assert np.all(piece.qd[-1] == 0.0)  # the released controller's rule
        plan_part = piece.times <= piece.tail_s + 1e-12
        # its knots are the plan's samples (bit for bit), none skipped
        index = np.searchsorted(times, piece.times[plan_part] - 1e-9)
        assert np.array_equal(piece.q[plan_part], seam.q[index])
        inside = knot_times[(knot_times >= piece.times[0]) & (knot_times <= piece.tail_s)]
        np.testing.assert_array_equal(piece.times[plan_part], inside)
        if k == len(pieces) - 1:
            assert piece.tail_s == np.inf and piece.times[-1] == times[-1]
            continue
        tail = piece.q[~plan_part]  # the stop's deceleration along the path, from the plan's
        at = int(np.searchsorted(times, piece.tail_s - 1e-9))  # pace at the last knot
        steps = np.diff(np.vstack([seam.q[at - 1:at + 1], tail]), axis=0)
        assert np.all(np.abs(np.diff(steps, axis=0)) <= decel * period**2 * 1.001)
        following = pieces[k + 1]
        assert following.times[0] <= following.send_s - delivery.BEHIND_S
        assert following.send_s + (delivery.COPIES - 1) * delivery.COPY_INTERVAL_S \
            < piece.tail_s
    sendings = delivery.sending_times(pieces)
    assert [k for _, k in sendings] == sorted(k for _, k in sendings)


# ------------------------------------------------------------- the strict controller

def _reports(states, since_ns: int, until_ns: int) -> tuple[np.ndarray, np.ndarray]:
    rows = [m for m in states.messages() if since_ns <= m["stamp_ns"] <= until_ns]
    return (np.array([m["stamp_ns"] for m in rows]) * 1e-9,
            np.array([m["position"] for m in rows]))


@pytest.mark.ros2
def test_a_seam_of_20000_samples_in_pieces_is_followed_to_its_end_as_planned(
        er50, ros2_domain, tmp_path):
    """Best-effort subscription, pieces of at most 16 points: every /joint_states report
    lies on the spline through the plan's knots (timed from the stamp) within 1e-6 rad,
    across every replacement, to the end."""
    controller = start_strict_controller(tmp_path, er50, er50.home)
    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    output = make_output("ros2", er50, max_points=16)
    try:
        seam = _seam(er50, 0.05, 1000.0)
        assert len(seam) >= 20_000
        output.open()
        assert states.wait_for(1, timeout_s=10)
        result = output.stream(seam)
        assert result.status is StreamStatus.COMPLETED, result.message
        received = controller.messages()
        assert all(m["accepted"] for m in received), [m["reason"] for m in received]
        assert len({m["stamp_ns"] for m in received}) == 1  # one stamp: the plan's start
        assert len(received) >= 1 + 2 * delivery.COPIES  # three pieces at least
        stamp_ns = received[0]["stamp_ns"]
        times = seam.times - seam.times[0]
        knots = select_knots(times, seam.q, seam.qd, lever_arms(er50.spec))
        t, q = _reports(states, stamp_ns, stamp_ns + int((times[-1] + 0.3) * 1e9))
        assert t[-1] - stamp_ns * 1e-9 > times[-1]  # to its end
        expected = _spline_through(times, seam.q, seam.qd, knots,
                                   np.clip(t - stamp_ns * 1e-9, 0.0, times[-1]))
        gap = np.abs(q - expected).max(axis=1)
        worst = int(np.argmax(gap))
        arrivals = [round(m["received_stamp_ns"] * 1e-9 - stamp_ns * 1e-9, 3) for m in received]
        assert gap[worst] <= 1e-6, (f"{gap[worst]:.2e} rad at {t[worst] - stamp_ns * 1e-9:.3f} s"
                                    f" from the stamp; pieces arrived at {arrivals}")
        np.testing.assert_allclose(output.measured_q(), seam.q[-1], rtol=0, atol=1e-9)
        assert result.max_tracking_error_rad < 1e-5  # timed from the stamp, not publication
    finally:
        output.close()
        states.stop()
        controller.stop()


@pytest.mark.ros2
def test_a_lost_piece_is_a_controlled_stop_and_a_failure_that_says_so(er50, ros2_domain,
                                                                      tmp_path):
    """Every copy of the second piece lost: the robot decelerates along the first piece's
    tail to rest, within the stop's limits, and the stream fails naming the piece."""
    lost = tuple(range(2, 2 + delivery.COPIES))  # message 1 is the first piece
    controller = start_strict_controller(tmp_path, er50, er50.home, lost=lost)
    states = start_recorder(tmp_path, "joint_states", "/joint_states")
    output = make_output("ros2", er50, max_points=16)
    try:
        seam = _seam(er50, 0.1, 100.0)
        output.open()
        assert states.wait_for(1, timeout_s=10)
        result = output.stream(seam)
        assert result.status is StreamStatus.FAILED
        assert "did not receive piece 2 of" in result.message, result.message
        first = controller.messages()[0]
        # the first piece ends with its tail: at rest by its end + 0.2 s, where it ends
        end = first["stamp_ns"] + int((first["points"][-1]["t"] + 0.2) * 1e9)
        time.sleep(max(end * 1e-9 - time.time() + 0.4, 0.0))
        t, q = _reports(states, end, end + int(0.3e9))
        assert len(t) > 10 and np.abs(q - q[0]).max() == 0.0
        np.testing.assert_allclose(q[0], first["points"][-1]["q"], rtol=0, atol=1e-9)
    finally:
        output.close()
        states.stop()
        controller.stop()


@pytest.mark.ros2
@pytest.mark.parametrize("lost, completes", [((1,), True), ((1, 2), False)])
def test_a_plan_the_controller_never_got_is_sent_again_with_a_new_stamp_then_failed(
        er50, ros2_domain, tmp_path, lost, completes):
    controller = start_strict_controller(tmp_path, er50, er50.home, lost=lost)
    output = make_output("ros2", er50)
    try:
        move = quintic_move(er50, er50.home, er50.home + 0.3)
        output.open()
        started = time.monotonic()
        result = output.stream(move)
        received = controller.messages()
        if completes:
            assert result.status is StreamStatus.COMPLETED, result.message
            assert len(received) == 1 and received[0]["accepted"]
            time.sleep(0.05)  # the controller's next report, at the end
            np.testing.assert_allclose(output.measured_q(), move.q[-1], rtol=0, atol=1e-9)
        else:
            assert result.status is StreamStatus.FAILED
            assert "did not start the trajectory" in result.message, result.message
            assert time.monotonic() - started < 1.0 + 2 * (delivery.START_CONFIRM_S + 0.3)
            np.testing.assert_allclose(output.measured_q(), er50.home, rtol=0, atol=0)
    finally:
        output.close()
        controller.stop()


@pytest.mark.ros2
def test_twenty_plans_of_20000_samples_all_reach_a_best_effort_subscriber(er50, ros2_domain,
                                                                        tmp_path):
    """Receipt only: the node hands 20 plans of 20,000 samples to the strict controller (each
    replacing the last); all 20 arrive, accepted."""
    controller = start_strict_controller(tmp_path, er50, er50.home)
    seam = _seam(er50, 0.05, 1000.0)
    times = seam.times - seam.times[0]
    knots = select_knots(times, seam.q, seam.qd, lever_arms(er50.spec))
    payload = struct.pack("<II", len(times), len(knots)) + times.astype("<f8").tobytes() \
        + seam.q.astype("<f8").tobytes() + seam.qd.astype("<f8").tobytes() \
        + knots.astype("<u4").tobytes()
    decel = ",".join(repr(float(v)) for v in deceleration(er50, StopKind.STOP))
    node = subprocess.Popen([str(ros2_python()), "-m", "outputs.ros2.node", "--mode",
                             "controller", "--joints", ",".join(er50.joint_names),
                             f"--stop-decel={decel}", f"--pause-decel={decel}"],
                            cwd=PROJECT_DIR, env=node_environment(), stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, bufsize=0)
    try:
        reader = p.FrameReader()

        def frames_until(kind: bytes, timeout_s: float = 20.0) -> bytes:
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                for got, body in reader.feed(os.read(node.stdout.fileno(), 1 << 16)):
                    if got == kind:
                        return body
            raise AssertionError(f"no {kind!r} from the node")

        frames_until(p.READY)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:  # the controller's reports, on our clock
            node.stdin.write(p.frame(p.QUERY))
            if struct.unpack("<4q", frames_until(p.COUNTS))[0] >= 1:
                break
            time.sleep(0.05)
        time.sleep(0.3)
        for _ in range(20):
            node.stdin.write(p.frame(p.TRAJECTORY, payload))
            frames_until(p.PUBLISHED)
            time.sleep(0.05)
        received = controller.wait_for(20, timeout_s=10)
        assert len(received) == 20 and all(m["accepted"] for m in received)
        assert all(len(m["points"]) == len(knots) for m in received)
    finally:
        node.stdin.close()
        node.wait(timeout=10)
        controller.stop()
