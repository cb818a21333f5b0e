"""How a plan reaches a joint_trajectory_controller: in pieces it accepts and cannot lose.

The released controllers (Humble, Jazzy, Kilted) subscribe with the system-default QoS,
best effort under Fast DDS, so a message of thousands of points (megabytes of fragments)
is often lost whole; they reject a trajectory that ends with a non-zero velocity; and a
new trajectory replaces the running one on arrival, after which the controller follows
the new message's own segments (or, before its first point, a spline from its state at
arrival). Delivery is built on those three rules:

* **Few points.** Only the plan's knots are sent (:mod:`motion.hermite_knots`: a subset of
  its samples that the controller's cubic interpolation turns back into the plan within
  0.01 mm at the TCP). A weld seam of 19,158 samples is 31 points.
* **Pieces that end at rest.** A plan with more knots than a message should carry is sent
  as pieces of at most ``max_points`` points, all stamped with the plan's start, so that
  each one agrees with the others wherever they overlap. Each piece but the last ends with
  a *tail*: the stopping segment from its last knot (:mod:`motion.stopping`, the stop's
  deceleration along the same path, ending at zero velocity), which the controller accepts
  and follows only if the next piece never arrives: a lost piece is a controlled stop.
* **Sent ahead, more than once.** Piece ``k + 1`` starts at a knot at least
  :data:`BEHIND_S` before it is first sent and is sent :data:`COPIES` times, from
  :data:`AHEAD_S` before piece ``k``'s tail would begin: on arrival the controller is on
  one of its segments (at the same place as on the piece it replaces), and an identical copy
  replacing it changes nothing.

:class:`FollowCheck` judges from ``/joint_states`` whether the controller follows: at the
latest :data:`START_CONFIRM_S` after the stamp, the robot is where the plan has it (within
:data:`FOLLOW_TOLERANCE_RAD`), or, while the plan has barely moved, still at the start.

numpy only: the ROS 2 node imports it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from motion.stopping import stopping_segment
from motion.trajectory import JointPath, SampledPlan

MAX_POINTS = 1000  # a message's points (knots and tail): ~100 KiB, delivered whole
AHEAD_S = 1.0  # piece k + 1 is first sent this long before piece k's tail [s]
COPIES = 3  # ... and sent this many times,
COPY_INTERVAL_S = 0.2  # this far apart [s]
BEHIND_S = 0.5  # its first knot lies this long before its first sending [s]
MIN_SPAN_S = 0.5  # each piece reaches this far past the next one's first sending [s]
START_CONFIRM_S = 0.5  # the robot follows the plan this long after its stamp [s]
# Farther than this from where the plan has it, the robot is not following (a lost piece,
# an ignored trajectory, a fault); well above a controller's lag at the planner's speeds.
FOLLOW_TOLERANCE_RAD = 0.02
STILL_RAD = 1e-3  # "still at the start": the tolerance a start is held to


@dataclass(frozen=True)
class Piece:
    """One message of a plan's delivery: its points' times count from the plan's stamp."""

    times: np.ndarray  # (M,) [s] from the stamp
    q: np.ndarray  # (M, n) [rad]
    qd: np.ndarray  # (M, n) [rad/s]
    send_s: float  # when it is first sent [s from the stamp]; <= 0 for the first
    tail_s: float  # where its tail begins (its last knot) [s]; inf for the last piece

    @property
    def end_s(self) -> float:
        return float(self.times[-1])


def split(times, q, qd, knots, decel, max_points: int = MAX_POINTS) -> list[Piece]:
    """The pieces of a plan (times [s] from 0, uniform; q, qd; its knots' indices) for
    messages of at most ``max_points`` points (a piece is longer only where its knots are so
    dense that it would not reach past the next piece's sending; tails are the stop's
    deceleration, ``decel`` [rad/s^2, (n,)])."""
    times = np.asarray(times, dtype=float)
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    knots = np.asarray(knots, dtype=np.int64)
    knot_times = times[knots]
    budget = max(max_points // 2, 2)  # half for the knots, the rest left to the tail
    pieces = []
    first, send_s = 0, -np.inf
    while True:
        last = min(first + budget - 1, len(knots) - 1)
        reach = max(knot_times[first] + AHEAD_S + BEHIND_S + MIN_SPAN_S, send_s + MIN_SPAN_S
                    + AHEAD_S)
        last = max(last, min(int(np.searchsorted(knot_times, reach)), len(knots) - 1))
        chosen = knots[first:last + 1]
        if last == len(knots) - 1:
            pieces.append(Piece(times[chosen], q[chosen], qd[chosen], send_s, np.inf))
            return pieces
        tail_s = float(knot_times[last])
        tail_times, tail_q, tail_qd = _tail(times, q, qd, int(knots[last]), decel)
        pieces.append(Piece(np.concatenate([times[chosen], tail_s + tail_times]),
                            np.vstack([q[chosen], tail_q]), np.vstack([qd[chosen], tail_qd]),
                            send_s, tail_s))
        send_s = tail_s - AHEAD_S
        # (it may start where this one did: each piece still ends later, as ``reach`` grows)
        first = int(np.searchsorted(knot_times, send_s - BEHIND_S, side="right")) - 1


def _tail(times, q, qd, index: int, decel):
    """A piece's tail after sample ``index``: the stop's deceleration along the path, ending
    at zero velocity (times [s] from the sample, q, qd). Slow enough to hold at once (no
    stopping samples), one point at rest half a period on along the path: a constant
    deceleration within the limit comes to rest there, and the controller accepts a
    trajectory only if it ends with zero velocity."""
    tail = stopping_segment(SampledPlan(times, q, qd), index, decel, splined=True)
    if len(tail.times):
        return tail.times, tail.q, tail.qd
    period = float(times[1] - times[0])
    at_rest = JointPath(times, q, qd).at(np.array([float(times[index]) + period / 2]))
    return np.array([period]), at_rest, np.zeros_like(at_rest)


def sending_times(pieces: list[Piece]) -> list[tuple[float, int]]:
    """(when [s from the stamp], piece index) of every sending after the first piece's,
    in order."""
    return sorted((piece.send_s + c * COPY_INTERVAL_S, k)
                  for k, piece in enumerate(pieces) if k > 0 for c in range(COPIES))


class Verdict(enum.Enum):
    WAITING = "waiting"  # before the confirmation time, or still at the start of a slow start
    FOLLOWING = "following"
    NOT_STARTED = "not started"  # still at the start where the plan has moved on
    OFF_PLAN = "off the plan"  # moved, but not where the plan has it


class FollowCheck:
    """Whether ``/joint_states`` shows the controller following a plan, from its stamp."""

    def __init__(self, times, q, qd):
        self._path = JointPath(times, q, qd)
        self._start = np.asarray(q[0], dtype=float)
        self.end_s = float(times[-1])  # the plan's duration [s]

    def expected(self, t_s: float) -> np.ndarray:
        """Where the plan has the robot [rad] ``t_s`` after its stamp (its ends outside)."""
        return self._path.at(np.array([t_s]))[0]

    def still(self, q_reported) -> bool:
        """Whether the robot is still at the plan's start."""
        return float(np.abs(np.asarray(q_reported, dtype=float) - self._start).max()) <= STILL_RAD

    def verdict(self, t_s: float, q_reported) -> tuple[Verdict, float]:
        """The verdict on a report stamped ``t_s`` after the plan's stamp, and its distance
        from the plan then [rad, the largest joint's]."""
        q_reported = np.asarray(q_reported, dtype=float)
        gap = float(np.abs(q_reported - self.expected(t_s)).max())
        if gap <= FOLLOW_TOLERANCE_RAD:
            return Verdict.FOLLOWING, gap
        if t_s < START_CONFIRM_S:
            return Verdict.WAITING, gap
        return (Verdict.NOT_STARTED if self.still(q_reported) else Verdict.OFF_PLAN), gap
