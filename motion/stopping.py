"""Stopping along the path: the samples that bring a running trajectory to rest.

A pause or a stop never ends a motion with a step to zero speed. The robot is
at sample k of a planned trajectory, moving; the stopping segment plays the
rest of the *same* joint path q(s) at a path time s that slows from the plan's
pace to rest, so the TCP stays on the line, circle or weave it was on (a weave
slows with the path and the torch comes to rest on the weave's path, never
weaving in place).

Each step is the shortest the joints allow (greedy, hence the quickest stop):
with the sample period h and the path times s_{j-1}, s_j already delivered,
the next one s_{j+1} = s_j + delta is the smallest delta in [0, s_j - s_{j-1}]
for which every joint's second difference stays within its deceleration limit,

    |q(s_{j+1}) - 2 q(s_j) + q(s_{j-1})| <= decel * h^2,

the same measure a drive's following error (or a test reading the samples)
applies. Slowing down only ever shrinks the path's own curvature term (it
scales with the square of the pace), so a step at the previous pace stays
feasible and the search always has an answer; the segment ends at the first
step where holding (delta = 0) is within the limit, or at the plan's end.

q(s) between the plan's samples is the cubic Hermite interpolant through their
positions and velocities (:class:`motion.trajectory.JointPath`): equal to the plan at
every sample, smooth between them (a 250 mm/s MoveL's stopping samples stay on its line
within 0.01 mm: tests/test_controlled_stop.py). The code is numpy only, so a process without the
Robotics Toolbox or numba (an output's child, a ROS node whose parent died)
computes the same stop.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from motion.trajectory import JointPath

# Candidates tried per step, then again between the last infeasible and the first
# feasible one: the step is found to 1/32^2 of the previous pace.
_CANDIDATES = 33
# The limit used, as a share of the joint's: a hair below it, so that round-off in the
# search never lands a second difference just above the limit.
_LIMIT_SHARE = 0.999
# A stop from any pace the planner allows ends well within this many steps.
_MAX_STEPS = 1_000_000


class StopKind(enum.Enum):
    """How hard a motion is brought to rest (always along its path)."""

    PAUSE = "pause"  # within every joint's acceleration limit (``max_accel_deg_s2``)
    STOP = "stop"  # the quickest the joints allow: their ``max_decel_deg_s2`` (default: accel)


def deceleration(model, kind: StopKind) -> np.ndarray:
    """The per-joint deceleration limit [rad/s^2] a stop of ``kind`` keeps."""
    return np.asarray(model.max_accel if kind is StopKind.PAUSE else model.max_decel, float)


@dataclass(frozen=True)
class StopReport:
    """How a stream was brought to rest: for the result, the operator and the recording."""

    kind: StopKind
    duration_s: float  # from the last planned sample to rest [s]
    tcp_distance_m: float  # along the planned TCP path [m]
    samples: int  # stopping samples delivered
    rest_index: int  # the plan's last sample at or before the rest point
    rest_path_time_s: float = 0.0  # where on the plan's time axis it rests [s]

    def sentence(self) -> str:
        if self.samples == 0:
            return "it was at rest"
        return (f"decelerated along the path for {self.duration_s:.2f} s "
                f"({self.tcp_distance_m * 1000:.1f} mm at the TCP)")


@dataclass(frozen=True)
class StopSample:
    """One sample of a stopping segment."""

    path_time_s: float  # where on the plan's time axis it lies [s]
    q: np.ndarray  # (n,) [rad]
    qd: np.ndarray  # (n,) [rad/s]
    dt_s: float | None = None  # after the sample before it [s]; None: one period


@dataclass(frozen=True)
class StoppingSegment:
    """A whole stopping segment: the samples after the one the robot is at, one period apart,
    the last at rest."""

    times: np.ndarray  # (M,) [s] after the sample the stop starts from (h, 2h, ...; splined:
    # the last one at its exact rest)
    q: np.ndarray  # (M, n) [rad]
    qd: np.ndarray  # (M, n) [rad/s]
    path_times: np.ndarray  # (M,) [s] the plan's time of each sample
    rest_path_time_s: float  # where on the plan it comes to rest [s]
    tcp_distance_m: float  # TCP path length from the stop's start to rest [m], when known

    @property
    def duration_s(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0


def stopping_samples(trajectory, index: int, decel,
                     after: tuple[float, float] | None = None,
                     splined: bool = False) -> Iterator[StopSample]:
    """The samples that follow sample ``index`` of ``trajectory`` (the last one delivered) to
    bring the robot to rest along its path, each joint within ``decel`` [rad/s^2, (n,)].

    ``after``: the path times of the last two samples delivered, when they were stopping
    samples themselves (a stop that follows a pause's deceleration); default those of
    samples ``index - 1`` and ``index``.

    ``splined``: the receiver splines through positions and velocities (a ros2_control
    controller) rather than holding each sample. It passes the last sample with the path's
    own velocity v, so the deceleration starts there, not between the last two samples: the
    first step keeps |q1 - q - v h| <= decel h^2 / 2. And the sample at rest is not one
    period after the one before it: a spline from that one's velocity to rest within a
    period would brake up to 3x harder than the limit (the greedy's last step can be tiny).
    It lies where and when a constant deceleration within every joint's limit from there
    comes to rest (``StopSample.dt_s``), a little further along the path.

    Yields nothing when the robot is already at rest there (or at the plan's end). Lazy: an
    output computes each sample just before it is due.
    """
    times = np.asarray(trajectory.times, dtype=float)
    if len(times) < 2 or index < 1 or index >= len(times) - 1:
        return
    path = JointPath(times, trajectory.q, trajectory.qd)
    period = float(times[1] - times[0])
    bound = np.asarray(decel, dtype=float) * _LIMIT_SHARE * period ** 2
    after = (float(times[index - 1]), float(times[index])) if after is None else after
    steps = _path_steps(path, after, bound, splined)
    current = next(steps, None)
    if current is None:
        return
    before = path.at(np.array([after[1]]))[0]
    # the sample before ``current``: its path time, joints and velocity (the first: the
    # last delivered, at the path's own velocity at its pace)
    pace = (after[1] - after[0]) / period
    last = (after[1], before, path.velocity(np.array([after[1]]))[0] * pace)
    for following in steps:  # each sample's velocity by central differences
        qd = (following[1] - before) / (2 * period)
        yield StopSample(current[0], current[1], qd)
        last = (current[0], current[1], qd)
        before, current = current[1], following
    if not splined:
        yield StopSample(current[0], current[1], np.zeros_like(current[1]))
        return
    yield _rest_for_a_spline(path, *last, current[0],
                             np.asarray(decel, dtype=float) * _LIMIT_SHARE, period)


def _rest_for_a_spline(path: JointPath, s: float, q, qd, s_greedy: float, decel,
                       period: float) -> StopSample:
    """The sample at rest after the one at path time ``s`` (joints ``q``, velocity ``qd``):
    a constant deceleration, the joint nearest its limit setting its time tau, rests tau
    later, half of tau's travel at that velocity on; found along the path (beyond
    ``s_greedy``, the greedy's own rest, or before it) by bisection on that joint."""
    share = np.abs(qd) / decel
    j = int(np.argmax(share))
    tau = float(share[j])
    if tau <= 0.0:  # (at rest already: one period on, where it is)
        return StopSample(s, np.array(q, dtype=float), np.zeros_like(qd), period)
    travel = abs(float(qd[j])) * tau / 2
    direction = math.copysign(1.0, float(qd[j]))
    # the travel lies within: it is under a period at the path's pace (tau <= 1.5 periods
    # where holding became feasible), the path's pace at most one
    low, high = s, min(path.end, s + 4 * max(s_greedy - s, period))
    if direction * (path.at(np.array([high]))[0][j] - q[j]) >= travel:
        for _ in range(40):  # to far below a nanometre of the joint's travel
            middle = (low + high) / 2
            if direction * (path.at(np.array([middle]))[0][j] - q[j]) < travel:
                low = middle
            else:
                high = middle
    rest = high  # (short of the travel only where the plan ends: at rest there)
    return StopSample(rest, path.at(np.array([rest]))[0], np.zeros_like(qd), tau)


def _path_steps(path: JointPath, after: tuple[float, float], bound,
                splined: bool) -> Iterator[tuple[float, np.ndarray]]:
    """(path time, joints) of each sample after the two at path times ``after`` until
    holding is within the bound."""
    s_prev, s_cur = after
    p_prev, p_cur = path.at(np.array([s_prev, s_cur]))
    step_bound = bound
    if splined:  # the first step measured from the velocity at the last sample:
        # a point one period back along it, and half the bound (see stopping_samples)
        p_prev = p_cur - path.velocity(np.array([s_cur]))[0] * (s_cur - s_prev)
        step_bound = bound / 2
    for _ in range(_MAX_STEPS):
        if s_cur >= path.end:
            return
        s_next, p_next = _next_step(path, s_prev, s_cur, p_prev, p_cur, step_bound)
        if s_next == s_cur:  # holding here keeps every joint within its limit: at rest
            return
        yield s_next, p_next
        s_prev, s_cur, p_prev, p_cur, step_bound = s_cur, s_next, p_cur, p_next, bound
    raise RuntimeError("the stopping segment did not converge")  # unreachable: see _MAX_STEPS


def _next_step(path: JointPath, s_prev, s_cur, p_prev, p_cur, bound):
    """The next path time (the smallest advance within the bound) and its joints."""
    pace = s_cur - s_prev
    lo, hi = s_cur, min(s_cur + pace, path.end)
    best = None
    for _ in range(2):  # a coarse grid over the pace, then a fine one inside its step
        candidates = np.linspace(lo, hi, _CANDIDATES)
        joints = path.at(candidates)
        excess = np.max(np.abs(joints - 2 * p_cur + p_prev) / bound, axis=1)
        feasible = np.flatnonzero(excess <= 1.0)
        if len(feasible) == 0:
            # The feasible advances fell between two candidates (a splined first step, its
            # half bound narrower than the grid: seen, 2.99x the limit taken) or round-off:
            # the gentlest, then the fine grid around it.
            k = int(np.argmin(excess))
            best = float(candidates[k]), joints[k]
            lo, hi = (float(candidates[max(k - 1, 0)]),
                      float(candidates[min(k + 1, _CANDIDATES - 1)]))
            continue
        k = int(feasible[0])
        best = float(candidates[k]), joints[k]
        if k == 0:
            break
        lo, hi = float(candidates[k - 1]), float(candidates[k])
    return best


def stopping_segment(trajectory, index: int, decel, splined: bool = False) -> StoppingSegment:
    """The whole stopping segment after sample ``index`` (see :func:`stopping_samples`):
    for an output that hands it to a controller in one piece, and for tests."""
    samples = list(stopping_samples(trajectory, index, decel, splined=splined))
    n = np.asarray(trajectory.q).shape[1]
    period = float(trajectory.times[1] - trajectory.times[0]) if len(trajectory.times) > 1 \
        else 0.0
    path_times = np.array([s.path_time_s for s in samples])
    start = float(trajectory.times[index]) if samples else 0.0
    rest = float(path_times[-1]) if samples else start
    return StoppingSegment(
        times=sample_times(samples, period),
        q=np.array([s.q for s in samples]).reshape(-1, n),
        qd=np.array([s.qd for s in samples]).reshape(-1, n),
        path_times=path_times,
        rest_path_time_s=rest,
        tcp_distance_m=tcp_distance(trajectory, start, rest),
    )


def sample_times(samples, period: float) -> np.ndarray:
    """Each stopping sample's time after the sample the stop starts from [s]."""
    return np.cumsum([period if s.dt_s is None else s.dt_s for s in samples], dtype=float)


def rest_index(trajectory, path_time_s: float) -> int:
    """The plan's last sample at or before a path time [s]."""
    times = np.asarray(trajectory.times, dtype=float)
    return int(np.clip(np.searchsorted(times, path_time_s + 1e-12, side="right") - 1, 0,
                       len(times) - 1))


def tcp_distance(trajectory, s_from: float, s_to: float) -> float:
    """The planned TCP path's length between two of the plan's times [m] (0 without TCP)."""
    tcp = getattr(trajectory, "tcp", None)
    if tcp is None or s_to <= s_from:
        return 0.0
    times = np.asarray(trajectory.times, dtype=float)
    tcp = np.asarray(tcp, dtype=float)
    inside = (times > s_from) & (times < s_to)
    points = np.vstack([_tcp_at(times, tcp, s_from), tcp[inside], _tcp_at(times, tcp, s_to)])
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _tcp_at(times, tcp, s) -> np.ndarray:
    return np.array([np.interp(s, times, tcp[:, axis]) for axis in range(tcp.shape[1])])


def braking_distance(speed: float, decel: float, delay_s: float = 0.0) -> float:
    """How far [m] (or [rad]) something at ``speed`` [/s] travels to rest braking at
    ``decel`` [/s^2] after ``delay_s`` [s] at its speed (a loop's one sample before the brake
    shows): ``v delay + v^2 / (2 a)``."""
    speed = abs(float(speed))
    return speed * delay_s + speed * speed / (2.0 * decel)


def braking_speed(distance: float, decel: float, delay_s: float = 0.0) -> float:
    """The highest speed [/s] that comes to rest within ``distance`` braking at ``decel``
    [/s^2] after ``delay_s`` [s]: :func:`braking_distance`'s inverse (0 for no distance)."""
    if distance <= 0.0:
        return 0.0
    return decel * (math.sqrt(delay_s * delay_s + 2.0 * distance / decel) - delay_s)
