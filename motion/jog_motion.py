"""A joint jog: one joint at a given speed and acceleration, the others still.

MoveJ scales speeds and accelerations together (an override ``o`` gives
``o`` and ``o**2``), which at a jog's few percent would take seconds to reach
speed. A pendant's jog runs slowly with the full acceleration instead, so a
held button moves at the jog speed almost at once and a release stops it
from there.
"""

from __future__ import annotations

import numpy as np

from errors import InputError
from motion.plan_checks import DEFAULT_RATE_HZ, check_joints, check_rate, invalid_joints
from motion.plan_result import PlanResult, PlanStatus
from motion.time_law import trapezoid
from motion.trajectory import Trajectory, at_rest


def plan_joint_jog(model, q_start, q_goal, joint: int, speed_rad_s: float, accel_rad_s2: float,
                   rate_hz=DEFAULT_RATE_HZ) -> PlanResult:
    """Joint ``joint`` from q_start to q_goal [rad] at most at ``speed_rad_s`` and
    ``accel_rad_s2``, both within the joint's limits; the other joints stay."""
    q_start = check_joints(model, q_start, "start joints")
    q_goal = check_joints(model, q_goal, "goal joints")
    dt = 1.0 / check_rate(rate_hz)
    if not 0 <= joint < model.n:
        raise InputError(f"joint index {joint}: allowed 0..{model.n - 1}")
    others = np.delete(np.abs(q_goal - q_start), joint)
    if others.size and others.max() > 0:
        raise InputError("a joint jog moves one joint; the goal moves others too")
    if not 0 < speed_rad_s <= model.max_speed[joint] or \
            not 0 < accel_rad_s2 <= model.max_accel[joint]:
        raise InputError(f"jog speed {np.degrees(speed_rad_s):g} deg/s and acceleration "
                         f"{np.degrees(accel_rad_s2):g} deg/s^2: allowed up to the joint's "
                         f"{np.degrees(model.max_speed[joint]):g} deg/s and "
                         f"{np.degrees(model.max_accel[joint]):g} deg/s^2")
    for what, q in (("start", q_start), ("goal", q_goal)):
        invalid = invalid_joints(model, q, what)
        if invalid is not None:
            return invalid
    delta = q_goal - q_start
    distance = abs(delta[joint])
    if distance < 1e-12:
        trajectory = at_rest(model, q_start, dt)
    else:
        law = trapezoid(speed_rad_s / distance, accel_rad_s2 / distance).on_period(dt)
        times, s, v = law.sample(dt)
        q = q_start + s[:, None] * delta
        q[-1] = q_goal
        trajectory = Trajectory(times, q, v[:, None] * delta, model.joint_names, 1.0 / dt,
                                model.fk(q)[:, :3, 3])
    return PlanResult(PlanStatus.OK, f"Joint jog of {trajectory.duration:.2f} s.", trajectory,
                      1.0, None)
