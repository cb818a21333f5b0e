"""The timed joint trajectory every planner produces, every output streams and every plot draws.

A :class:`Trajectory` has strictly increasing times [s] at a fixed rate,
joints [rad] and joint velocities [rad/s], plus the planned TCP positions [m].
Its last sample is at rest.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from errors import ControllerError, InputError

# Longest trajectory [s] (a leg's walk of many steps, a slow seam): one hour.
MAX_DURATION_S = 3600.0
# Most samples of one trajectory: an hour at the default 100 Hz (17 MB of ER50 joints).
MAX_SAMPLES = 360_000


class TrajectoryError(ControllerError):
    """Trajectories that cannot be played one after another (a programming error upstream)."""


class TrajectoryTooLongError(InputError):
    """A motion longer than a trajectory may be, refused before its samples exist."""


def check_length(duration_s: float, dt: float, what: str = "the motion") -> None:
    """TrajectoryTooLongError unless duration_s [s] <= MAX_DURATION_S and the samples
    every dt [s] number at most MAX_SAMPLES."""
    samples = duration_s / dt + 1
    if not within_length(duration_s, dt):
        raise TrajectoryTooLongError(
            f"{what} would take {duration_s:.6g} s ({samples:.6g} samples at {1 / dt:g} Hz): "
            f"allowed at most {MAX_DURATION_S:g} s and {MAX_SAMPLES} samples per trajectory")


def within_length(duration_s: float, dt: float) -> bool:
    """Whether :func:`check_length` lets duration_s [s] at dt [s] pass (NaN does not)."""
    return duration_s <= MAX_DURATION_S and duration_s / dt + 1 <= MAX_SAMPLES


def within_lengths(durations_s, dt: float) -> np.ndarray:
    """:func:`within_length` of each of an array of durations [s], at once."""
    durations_s = np.asarray(durations_s, float)
    return (durations_s <= MAX_DURATION_S) & (durations_s / dt + 1 <= MAX_SAMPLES)


@dataclass(frozen=True)
class Trajectory:
    times: np.ndarray  # (N,) [s], strictly increasing, times[0] == 0
    q: np.ndarray  # (N, n) [rad]
    qd: np.ndarray  # (N, n) [rad/s]
    joint_names: tuple[str, ...]
    rate_hz: float
    tcp: np.ndarray | None = None  # (N, 3) planned TCP positions [m], when known

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def __len__(self) -> int:
        return len(self.times)


def at_rest(model, q, dt) -> Trajectory:
    """One sample at joints q [rad]: a motion that stays where it is."""
    q = np.asarray(q, float)[None, :]
    return Trajectory(np.zeros(1), q.copy(), np.zeros_like(q), model.joint_names, 1.0 / dt,
                      model.fk(q)[:, :3, 3])


def sampled_trajectory(model, times, q, tcp, dt) -> Trajectory:
    """Trajectory from sampled joints (velocities: :func:`central_velocities`)."""
    return Trajectory(times, q, central_velocities(q, dt), model.joint_names, 1.0 / dt, tcp)


def central_velocities(q, dt) -> np.ndarray:
    """Joint velocities [rad/s] by central differences, zero at both (resting) ends."""
    qd = np.zeros_like(q)
    if len(q) > 2:
        qd[1:-1] = (q[2:] - q[:-2]) / (2 * dt)
    return qd


def concatenate(parts: Sequence[Trajectory]) -> Trajectory:
    """Trajectories played one after the other; each must start where the previous one ends.

    All parts share one rate and end at rest, so each later part's first sample
    (the previous end) is dropped and the times run on without a gap. A part of
    one sample (a segment that stays where it is) adds nothing.
    """
    parts = [p for p in parts if p is not None and len(p)]
    if not parts:
        raise TrajectoryError("nothing to concatenate: every part is empty")
    rate = parts[0].rate_hz
    if any(p.rate_hz != rate for p in parts):
        rates = ", ".join(f"{p.rate_hz:g}" for p in parts)
        raise TrajectoryError(f"trajectories at different rates ({rates} Hz) cannot be "
                              "concatenated: all parts need one rate")
    check_length((sum(len(p) for p in parts) - len(parts)) / rate, 1.0 / rate, "the path")
    q = [parts[0].q]
    qd = [parts[0].qd]
    tcp = [parts[0].tcp]
    q_end = parts[0].q[-1]  # kept apart: a one-sample part appends nothing
    for number, part in enumerate(parts[1:], start=2):
        gap = float(np.max(np.abs(part.q[0] - q_end)))
        if gap > 1e-6:
            raise TrajectoryError(f"part {number} starts {gap:.3g} rad away from where part "
                                  f"{number - 1} ends: allowed 1e-06 rad")
        q.append(part.q[1:])
        qd.append(part.qd[1:])
        tcp.append(None if part.tcp is None else part.tcp[1:])
        q_end = part.q[-1]
    q = np.vstack(q)
    times = np.arange(len(q)) / rate
    tcp = None if any(t is None for t in tcp) else np.vstack(tcp)
    return Trajectory(times, q, np.vstack(qd), parts[0].joint_names, rate, tcp)


class SampledPlan:
    """A plan known only by its samples (times [s], q [rad], qd [rad/s]; no TCP path), as
    :mod:`motion.stopping` reads a trajectory: what a ROS 2 node holds of the plan it
    delivers."""

    def __init__(self, times, q, qd):
        self.times, self.q, self.qd, self.tcp = times, q, qd, None


class JointPath:
    """A trajectory's joint path q(s) [rad] as a smooth function of its time s [s]: the cubic
    Hermite interpolant through the samples' positions and velocities (equal to them at
    every sample). Stops (:mod:`motion.stopping`) and speed caps (:mod:`motion.speed_cap`)
    replay it at another pace."""

    def __init__(self, times, q, qd):
        self.times = np.asarray(times, dtype=float)
        self.q = np.asarray(q, dtype=float)
        self.qd = np.asarray(qd, dtype=float)
        self.end = float(self.times[-1])

    def at(self, s) -> np.ndarray:
        """q at path times s (an array, (m,) -> (m, n)); clamped to the plan's ends."""
        i, h, u = self._segments(s)
        u2, u3 = u * u, u * u * u
        return ((2 * u3 - 3 * u2 + 1) * self.q[i] + (u3 - 2 * u2 + u) * h * self.qd[i]
                + (3 * u2 - 2 * u3) * self.q[i + 1] + (u3 - u2) * h * self.qd[i + 1])

    def velocity(self, s) -> np.ndarray:
        """dq/ds at path times s [rad/s, (m,) -> (m, n)]: the interpolant's own derivative."""
        i, h, u = self._segments(s)
        u2 = u * u
        return ((6 * u2 - 6 * u) * self.q[i] / h + (3 * u2 - 4 * u + 1) * self.qd[i]
                + (6 * u - 6 * u2) * self.q[i + 1] / h + (3 * u2 - 2 * u) * self.qd[i + 1])

    def _segments(self, s):
        """Each path time's segment index, its length [s] and where in it (0..1), as columns;
        clamped to the plan's ends."""
        s = np.clip(np.asarray(s, dtype=float), self.times[0], self.end)
        i = np.clip(np.searchsorted(self.times, s, side="right") - 1, 0, len(self.times) - 2)
        h = (self.times[i + 1] - self.times[i])[:, None]
        return i, h, (s[:, None] - self.times[i][:, None]) / h
