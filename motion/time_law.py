"""Time laws s(t): how fast a motion runs along its path parameter s from 0 to 1."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from errors import ControllerError
from motion.trajectory import check_length

# Slowest path speed ds/dt [1/s] accepted at an interior node of a speed grid: the whole
# path (s from 0 to 1) at this speed would take 1e9 s, some thirty years.
MIN_NODE_SPEED = 1e-9


class StandstillError(ControllerError):
    """A speed grid that comes to rest inside the path: the motion would never arrive."""

    def __init__(self, node: int, s: float):
        super().__init__(f"the path speed falls to zero at s = {s:.6f} (node {node}), inside "
                         "the path: allowed only at its ends")
        self.node = node
        self.s = s


@dataclass(frozen=True)
class TimeLaw:
    """s(t) from 0 to 1, piecewise constant acceleration, at rest at both ends."""

    t: np.ndarray  # (M+1,) knot times [s]
    s: np.ndarray  # (M+1,) path parameter at the knots
    v: np.ndarray  # (M+1,) ds/dt at the knots [1/s]
    a: np.ndarray  # (M,) d2s/dt2 in each piece [1/s^2]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def stretched(self, factor: float) -> TimeLaw:
        """The same motion played ``factor`` times slower."""
        return TimeLaw(self.t * factor, self.s, self.v / factor, self.a / factor**2)

    def on_period(self, dt: float) -> TimeLaw:
        """Stretched (never shortened) so that the duration is a whole number of periods."""
        periods = max(math.ceil(self.duration / dt - 1e-9), 1)
        return self.stretched(periods * dt / self.duration)

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times, s and ds/dt every ``dt``; the duration must be on the period.

        TrajectoryTooLongError, before anything is allocated, for a motion longer than
        a trajectory may be (:func:`motion.trajectory.check_length`)."""
        check_length(self.duration, dt)
        count = round(self.duration / dt)
        times = np.arange(count + 1) * dt
        piece = np.minimum(np.maximum(np.searchsorted(self.t, times, side="right") - 1, 0),
                           len(self.a) - 1)  # np.clip, without its checks on ints
        tau = times - self.t[piece]
        s = self.s[piece] + self.v[piece] * tau + 0.5 * self.a[piece] * tau**2
        v = self.v[piece] + self.a[piece] * tau
        s[-1], v[-1] = 1.0, 0.0
        return times, np.clip(s, 0.0, 1.0), np.maximum(v, 0.0)


def trapezoid(v_max: float, a_max: float) -> TimeLaw:
    """Fastest rest-to-rest s: 0 -> 1 with |ds/dt| <= v_max, |d2s/dt2| <= a_max."""
    if v_max * v_max >= a_max:  # triangle: the peak speed is never reached
        t_ramp = math.sqrt(1.0 / a_max)
        peak = a_max * t_ramp
        return TimeLaw(np.array([0.0, t_ramp, 2 * t_ramp]), np.array([0.0, 0.5, 1.0]),
                       np.array([0.0, peak, 0.0]), np.array([a_max, -a_max]))
    t_ramp = v_max / a_max
    s_ramp = 0.5 * v_max * t_ramp
    t_cruise = (1.0 - 2 * s_ramp) / v_max
    return TimeLaw(np.array([0.0, t_ramp, t_ramp + t_cruise, 2 * t_ramp + t_cruise]),
                   np.array([0.0, s_ramp, 1.0 - s_ramp, 1.0]),
                   np.array([0.0, v_max, v_max, 0.0]), np.array([a_max, 0.0, -a_max]))


def law_from_grid(s: np.ndarray, u: np.ndarray) -> TimeLaw:
    """Time law through nodes s with squared speeds u [1/s^2] (s'' constant between nodes).

    Only the two end nodes may be at rest: a zero (or vanishing) speed inside the
    path would take an infinite time, and raises :class:`StandstillError` instead.
    A grid of two nodes (both at rest) has no interior to move through.
    """
    v = np.sqrt(np.maximum(u, 0.0))
    ds = np.diff(s)
    if len(s) < 3:
        raise StandstillError(len(s) - 1, float(s[-1]))
    resting = np.flatnonzero(v[1:-1] <= MIN_NODE_SPEED)
    if resting.size:
        node = int(resting[0]) + 1
        raise StandstillError(node, float(s[node]))
    dt = 2.0 * ds / (v[:-1] + v[1:])
    a = (v[1:] - v[:-1]) / dt
    return TimeLaw(np.concatenate([[0.0], np.cumsum(dt)]), s, v, a)
