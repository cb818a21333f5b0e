"""Seam tracking on the sim output (outputs/tracking.py): the goal of issue 23's item 3 on a
real PyBullet scene (tests/seam_runs.py: the ER50, a V-groove bent +-5 mm off a 300 mm
line), errors by the model's FK of the joints read back from the simulation against the
scene's root polyline. Untracked, the torch would be up to 5 mm off (the bend's apex:
the programmed line is straight)."""

from __future__ import annotations

import numpy as np
import pytest
from seam_runs import START_MM, tracked_run

from motion.seam_tracking import TrackingLimits, TrackStatus
from motion.stopping import StopKind
from outputs import StreamStatus
from programs.run_control import RunControl


@pytest.fixture(scope="module")
def goal_run(er50):
    return tracked_run(er50, speed_mm_s=10.0, noise_mm=0.1, latency_ms=30.0)


def test_a_bent_seam_is_followed_within_half_a_millimetre(goal_run, er50):
    run = goal_run
    assert run.result.status is StreamStatus.COMPLETED, run.result.message
    errors = run.errors_m()
    assert len(errors) == 3026 and errors.max() < 0.5e-3, errors.max()
    # it did follow the bend: the torch went out to the apexes, 5 mm either side
    lateral = run.tcp[:, 0] * 1000 - START_MM[0]
    assert lateral.max() > 4.5 and lateral.min() < -4.5
    # the joints within their limits at every sample
    assert (run.q >= er50.limits[:, 0]).all() and (run.q <= er50.limits[:, 1]).all()
    # every reading found the seam; the tracker tracked after its first reading
    assert all(r.found for r in run.correction.readings)
    assert {step.status for _, step in run.correction.log} == {TrackStatus.WAITING,
                                                               TrackStatus.TRACKING}


def test_the_correction_is_smooth(goal_run):
    limits = TrackingLimits()
    times = np.array([t for t, _ in goal_run.correction.log])
    correction = np.array([step.correction for _, step in goal_run.correction.log])
    velocity = np.diff(correction, axis=0) / np.diff(times)[:, None]
    accel = np.diff(velocity, axis=0) / np.diff(times)[1:, None]
    assert np.linalg.norm(velocity, axis=1).max() <= limits.max_speed * (1 + 1e-9)
    assert np.linalg.norm(accel, axis=1).max() <= limits.max_accel * (1 + 1e-6)
    assert np.linalg.norm(correction, axis=1).max() <= limits.max_offset


def test_a_dropout_shorter_than_the_look_ahead_is_bridged(er50):
    # the groove missing from 40 to 55 mm: 15 mm, the look-ahead 30 mm
    run = tracked_run(er50, speed_mm_s=20.0, gap_mm=(40, 55), length_mm=150)
    assert run.result.status is StreamStatus.COMPLETED, run.result.message
    assert TrackStatus.BRIDGING in {step.status for _, step in run.correction.log}
    assert not all(r.found for r in run.correction.readings)
    assert run.errors_m().max() < 0.5e-3


def test_a_dropout_longer_than_the_look_ahead_is_a_controlled_stop_with_the_arc_off(er50):
    control = RunControl()
    arc = ["on"]
    control.on_halt = lambda: arc.append("off")
    outputs = []

    def lost(step):
        outputs.append(step)
        control.request_stop()

    # the groove missing from 40 to 100 mm: 60 mm, twice the look-ahead
    run = tracked_run(er50, speed_mm_s=20.0, gap_mm=(40, 100), length_mm=150,
                      on_lost=lost, control=control)
    result = run.result
    assert result.status is StreamStatus.STOPPED, result.message
    assert "seam was lost" in result.message and arc == ["on", "off"]
    assert result.stop is not None and result.stop.kind is StopKind.STOP
    assert len(outputs) == 1 and outputs[0].lost_for_m > 0.030
    # the torch reached the last point seen (the groove ends at 40 mm; the profile loses it a
    # little before, when the groove's end is inside the line's fan) and came to rest
    # there, within a sample (0.2 mm) and a stop from 20 mm/s
    last_seen = max(r.line_point[1] for r in run.correction.readings if r.found) * 1000 \
        - START_MM[1]
    rest_y = run.tcp[-1, 1] * 1000 - START_MM[1]
    assert 35 < last_seen <= 40 and last_seen - 0.5 < rest_y < last_seen + 3, \
        (last_seen, rest_y)
    # on the seam up to there, the correction held from the LOST step on
    assert run.errors_m().max() < 0.5e-3
    lost_at = next(i for i, (_, step) in enumerate(run.correction.log) if step.stops)
    held = [step.correction for _, step in run.correction.log[lost_at:]]
    np.testing.assert_allclose(held, [run.correction.log[lost_at - 1][1].correction]
                               * len(held), atol=1e-4)
