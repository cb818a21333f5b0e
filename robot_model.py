"""The kinematic model of one robot: FK and Jacobians from the Robotics Toolbox,
inverse kinematics with every branch, and explanations an operator can act on.

``load_robot("er50")`` reads ``config/robots/er50.yaml`` and returns a
:class:`RobotModel`. All values are SI (metres, radians); operator units are
converted at the edges by :mod:`units`.

This module is the public face of :mod:`kinematics`: the model, its FK and
conditioning (:mod:`kinematics.model`), IK dispatch (:mod:`kinematics.ik`),
the method choice with its self-check (:mod:`kinematics.ik_method`: a closed
form whenever the geometry allows it and it passes a check against FK at the
first IK call, otherwise numeric) and the explanations, with the one
near-singularity rule (:mod:`kinematics.explain`). Either way every returned
solution lies inside the joint ranges, counts each 2*pi-equivalent that fits
a range as a solution of its own, and reaches the target to ``ACCURACY_M`` /
``ACCURACY_RAD``.
"""

from __future__ import annotations

from pathlib import Path

from kinematics.explain import NEAR_SINGULAR_CONDITION, Nearness, near_singularity
from kinematics.ik_method import ACCURACY_M, ACCURACY_RAD, IKMethod
from kinematics.ik_result import IKBatchResult, IKResult, IKSolutionSet, IKStatus, Solution
from kinematics.model import RobotModel
from kinematics.spec import load_spec


def load_robot(name_or_path: str | Path, toolbox: bool = True, *,
               ik_in_c: bool = False) -> RobotModel:
    """A robot from ``config/robots/NAME.yaml`` or from a YAML file path.

    ``toolbox=False``: FK and Jacobians by numpy, without importing the toolbox
    (see :class:`RobotModel`); the CLI's fk, solve and serve use it. ``ik_in_c``: a closed
    form through the robot's compiled C export, without numba (the CLI's one-shot solve; with
    ``toolbox=False`` the window's model and the CLI's program and motion commands', see
    cli.common.load_motion_robot)."""
    return RobotModel(load_spec(name_or_path), toolbox, ik_in_c=ik_in_c)


__all__ = [
    "ACCURACY_M", "ACCURACY_RAD", "IKBatchResult", "IKMethod", "IKResult", "IKSolutionSet",
    "IKStatus", "NEAR_SINGULAR_CONDITION", "Nearness", "RobotModel", "Solution", "load_robot",
    "near_singularity",
]
