"""The few samples of a plan that a controller's cubic interpolation turns back into it.

A joint_trajectory_controller interpolates between the points it is given with the cubic
Hermite spline through their positions and velocities. Sending it every sample of a plan
(100 per second) makes a long motion megabytes of DDS fragments, which a best-effort
subscription loses; a plan is smooth, so most samples are redundant. :func:`select_knots`
keeps a subset of the plan's own samples (never refitted: each point sent is a sample,
bit for bit) such that the spline through them passes every skipped sample within a TCP
tolerance.

The TCP error of a joint error ``dq`` is bounded without FK: a revolute joint ``j`` turned
by ``dq_j`` moves the TCP by at most ``dq_j`` times its distance from the joint's axis,
which is at most ``lever_arms(spec)[j]``, the sum of the lengths of the links (and tool)
beyond it. To first order the bound is ``sum_j lever_j |dq_j|``; the second order is
``lever * dq^2``, 1e-10 m at the tolerances used here. The check covers every skipped sample
(the plan is known only at its samples), and a span is accepted only once all of them pass.

numpy only, like :mod:`motion.stopping`: the ROS 2 node may import it.
"""

from __future__ import annotations

import numpy as np

from motion.trajectory import JointPath

# The controller's interpolation stays this close to the plan at the TCP [m]: 0.01 mm.
TCP_TOLERANCE_M = 1e-5


def lever_arms(spec) -> np.ndarray:
    """For each joint, a bound on the distance from its axis to the TCP [m]: the lengths
    (``a``, ``d``) of its own link and every link after it, plus the tool's offset."""
    tool = float(np.linalg.norm(np.asarray(spec.tool, dtype=float)[:3, 3]))
    lengths = np.array([np.hypot(j.a, j.d) for j in spec.joints])
    return np.cumsum(lengths[::-1])[::-1] + tool


def select_knots(times, q, qd, lever_arms_m, tolerance_m: float = TCP_TOLERANCE_M) -> np.ndarray:
    """Indices (sorted, the first and last sample included) of the samples to send.

    times [s, (m,)], q [rad, (m, n)], qd [rad/s, (m, n)]: the plan's samples.
    Greedy from each kept sample: the span to the next is doubled while the spline over it
    passes every sample in between, then bisected between the last span that passed and the
    first that did not; every span kept has been checked sample by sample.
    """
    times = np.asarray(times, dtype=float)
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    weights = np.asarray(lever_arms_m, dtype=float)
    m = len(times)
    if m <= 2:
        return np.arange(m)

    def passes(i: int, j: int) -> bool:
        if j - i < 2:
            return True
        inner = slice(i + 1, j)
        spline = JointPath(times[[i, j]], q[[i, j]], qd[[i, j]]).at(times[inner])
        return float((np.abs(spline - q[inner]) @ weights).max()) <= tolerance_m

    kept = [0]
    i = 0
    while i < m - 1:
        step = 1
        while i + 2 * step <= m - 1 and passes(i, i + 2 * step):
            step *= 2
        # good passes; bad failed, or lies beyond the plan's end
        good, bad = step, (2 * step if i + 2 * step <= m - 1 else m - i)
        while bad - good > 1:
            middle = (good + bad) // 2
            if passes(i, i + middle):
                good = middle
            else:
                bad = middle
        i += good
        kept.append(i)
    return np.asarray(kept, dtype=np.int64)
