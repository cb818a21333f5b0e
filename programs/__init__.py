"""Weld programs: operator inputs above the planner.

* :mod:`programs.syntax`: the ``*.weld`` text, parsed into instructions (errors name file,
  line and column).
* :mod:`programs.cell`: ``config/cell.yaml``, the tools (flange -> TCP) and work objects
  (world -> fixture).
* :mod:`programs.resolve`: instructions with the cell, the pose store and the robot's state
  (tool, work object, speed, zone, weave) applied: moves in world frame and SI units, events.
* :mod:`programs.plan`: the whole program planned before anything moves (the pre-check);
  a timeline of motions and events.
* :mod:`programs.runner`: a planned program executed on an output, events between motions.
* :mod:`programs.convert`: a seam CSV written as a program.
"""
