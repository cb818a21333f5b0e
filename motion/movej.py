"""MoveJ: all joints on a straight line in joint space, synchronised.

One trapezoidal profile keeps every joint within its speed and acceleration
limit. The line lies inside the joint ranges because both ends do: nothing is
ever wrapped to +-pi (J3 of the ER50 runs 85..250 deg).
"""

from __future__ import annotations

import numpy as np

from motion.plan_checks import (
    DEFAULT_RATE_HZ,
    check_joints,
    check_override,
    check_rate,
    invalid_joints,
)
from motion.plan_result import PlanResult, PlanStatus
from motion.time_law import trapezoid
from motion.trajectory import Trajectory, at_rest


def plan_movej(model, q_start, q_goal, speed_override=1.0, rate_hz=DEFAULT_RATE_HZ,
               tcp_speed_m_s=None, flange_from_tcp=None) -> PlanResult:
    """Synchronised joint move from q_start to q_goal [rad], inside the joint ranges.

    ``tcp_speed_m_s``: the TCP's speed at most [m/s] (the caller's override applied), the TCP
    being the model's composed with the inverse of ``flange_from_tcp`` (4, 4) when given:
    its time law's peak rate is lowered to keep it (:mod:`motion.movej_tcp`)."""
    q_start = check_joints(model, q_start, "start joints")
    q_goal = check_joints(model, q_goal, "goal joints")
    override = check_override(speed_override)
    dt = 1.0 / check_rate(rate_hz)
    for what, q in (("start", q_start), ("goal", q_goal)):
        invalid = invalid_joints(model, q, what)
        if invalid is not None:
            return invalid
    q_goal = np.clip(q_goal, model.limits[:, 0], model.limits[:, 1])
    q_start = np.clip(q_start, model.limits[:, 0], model.limits[:, 1])
    trajectory = movej_trajectory(model, q_start, q_goal, override, dt)
    if tcp_speed_m_s is not None:
        trajectory = _within_tcp_speed(model, q_start, q_goal, override, dt, trajectory,
                                       float(tcp_speed_m_s), flange_from_tcp)
    return PlanResult(PlanStatus.OK, f"Joint move of {trajectory.duration:.2f} s.", trajectory,
                      1.0, None)


def _within_tcp_speed(model, q_start, q_goal, override, dt, trajectory, bound, flange):
    """The move with its path rate capped where its TCP reaches ``bound`` [m/s] (the
    joints' accelerations as they were), capped again by what the samples still exceed."""
    from motion.movej_tcp import MARGIN, peak_tcp_speed, tcp_rate

    rate = tcp_rate(model, q_start, q_goal, bound, flange)
    for _ in range(4):
        trajectory = movej_trajectory(model, q_start, q_goal, override, dt, rate)
        peak = peak_tcp_speed(model, trajectory.q, dt, flange)
        if peak <= bound:
            break
        rate *= MARGIN * bound / peak
    return trajectory


def movej_trajectory(model, q_start, q_goal, override, dt, max_rate=np.inf) -> Trajectory:
    """The joint move between two checked joint vectors [rad], sampled every dt [s]; its
    path parameter (0..1) at most ``max_rate`` [1/s]."""
    delta = q_goal - q_start
    moving = np.abs(delta) > 1e-12
    if not moving.any():
        return at_rest(model, q_start, dt)
    # One profile s(t) for every joint: q = q_start + delta * s, synchronised by construction.
    v_max = min(float(np.min(model.max_speed[moving] * override / np.abs(delta[moving]))),
                float(max_rate))
    a_max = float(np.min(model.max_accel[moving] * override**2 / np.abs(delta[moving])))
    times, s, v = trapezoid(v_max, a_max).on_period(dt).sample(dt)
    q = q_start + s[:, None] * delta
    q[-1] = q_goal
    tcp = model.fk(q)[:, :3, 3]
    return Trajectory(times, q, v[:, None] * delta, model.joint_names, 1.0 / dt, tcp)
