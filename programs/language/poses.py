"""``offs`` and ``reltool`` on poses as the operator writes them: (x, y, z [mm], roll,
pitch, yaw [deg]), R = Rz(yaw) Ry(pitch) Rx(roll), in the frame of the work object active
at the move that uses them (as RAPID's Offs and RelTool: a robtarget is in its work
object's frame, so neither needs the work object itself). Both keep a target's
configuration (:class:`Target`), as RAPID's keep a robtarget's robconf.
"""

from __future__ import annotations

import math

import numpy as np

from units import matrix_to_rpy, rpy_to_matrix


class Target(tuple):
    """A pose (six floats) with the configuration its target statement gave it (``conf``,
    programs.configuration's token): a move to it ends on that branch."""

    conf: str
    conf_at: str  # where the conf= is written: file:line

    def __new__(cls, values, conf: str, conf_at: str):
        made = super().__new__(cls, values)
        made.conf, made.conf_at = conf, conf_at
        return made


def configured_as(pose, result) -> tuple[float, ...]:
    """``result`` with ``pose``'s configuration, if it has one: as RAPID's Offs and RelTool
    keep a robtarget's robconf."""
    conf = getattr(pose, "conf", None)
    return result if conf is None else Target(result, conf, pose.conf_at)


def offs(pose, dx: float, dy: float, dz: float) -> tuple[float, ...]:
    """``pose`` shifted by (dx, dy, dz) [mm] along the work object's axes; orientation kept."""
    x, y, z, *rpy = pose
    return (x + dx, y + dy, z + dz, *rpy)


def reltool(pose, dx: float, dy: float, dz: float, rx: float = 0.0, ry: float = 0.0,
            rz: float = 0.0) -> tuple[float, ...]:
    """``pose`` moved by (dx, dy, dz) [mm] along its own (the tool's) axes, then turned about
    the tool's x by rx, the new y by ry, the new z by rz [deg]:
    T = P Trans(d) Rx(rx) Ry(ry) Rz(rz)."""
    rotation = rpy_to_matrix(np.radians(pose[3:]))
    position = np.asarray(pose[:3], float) + rotation @ np.array([dx, dy, dz], float)
    turn = _rx(math.radians(rx)) @ _ry(math.radians(ry)) @ _rz(math.radians(rz))
    rpy = np.degrees(matrix_to_rpy(rotation @ turn))
    return (*(float(v) for v in position), *(float(v) for v in rpy))


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
