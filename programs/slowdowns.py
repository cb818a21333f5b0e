"""Slow-downs: where a planned MoveL or MoveC runs below 80 % of its programmed speed, and why.

The chain planner slows the TCP wherever a joint would exceed its speed or acceleration
limit, or the orientation its speed (:mod:`motion.chain_plan`); the plan stays safe, but a
seam welded slower than programmed gets more heat. This module finds those stretches in
the planned samples and names what binds, so that the pre-check says them before anything
moves.

What the TCP is expected to do is the programmed speed times the override, except where the
program itself asks for less: the ramps into and out of every stop (at the chain's TCP
acceleration, as :func:`motion.chain_plan.plan_chain` plans them) and the zones. Zones keep
their own rule and warning (:class:`programs.plan.SlowZone`, below half speed, with a zone and
a speed that keep half): here their samples are left out, and the ramps into and out of them
start from the speed they are taken at, so a slow zone is not said twice. A stretch is a run
of samples of one move whose speed along the programmed path (the weave left out) is below
:data:`SLOW_SHARE` of that expectation. Its cause is the largest share of a limit used over
it: a joint's speed or acceleration limit (named), or the orientation speed; and a pass near
a singularity is said with the Jacobian's condition number at the slowest sample and the
singularity's name when the model's closed form labels it (wrist, shoulder, elbow).

All of it is vectorised over the samples: the expectation is two running minima (the ramps
forwards and backwards from every stop and zone sample), so a program of 10,000 moves costs
a few array passes.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from kinematics.explain import near_singularities
from motion.chain_plan import GRID_STEP_M, MAX_GRID_NODES
from motion.movel import DEFAULT_ORIENTATION_SPEED_RAD_S, DEFAULT_RAMP_S
from motion.plan_checks import MAX_TCP_ACCEL_M_S2
from units import m_to_mm, rad_to_deg

# The rule: below this share of the programmed speed (times the override) is said.
SLOW_SHARE = 0.8
# A zone's samples are those within its radius of its corner, widened by this for rounding.
ZONE_SLACK_M = 1e-6
# Near a stop or a zone, within this many steps of the planner's speed grid, the planned
# speed is taken as the program's (see :func:`_ramps`): the step the planner interpolates
# into it, and half a step for the samples either side. 1.0 left a false report of a ramp in
# a seeded sweep of 30 random 4-move chains; 2.5 hid 6 mm of a 10 mm move turned too fast.
NEAR_GRID_STEPS = 1.5
# What binds is looked for this close to the slowest sample [s] ...
CAUSE_WINDOW_S = 0.02
# ... where a limit used this much binds (the planner keeps 97 % of each, 90 % in a curve).
BINDING_SHARE = 0.8


class Cause(enum.Enum):
    JOINT_SPEED = "joint_speed"  # a joint at its velocity limit
    JOINT_ACCELERATION = "joint_acceleration"  # a joint at its acceleration limit
    ORIENTATION_SPEED = "orientation_speed"  # the TCP turning at its orientation speed


@dataclass(frozen=True)
class SlowDown:
    """A stretch of a MoveL or MoveC below :data:`SLOW_SHARE` of its programmed speed: a
    warning, the plan is within every limit. Speeds as programmed (before the override)
    except ``lowest_mm_s``; distances along the programmed path from the move's start."""

    line: int
    start_mm: float  # where the stretch begins, from the move's start point
    length_mm: float
    programmed_mm_s: float  # the move's programmed speed
    lowest_mm_s: float  # the lowest TCP speed in the stretch (with the override)
    override: float
    cause: Cause
    joint: str | None  # the joint whose limit binds (None: the orientation speed)
    limit_share: float  # the largest share of that limit used over the stretch
    orientation_deg_s: float  # the orientation speed allowed (with the override)
    condition_number: float  # of the Jacobian at the slowest sample
    singularity: str | None  # the named singularity there, if the model labels it
    singular: bool  # near a singularity there, by the one rule (kinematics.explain)
    where: str | None = None  # the line with its call stack (an unrolled program's)

    @property
    def share(self) -> float:
        return self.lowest_mm_s / (self.programmed_mm_s * self.override)

    @property
    def singularity_kind(self) -> str | None:
        """``wrist``, ``shoulder``, ``elbow`` (``knee``, ``hip-roll`` for a leg), or None."""
        return None if self.singularity is None else self.singularity.split()[1]

    @property
    def cause_text(self) -> str:
        if self.cause is Cause.ORIENTATION_SPEED:
            text = (f"the orientation speed at {self.limit_share * 100:.0f} % of its "
                    f"{self.orientation_deg_s:.0f} °/s")
        else:
            which = "velocity" if self.cause is Cause.JOINT_SPEED else "acceleration"
            text = f"{self.joint} at {self.limit_share * 100:.0f} % of its {which} limit"
        if self.singular:
            near = self.singularity or "a singularity"
            text += (f", in a pass near {near}, condition number "
                     f"{_condition_text(self.condition_number)}")
        return text

    @property
    def message(self) -> str:
        return (f"Line {self.where or self.line}: the TCP slows to {self.lowest_mm_s:.0f} mm/s, "
                f"{self.share * 100:.0f} % of the programmed "
                f"{self.programmed_mm_s * self.override:.0f} mm/s, over {self.length_mm:.0f} mm "
                f"from {self.start_mm:.0f} mm along the move: {self.cause_text}.")


def slow_down_sentence(downs) -> str:
    """The plan's and the run's summary of the slow-downs ('' when there are none)."""
    if not downs:
        return ""
    named = {d.line: d.where or str(d.line) for d in downs}  # an unrolled line: its stack
    lines = [named[line] for line in sorted(named)]
    return (f" {len(downs)} slow-down{'s' if len(downs) > 1 else ''} below "
            f"{SLOW_SHARE * 100:.0f} % of the programmed speed (line{'s' if len(lines) > 1 else ''}"
            f" {', '.join(lines)}).")


def find_slow_downs(model, planned, moves, override: float,
                    orientation_speeds_rad_s=None) -> list[SlowDown]:
    """The slow-downs of ``planned`` (a :class:`motion.blended_path.BlendedPlan`) of the
    program's ``moves`` (its ``moves`` index them), planned at ``override``; the orientation
    speed per move [rad/s] (default :data:`DEFAULT_ORIENTATION_SPEED_RAD_S`)."""
    trajectory, centre = planned.trajectory, planned.centre
    if trajectory is None or centre is None or len(trajectory) < 3:
        return []
    dt = 1.0 / trajectory.rate_hz
    owner = np.asarray(planned.moves, int)
    count = len(moves)
    speeds = np.array([m.speed_m_s for m in moves], float)
    omega = np.full(count, DEFAULT_ORIENTATION_SPEED_RAD_S) if orientation_speeds_rad_s is None \
        else np.asarray(orientation_speeds_rad_s, float)
    v = np.linalg.norm(np.gradient(centre, axis=0), axis=1) / dt  # along the path [m/s]
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centre, axis=0), axis=1))])
    in_zone, blended, radius = _zone_samples(planned.zones, owner, centre, count)
    # stops: both ends and every change of move at a corner that is not blended
    rest = np.zeros(len(v), bool)
    rest[[0, -1]] = True
    change = np.flatnonzero(owner[1:] != owner[:-1])
    rest[change[~blended[owner[change]]]] = True
    programmed = speeds[owner] * override
    expected = np.minimum(programmed, _ramps(v, d, owner, speeds, rest, in_zone, override))
    slow = (v < SLOW_SHARE * expected) & ~in_zone & ~rest
    index = np.flatnonzero(slow)
    if index.size == 0:
        return []
    breaks = np.flatnonzero((np.diff(index) > 1) | (owner[index[1:]] != owner[index[:-1]]))
    first = np.concatenate([[0], breaks + 1])  # into index: each stretch's first sample
    last = np.concatenate([breaks, [len(index) - 1]])
    stretch = np.repeat(np.arange(len(first)), last - first + 1)
    # each stretch's slowest sample where the program expects full speed (or, in a move too
    # short to reach it, where it expects the most): not a sample of its ramps
    level = np.floor(expected[index] / programmed[index] * 1000.0)
    lowest = index[np.lexsort((v[index], -level, stretch))[first]]
    shares, kinds, joints = _limits_used(model, trajectory, index, first, lowest, override,
                                         omega[owner])
    _, condition = model.conditioning_batch(trajectory.q[lowest])
    near, names = near_singularities(model, trajectory.q[lowest], condition)
    start = _move_starts(d, owner, in_zone, radius)
    downs = []
    for k in range(len(first)):
        i0, i1, low = index[first[k]], index[last[k]], lowest[k]
        move = moves[owner[i0]]
        cause = (Cause.JOINT_SPEED, Cause.JOINT_ACCELERATION, Cause.ORIENTATION_SPEED)[kinds[k]]
        downs.append(SlowDown(
            move.line, float(m_to_mm(d[i0] - start[owner[i0]])), float(m_to_mm(d[i1] - d[i0])),
            float(m_to_mm(move.speed_m_s)), float(m_to_mm(v[low])), override, cause,
            None if cause is Cause.ORIENTATION_SPEED else model.joint_names[joints[k]],
            float(shares[k]), float(rad_to_deg(omega[owner[i0]] * override)),
            float(condition[k]), names[k][0] if names[k] else None, bool(near[k])))
    return downs


def _zone_samples(zones, owner, centre, count):
    """(N,) samples inside a zone (within its radius of its corner: a blend's samples belong
    to the move it leads into), (count,) whether each move's end is blended, and the zone
    radius at each move's end [m] (0: none)."""
    corner = np.full((count, 3), np.nan)
    radius = np.zeros(count)
    for zone in zones:
        corner[zone.move], radius[zone.move] = zone.corner, zone.radius_m
    blended = radius > 0
    before = _previous_moves(owner, count)
    inside = np.zeros(len(owner), bool)
    for move in (owner, before[owner]):
        has = (move >= 0) & blended[np.maximum(move, 0)]
        m = move[has]
        inside[has] |= np.linalg.norm(centre[has] - corner[m], axis=1) <= radius[m] + ZONE_SLACK_M
    return inside, blended, radius


def _ramps(v, d, owner, speeds, rest, in_zone, override) -> np.ndarray:
    """(N,) the highest speed [m/s] the chain's TCP acceleration allows from the stops and
    the zone samples (at the speeds they are taken at), forwards and backwards. Each run
    between stops ramps at its chain's acceleration (:func:`motion.chain_plan.plan_chain`:
    its highest programmed speed reached in :data:`DEFAULT_RAMP_S`, at most
    :data:`MAX_TCP_ACCEL_M_S2`, times the override squared).

    The planner sets its speeds at the nodes of a grid (:func:`motion.chain_plan._grid`),
    s'^2 linear between them: a ramp's last step into a stop, and the node before a zone,
    which takes the zone's speed already, are slower than the ramp. So the samples within
    :data:`NEAR_GRID_STEPS` grid steps of a stop or a zone count as held too, at the speeds
    planned there."""
    run = np.cumsum(rest)[:-1] - 1  # per interval between samples: its run between stops
    begins = np.flatnonzero(np.diff(np.concatenate([[-1], run])))
    top = np.maximum.reduceat(speeds[owner[1:]], begins)
    accel = np.minimum(top / DEFAULT_RAMP_S, MAX_TCP_ACCEL_M_S2) * override**2
    # w = 2 a d with a run's own a; continuous, so a stop dominates everything before it
    w = np.concatenate([[0.0], np.cumsum(2.0 * accel[run] * np.diff(d))])
    lengths = np.add.reduceat(np.diff(d), begins)
    step = NEAR_GRID_STEPS * np.maximum(GRID_STEP_M, lengths / (MAX_GRID_NODES - 1))
    step = np.concatenate([step[run], step[-1:]])  # per sample (a stop: the run before it)
    held = rest | in_zone
    before = np.maximum.accumulate(np.where(held, d, -np.inf))
    after = np.minimum.accumulate(np.where(held, d, np.inf)[::-1])[::-1]
    held |= (d - before <= step) | (after - d <= step)
    speed2 = np.where(rest, 0.0, v * v)
    forward = w + np.minimum.accumulate(np.where(held, speed2 - w, np.inf))
    backward = np.minimum.accumulate(np.where(held, speed2 + w, np.inf)[::-1])[::-1] - w
    return np.sqrt(np.maximum(np.minimum(forward, backward), 0.0))


def _limits_used(model, trajectory, index, first, lowest, override, omega):
    """Per stretch: the largest share of a limit used around its slowest sample (within
    :data:`CAUSE_WINDOW_S`), or over the whole stretch when none there comes near binding
    (a weave slowed as a whole peaks elsewhere); which kind (0 joint speed, 1 joint
    acceleration, 2 orientation speed) and which joint."""
    dt = 1.0 / trajectory.rate_hz
    qd = trajectory.qd
    speed = np.abs(qd[index]) / (model.max_speed * override)
    accel = np.abs(np.gradient(qd, axis=0)[index]) / dt / (model.max_accel * override**2)
    ahead = np.minimum(index + 1, len(qd) - 1)
    behind = np.maximum(index - 1, 0)
    rotation = model.fk(np.concatenate([trajectory.q[behind], trajectory.q[ahead]]))[:, :3, :3]
    half = len(index)
    turn = np.einsum("kji,kjl->kil", rotation[:half], rotation[half:])
    cos = np.clip((np.trace(turn, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    turning = np.arccos(cos) / ((ahead - behind) * dt) / (omega[index] * override)
    shares = np.column_stack([speed, accel, turning])
    whole = np.maximum.reduceat(shares, first, axis=0)
    stretch = np.repeat(np.arange(len(first)), np.diff(np.concatenate([first, [len(index)]])))
    near = np.abs(index - lowest[stretch]) * dt <= CAUSE_WINDOW_S
    around = np.maximum.reduceat(np.where(near[:, None], shares, 0.0), first, axis=0)
    used = np.where((around.max(axis=1) >= BINDING_SHARE)[:, None], around, whole)
    n = model.n
    best = np.argmax(used, axis=1)
    kinds = np.minimum(best // n, 2)
    joints = np.where(kinds < 2, best % n, -1)
    return used[np.arange(len(first)), best], kinds, joints


def _move_starts(d, owner, in_zone, radius) -> np.ndarray:
    """(count,) the path distance [m] at each move's programmed start point: its first sample,
    or for a move entered through a zone, its first sample past it less the zone's radius
    (the zone joins the move its radius after the corner)."""
    count = len(radius)
    start = np.zeros(count)
    moves, at = np.unique(owner, return_index=True)
    start[moves] = d[at]
    outside = np.flatnonzero(~in_zone)
    moves_out, at_out = np.unique(owner[outside], return_index=True)
    before = _previous_moves(owner, count)
    entered = before[moves_out] >= 0
    entered[entered] = radius[before[moves_out][entered]] > 0
    start[moves_out[entered]] = d[outside[at_out[entered]]] - radius[before[moves_out[entered]]]
    return start


def _previous_moves(owner, count) -> np.ndarray:
    """(count,) the move played before each one in the samples (-1: none; moves that go
    nowhere have no samples)."""
    before = np.full(count, -1)
    order = owner[np.concatenate([[True], owner[1:] != owner[:-1]])]
    before[order[1:]] = order[:-1]
    return before


def _condition_text(value: float) -> str:
    return "inf" if not math.isfinite(value) else f"{value:.0f}"
