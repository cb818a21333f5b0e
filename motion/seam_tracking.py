"""Seam tracking: the programmed path's correction from a look-ahead sensor's readings.

Numpy only, no output and no display (the streaming side is
:mod:`outputs.tracking`). A reading taken with the torch at arc length ``s``
saw the seam at ``s + lookahead``: its deviation from the programmed path
there (world, [m]) is kept under that key (:meth:`SeamTracker.observe`). At
each sample the torch at ``s`` (:meth:`SeamTracker.step`) aims at the
deviation interpolated at ``s``, made square to the travel and bounded by
``max_offset``; the correction moves towards it smoothly: a first-order
approach (``gain``: the fraction of the remaining error per sample) within a
speed and an acceleration bound, braking in time so that it does not overshoot
(speed at most what braking at the bound, sample by sample, stops within the
remaining error). The torch's start is taken to be on the seam (taught or
found by a search): from there to the first point the sensor saw, the
deviation is interpolated from zero. Latency costs nothing while
``latency x speed < lookahead``: readings are keyed by where they were taken.

While the sensor sees no seam the torch goes on over what it saw before
(BRIDGING, the correction held at the last deviation beyond it); once the
torch is past the last point seen (the seam lost for longer than the
look-ahead) the step is LOST: the caller stops the motion (a controlled stop,
the arc off) with the correction held where it is.
"""

from __future__ import annotations

import bisect
import enum
import math
from dataclasses import dataclass

import numpy as np

from errors import InputError
from units import m_to_mm


class TrackStatus(enum.Enum):
    WAITING = "waiting"  # no reading yet: no correction
    TRACKING = "tracking"
    LIMITED = "limited"  # the seam is farther off than max_offset: held at the bound
    BRIDGING = "bridging"  # the sensor lost the seam; the torch is still on what it saw
    LOST = "lost"  # the torch is past the last point seen: stop


@dataclass(frozen=True)
class TrackingLimits:
    """The correction's bounds, SI."""

    max_offset: float = 0.010  # [m], ``max_mm``
    gain: float = 0.3  # fraction of the remaining error corrected per sample, 0 < gain <= 1
    max_speed: float = 0.020  # of the correction itself [m/s]
    max_accel: float = 0.200  # [m/s^2]

    def __post_init__(self):
        if not 0 < self.gain <= 1 or self.max_offset <= 0 or self.max_speed <= 0 \
                or self.max_accel <= 0:
            raise InputError(f"tracking limits out of range: {self}; allowed 0 < gain <= 1 "
                             "and positive bounds")


DEFAULT_LIMITS = TrackingLimits()


@dataclass(frozen=True)
class TrackStep:
    status: TrackStatus
    message: str
    correction: np.ndarray  # (3,) world [m], added to the programmed TCP position
    velocity: np.ndarray  # (3,) of the correction [m/s]
    lost_for_m: float  # the sensor's travel since it last saw the seam [m]

    @property
    def stops(self) -> bool:
        return self.status is TrackStatus.LOST


class SeamTracker:
    """One tracked motion's correction, sample by sample (``period`` [s])."""

    def __init__(self, lookahead: float, period: float,
                 limits: TrackingLimits = DEFAULT_LIMITS):
        self.lookahead, self.period, self.limits = float(lookahead), float(period), limits
        self._keys: list[float] = []  # arc lengths the sensor saw the seam at [m]
        self._deviations: list[np.ndarray] = []
        self._last_key = -math.inf  # of any reading, found or not
        self._last_found = -math.inf
        self._start: float | None = None  # the torch's arc length at its first step
        self.correction = np.zeros(3)
        self.velocity = np.zeros(3)

    def observe(self, key_s: float, deviation) -> None:
        """A reading of the seam at arc length ``key_s`` [m] (the torch's when it was taken
        plus the look-ahead): its deviation from the programmed path (3,) [m], None when the
        sensor saw no seam. Keys arrive in increasing order."""
        self._last_key = max(self._last_key, key_s)
        if deviation is None:
            return
        if self._keys and key_s <= self._keys[-1]:
            return  # not ahead of the last one (a halted torch): nothing new
        self._keys.append(float(key_s))
        self._deviations.append(np.asarray(deviation, dtype=float))
        self._last_found = float(key_s)

    def step(self, s: float, travel) -> TrackStep:
        """The correction for the torch at arc length ``s`` [m] moving along ``travel`` (3,)."""
        if not self._keys:
            return self._result(TrackStatus.WAITING, "No seam reading yet.", 0.0)
        # how far the sensor (a look-ahead beyond the torch) went since it saw the seam
        lost_for = max(0.0, s + self.lookahead - self._last_found) \
            if self._last_key > self._last_found else 0.0
        if self._start is None:  # the programmed start is on the seam (taught or searched)
            self._start = float(s)
            if s < self._keys[0]:
                self._keys.insert(0, self._start)
                self._deviations.insert(0, np.zeros(3))
        if s > self._last_found:
            return self._result(TrackStatus.LOST, (
                f"The seam was lost for {m_to_mm(lost_for):.1f} mm, more than the sensor's "
                f"look-ahead of {m_to_mm(self.lookahead):g} mm: the torch is past the last "
                "point seen."), lost_for)
        target = self._deviation_at(s)
        travel = np.asarray(travel, dtype=float)
        travel = travel / np.linalg.norm(travel)
        target = target - (target @ travel) * travel  # along the travel is the timing's
        status = TrackStatus.BRIDGING if self._last_key > self._last_found else \
            TrackStatus.TRACKING
        size = float(np.linalg.norm(target))
        if size > self.limits.max_offset:
            target *= self.limits.max_offset / size
            status = TrackStatus.LIMITED
        self._approach(target)
        messages = {
            TrackStatus.TRACKING: "Tracking the seam.",
            TrackStatus.BRIDGING: f"Bridging: the sensor has not seen the seam for "
                                  f"{m_to_mm(lost_for):.1f} mm.",
            TrackStatus.LIMITED: f"The seam is {m_to_mm(size):.1f} mm off the programmed path, "
                                 f"more than max {m_to_mm(self.limits.max_offset):g} mm: the "
                                 "correction is held at the bound.",
        }
        return self._result(status, messages[status], lost_for)

    def hold(self) -> TrackStep:
        """The correction coming to rest where it is (a stop along the path): its speed
        brought to zero within the acceleration bound."""
        speed = float(np.linalg.norm(self.velocity))
        if speed > 0:
            self.velocity = self.velocity * max(0.0, 1 - self.limits.max_accel * self.period
                                                / speed)
        self.correction = self.correction + self.velocity * self.period
        return self._result(TrackStatus.LOST, "Holding the correction while stopping.", 0.0)

    # ------------------------------------------------------------------ internals
    def _deviation_at(self, s: float) -> np.ndarray:
        keys = self._keys
        i = bisect.bisect_right(keys, s)
        if i == 0:
            return self._deviations[0].copy()  # before the first point seen: as there
        if i == len(keys):
            return self._deviations[-1].copy()
        u = (s - keys[i - 1]) / (keys[i] - keys[i - 1])
        return (1 - u) * self._deviations[i - 1] + u * self._deviations[i]

    def _approach(self, target: np.ndarray) -> None:
        limits, dt = self.limits, self.period
        error = target - self.correction
        distance = float(np.linalg.norm(error))
        if distance > 0:
            # the speed from which braking at max_accel, one step at a time, ends on the
            # target: v^2 / 2a + v dt / 2 <= distance
            a = limits.max_accel
            braking = (math.sqrt((a * dt) ** 2 + 8 * a * distance) - a * dt) / 2
            speed = min(limits.gain * distance / dt, limits.max_speed, braking)
            wanted = error * (speed / distance)
        else:
            wanted = np.zeros(3)
        change = wanted - self.velocity
        size = float(np.linalg.norm(change))
        if size > limits.max_accel * dt:
            change *= limits.max_accel * dt / size
        self.velocity = self.velocity + change
        self.correction = self.correction + self.velocity * dt

    def _result(self, status: TrackStatus, message: str, lost_for: float) -> TrackStep:
        return TrackStep(status, message, self.correction.copy(), self.velocity.copy(), lost_for)
