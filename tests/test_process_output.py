"""The output in a child process: the same stream, stop within a period, a dead child is FAILED."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest
from outputs_helpers import quintic_move, with_joints

from errors import InputError
from outputs import OutputState, SafetyError, StreamStatus, make_output
from outputs.process_output import ProcessOutput
from outputs.safety_gate import GateReason

PERIOD_S = 0.01


def one_second_move(model, q_start):
    """A 1 s rest-to-rest move at 100 Hz at a fifth of the speed limits."""
    fraction = 0.2
    return quintic_move(model, q_start, q_start + model.max_speed * fraction * 8 / 15,
                        speed_fraction=fraction)


@pytest.fixture(scope="module")
def none_output(er50):
    output = make_output("none", er50, isolated=True)
    output.open(start_q=er50.home)
    yield output
    output.close()


def _stream_recorded(output, trajectory, **kwargs):
    seen = []
    result = output.stream(trajectory, on_sample=lambda k, t, q: seen.append((k, t, q.copy())),
                           **kwargs)
    return result, seen


@pytest.mark.parametrize("name", ["none", "sim"])
def test_every_sample_is_reported_in_order_as_planned(er50, name):
    output = make_output(name, er50, isolated=True)
    assert isinstance(output, ProcessOutput) and output.name == name
    try:
        output.open(start_q=er50.home)
        trajectory = quintic_move(er50, er50.home, er50.home + 0.05)
        result, seen = _stream_recorded(output, trajectory)
        assert result.status is StreamStatus.COMPLETED, result.message
        assert result.samples_sent == len(trajectory)
        assert [k for k, _, _ in seen] == list(range(len(trajectory)))
        np.testing.assert_array_equal([t for _, t, _ in seen], trajectory.times)
        np.testing.assert_array_equal(np.array([q for _, _, q in seen]), trajectory.q)
        np.testing.assert_allclose(result.last_q, trajectory.q[-1])
        assert output.status().state is OutputState.READY
        if name == "sim":  # measured in the child's simulation
            assert result.max_tracking_error_rad is not None
            np.testing.assert_allclose(output.measured_q(), trajectory.q[-1], atol=1e-2)
    finally:
        output.close()
    assert output.status().state is OutputState.CLOSED


def test_a_stop_decelerates_from_within_one_period(er50, none_output):
    """No planned sample is sent more than a period after the stop; the child's own
    deceleration follows (its samples reported with their joints), within the limits."""
    trajectory = one_second_move(er50, none_output.status().last_q)
    assert abs(trajectory.duration - 1.0) <= 1.5 * PERIOD_S
    stopped_at = []

    def stop_later():
        time.sleep(0.5)
        stopped_at.append(time.monotonic())
        none_output.stop()
        stopped_at.append(time.monotonic())

    timer = threading.Thread(target=stop_later)
    timer.start()
    result, seen = _stream_recorded(none_output, trajectory)
    timer.join()
    assert stopped_at[1] - stopped_at[0] < 0.001  # stop() never waits
    assert result.status is StreamStatus.STOPPED, result.message
    planned = result.samples_sent - result.stop.samples
    after_stop = int((none_output.delivery_times[:planned] > stopped_at[0]).sum())
    assert after_stop <= 2  # one period's worth, + 1
    assert 30 <= planned <= 70 and result.samples_sent == len(seen)
    sent = np.array([q for _, _, q in seen])
    np.testing.assert_array_equal(sent[-1], result.last_q)
    accel = np.abs(np.diff(np.vstack([sent, sent[-1:], sent[-1:]]), 2, axis=0)) / PERIOD_S ** 2
    assert (accel <= er50.max_decel * (1 + 1e-9)).all()
    # Holding where it stopped: the next trajectory starts there.
    back = quintic_move(er50, result.last_q, er50.home)
    assert none_output.stream(back).status is StreamStatus.COMPLETED


def test_the_safety_gate_still_refuses_a_bad_trajectory(er50, none_output):
    trajectory = quintic_move(er50, er50.home, er50.home + 0.05)
    bad = trajectory.q.copy()
    bad[len(bad) // 2, 1] = er50.limits[1, 1] + 0.1
    result, seen = _stream_recorded(none_output, with_joints(trajectory, bad))
    assert result.status is StreamStatus.REJECTED
    assert result.samples_sent == 0 and seen == []
    assert "joint_2" in result.message and "Nothing was sent" in result.message


def test_a_stop_between_the_request_and_the_stream_counts(er50, none_output):
    token = none_output.prepare()
    none_output.stop()
    result, seen = _stream_recorded(none_output, quintic_move(er50, er50.home, er50.home + 0.05),
                                    token=token)
    assert result.status is StreamStatus.STOPPED and seen == []


def test_single_samples_and_their_refusals_come_back_as_in_process(er50, none_output):
    with pytest.raises(SafetyError) as refused:
        none_output.send(1.0, er50.home + 0.1)
    assert refused.value.reason is GateReason.TOO_FAST
    with pytest.raises(InputError, match="clock and sleep cannot be replaced"):
        none_output.stream(quintic_move(er50, er50.home, er50.home + 0.05),
                           clock=lambda: 0.0)


def test_a_killed_child_fails_the_stream_and_the_next_one_works(er50):
    output = make_output("none", er50, isolated=True)
    try:
        output.open(start_q=er50.home)
        trajectory = one_second_move(er50, er50.home)
        killed_at = []

        def kill_later():
            time.sleep(0.3)
            killed_at.append(time.monotonic())
            os.kill(output.pid, signal.SIGKILL)

        killer = threading.Thread(target=kill_later)
        killer.start()
        result = output.stream(trajectory)
        ended_at = time.monotonic()
        killer.join()
        assert result.status is StreamStatus.FAILED
        assert ended_at - killed_at[0] < 2.0
        assert "process ended unexpectedly" in result.message
        assert 10 <= result.samples_sent < len(trajectory)
        assert output.status().state is OutputState.FAULT
        output.open(start_q=result.last_q)
        again = output.stream(quintic_move(er50, result.last_q, er50.home))
        assert again.status is StreamStatus.COMPLETED, again.message
    finally:
        pid = output.pid
        output.close()
    with pytest.raises(ProcessLookupError):  # close() ended the child
        os.kill(pid, 0)


def test_started_from_the_robot_file_before_its_model_exists(er50, leg):
    """The window starts the output's process while the toolbox is still being imported."""
    from outputs import OutputError

    output = ProcessOutput.for_spec("none", er50.spec)
    try:
        with pytest.raises(OutputError, match="started for another robot file"):
            output.attach(leg)
        output.attach(er50)
        assert output.model is er50
        output.open(start_q=er50.home)
        trajectory = quintic_move(er50, er50.home, er50.home + np.radians([5, 0, 0, 0, 0, 0]))
        assert output.stream(trajectory, sleep=time.sleep).ok
    finally:
        output.close()


def test_the_seam_readings_go_back_in_bounded_batches_none_lost(er50):
    """The child's progress carries every seam reading taken since the last batch, at most
    SEAM_PER_FLUSH a batch, the rest with the next (over a real pipe); the parent's
    SeamHeard gives the readings after a count, the newest SEAM_KEPT of them."""
    import multiprocessing

    from outputs.process_child import SEAM_PER_FLUSH, _flush, _Readings
    from outputs.process_output import SEAM_KEPT, SeamHeard
    from outputs.seam_sensor import SensorConfig, reading_from_ranges, sensor_frame

    config = SensorConfig(rays=9)
    frame = sensor_frame(np.diag([1.0, -1.0, -1.0, 1.0]), [1.0, 0.0, 0.0], config)
    readings = _Readings(joints=False)
    taken_count = 2 * SEAM_PER_FLUSH + 22
    for k in range(taken_count):
        readings.on_seam(reading_from_ranges(config, frame, 0.01 * k, np.full(9, 0.05)))
        readings.on_reported(np.zeros(6))  # not kept: no recorder in the parent
    output = make_output("none", er50)  # its status() rides along with each batch
    parent, child = multiprocessing.Pipe()
    try:
        taken, batches = (0, 0, 0, 0), []
        for _ in range(4):
            taken = _flush(child, output, [], readings, taken)
            while parent.poll(0):
                kind, value, _status = parent.recv()
                assert kind == "progress" and value[1] == []
                batches.append([reading.time_s for reading, _at in value[5]])
    finally:
        parent.close()
        child.close()
    assert [len(b) for b in batches] == [SEAM_PER_FLUSH, SEAM_PER_FLUSH, 22]  # then none
    np.testing.assert_allclose(sum(batches, []), 0.01 * np.arange(taken_count))

    heard = SeamHeard()
    for k in range(2 * SEAM_KEPT + 5):
        heard.add(k, None)
    assert heard.count == 2 * SEAM_KEPT + 5
    assert [s for s, _ in heard.since(heard.count - 3)] == [heard.count - 3, heard.count - 2,
                                                            heard.count - 1]
    kept = heard.since(0)  # the oldest trimmed: the newest SEAM_KEPT at least
    assert SEAM_KEPT <= len(kept) <= 2 * SEAM_KEPT and kept[-1][0] == heard.count - 1
    assert [s for s, _ in kept] == list(range(heard.count - len(kept), heard.count))

