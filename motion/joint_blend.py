"""MoveJ after MoveJ with a zone: the corner rounded in joint space instead of stopping there.

The zone is a TCP distance, as in RAPID's zonedata: on the joint-space line into the
corner the blend starts where the TCP is r from the programmed point, on the line
out of it it ends where the TCP is r from it again (r clamped to half the shorter of
the two moves' TCP chords, and each end kept in the half of its move next to the
corner, so that two zones never overlap). Between them runs a quadratic Bezier curve
in joint space whose middle control point is the corner's joints: it is tangent to
both lines (the path, taken by its length, has a continuous dq/ds, so the joint
velocities are continuous), and it lies in the convex hull of three in-range joint
vectors, so inside the joint ranges. The TCP's distance from the point is checked
on the curve; a curve that strays further than r is redone with half the radius
(at most :data:`RADIUS_HALVINGS` times), then the corner is fine. A corner whose
joint directions turn back by more than :data:`motion.blend.MAX_BLEND_TURN_DEG`
is fine. A run of blended moves that the joints cannot take, or that would take longer
than stopping at its corners (a short move into a turn of other joints: 1.28 s against
1.17 s seen), stops at them instead: a zone never makes a motion slower or refused. The
whole run of blended moves is timed as one path: the time-optimal speed under the
joints' speed limits (each move's at its own share), their accelerations along the curve
(:func:`motion.chain_plan.curvature_limit`) and along the path
(:func:`motion.retiming.slowed_law`), then checked on the samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motion.blend import MAX_BLEND_TURN_DEG, MIN_ZONE_M
from motion.chain_plan import BLEND_NODES, MAX_GRID_NODES, MIN_GRID_NODES, curvature_limit
from motion.movej import movej_trajectory
from motion.retiming import (
    LIMIT_MARGIN,
    MAX_RETIMING_ROUNDS,
    limit_ratios,
    slowed_law,
    speed_limit_curve,
    stalled,
    stretch_factor,
    within_limits,
)
from motion.time_law import StandstillError
from motion.trajectory import Trajectory, concatenate, sampled_trajectory

# Samples along a move's half where the TCP's distance from the corner is looked up.
SEARCH_SAMPLES = 129
# Samples of a blend curve: the check of the TCP's distance, and its length table (dense:
# the table's knots are small kinks in dq/ds, which sampled accelerations feel).
CURVE_SAMPLES = 129
LENGTH_TABLE = 1025
RADIUS_HALVINGS = 6
# The blend's ends are interpolated between searched samples: the TCP may be this much
# further from the point than the radius there [m].
RADIUS_TOLERANCE_M = 1e-6
# Grid of the speed limit curve: a node every this much path length (seconds at full
# joint speed: the metric weighs each joint by its speed limit).
GRID_STEP_S = 0.004
# The path's own bound on s'' [1/s^2]: none (the joints' accelerations bound it).
NO_PATH_ACCEL = 1e12
# Below this excess over a limit, retiming stretches on even when a round gained little.
SAMPLING_EXCESS = 1.02


@dataclass(frozen=True)
class JointMove:
    q_goal: np.ndarray  # (n,) [rad], inside the joint ranges
    share: float  # of the joint speeds, 0 < share <= 1
    zone_m: float  # TCP blend radius at its end [m]; 0: fine


@dataclass(frozen=True)
class JointCorner:
    """A blended corner: where the blend leaves and joins the moves (their parameters in
    0..1 along the joint-space line) and the radius it keeps."""

    leave: float
    join: float
    radius_m: float


@dataclass(frozen=True)
class BlendedJointPlan:
    trajectory: Trajectory  # a run its blend does not suit stops at its corners instead
    moves: np.ndarray  # (N,) the move of every sample (a blend: the move it leads into)
    corners: tuple[JointCorner | None, ...]  # per corner; None: fine (or stopped there)


class _Line:
    def __init__(self, a, b, weight):
        self.a, self.b = a, b
        self.length = float(np.linalg.norm((b - a) * weight))

    def q(self, u):
        return self.a + np.asarray(u, float)[:, None] * (self.b - self.a)


class _Curve:
    """Quadratic Bezier a -> c -> b in joint space, parametrized by its (weighted) length."""

    def __init__(self, a, c, b, weight):
        self.control = (a, c, b)
        w = np.linspace(0.0, 1.0, LENGTH_TABLE)
        points = self._bezier(w)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0) * weight,
                                                               axis=1))])
        self.length = float(arc[-1])
        self._w, self._u = w, arc / arc[-1] if arc[-1] > 0 else w

    def _bezier(self, w):
        a, c, b = self.control
        w = np.asarray(w, float)[:, None]
        return (1 - w) ** 2 * a + 2 * (1 - w) * w * c + w**2 * b

    def q(self, u):
        return self._bezier(np.interp(np.asarray(u, float), self._u, self._w))


class _Path:
    """Pieces one after another, s in [0, 1] proportional to their lengths."""

    def __init__(self, pieces, owners, joints: int):
        self.pieces, self.owners, self.joints = pieces, np.array(owners), joints
        lengths = np.array([p.length for p in pieces])
        self.total = float(lengths.sum())
        self.bounds = np.concatenate([[0.0], np.cumsum(lengths)]) / self.total

    def locate(self, s):
        index = np.clip(np.searchsorted(self.bounds, s, side="right") - 1, 0,
                        len(self.pieces) - 1)
        width = self.bounds[index + 1] - self.bounds[index]
        u = np.clip((np.asarray(s) - self.bounds[index]) / np.where(width > 0, width, 1.0),
                    0.0, 1.0)
        return index, u

    def q(self, s):
        index, u = self.locate(np.asarray(s, float))
        out = np.zeros((len(index), self.joints))
        for i in np.unique(index):
            rows = index == i
            out[rows] = self.pieces[i].q(u[rows])
        return out


def plan_blended_joint_moves(model, q_start, moves, dt, override=1.0,
                             flange_from_tcp=None) -> BlendedJointPlan:
    """Plan joint moves from q_start [rad], their corners blended by their zones.

    ``flange_from_tcp`` (4, 4): a TCP pose times it is the model's pose (default identity):
    the zone is measured at that TCP. The last move's zone is ignored (it stops)."""
    tcp_from_model = np.linalg.inv(np.eye(4) if flange_from_tcp is None else flange_from_tcp)

    def tcp(q):
        return (model.fk(np.atleast_2d(q)) @ tcp_from_model)[:, :3, 3]

    points = [np.asarray(q_start, float)]
    kept = []
    for index, move in enumerate(moves):
        goal = np.asarray(move.q_goal, float)
        if np.max(np.abs(goal - points[-1])) > 1e-12:
            points.append(goal)
            kept.append(index)
    if not kept:
        return BlendedJointPlan(movej_trajectory(model, points[0], points[0], override, dt),
                                np.array([len(moves) - 1]), ())
    weight = 1.0 / np.asarray(model.max_speed, float)
    corners = [corner(tcp, points[k], points[k + 1], points[k + 2], moves[kept[k]].zone_m,
                      weight) for k in range(len(kept) - 1)]
    shares = np.array([moves[i].share for i in kept])
    parts, owners, first = [], [], 0
    ends = [k for k, c in enumerate(corners) if c is None] + [len(kept) - 1]
    for last in ends:
        run = range(first, last + 1)
        if first == last:  # a move between two stops: the synchronised MoveJ
            part = movej_trajectory(model, points[first], points[first + 1],
                                    override * shares[first], dt)
            sample_moves = np.full(len(part), kept[first])
        else:
            part, sample_moves = _run(model, points, corners, shares, run, weight,
                                      override, dt)
            stops, stop_moves = _stopping(model, points, shares, run, override, dt)
            if part is None or part.duration > stops.duration:
                # a blend that the joints cannot take, or that is slower than stopping at
                # the corners (a short move into a turn of other joints): they stop
                part, sample_moves = stops, stop_moves
                corners[first:last] = [None] * (last - first)
            sample_moves = np.array([kept[m] for m in sample_moves])
        parts.append(part)
        owners.append(sample_moves if not owners else sample_moves[1:])
        first = last + 1
    return BlendedJointPlan(concatenate(parts), np.concatenate(owners), tuple(corners))


def corner(tcp, q0, q1, q2, zone_m, weight) -> JointCorner | None:
    """The blend at q1 between the lines q0 -> q1 and q1 -> q2 for a TCP zone of zone_m,
    or None (fine) when none keeps the TCP within the radius."""
    p0, p1, p2 = tcp(np.array([q0, q1, q2]))
    radius = min(zone_m, 0.5 * np.linalg.norm(p1 - p0), 0.5 * np.linalg.norm(p2 - p1))
    d_in, d_out = (q1 - q0) * weight, (q2 - q1) * weight
    cos_turn = float(d_in @ d_out / (np.linalg.norm(d_in) * np.linalg.norm(d_out)))
    if radius < MIN_ZONE_M or cos_turn < math.cos(math.radians(MAX_BLEND_TURN_DEG)):
        return None
    lam_in = np.linspace(1.0, 0.5, SEARCH_SAMPLES)  # from the corner back to the middle
    lam_out = np.linspace(0.0, 0.5, SEARCH_SAMPLES)
    reach_in = np.linalg.norm(tcp(q0 + lam_in[:, None] * (q1 - q0)) - p1, axis=1)
    reach_out = np.linalg.norm(tcp(q1 + lam_out[:, None] * (q2 - q1)) - p1, axis=1)
    check = np.linspace(0.0, 1.0, CURVE_SAMPLES)[:, None]
    for _ in range(RADIUS_HALVINGS + 1):
        leave = 1.0 - _first_reach(1.0 - lam_in, reach_in, radius)
        join = _first_reach(lam_out, reach_out, radius)
        a, b = q0 + leave * (q1 - q0), q1 + join * (q2 - q1)
        curve = (1 - check) ** 2 * a + 2 * (1 - check) * check * q1 + check**2 * b
        if np.linalg.norm(tcp(curve) - p1, axis=1).max() <= radius + RADIUS_TOLERANCE_M:
            return JointCorner(float(leave), float(join), float(radius))
        radius *= 0.5
        if radius < MIN_ZONE_M:
            break
    return None


def _first_reach(away, reach, radius) -> float:
    """How far from the corner (a line parameter, rising) the TCP first is ``radius`` from
    it, interpolated between samples; the farthest sample (half the move) if never."""
    beyond = np.flatnonzero(reach >= radius)
    if beyond.size == 0:
        return float(away[-1])
    j = int(beyond[0])
    if j == 0:
        return float(away[0])
    # linear between the last sample within the radius and the first beyond it
    f = (radius - reach[j - 1]) / (reach[j] - reach[j - 1])
    return float(away[j - 1] + f * (away[j] - away[j - 1]))


def _stopping(model, points, shares, run, override, dt):
    """The moves of ``run`` one after another, each the synchronised MoveJ, and each
    sample's move."""
    parts = [movej_trajectory(model, points[m], points[m + 1], override * shares[m], dt)
             for m in run]
    owners = [np.full(len(parts[0]), run[0])] + [np.full(len(part) - 1, m)
                                                 for m, part in zip(run[1:], parts[1:])]
    return concatenate(parts), np.concatenate(owners)


def _run(model, points, corners, shares, run, weight, override, dt):
    """One rest-to-rest motion through the moves of ``run``, its corners blended, and each
    sample's move; (None, None) when the joints cannot take it (the caller then stops at
    the corners)."""
    pieces, owners = [], []
    start = points[run[0]]
    for m in run:
        q1 = points[m + 1]
        c = corners[m] if m < run[-1] else None
        if c is None:
            end = q1
        else:
            end = points[m] + c.leave * (q1 - points[m])
        pieces.append(_Line(start, end, weight))
        owners.append(m)
        if c is not None:
            start = q1 + c.join * (points[m + 2] - q1)
            pieces.append(_Curve(end, q1, start, weight))
            owners.append(m + 1)
    keep = [i for i, p in enumerate(pieces) if p.length > 1e-12]
    path = _Path([pieces[i] for i in keep], [owners[i] for i in keep], len(start))
    vmax = np.asarray(model.max_speed, float) * override
    amax = np.asarray(model.max_accel, float) * (override * float(shares[list(run)].max())) ** 2
    # less a hair, as motion.chain_plan's grid: the count does not flip on a last digit
    count = int(np.clip(math.ceil(path.total / GRID_STEP_S - 1e-9), MIN_GRID_NODES,
                        MAX_GRID_NODES))
    nodes = [np.linspace(0.0, 1.0, count), path.bounds]
    nodes += [np.linspace(path.bounds[i], path.bounds[i + 1], BLEND_NODES)
              for i, p in enumerate(path.pieces) if isinstance(p, _Curve)]
    grid = np.unique(np.concatenate(nodes))
    q_grid = path.q(grid)
    # per node the lower share of the moves it touches (a boundary node belongs to both)
    index, _ = path.locate(grid)
    share = shares[path.owners[index]]
    share = np.minimum(share, np.concatenate([share[1:], share[-1:]]))
    u_limit, _ = speed_limit_curve(grid, q_grid, np.full(len(grid), np.inf), vmax * LIMIT_MARGIN)
    u_limit = np.minimum(u_limit * share**2, curvature_limit(grid, q_grid, amax * LIMIT_MARGIN))
    try:
        law = slowed_law(grid, q_grid, u_limit, NO_PATH_ACCEL, amax * LIMIT_MARGIN)
    except StandstillError:
        return None, None  # the joints cannot take the blended corners at any speed
    factor, worst = 1.0, math.inf
    for _ in range(MAX_RETIMING_ROUNDS):
        times, s, _ = law.stretched(factor).on_period(dt).sample(dt)
        q = path.q(s)
        q[-1] = points[run[-1] + 1]
        ratio_v, ratio_a = limit_ratios(q, dt, vmax, amax)
        if within_limits(ratio_v, ratio_a):
            index, _ = path.locate(s)
            return sampled_trajectory(model, times, q, model.fk(q)[:, :3, 3], dt), \
                path.owners[index]
        # an excess of a few per cent is sampling, which a little more time cures
        if stalled(worst, ratio_v, ratio_a) and max(ratio_v, ratio_a) > SAMPLING_EXCESS:
            break
        worst = max(ratio_v, ratio_a)
        factor *= stretch_factor(ratio_v, ratio_a) * (1.0 + 1e-3)
    return None, None  # not within the limits however slow
