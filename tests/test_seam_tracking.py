"""The seam tracker alone (motion/seam_tracking.py), fed readings of a known seam.

The programmed path runs along +x at ``speed``; the seam's deviation from it is
(0, y(s), 0) with y a known function of the arc length. A perfect sensor
``lookahead`` ahead reports y(s + lookahead) at every sample; the correction must
follow y(s) at the torch within its bounds: |v| <= max_speed and |dv/dt| <=
max_accel on every sample (finite differences), |correction| <= max_offset."""

from __future__ import annotations

import numpy as np
import pytest

from errors import InputError
from motion.seam_tracking import SeamTracker, TrackingLimits, TrackStatus

PERIOD = 0.01
LOOKAHEAD = 0.03
DEFAULT = TrackingLimits()
X = np.array([1.0, 0.0, 0.0])


def bent(s):
    """A seam bent to +5 mm at 150 mm and back at 300 mm (a triangle) [m]."""
    return 0.005 * np.clip(1 - np.abs(s - 0.15) / 0.15, 0, None)


def run(deviation, speed=0.01, length=0.3, limits=DEFAULT, seen=lambda s: True,
        noise=0.0, rng=None):
    """The tracker over the path: per sample the status and the correction's y."""
    tracker = SeamTracker(LOOKAHEAD, PERIOD, limits)
    statuses, ys, corrections = [], [], []
    for k in range(int(round(length / speed / PERIOD)) + 1):
        s = k * speed * PERIOD
        ahead = s + LOOKAHEAD
        if seen(ahead):
            y = deviation(ahead) + (rng.normal(0, noise) if noise else 0.0)
            tracker.observe(ahead, [0.0, y, 0.0])
        else:
            tracker.observe(ahead, None)
        step = tracker.step(s, X)
        statuses.append(step.status)
        corrections.append(step.correction)
        ys.append(step.correction[1])
        if step.stops:
            break
    return statuses, np.array(ys), np.array(corrections)


def assert_smooth(corrections, limits):
    velocity = np.diff(corrections, axis=0) / PERIOD
    accel = np.diff(velocity, axis=0) / PERIOD
    assert np.linalg.norm(velocity, axis=1).max() <= limits.max_speed * (1 + 1e-9)
    assert np.linalg.norm(accel, axis=1).max() <= limits.max_accel * (1 + 1e-9)
    assert np.linalg.norm(corrections, axis=1).max() <= limits.max_offset * (1 + 1e-9)


@pytest.mark.parametrize("speed", [0.01, 0.05])
def test_a_bent_seam_is_followed_within_its_bounds(speed):
    statuses, ys, corrections = run(bent, speed)
    s = np.arange(len(ys)) * speed * PERIOD
    assert set(statuses) == {TrackStatus.TRACKING}
    assert np.abs(ys - bent(s)).max() < 1e-4  # 0.1 mm
    assert_smooth(corrections, TrackingLimits())


def test_a_step_is_taken_within_the_speed_and_acceleration_bounds_without_overshoot():
    limits = TrackingLimits(max_speed=0.005, max_accel=0.05)
    statuses, ys, corrections = run(lambda s: 0.004 * (s >= 0.1), limits=limits)
    assert_smooth(corrections, limits)
    assert ys.max() <= 0.004 * (1 + 1e-3) and ys[-1] == pytest.approx(0.004, abs=1e-6)
    # at most 5 mm/s: 4 mm takes at least 0.8 s
    start = np.argmax(ys > 1e-9)
    assert np.argmax(ys > 0.004 - 1e-6) - start >= 0.8 / PERIOD


def test_a_seam_farther_off_than_max_offset_is_held_at_the_bound():
    limits = TrackingLimits(max_offset=0.003)
    statuses, ys, corrections = run(bent, limits=limits)
    assert TrackStatus.LIMITED in statuses
    assert ys.max() == pytest.approx(0.003, abs=1e-5)
    assert_smooth(corrections, limits)


def test_noise_is_smoothed_by_the_gain():
    rng = np.random.default_rng(5)
    _, ys, _ = run(lambda s: 0.002, noise=1e-4, rng=rng)
    settled = ys[400:]  # the torch past the first point seen, 30 mm from the start
    assert abs(settled.mean() - 0.002) < 2e-5 and settled.std() < 0.5e-4


def test_a_short_dropout_is_bridged_and_a_long_one_stops_past_the_last_point_seen():
    short = lambda s: not 0.10 <= s < 0.12  # noqa: E731 (20 mm < 30 mm look-ahead)
    statuses, ys, _ = run(bent, seen=short)
    assert TrackStatus.BRIDGING in statuses and TrackStatus.LOST not in statuses
    s = np.arange(len(ys)) * 0.01 * PERIOD
    assert np.abs(ys - bent(s)).max() < 3e-4  # linear over the gap: the bend's apex missed

    long = lambda s: not 0.10 <= s < 0.20  # noqa: E731
    statuses, ys, _ = run(bent, seen=long)
    assert statuses[-1] is TrackStatus.LOST
    s_stop = (len(ys) - 1) * 0.01 * PERIOD
    # the last point seen was at 100 mm: the torch stops as it passes it, the sensor
    # having gone one look-ahead without the seam
    assert s_stop == pytest.approx(0.10, abs=0.01 * PERIOD * 1.5)


def test_no_reading_no_correction_and_the_limits_are_checked():
    tracker = SeamTracker(LOOKAHEAD, PERIOD)
    step = tracker.step(0.0, X)
    assert step.status is TrackStatus.WAITING and not step.correction.any()
    with pytest.raises(InputError, match="0 < gain <= 1"):
        TrackingLimits(gain=0)


def test_hold_brakes_the_correction_within_the_acceleration_bound():
    limits = TrackingLimits()
    tracker = SeamTracker(LOOKAHEAD, PERIOD, limits)
    for k in range(40):
        tracker.observe(k * 1e-4, [0, 0.01, 0])  # a seam 10 mm off from the start
        tracker.step(k * 1e-4, X)
    assert np.linalg.norm(tracker.velocity) > 0.01
    corrections = [tracker.correction.copy()]
    for _ in range(100):
        corrections.append(tracker.hold().correction)
    corrections = np.array(corrections)
    assert np.linalg.norm(np.diff(corrections[-2:], axis=0)) < 1e-9  # at rest
    accel = np.diff(np.diff(corrections, axis=0), axis=0) / PERIOD**2
    assert np.linalg.norm(accel, axis=1).max() <= limits.max_accel * (1 + 1e-6)
