"""Teach-pendant jog steps as goals: one joint by a step, or the TCP by a step (no tkinter here).

TCP steps follow pendant conventions. In the **base** frame a linear step
moves along a world axis and an angular step turns about a world axis through
the TCP point (the TCP stays where it is). In the **tool** frame both are
taken in the TCP's own axes: ``goal = tcp @ delta``. Angles about x, y, z are
roll, pitch and yaw.
"""

from __future__ import annotations

import enum

import numpy as np

from er50_gui.controllers.active_frames import WORLD, ActiveFrames
from errors import InputError
from units import rad_to_deg, rpy_to_matrix

LINEAR_AXES = ("x", "y", "z")
ANGULAR_AXES = ("roll", "pitch", "yaw")


class Frame(enum.Enum):
    BASE = "base"  # the world's axes, turning about them through the TCP point
    TOOL = "tool"  # the active tool's own axes
    WOBJ = "wobj"  # the active work object's axes, turning about them through the TCP


def jog_axes(model) -> tuple[str, ...]:
    """The TCP axes a robot jogs along: positions only for a position-only robot."""
    return LINEAR_AXES if model.position_only else LINEAR_AXES + ANGULAR_AXES


def joint_goal(model, q, joint: int, step_rad: float) -> tuple[np.ndarray, bool]:
    """(q with one joint moved by ``step_rad`` [rad] and stopped at its soft limit, whether
    it was stopped there); InputError when the joint is already at that end of its range."""
    goal = np.array(q, dtype=float)
    lower, upper = model.limits[joint]
    goal[joint] = min(max(goal[joint] + step_rad, lower), upper)
    if (step_rad > 0 and q[joint] >= upper) or (step_rad < 0 and q[joint] <= lower):
        low, high = rad_to_deg([lower, upper])
        raise InputError(f"{model.joint_names[joint]} is at the end of its range "
                         f"{low:.1f}..{high:.1f} deg; not moved.")
    return goal, goal[joint] != q[joint] + step_rad


def tcp_goal(model, q, axis: str, step: float, frame: Frame,
             frames: ActiveFrames = WORLD) -> np.ndarray:
    """The model's TCP target of a jog of the active tool's TCP (``frames``): (4, 4), or (3,)
    for a position-only robot.

    ``step`` is [m] for x, y, z and [rad] for roll, pitch, yaw, signed.
    """
    axes = jog_axes(model)
    if axis not in axes:
        raise InputError(f"{model.name} jogs along {', '.join(axes)}; not {axis!r}.")
    delta = np.eye(4)
    if axis in LINEAR_AXES:
        delta[:3, 3] = np.eye(3)[LINEAR_AXES.index(axis)] * step
    else:
        rpy = np.zeros(3)
        rpy[ANGULAR_AXES.index(axis)] = step
        delta[:3, :3] = rpy_to_matrix(rpy)
    tcp = frames.tcp(model, q)
    if Frame(frame) is Frame.TOOL:
        goal = tcp @ delta
    else:  # the world's axes, or the work object's, through the TCP point
        axes = np.eye(3) if Frame(frame) is Frame.BASE else frames.world_from_wobj[:3, :3]
        goal = tcp.copy()
        goal[:3, :3] = axes @ delta[:3, :3] @ axes.T @ tcp[:3, :3]
        goal[:3, 3] = tcp[:3, 3] + axes @ delta[:3, 3]
    goal = frames.model_target(goal)
    return goal[:3, 3].copy() if model.position_only else goal
