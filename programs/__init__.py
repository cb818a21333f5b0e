"""Operator inputs above the planner (they may use :mod:`trajectory_planner`; the planner never
imports them).

* :mod:`programs.weld_path`: weld seam and foot path CSV files, and the check before a replay.
* :mod:`programs.foot_steps`: the leg's built-in step (swing and stance).
* :mod:`programs.pose_store`: named poses per robot in a JSON file that is never lost.
* :mod:`programs.trajectory_csv`, :mod:`programs.trajectory_plot`: a trajectory as CSV and
  as a plot.

Weld programs:

* :mod:`programs.syntax`: the ``*.weld`` text, parsed into instructions (errors name file,
  line and column).
* :mod:`programs.language`: targets, variables, offs/reltool, loops, procedures, includes
  and inline frames, unrolled into those instructions before resolve.
* :mod:`programs.cell`: ``config/cell.yaml``, the tools (flange -> TCP) and work objects
  (world -> fixture).
* :mod:`programs.resolve`: instructions with the cell, the pose store and the robot's state
  (tool, work object, speed, zone, weave) applied: moves in world frame and SI units, events.
* :mod:`programs.plan`: the whole program planned before anything moves (the pre-check);
  a timeline of motions and events.
* :mod:`programs.runner`: a planned program executed on an output, events between motions.
* :mod:`programs.convert`: a seam CSV written as a program.
"""
