"""Outputs: where executed trajectories go, each behind the safety gate.

``make_output("sim", model)`` returns a :class:`~outputs.interface.MotionOutput` (an
:class:`~outputs.base.Output`, or with ``isolated`` a ProcessOutput); the
name is all a caller (CLI, GUI) chooses, so adding an output means adding a
module and one line in :data:`_FACTORIES`, nothing in the planner or the GUI.
"""

from __future__ import annotations

import importlib
import inspect

from errors import InputError
from outputs.base import (
    Output,
    OutputError,
    OutputState,
    OutputStatus,
    StreamResult,
    StreamStatus,
)
from outputs.interface import MotionOutput
from outputs.safety_gate import GateReason, SafetyError, SafetyGate

OUTPUT_NAMES = ("none", "sim", "ros", "ros2")

# name -> (module, class); imported on demand (pybullet is not needed for "none"; rospy and
# rclpy are never imported here: their nodes run in child processes).
_FACTORIES = {
    "none": ("outputs.none_output", "NoneOutput"),
    "sim": ("outputs.pybullet.sim_output", "SimOutput"),
    "ros": ("outputs.ros1.output", "RosOutput"),
    "ros2": ("outputs.ros2.output", "Ros2Output"),
}

__all__ = [
    "OUTPUT_NAMES", "GateReason", "MotionOutput", "Output", "OutputError", "OutputState",
    "OutputStatus",
    "SafetyError", "SafetyGate", "StreamResult", "StreamStatus", "make_output",
]


def make_output(name: str, model, *, isolated: bool = False, **options) -> MotionOutput:
    """A closed output of that name for ``model``; ``options`` go to its constructor.

    ``isolated``: run it in a child process (:mod:`outputs.process_output`), so
    that the caller's own threads (a window drawing) cannot delay its samples.
    """
    output_class = _output_class(name, options)
    if isolated:
        from outputs.process_output import ProcessOutput

        return ProcessOutput(name, model, **options)
    return output_class(model, **options)


def _output_class(name: str, options) -> type:
    """The output's class, once ``options`` are known to be its constructor's."""
    if name not in _FACTORIES:
        raise InputError(f"unknown output {name!r}; allowed: {', '.join(OUTPUT_NAMES)}")
    module, class_name = _FACTORIES[name]
    output_class = getattr(importlib.import_module(module), class_name)
    allowed = [p for p in inspect.signature(output_class).parameters if p != "model"]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise InputError(f"the {name} output has no option {unknown[0]!r}; "
                         f"allowed: {', '.join(allowed)}")
    return output_class
