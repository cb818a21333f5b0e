"""Keeping sampled joint motion within the joint speed and acceleration limits.

Limits are checked on the samples, as a controller streaming them sees them
(finite differences at the output rate). A MoveL that is too fast somewhere is
slowed there only (time-optimal scaling along the path under a speed limit
curve); what sampling still leaves slightly too fast is played a little slower
as a whole, for at most :data:`MAX_RETIMING_ROUNDS` rounds, and only while each
round reduces the excess (one that does not is a step in the joints).
"""

from __future__ import annotations

import math

import numpy as np

from motion import path_kernels
from motion.time_law import TimeLaw, law_from_grid
from motion.trajectory import central_velocities

# The speed profile is built for this share of each joint limit, so that
# sampling it at the output rate stays within the full limit.
LIMIT_MARGIN = 0.97
# Attempts at stretching a slowed profile until every sample is within the limits.
MAX_RETIMING_ROUNDS = 12
# A round must cut the worst excess by this share, or the excess is a step in the
# joints that no slowing cures (and stretching on would only multiply the samples).
MIN_PROGRESS = 0.01
# Tolerance of the limit checks on sampled trajectories (rounding only).
LIMIT_TOLERANCE = 1e-9


def stalled(previous_worst: float, ratio_v: float, ratio_a: float) -> bool:
    """True when a retiming round did not reduce the worst excess enough to go on."""
    return max(ratio_v, ratio_a) > (1.0 - MIN_PROGRESS) * previous_worst


def limit_ratios(q, dt, vmax, amax) -> tuple[float, float]:
    """Largest sampled joint speed and acceleration, as multiples of their limits."""
    if len(q) < 2:
        return 0.0, 0.0
    step = np.diff(q, axis=0) / dt
    ratio_v = float(np.max(np.abs(step) / vmax))
    if len(q) < 3:
        return ratio_v, 0.0
    # The first and last samples are at rest: count the steps into and out of them.
    velocity = np.vstack([np.zeros((1, q.shape[1])), step, np.zeros((1, q.shape[1]))])
    ratio_a = float(np.max(np.abs(np.diff(velocity, axis=0)) / dt / amax))
    # The velocities the trajectory carries (central differences) must keep to it as well.
    central = central_velocities(q, dt)
    ratio_a = max(ratio_a, float(np.max(np.abs(np.diff(central, axis=0)) / dt / amax)))
    return ratio_v, ratio_a


def within_limits(ratio_v, ratio_a) -> bool:
    """Whether :func:`limit_ratios` says every sample keeps to its limits."""
    return ratio_v <= 1.0 + LIMIT_TOLERANCE and ratio_a <= 1.0 + LIMIT_TOLERANCE


def stretch_factor(ratio_v, ratio_a) -> float:
    """How much slower to play a motion whose samples exceed the limits by these ratios.

    Speeds scale with 1 / factor and accelerations with 1 / factor^2, except
    at a rest, where a sampled acceleration is the last step's speed over one
    period and scales with 1 / factor only: small excesses, which are that,
    are taken linearly so that retiming converges.
    """
    accel = math.sqrt(ratio_a) if ratio_a > 1.1 else ratio_a
    return max(ratio_v, accel, 1.0)


def worst_sample(q, dt, vmax, amax) -> tuple[int, int]:
    """(sample, joint) where a joint exceeds its speed or acceleration limit most."""
    rest = np.zeros((1, q.shape[1]))
    velocity = np.vstack([rest, np.diff(q, axis=0) / dt, rest])  # into each sample, then out
    ratio = np.maximum(np.abs(velocity[:-1]) / vmax, np.abs(np.diff(velocity, axis=0)) / dt / amax)
    sample, joint = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    return int(sample), int(joint)


def not_converged_text(ratio_v, ratio_a, joint: str | None = None) -> str:
    """Why retiming gave up, for the operator: which limit is still exceeded, by how much,
    and by which joint when it is known."""
    which, ratio = ("speed", ratio_v) if ratio_v >= ratio_a else ("acceleration", ratio_a)
    who = "a joint" if joint is None else joint
    return (f"{who} still needs {ratio * 100:.0f} % of its {which} limit after slowing "
            "down: it steps between two samples by more than playing slower removes")


def speed_limit_curve(s, q, v_s, vmax):
    """Largest (ds/dt)^2 per node keeping every joint within vmax, and the joint that binds."""
    dq_ds = np.diff(q, axis=0) / np.diff(s)[:, None]
    with np.errstate(divide="ignore"):
        per_joint = (vmax / np.abs(dq_ds)) ** 2  # (M, n) per interval
    interval = np.min(per_joint, axis=1)
    binding = np.argmin(per_joint, axis=1)
    nodes = np.minimum(np.concatenate([interval[:1], interval]),
                       np.concatenate([interval, interval[-1:]]))
    limiting = np.concatenate([binding[:1], binding])
    return np.minimum(nodes, v_s**2), limiting


def slowed_law(s, q, u_limit, a_s, amax) -> TimeLaw:
    """Time-optimal profile under the speed limit curve and the joint accelerations."""
    ds = np.diff(s)
    keep = np.concatenate([[True], ds > 1e-15])  # nodes sampled twice at rest
    s, q, u_limit = s[keep], q[keep], u_limit[keep]
    ds = np.diff(s)
    dq_ds = np.diff(q, axis=0) / ds[:, None]
    qp = np.vstack([dq_ds[:1], 0.5 * (dq_ds[1:] + dq_ds[:-1]), dq_ds[-1:]])
    qpp = np.zeros_like(qp)
    qpp[1:-1] = (dq_ds[1:] - dq_ds[:-1]) / (0.5 * (ds[1:] + ds[:-1]))[:, None]
    c = np.ascontiguousarray  # one kernel signature whatever the inputs' layout
    u = path_kernels.reachable_speed(c(ds), qp, qpp, c(u_limit), float(a_s), c(amax, dtype=float))
    return law_from_grid(s, u)
