"""Timed joint trajectories: MoveJ, MoveL and paths through waypoints.

A :class:`Trajectory` is what every output streams and every plot draws:
strictly increasing times [s] at a fixed rate, joints [rad] and joint
velocities [rad/s], plus the planned TCP positions [m]. Its last sample is at
rest. Planners return a :class:`PlanResult`: a status, a sentence for the
operator, and the feasible part of the motion.

* **MoveJ** moves all joints on a straight line in joint space, synchronised,
  with one trapezoidal profile that keeps every joint within its speed and
  acceleration limit. The line lies inside the joint ranges because both ends
  do: nothing is ever wrapped to +-pi (J3 of the ER50 runs 85..250 deg).
* **MoveL** moves the TCP on a straight line with SLERP orientation and a
  trapezoidal path speed. Every sample is solved with the batch analytic IK and
  the start's configuration is followed (per sample, the in-limit solution
  with the same branch label nearest the previous sample). Where a joint would
  exceed its speed or acceleration limit the path is slowed locally (time
  optimal scaling along the path); a branch flip, a joint jump, a singularity,
  a joint range or the workspace boundary stops planning, and the result says
  how far it got (as MoveIt's Cartesian path does).
* **Paths** MoveJ to the first waypoint, then MoveL through the others,
  stopping at each, in the configuration nearest the start joints among
  those that carry the whole path.
* **Blended moves** (MoveL and MoveC, :func:`plan_blended_moves`) run one after another
  with their corners rounded within each move's zone (blend radius), tangent-continuous
  and without stopping, optionally weaving across the seam.
* **Blended joint moves** (MoveJ after MoveJ, :func:`plan_blended_joint_moves`): the corners
  rounded in joint space where the TCP comes within each move's zone, C1, within the joints'
  speed and acceleration limits.
* **Timed paths** follow targets given as a function of time in the start's
  configuration, played slower as a whole where a joint would be too fast.

Speed override ``o`` (0.01..1) slows a motion as a whole: it plans with
speeds times ``o`` and accelerations times ``o**2``, i.e. the full-speed
motion played ``1/o`` times slower.

This module is the planner's public face; the work is done in :mod:`motion`:

* :mod:`motion.trajectory`: :class:`Trajectory` and :func:`concatenate`.
* :mod:`motion.plan_result`: :class:`PlanStatus` and :class:`PlanResult`.
* :mod:`motion.plan_checks`: the allowed rates, overrides, TCP speeds, joints, targets.
* :mod:`motion.time_law`: time laws s(t) (trapezoid, through a speed grid).
* :mod:`motion.movej`, :mod:`motion.movel`, :mod:`motion.paths`, :mod:`motion.timed_path`,
  :mod:`motion.blended_path`: the planners; :mod:`motion.movec` (arcs), :mod:`motion.curves`,
  :mod:`motion.blend` (zones), :mod:`motion.chain_plan`, :mod:`motion.weave`: the blended moves;
  :mod:`motion.joint_blend`: the blended joint moves.
* :mod:`motion.branch_tracking`, :mod:`motion.retiming`: keeping a configuration along
  a sampled motion, and keeping its samples within the joint speed and acceleration limits.
"""

from motion.blended_path import BlendedPlan, CartesianMove, plan_blended_moves
from motion.joint_blend import BlendedJointPlan, JointMove, plan_blended_joint_moves
from motion.movec import ArcError
from motion.movej import plan_movej
from motion.movel import plan_movel
from motion.paths import plan_path
from motion.plan_checks import (
    DEFAULT_RATE_HZ,
    MAX_RATE_HZ,
    MAX_TCP_ACCEL_M_S2,
    MAX_TCP_SPEED_M_S,
    MIN_OVERRIDE,
    MIN_RATE_HZ,
)
from motion.plan_result import PlanResult, PlanStatus
from motion.timed_path import plan_timed_path
from motion.trajectory import Trajectory, concatenate
from motion.weave import Weave

__all__ = [
    "DEFAULT_RATE_HZ",
    "MAX_RATE_HZ",
    "MAX_TCP_ACCEL_M_S2",
    "MAX_TCP_SPEED_M_S",
    "MIN_OVERRIDE",
    "MIN_RATE_HZ",
    "ArcError",
    "BlendedJointPlan",
    "BlendedPlan",
    "CartesianMove",
    "JointMove",
    "PlanResult",
    "PlanStatus",
    "Trajectory",
    "Weave",
    "concatenate",
    "plan_blended_joint_moves",
    "plan_blended_moves",
    "plan_movej",
    "plan_movel",
    "plan_path",
    "plan_timed_path",
]
