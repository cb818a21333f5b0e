"""The planner, whose public face is :mod:`trajectory_planner` (no module here imports it;
what operators feed the planner lives above it, in :mod:`programs`):

* :mod:`motion.trajectory`: the timed joint trajectory, and trajectories played one after another.
* :mod:`motion.plan_result`: a planner's status and sentence for the operator.
* :mod:`motion.plan_checks`: the rates, overrides, TCP speeds, joints and targets it accepts.
* :mod:`motion.time_law`: time laws s(t) along a path (trapezoid, through a speed grid).
* :mod:`motion.movej`: joint moves. :mod:`motion.movel`: straight TCP lines.
* :mod:`motion.paths`: MoveJ then MoveL through waypoints, in the configuration that carries them.
* :mod:`motion.timed_path`: targets given as a function of time (the leg's step).
* :mod:`motion.branch_tracking`: one IK configuration followed along sampled targets.
* :mod:`motion.retiming`: sampled joints kept within their speed and acceleration limits.
* :mod:`motion.path_kernels`: the planner's compiled per-sample loops.
"""
