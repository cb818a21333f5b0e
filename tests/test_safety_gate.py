"""The safety gate, the output state machine and real-time pacing (none output, no ROS)."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from outputs_helpers import VirtualClock, quintic_move, with_joints

from errors import InputError
from outputs import (
    OUTPUT_NAMES,
    GateReason,
    OutputError,
    OutputState,
    SafetyError,
    SafetyGate,
    StreamStatus,
    make_output,
)
from outputs.base import SEND_PERIOD_S
from outputs.safety_gate import SPEED_MARGIN
from outputs.streaming import Pacing, run_paced
from trajectory_planner import Trajectory


class RecordingOutput:
    """Builds a none output whose deliveries are recorded (the base class's only hook)."""

    @staticmethod
    def create(model):
        from outputs.none_output import NoneOutput

        class Recording(NoneOutput):
            def __init__(self, model):
                super().__init__(model)
                self.delivered = []

            def _deliver(self, time_s, q, first):
                self.delivered.append((time_s, q.copy()))

        return Recording(model)


# ------------------------------------------------------------------ gate
def test_without_a_known_start_the_gate_refuses_samples_and_trajectories(er50):
    gate = SafetyGate(er50)
    with pytest.raises(SafetyError) as caught:
        gate.check(0.0, er50.home)
    assert caught.value.reason is GateReason.UNKNOWN_START
    trajectory = quintic_move(er50, er50.home, er50.home + 0.1)
    with pytest.raises(SafetyError) as caught:
        gate.check_trajectory(trajectory.joint_names, trajectory.times, trajectory.q)
    assert caught.value.reason is GateReason.UNKNOWN_START
    gate.start_at(er50.home)
    q = gate.check(0.01, er50.home)  # from a declared start, in limits, no step
    assert np.array_equal(q, er50.home)


@pytest.mark.parametrize("corrupt, reason", [
    (lambda q: np.r_[q, 0.0], GateReason.WRONG_COUNT),
    (lambda q: q[:-1], GateReason.WRONG_COUNT),
    (lambda q: np.where(np.arange(q.size) == 2, np.nan, q), GateReason.NOT_FINITE),
    (lambda q: np.where(np.arange(q.size) == 0, np.inf, q), GateReason.NOT_FINITE),
    (lambda q: np.where(np.arange(q.size) == 2, math.radians(260), q), GateReason.OUT_OF_LIMITS),
    (lambda q: np.where(np.arange(q.size) == 4, math.radians(-116), q), GateReason.OUT_OF_LIMITS),
])
def test_corrupt_samples_are_rejected_with_the_reason(er50, corrupt, reason):
    gate = SafetyGate(er50)
    with pytest.raises(SafetyError) as caught:
        gate.check(0.0, corrupt(er50.home.copy()))
    assert caught.value.reason is reason


def test_out_of_limit_message_says_what_is_allowed(er50):
    q = er50.home.copy()
    q[2] = math.radians(260)
    with pytest.raises(SafetyError, match=r"joint_3 = 260.000 deg; allowed 85.000 <= joint_3 "
                                          r"<= 250.000"):
        SafetyGate(er50).check(0.0, q)


@pytest.mark.parametrize("joint", range(6))
def test_step_limit_is_speed_times_dt_plus_the_documented_margin(er50, joint):
    gate = SafetyGate(er50)
    dt = 0.01
    gate.start_at(er50.home, 0.0)
    allowed = er50.max_speed[joint] * dt * (1 + SPEED_MARGIN)
    just_inside = er50.home.copy()
    just_inside[joint] += allowed * 0.999
    gate.check(dt, just_inside)
    just_outside = er50.home.copy()
    just_outside[joint] += allowed * 1.001
    with pytest.raises(SafetyError) as caught:
        gate.check(dt, just_outside)
    assert caught.value.reason is GateReason.TOO_FAST
    assert er50.joint_names[joint] in str(caught.value)


def test_time_must_increase(er50):
    gate = SafetyGate(er50)
    gate.start_at(er50.home, 1.0)
    with pytest.raises(SafetyError) as caught:
        gate.check(1.0, er50.home)
    assert caught.value.reason is GateReason.TIME_NOT_INCREASING


def test_wrong_joint_names_are_rejected(er50):
    with pytest.raises(SafetyError) as caught:
        SafetyGate(er50).check_names(tuple(reversed(er50.joint_names)))
    assert caught.value.reason is GateReason.WRONG_NAMES


@settings(derandomize=True, max_examples=60, deadline=None)
@given(data=st.data())
def test_any_move_within_the_speed_limits_passes(er50, data):
    fractions = data.draw(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6))
    goal = er50.limits[:, 0] + np.array(fractions) * np.diff(er50.limits, axis=1)[:, 0]
    trajectory = quintic_move(er50, er50.home, goal, speed_fraction=data.draw(st.floats(0.1, 1.0)))
    gate = SafetyGate(er50)
    gate.start_at(er50.home, -0.01)
    gate.check_trajectory(trajectory.joint_names, trajectory.times, trajectory.q)


# --------------------------------------------------------------- outputs
def test_make_output_knows_exactly_the_listed_names(er50):
    assert OUTPUT_NAMES == ("none", "sim", "ros", "ros2")
    assert make_output("none", er50).name == "none"
    with pytest.raises(InputError, match="allowed: none, sim, ros, ros2"):
        make_output("rviz", er50)


def corrupted(er50, kind):
    trajectory = quintic_move(er50, er50.home, er50.home + 0.4, speed_fraction=0.5)
    q = trajectory.q.copy()
    k = len(q) // 2
    if kind == "jump":
        q[k:, 1] += math.radians(10)
    elif kind == "nan":
        q[k, 3] = np.nan
    else:
        q[k:, 2] = math.radians(251)
    return with_joints(trajectory, q), k


@pytest.mark.parametrize("kind", ["jump", "nan", "out_of_limits"])
def test_a_corrupted_trajectory_is_refused_before_anything_moves(er50, kind):
    output = RecordingOutput.create(er50)
    trajectory, k = corrupted(er50, kind)
    clock = VirtualClock()
    result = output.stream(trajectory, clock=clock, sleep=clock.sleep)
    assert result.status is StreamStatus.REJECTED
    assert f"sample {k} " in result.message and "Nothing was sent" in result.message
    assert output.delivered == [] and result.samples_sent == 0
    assert output.status().state is OutputState.STOPPED


@pytest.mark.parametrize("kind", ["jump", "nan", "out_of_limits"])
def test_sample_by_sample_the_gate_stops_at_the_bad_one_and_holds(er50, kind):
    output = RecordingOutput.create(er50)
    trajectory, k = corrupted(er50, kind)
    output.open()
    t0 = output.gate.last_time + 0.01
    for i in range(k):
        output.send(t0 + trajectory.times[i], trajectory.q[i])
    with pytest.raises(SafetyError):
        output.send(t0 + trajectory.times[k], trajectory.q[k])
    assert len(output.delivered) == k
    status = output.status()
    assert status.state is OutputState.STOPPED and "holding" in status.message
    assert np.array_equal(status.last_q, trajectory.q[k - 1])
    assert np.array_equal(output.measured_q(), trajectory.q[k - 1])


def test_the_next_trajectory_must_start_at_the_held_position(er50):
    output = RecordingOutput.create(er50)
    clock = VirtualClock()
    first = quintic_move(er50, er50.home, er50.home + 0.2)
    assert output.stream(first, clock=clock, sleep=clock.sleep).ok
    onwards = quintic_move(er50, first.q[-1], er50.home)
    assert output.stream(onwards, clock=clock, sleep=clock.sleep).ok
    elsewhere = quintic_move(er50, er50.home + 0.3, er50.home)
    result = output.stream(elsewhere, clock=clock, sleep=clock.sleep)
    assert result.status is StreamStatus.REJECTED and "Nothing was sent" in result.message
    assert "the robot is at (0.000, -60.000, 170.000" in result.message
    assert "the trajectory starts at (17.189, -42.811" in result.message


def test_a_first_sample_one_slow_period_away_is_refused_not_sent_at_once(er50):
    """At 1 Hz a 150 deg first step is "within one period" of J1's speed: still refused."""
    output = RecordingOutput.create(er50)
    start = er50.home.copy()
    start[0] += math.radians(150)
    jump = Trajectory(np.array([0.0, 1.0]), np.array([start, start]), np.zeros((2, 6)),
                      tuple(er50.joint_names), 1.0)
    clock = VirtualClock()
    result = output.stream(jump, clock=clock, sleep=clock.sleep)
    assert result.status is StreamStatus.REJECTED and output.delivered == []
    assert "a trajectory must start where the robot is" in result.message
    within = er50.home + 0.9e-6  # round-off of a planner's start is accepted
    assert output.stream(quintic_move(er50, within, er50.home + 0.1), clock=clock,
                         sleep=clock.sleep).ok


def test_an_output_starts_from_the_declared_position_or_home(er50):
    clock = VirtualClock()
    fresh = RecordingOutput.create(er50)
    fresh.open()  # nothing declared: an output that drives nothing assumes home
    assert np.array_equal(fresh.status().last_q, er50.home)
    declared = RecordingOutput.create(er50)
    there = er50.home + np.radians([20, 0, 10, 0, 0, 0])
    declared.open(start_q=there)
    from_home = declared.stream(quintic_move(er50, er50.home, there), clock=clock,
                                sleep=clock.sleep)
    assert from_home.status is StreamStatus.REJECTED and declared.delivered == []
    assert declared.stream(quintic_move(er50, there, er50.home), clock=clock,
                           sleep=clock.sleep).ok
    with pytest.raises(OutputError, match="holds the robot at"):
        declared.open(start_q=there)  # already open, holding home: a different start is wrong
    with pytest.raises(OutputError, match="cannot start there"):
        RecordingOutput.create(er50).open(start_q=er50.limits[:, 1] + 0.1)


def test_send_delivers_at_once_so_its_step_is_capped_at_one_send_period(er50):
    output = RecordingOutput.create(er50)
    output.open()
    far = er50.home.copy()
    far[0] += math.radians(60)  # J1 could do that in 10 s, but it would be sent now
    with pytest.raises(SafetyError) as caught:
        output.send(10.0, far)
    assert caught.value.reason is GateReason.TOO_FAST and "in 10.0 ms" in str(caught.value)
    step = er50.home.copy()
    step[0] += er50.max_speed[0] * SEND_PERIOD_S * 0.99
    output.send(10.0, step)
    assert len(output.delivered) == 1


def test_send_is_refused_while_a_stream_runs(er50):
    output = RecordingOutput.create(er50)
    refused = []

    def on_sample(k, t, q):
        if k == 3:
            with pytest.raises(OutputError, match="streaming"):
                output.send(100.0, q)
            refused.append(k)

    clock = VirtualClock()
    assert output.stream(quintic_move(er50, er50.home, er50.home + 0.1), on_sample=on_sample,
                         clock=clock, sleep=clock.sleep).ok
    assert refused == [3]


def test_a_stop_between_asking_and_streaming_is_kept_with_a_run_token(er50):
    output = RecordingOutput.create(er50)
    trajectory = quintic_move(er50, er50.home, er50.home + 0.1)
    token = output.prepare()  # the operator asks for the move
    output.stop()  # and presses stop before the stream takes the lock
    clock = VirtualClock()
    result = output.stream(trajectory, clock=clock, sleep=clock.sleep, token=token)
    assert result.status is StreamStatus.STOPPED and output.delivered == []
    assert output.stream(trajectory, clock=clock, sleep=clock.sleep,
                         token=output.prepare()).ok  # a new request runs


@pytest.mark.parametrize("margin", [-0.01, 0.21, float("nan"), True])
def test_the_speed_margin_is_validated(er50, margin):
    with pytest.raises(InputError, match="allowed 0 <= margin <= 0.2"):
        make_output("none", er50, speed_margin=margin)


def test_a_hook_failure_is_a_fault_and_the_next_open_works(er50):
    from outputs.none_output import NoneOutput

    class Flaky(NoneOutput):
        failures = 1

        def _deliver(self, time_s, q, first):
            if self.failures and len(self.gate.last_q) and time_s > 0.05:
                self.failures -= 1
                raise RuntimeError("driver crashed")

    output = Flaky(er50)
    clock = VirtualClock()
    result = output.stream(quintic_move(er50, er50.home, er50.home + 0.1), clock=clock,
                           sleep=clock.sleep)
    assert result.status is StreamStatus.FAILED and "RuntimeError: driver crashed" in \
        result.message
    assert output.status().state is OutputState.FAULT
    onwards = quintic_move(er50, result.last_q, er50.home)
    assert output.stream(onwards, clock=clock, sleep=clock.sleep).ok  # reopened, held position


def test_close_during_a_stream_stops_it_first_and_stays_closed(er50):
    output = make_output("none", er50)
    trajectory = quintic_move(er50, er50.home, er50.home + 0.5, rate_hz=50.0, speed_fraction=0.2)
    results = []
    streaming = threading.Event()
    worker = threading.Thread(target=lambda: results.append(output.stream(
        trajectory, on_sample=lambda k, t, q: streaming.set())))
    worker.start()
    assert streaming.wait(5.0)
    started = time.monotonic()
    output.close()
    assert time.monotonic() - started < 2 / trajectory.rate_hz + 0.1  # stopped, then closed
    worker.join(5.0)
    assert results[0].status is StreamStatus.STOPPED
    assert output.status().state is OutputState.CLOSED  # the ended stream did not reopen it


# ---------------------------------------------------------------- pacing
def test_pacing_uses_absolute_deadlines_without_drift():
    clock = VirtualClock()
    times = np.arange(1001) * 0.004
    emitted = []

    def emit(k):
        emitted.append(clock())
        clock.advance(0.0013 if k % 7 else 0.0061)  # slow samples, some later than a period

    result = run_paced(times, emit, lambda: False, clock, clock.sleep)
    assert result.outcome is Pacing.COMPLETED and result.emitted == 1001
    assert result.late == 0 and result.shifted_s == 0.0
    deadlines = emitted[0] + times
    lateness = np.array(emitted) - deadlines
    assert lateness.min() >= 0
    assert lateness.max() < 0.0031  # a slow sample delays only the next one, nothing accumulates
    assert emitted[-1] - emitted[0] == pytest.approx(4.0, abs=0.0031)


def test_after_a_stall_the_schedule_shifts_instead_of_bursting(er50):
    output = make_output("none", er50)
    trajectory = quintic_move(er50, er50.home, er50.home + 0.3, rate_hz=100.0)
    clock = VirtualClock()
    emitted = []

    def on_sample(k, t, q):
        emitted.append(clock())
        if k == 10:
            clock.advance(0.2)  # the machine stalls for 200 ms after sample 10

    result = output.stream(trajectory, on_sample=on_sample, clock=clock, sleep=clock.sleep)
    assert result.ok and result.late_samples == 1
    assert result.max_lateness_s == pytest.approx(0.19, abs=1e-9)
    assert "shifted by 190.0 ms" in result.message
    intervals = np.diff(emitted)
    assert intervals.min() >= 0.01 - 1e-9  # no two samples back to back
    assert emitted[-1] - emitted[0] == pytest.approx(trajectory.duration + 0.19, abs=1e-9)


def test_stop_takes_effect_within_one_sample_period(er50):
    """From the next sample on the robot decelerates along its path (motion.stopping): no
    planned sample is sent after the one that was due when the stop came, and the stream
    ends at rest where its last sample put the robot."""
    output = make_output("none", er50)
    trajectory = quintic_move(er50, er50.home, er50.home + 0.5, rate_hz=50.0, speed_fraction=0.2)
    stopped_at = []
    delivered = []

    def stop_later():
        time.sleep(0.3)
        stopped_at.append(time.monotonic())
        output.stop()

    def on_sample(k, t, q):
        delivered.append((time.monotonic(), t, np.array(q)))

    threading.Thread(target=stop_later).start()
    result = output.stream(trajectory, on_sample=on_sample)
    assert result.status is StreamStatus.STOPPED
    planned = result.samples_sent - result.stop.samples
    assert 0 < planned < len(trajectory) and result.stop.samples > 0
    plan_times = [t for _, t, _ in delivered[:planned]]
    assert np.allclose(plan_times, trajectory.times[:planned])
    assert sum(at > stopped_at[0] for at, _, _ in delivered[:planned]) <= 1
    np.testing.assert_array_equal(result.last_q, delivered[-1][2])
    assert output.status().state is OutputState.STOPPED


def test_on_sample_sees_every_sample_in_order(er50):
    output = make_output("none", er50)
    trajectory = quintic_move(er50, er50.home, er50.home + 0.1)
    seen = []
    clock = VirtualClock()
    output.stream(trajectory, on_sample=lambda k, t, q: seen.append((k, t)), clock=clock,
                  sleep=clock.sleep)
    assert seen == [(k, float(t)) for k, t in enumerate(trajectory.times)]


def test_wrong_joint_names_are_rejected_as_a_result(er50):
    bad = Trajectory(np.array([0.0]), er50.home[None], np.zeros((1, 6)), ("a",) * 6, 100.0)
    result = make_output("none", er50).stream(bad)
    assert result.status is StreamStatus.REJECTED and "joints are a, a" in result.message


def test_unknown_output_options_are_named(er50):
    with pytest.raises(InputError, match="the none output has no option 'gui'; allowed: "
                                         "speed_margin, scene, urdf"):
        make_output("none", er50, gui=True)


def test_a_stop_during_the_pre_checks_is_not_lost(er50):
    """stop() never waits for the lock, and a stop pressed while checking still counts."""
    from outputs.none_output import NoneOutput

    class SlowCheck(NoneOutput):
        def _refusal(self, trajectory):
            stopper = threading.Thread(target=self.stop)
            started = time.monotonic()
            stopper.start()
            stopper.join(timeout=1.0)
            assert not stopper.is_alive() and time.monotonic() - started < 0.5
            return None

    output = SlowCheck(er50)
    result = output.stream(quintic_move(er50, er50.home, er50.home + 0.1))
    assert result.status is StreamStatus.STOPPED and result.samples_sent == 0


def first_unsafe_sample(model, times, q):
    """An independent, vectorised statement of the gate's rules; the first bad index or None."""
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(q).all(axis=1)
        bad |= ((q < model.limits[:, 0] - 1e-9) | (q > model.limits[:, 1] + 1e-9)).any(axis=1)
        step = np.abs(np.diff(q, axis=0))
        allowed = model.max_speed * np.diff(times)[:, None] * (1 + SPEED_MARGIN) + 1e-9
        bad[1:] |= (step > allowed).any(axis=1)
    return int(np.argmax(bad)) if bad.any() else None


@settings(derandomize=True, max_examples=200, deadline=None)
@given(data=st.data())
def test_the_gate_refuses_exactly_what_the_rules_forbid(er50, data):
    trajectory = quintic_move(er50, er50.home, er50.home + 0.3, speed_fraction=0.9)
    q = trajectory.q.copy()
    k = data.draw(st.integers(1, len(q) - 1))
    j = data.draw(st.integers(0, er50.n - 1))
    q[k, j] = data.draw(st.one_of(
        st.floats(-0.05, 0.05).map(lambda d: q[k, j] + d),  # small or large steps
        st.floats(-10.0, 10.0),  # anywhere, often outside the limits
        st.sampled_from([np.nan, np.inf, -np.inf])))
    expected = first_unsafe_sample(er50, trajectory.times, q)
    gate = SafetyGate(er50)
    gate.start_at(q[0], -0.01)
    if expected is None:
        gate.check_trajectory(trajectory.joint_names, trajectory.times, q)
    else:
        with pytest.raises(SafetyError) as caught:
            gate.check_trajectory(trajectory.joint_names, trajectory.times, q)
        assert caught.value.index == expected
