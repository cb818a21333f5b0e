"""Every output, and the window's output process, offer the MotionOutput Protocol with its
very signatures: a caller typed against it (the runner, the window) sees the same methods,
arguments and defaults whichever output it holds."""

from __future__ import annotations

import inspect

import pytest

from outputs import make_output
from outputs.interface import MotionOutput
from outputs.none_output import NoneOutput
from outputs.process_output import ProcessOutput
from outputs.pybullet.sim_output import SimOutput
from outputs.ros1.output import RosOutput
from outputs.ros2.output import Ros2Output

METHODS = [name for name, value in vars(MotionOutput).items()
           if callable(value) and not name.startswith("_")]
PROPERTIES = [name for name, value in vars(MotionOutput).items() if isinstance(value, property)]


def parameters(function):
    return [(p.name, p.kind, p.default is inspect.Parameter.empty)
            for p in inspect.signature(function).parameters.values()]


@pytest.mark.parametrize("output_class", [NoneOutput, SimOutput, RosOutput, Ros2Output,
                                          ProcessOutput])
def test_each_output_has_the_protocols_signatures(output_class):
    assert set(METHODS) >= {"open", "stream", "stop", "send", "status", "observe", "close"}
    for name in METHODS:
        assert parameters(getattr(output_class, name)) == parameters(
            getattr(MotionOutput, name)), name


def test_instances_are_motion_outputs(er50):
    plain = make_output("none", er50)
    isolated = make_output("none", er50, isolated=True)
    try:
        assert isinstance(plain, MotionOutput) and isinstance(isolated, MotionOutput)
        assert PROPERTIES == ["scene", "urdf_path"]
        for output in (plain, isolated):
            assert all(hasattr(output, name) for name in PROPERTIES)
        assert plain.scene is None and isolated.scene is None  # none: only when given
        sim = make_output("sim", er50, isolated=True)
        try:
            assert sim.scene.floor_z == 0.0 and sim.urdf_path.name.endswith(".urdf")
        finally:
            sim.close()
    finally:
        isolated.close()
