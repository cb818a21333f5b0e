"""PyBullet plumbing shared by the simulation and the collision checker.

PyBullet's C code prints to the process's stdout and stderr (its build time
on connect, warnings while loading a URDF); that would corrupt the CLI's JSON
output and its one-line errors, so both happen with the native streams
pointed at /dev/null. Any ``pybullet.error`` (a physics client that is gone,
a URDF PyBullet cannot parse) becomes an :class:`~outputs.base.OutputError`
with a sentence (:func:`errors_as_output_error`), so callers handle one error.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from errors import OutputError

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def native_output_silenced():
    """Send file descriptors 1 and 2 to /dev/null for the duration (C printf included)."""
    sys.stdout.flush()
    sys.stderr.flush()
    _LIBC.fflush(None)
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        _LIBC.fflush(None)
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


with native_output_silenced():
    import pybullet


@contextlib.contextmanager
def errors_as_output_error(what: str):
    """Re-raise ``pybullet.error`` inside the block as OutputError naming ``what``."""
    try:
        yield
    except pybullet.error as exc:
        raise OutputError(f"{what}: PyBullet failed ({exc})") from None


def create_floor(client: int, floor_z: float) -> int:
    """A static plane at height ``floor_z`` [m] (the sim's ground and the checker's floor)."""
    shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=client)
    return pybullet.createMultiBody(0, shape, basePosition=[0, 0, floor_z],
                                    physicsClientId=client)


@dataclass(frozen=True)
class RobotBody:
    """A robot loaded into a PyBullet client: body id and index maps."""

    client: int
    body: int
    joint_indices: tuple[int, ...]  # PyBullet joint index of each model joint, in model order
    link_names: dict[int, str]  # PyBullet link index (-1 = base) -> URDF link name
    parents: dict[int, int]  # link index -> parent link index
    tool_index: int  # the tool0 link
    wire_index: int | None = None  # the torch's wire tip (outputs.pybullet.torch), if any


def display_problem() -> str | None:
    """Why PyBullet's window cannot open here, or None.

    Asked before connecting: without a display PyBullet's GUI mode calls exit(1)
    itself, with its messages muted, so the process would end without a word.
    """
    display = os.environ.get("DISPLAY")
    if not display:
        return "PyBullet's window needs a display and DISPLAY is not set (use a desktop or Xvfb)"
    try:
        xlib = ctypes.CDLL("libX11.so.6")
    except OSError:
        return "PyBullet's window needs a display and libX11 is not installed"
    xlib.XOpenDisplay.restype = ctypes.c_void_p
    xlib.XOpenDisplay.argtypes = [ctypes.c_char_p]
    xlib.XCloseDisplay.argtypes = [ctypes.c_void_p]
    handle = xlib.XOpenDisplay(display.encode())
    if not handle:
        return f"PyBullet's window needs a display and DISPLAY={display} does not answer"
    xlib.XCloseDisplay(handle)
    return None


def connect(gui: bool = False) -> int:
    """A new physics client: DIRECT (no window) unless ``gui``."""
    problem = display_problem() if gui else None
    if problem is not None:
        raise OutputError(problem)
    with native_output_silenced():
        client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
    if client < 0:
        raise OutputError("PyBullet could not start" + (" a GUI window (is DISPLAY set?)"
                                                         if gui else ""))
    return client


def disconnect(client: int) -> None:
    """Close a physics client if it is still open (the GUI prints its shutdown)."""
    if pybullet.isConnected(client):
        with native_output_silenced():
            pybullet.disconnect(client)


def load_robot_body(client: int, urdf_path: Path, joint_names, flags: int = 0) -> RobotBody:
    """Load the URDF with a fixed base and match its joints to the model's by name."""
    if not Path(urdf_path).is_file():
        raise OutputError(f"URDF file {urdf_path} does not exist; generate it with "
                          "'python main.py urdf --robot ROBOT'")
    with native_output_silenced(), errors_as_output_error(f"URDF file {urdf_path}"):
        body = pybullet.loadURDF(str(urdf_path), useFixedBase=True,
                                 flags=flags | pybullet.URDF_USE_INERTIA_FROM_FILE,
                                 physicsClientId=client)
    by_name = {}
    link_names = {-1: pybullet.getBodyInfo(body, physicsClientId=client)[0].decode()}
    parents = {}
    for index in range(pybullet.getNumJoints(body, physicsClientId=client)):
        info = pybullet.getJointInfo(body, index, physicsClientId=client)
        by_name[info[1].decode()] = index
        link_names[index] = info[12].decode()
        parents[index] = info[16]
    missing = [name for name in joint_names if name not in by_name]
    if missing:
        raise OutputError(f"URDF file {urdf_path} has no joint {missing[0]}; its joints are "
                          f"{', '.join(by_name)}; regenerate it from the robot file")
    tools = [i for i, name in link_names.items() if name == "tool0"]
    if not tools:
        raise OutputError(f"URDF file {urdf_path} has no link tool0")
    wires = [i for i, name in link_names.items() if name == "wire_tip"]
    return RobotBody(client, body, tuple(by_name[n] for n in joint_names), link_names, parents,
                     tools[0], wires[0] if wires else None)


def set_joints(robot: RobotBody, q) -> None:
    """Place the joints at q [rad] at rest (no dynamics: a reset, not a motion)."""
    with errors_as_output_error("the PyBullet simulation"):
        for index, value in zip(robot.joint_indices, q, strict=True):
            pybullet.resetJointState(robot.body, index, float(value), 0.0,
                                     physicsClientId=robot.client)
