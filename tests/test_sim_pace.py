"""The outputs' pace: ``fast`` streams the same samples as ``real``, without waiting.

The reference is the same output at pace ``real`` (each sample at its time on the
monotonic clock): PyBullet steps to each sample's stream time, so the joints it measures
must be the same whatever the wall clock did in between."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from outputs_helpers import quintic_move

from errors import InputError
from main import main
from outputs import StreamStatus, make_output
from outputs.streaming import Pace, VirtualClock, run_paced

# Speed is the benchmarks' to measure, never a timed test's (the machine is shared): what
# these tests check of the pace is what the stream asked to sleep and what its clock read.


@pytest.fixture
def sleeps(monkeypatch):
    """Every time.sleep [s] asked by this thread (the stream's: it runs in the caller's)
    while the test runs; each still sleeps as asked."""
    import threading

    asked, sleep, me = [], time.sleep, threading.get_ident()

    def recorded(seconds):
        if threading.get_ident() == me:
            asked.append(seconds)
        sleep(seconds)

    monkeypatch.setattr(time, "sleep", recorded)  # outputs.streaming's and precise_sleep's
    return asked


def measured_run(model, pace, trajectory, **stream):
    """(result, joints measured after each sample [rad], the output's pace clock [s] at
    each sample) of one stream (``stream``: its clock and sleep)."""
    output = make_output("sim", model, pace=pace)
    measured, at = [], []

    def on_sample(k, t, q):
        measured.append(output.measured_q())
        at.append(None if output.pace_clock is None else output.pace_clock())

    try:
        output.open(start_q=trajectory.q[0])
        result = output.stream(trajectory, on_sample=on_sample, **stream)
    finally:
        output.close()
    return result, np.array(measured), at


def test_fast_measures_the_joints_real_time_measures_and_never_sleeps(er50, sleeps):
    goal = er50.home + np.radians([20, 10, -15, 30, -20, 40])
    trajectory = quintic_move(er50, er50.home, goal, speed_fraction=0.5)
    real, real_q, _ = measured_run(er50, "real", trajectory)
    sleeps.clear()
    fast, fast_q, at = measured_run(er50, Pace.FAST, trajectory)
    assert real.status is fast.status is StreamStatus.COMPLETED, (real.message, fast.message)
    assert fast.samples_sent == real.samples_sent == len(trajectory)
    # the physics stepped to the same stream times: the same joints, read back
    np.testing.assert_allclose(fast_q, real_q, atol=1e-9)
    assert fast.max_tracking_error_rad == pytest.approx(real.max_tracking_error_rad, abs=1e-9)
    # fast slept for none (only the GIL's yields, sleep(0)); its own clock went on by each
    # sample's time instead
    assert sleeps and max(sleeps) == 0.0, max(sleeps)
    np.testing.assert_allclose(at, trajectory.times - trajectory.times[0], atol=1e-12)
    assert fast.late_samples == 0 and fast.max_lateness_s == 0.0


@pytest.mark.parametrize("name", ["sim", "none"])
def test_real_time_waits_for_each_samples_deadline_on_the_clock_it_is_given(er50, name):
    """At pace real the stream paces on the clock given (a VirtualClock here, so that what
    it waited is exact): each sample is delivered at its deadline, not before, after sleeps
    of at most one slice each that add up to the trajectory's duration."""
    from outputs.streaming import MAX_SLICE_S

    trajectory = quintic_move(er50, er50.home, er50.home + 0.3, speed_fraction=0.2)
    clock, asked = VirtualClock(7.0), []

    def sleep(seconds):
        asked.append(seconds)
        clock.sleep(seconds)

    output = make_output(name, er50, pace="real")
    due = []
    try:
        output.open(start_q=trajectory.q[0])
        result = output.stream(trajectory, on_sample=lambda k, t, q: due.append(clock()),
                               clock=clock, sleep=sleep)
    finally:
        output.close()
    assert result.ok and result.samples_sent == len(trajectory), result.message
    np.testing.assert_allclose(due, 7.0 + trajectory.times - trajectory.times[0], atol=1e-9)
    assert 0 < max(asked) <= MAX_SLICE_S
    assert sum(asked) == pytest.approx(trajectory.times[-1] - trajectory.times[0], abs=1e-9)


def test_seam_tracking_with_latency_and_noise_corrects_the_same_at_both_paces(er50):
    """The seam tests run at pace fast: the sensor's latency (30 ms) and its seeded noise
    count in stream time, so the corrected joints sent are the real-time run's."""
    from functools import partial

    from seam_runs import tracked_run

    from outputs.pybullet.sim_output import SimOutput
    from outputs.streaming import precise_sleep

    real = tracked_run(er50, speed_mm_s=30.0, length_mm=30.0, clock=time.monotonic,
                       sleep=precise_sleep)
    fast = tracked_run(er50, speed_mm_s=30.0, length_mm=30.0,
                       output_class=partial(SimOutput, pace="fast"))
    assert real.result.ok and fast.result.ok, (real.result.message, fast.result.message)
    assert len(fast.q) == len(real.q) > 100
    assert np.abs(real.q - real.planned.q[:len(real.q)]).max() > 1e-4  # it did correct
    np.testing.assert_allclose(fast.q, real.q, atol=1e-12)
    np.testing.assert_allclose(fast.tcp, real.tcp, atol=1e-9)


def test_a_virtual_clock_paces_every_sample_at_its_time_without_sleeping(sleeps):
    clock = VirtualClock(5.0)
    times = np.arange(50) * 0.01
    due = []
    result = run_paced(times, lambda k: due.append(clock()), lambda: False, clock, clock.sleep)
    assert sleeps and max(sleeps) == 0.0  # 0.49 s of samples, none slept for
    assert result.emitted == 50 and result.late == 0
    np.testing.assert_allclose(due, 5.0 + times, atol=1e-12)


def test_a_stop_from_another_thread_ends_a_fast_stream(er50):
    """Fast still checks the stop before every sample: the operator's stop works."""
    trajectory = quintic_move(er50, er50.home, er50.home + 0.5, speed_fraction=0.2)
    output = make_output("sim", er50, pace="fast")
    try:
        output.open(start_q=trajectory.q[0])
        result = output.stream(trajectory,
                               on_sample=lambda k, t, q: k == 20 and output.stop())
    finally:
        output.close()
    assert result.status is StreamStatus.STOPPED, result.message
    assert 20 < result.samples_sent < len(trajectory)


@pytest.mark.parametrize("name", ["sim", "none"])
def test_an_unknown_pace_is_refused_naming_the_allowed_ones(er50, name):
    with pytest.raises(InputError, match=f"the {name} output's pace 'quick': allowed real, fast"):
        make_output(name, er50, pace="quick")


def test_the_none_output_at_pace_fast_delivers_every_sample_without_waiting(er50, sleeps):
    trajectory = quintic_move(er50, er50.home, er50.home + 0.3, speed_fraction=0.2)
    output = make_output("none", er50, pace="fast")
    times = []
    try:
        output.open(start_q=trajectory.q[0])
        result = output.stream(trajectory, on_sample=lambda k, t, q: times.append(t))
    finally:
        output.close()
    assert result.ok and result.samples_sent == len(trajectory)
    np.testing.assert_allclose(times, trajectory.times, atol=1e-12)
    assert sleeps and max(sleeps) == 0.0, max(sleeps)  # only the GIL's yields
    # the output's own clock went on by the trajectory's duration, as real time would
    assert output.pace_clock() == pytest.approx(trajectory.times[-1] - trajectory.times[0])


WAIT_PROGRAM = ("robot er50\nspeed 500\nmovej joints=[0, -60, 170, 0, 60, 0] speed=50%\n"
                "wait 3\nmovej joints=[10, -60, 170, 0, 60, 0] speed=50%\n")


def test_a_run_at_sim_pace_fast_passes_its_wait_at_once_on_run_time(tmp_path, capsys,
                                                                    sleeps, monkeypatch):
    """The run's loop (programs/runner.py) passes a wait on the output's virtual clock: the
    3 s go to VirtualClock.sleep, and time.sleep is asked for no more than the loop's poll
    while the stream goes on."""
    from programs.runner import POLL_S

    virtual, advance = [], VirtualClock.sleep
    monkeypatch.setattr(VirtualClock, "sleep",
                        lambda self, seconds: (virtual.append(seconds), advance(self, seconds)))
    path = tmp_path / "wait.weld"
    path.write_text(WAIT_PROGRAM)
    code = main(["run", str(path), "--output", "sim", "--sim-pace", "fast", "--json"])
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert code == 0 and summary["status"] == "completed", (summary, err)
    assert summary["duration_s"] >= 3.0  # the wait counted on the run's clock
    assert max(virtual) >= 3.0 - 1e-9  # ... passed on the virtual clock at once
    assert max(sleeps) <= POLL_S  # ... and not slept for


def test_sim_pace_with_another_output_is_refused(tmp_path, capsys):
    path = tmp_path / "wait.weld"
    path.write_text(WAIT_PROGRAM)
    code = main(["run", str(path), "--output", "none", "--sim-pace", "fast"])
    _, err = capsys.readouterr()
    assert code == 2 and "--sim-pace applies to --output sim, not --output none" in err


def test_the_windows_sim_pace_with_another_output_is_refused_before_it_opens(capsys):
    from er50_gui.app import build_parser, run_window

    code = run_window(build_parser().parse_args(["--output", "none", "--sim-pace", "fast"]))
    _, err = capsys.readouterr()
    assert code == 2
    assert err == "error: --sim-pace applies to --output sim, not --output none\n"
