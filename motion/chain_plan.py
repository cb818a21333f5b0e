"""A chain of TCP pieces (lines, arcs, blends) planned as one motion from rest to rest.

Each piece has its own programmed speed; the path speed is the time-optimal
one under that speed, the joints' speed limit curve and the TCP and joint
accelerations (:mod:`motion.retiming`), so the TCP does not stop inside the
chain. A weave (:mod:`motion.weave`) adds a lateral offset as a function of
time or of the distance along the seam; what the samples leave too fast is played
slower as a whole, as MoveL does. The configuration of the start is kept
(:mod:`motion.branch_tracking`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from motion import path_kernels
from motion.branch_tracking import MAX_SLOWDOWN, explain_stop, follow
from motion.curves import Blend
from motion.movel import DEFAULT_ORIENTATION_SPEED_RAD_S, DEFAULT_RAMP_S, Stop
from motion.plan_checks import MAX_TCP_ACCEL_M_S2
from motion.plan_result import PlanStatus, mm_text
from motion.retiming import (
    LIMIT_MARGIN,
    MAX_RETIMING_ROUNDS,
    limit_ratios,
    not_converged_text,
    slowed_law,
    speed_limit_curve,
    stalled,
    stretch_factor,
    within_limits,
    worst_sample,
)
from motion.time_law import StandstillError
from motion.trajectory import Trajectory, sampled_trajectory

# Grid of the speed limit curve: a node every this many metres of extent, within bounds.
GRID_STEP_M = 0.002
MIN_GRID_NODES = 16
MAX_GRID_NODES = 4000
BLEND_NODES = 33
SAME_NODE = 1e-12  # nodes closer than this [share of the chain] are one
MAX_ZONE_SIDE_NODES = 128  # an orientation zone's nodes on either side of its blend
CURVATURE_SHARE = 0.9
# Retiming rounds that did not reduce the excess, each then stretched by JOLT_STRETCH more.
MAX_JOLTS = 3
JOLT_STRETCH = 1.05


@dataclass(frozen=True)
class ChainMotion:
    trajectory: Trajectory | None
    pieces: np.ndarray | None  # (N,) the piece index of every sample
    s: np.ndarray | None  # (N,) the chain parameter of every sample
    stop: Stop | None  # where and why it cannot go on (then trajectory is None)
    piece_stopped: int | None  # the piece where it stopped
    slowed: bool  # played slower as a whole than programmed (a weave too fast for a joint)
    centre: np.ndarray | None = None  # (N, 3) [m] the chain's position at every sample (the
    # programmed path: a weave left out)


def plan_chain(model, q_start, label, chain, dt, override=1.0, weave=None) -> ChainMotion:
    """Plan ``chain`` (:class:`motion.curves.Chain`) from q_start [rad] in configuration label."""
    vmax = model.max_speed * override
    amax = model.max_accel * override**2
    total = chain.total_m
    accel = min(float(chain.speeds_m_s.max()) / DEFAULT_RAMP_S, MAX_TCP_ACCEL_M_S2)
    a_s = accel * override**2 / total
    grid = _grid(chain)
    step_limit = vmax * dt * MAX_SLOWDOWN
    q_grid, stop, where, (_, pieces, _) = _track(model, chain, q_start, label, grid, None,
                                                 step_limit)
    if stop is not None:
        return ChainMotion(None, None, None, stop, where, False)
    # Per node the lower speed of the pieces it touches (a boundary node belongs to both).
    cap = chain.speeds_m_s[pieces]
    ahead = np.concatenate([cap[1:], cap[-1:]])
    v_s = np.minimum(cap, ahead) * override / total
    turn_rate = 0.0
    if any(p.angle_rad > 1e-12 for p in chain.pieces):
        turn_rate, omega_s = _orientation_bounds(chain, grid, pieces)
        v_s = np.minimum(v_s, omega_s * override)
    if turn_rate > 0:  # the orientation reaches its speed in DEFAULT_RAMP_S as the TCP does
        alpha = float(chain_omegas(chain).min()) / DEFAULT_RAMP_S
        a_s = min(a_s, alpha * override**2 / turn_rate)
    u_limit, _ = speed_limit_curve(grid, q_grid, v_s, vmax * LIMIT_MARGIN)
    u_limit = np.minimum(u_limit, curvature_limit(grid, q_grid, amax * LIMIT_MARGIN))
    try:
        law = slowed_law(grid, q_grid, u_limit, a_s, amax * LIMIT_MARGIN)
    except StandstillError as exc:
        index, _ = chain.locate(np.array([exc.s]))
        at = mm_text(chain.position(np.array([exc.s]))[0])
        return ChainMotion(None, None, None, Stop(PlanStatus.SINGULAR, f"At {at} the joints "
                           "cannot follow the path at any TCP speed within their limits.", 0.0),
                           int(index[0]), False)
    factor, slowed, worst, jolts = 1.0, False, math.inf, 0
    for _ in range(MAX_RETIMING_ROUNDS):
        timed = law.stretched(factor).on_period(dt)
        times, s, _ = timed.sample(dt)
        offset = None if weave is None else _weave_offset(chain, weave, times, s)
        q, stop, where, (_, index, centre) = _track(model, chain, q_start, label, s, offset,
                                                    step_limit)
        if stop is not None:
            return ChainMotion(None, None, None, stop, where, False)
        ratio_v, ratio_a = limit_ratios(q, dt, vmax, amax)
        if within_limits(ratio_v, ratio_a):
            tcp = centre + (0.0 if offset is None else offset)  # a new array: not centre
            return ChainMotion(sampled_trajectory(model, times, q, tcp, dt), index, s, None,
                               None, slowed, centre)
        margin = 1.0 + 1e-3
        if stalled(worst, ratio_v, ratio_a):
            # A narrow peak (a tight blend) can come out higher once resampled: a few
            # firmer stretches before calling it a step that no slowing cures.
            if jolts >= MAX_JOLTS:
                break
            jolts += 1
            margin = JOLT_STRETCH
        worst = max(ratio_v, ratio_a)
        factor *= stretch_factor(ratio_v, ratio_a) * margin
        slowed = True
    sample, joint = worst_sample(q, dt, vmax, amax)
    index, _ = chain.locate(s[[sample]])
    where = mm_text(chain.position(s[[sample]])[0])
    if weave is not None and not weave.by_length:  # on time: playing slower does not help
        reason = (f"the weave ({weave.text}) needs "
                  f"{max(ratio_v, ratio_a) * 100:.0f} % of a joint's "
                  f"{'speed' if ratio_v >= ratio_a else 'acceleration'} limit: lower its "
                  "frequency or width")
    else:
        reason = not_converged_text(ratio_v, ratio_a, model.joint_names[joint])
    stop = Stop(PlanStatus.SPEED_LIMITS, f"Near {where} {reason}.", 0.0)
    return ChainMotion(None, None, None, stop, int(index[0]), False)


def chain_omegas(chain) -> np.ndarray:
    """(P,) the pieces' orientation speeds [rad/s] (the default where none are given)."""
    if chain.omegas_rad_s is None:
        return np.full(len(chain.pieces), DEFAULT_ORIENTATION_SPEED_RAD_S)
    return chain.omegas_rad_s


def _orientation_bounds(chain, grid, pieces) -> tuple[float, np.ndarray]:
    """The largest turn rate |dR/ds| [rad] on the grid, and per node the largest ds/dt
    [1/s] at which the tool turns within its pieces' orientation speeds (the lower of the
    two pieces a boundary node touches), from the geodesic angles between the nodes."""
    rotations = chain.rotation(grid)
    angle = Rotation.from_matrix(np.swapaxes(rotations[:-1], 1, 2) @ rotations[1:]).magnitude()
    ds = np.diff(grid)
    rate = np.where(ds > 1e-15, angle / np.where(ds > 1e-15, ds, 1.0), 0.0)
    omegas = chain_omegas(chain)[pieces]
    omega = np.minimum(omegas[:-1], omegas[1:])
    with np.errstate(divide="ignore"):
        per_interval = np.where(rate > 1e-12, omega / np.maximum(rate, 1e-300), np.inf)
    nodes = np.minimum(np.concatenate([per_interval[:1], per_interval]),
                       np.concatenate([per_interval, per_interval[-1:]]))
    return float(rate.max(initial=0.0)), nodes


def curvature_limit(s, q, amax) -> np.ndarray:
    """Largest s'^2 per node at which the joints' accelerations along a curve (q'' s'^2)
    use at most :data:`CURVATURE_SHARE` of their limits, leaving the rest for speeding up
    and slowing down (a blend's turn, which the time law alone does not see)."""
    ds = np.diff(s)
    keep = ds > 1e-15
    dq_ds = np.diff(q, axis=0)[keep] / ds[keep][:, None]
    mid = 0.5 * (s[1:] + s[:-1])[keep]
    qpp = np.zeros_like(q)
    if len(dq_ds) > 1:
        inner = np.diff(dq_ds, axis=0) / np.diff(mid)[:, None]
        # per node: the second derivative of the intervals around it
        at = np.minimum(np.maximum(np.searchsorted(mid, s) - 1, 0), len(inner) - 1)
        qpp = inner[at]
    with np.errstate(divide="ignore"):
        per_joint = CURVATURE_SHARE * amax / np.abs(qpp)
    return np.min(per_joint, axis=1)


def _grid(chain) -> np.ndarray:
    """Nodes of the speed limit curve: evenly spread, every piece's ends, and
    :data:`BLEND_NODES` inside each blend, whose curvature the joints' accelerations feel."""
    # less a hair: a length that is a whole number of steps gives one count, whichever last
    # digit its FK's rounding gave it (160 mm came out 80.00000000000001 steps by one FK,
    # 79.99999999999999 by another: 81 nodes against 80, plans 3e-6 rad apart)
    count = int(np.clip(math.ceil(chain.total_m / GRID_STEP_M - 1e-9), MIN_GRID_NODES,
                        MAX_GRID_NODES))
    bounds = chain.bounds
    even = np.linspace(0.0, 1.0, count)
    blends = np.array([i for i, piece in enumerate(chain.pieces) if isinstance(piece, Blend)],
                      int)
    # an orientation zone reaches past its blend by as much on either side: nodes as
    # dense as the blend's there too, in a grid of their own
    reach = np.zeros(len(blends))
    if chain.orientation is not None and len(blends):
        reach = np.maximum(chain.orientation.radii[:len(blends)]
                           - 0.5 * chain.sigma_spans[blends, 1], 0.0) / chain.total_m
    low = np.maximum(bounds[blends] - reach, 0.0)
    high = np.minimum(bounds[blends + 1] + reach, 1.0)
    # inside a blend (or its zone) its own evenly spread nodes only: a node of the even grid
    # next to one of them would make the curvature's finite differences noisy there
    cover = np.zeros(len(even) + 1)
    np.add.at(cover, np.searchsorted(even, low, side="right"), 1.0)
    np.add.at(cover, np.searchsorted(even, high, side="left"), -1.0)
    inside = np.cumsum(cover)[:-1] > 0
    step = (bounds[blends + 1] - bounds[blends]) / (BLEND_NODES - 1)
    zoned = reach > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        side = np.minimum(np.maximum(np.ceil(reach[zoned] / step[zoned]), 1),
                          MAX_ZONE_SIDE_NODES).astype(int) + 1
    nodes = [bounds, _linspaces(bounds[blends], bounds[blends + 1], BLEND_NODES),
             _linspaces(low[zoned], bounds[blends][zoned], side),
             _linspaces(bounds[blends + 1][zoned], high[zoned], side), even[~inside]]
    grid = np.unique(np.concatenate(nodes))
    # two zones' side nodes meet where the piece between them ends: one node there, not two
    # a rounding apart (a step of 1e-17 would make the curvature's differences explode)
    return grid[np.concatenate([[True], np.diff(grid) > SAME_NODE])]


def _linspaces(start, stop, num) -> np.ndarray:
    """np.linspace(start[j], stop[j], num[j]) for every j (num >= 2), one after another,
    by its own arithmetic (start + i step, the last exactly stop)."""
    num = np.broadcast_to(np.asarray(num, int), np.shape(start))
    if not num.size:
        return np.zeros(0)
    ends = np.cumsum(num)
    i = np.arange(ends[-1]) - np.repeat(ends - num, num)
    out = i * np.repeat((stop - start) / (num - 1), num) + np.repeat(start, num)
    out[ends - 1] = stop
    return out


def _weave_offset(chain, weave, times, s) -> np.ndarray:
    return weave.offsets(times, chain.position(s), chain.tangent(s), chain.rotation(s))


def _track(model, chain, q_start, label, s, offset, step_limit):
    """IK of the chain's samples: (q, None, None, placed) or (None, Stop, piece index,
    placed), ``placed`` the samples' :meth:`motion.curves.Chain.placed`."""
    placed = chain.placed(s, offset)
    poses = placed[0]
    q, index, code = follow(model, chain.targets(poses), q_start, label, step_limit)
    if code == path_kernels.TRACK_OK:
        return q, None, None, placed
    status, reason = explain_stop(model, label, q_start, q, index, code, step_limit)
    piece, _ = chain.locate(s[[index]])
    s_good = 0.0 if index == 0 else float(s[index - 1])
    return None, Stop(status, f"At {mm_text(poses[index, :3, 3])} {reason}.", s_good), \
        int(piece[0]), placed
