"""The live state panel: joints against their ranges, the TCP, the output, the motion's progress."""

from __future__ import annotations

import math
from dataclasses import dataclass

from er50_gui.controllers.active_frames import WORLD, ActiveFrames
from er50_gui.controllers.motion_runner import Activity, MotionRunner
from units import m_to_mm, matrix_to_rpy, rad_to_deg


@dataclass(frozen=True)
class LiveState:
    robot: str
    activity: Activity
    joint_names: tuple[str, ...]  # from the robot file
    joints_deg: tuple[float, ...]
    limits_deg: tuple[tuple[float, float], ...]
    tcp_mm: tuple[float, float, float]  # the robot file's TCP in the world
    tcp_rpy_deg: tuple[float, float, float] | None  # None for a position-only robot
    output: str
    output_text: str  # "sim: streaming, 100 Hz"
    tracking_error_deg: float | None
    progress: float | None  # 0..1 of the running trajectory, None when idle
    frame: str = "tool of the robot file, world"  # the active tool and work object
    frame_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the active TCP in the wobj
    frame_rpy_deg: tuple[float, float, float] | None = None


def live_state(runner: MotionRunner, frames: ActiveFrames = WORLD) -> LiveState | None:
    """What the panel shows; the TCP also as the active tool in the active work object."""
    model = runner.model
    if model is None:
        return None
    xyz, rpy = _pose_text(model, model.fk(runner.q))
    in_frame, in_frame_rpy = _pose_text(model, frames.tcp_in_wobj(model, runner.q))
    status = runner.output_status
    tracking = None
    if status is not None and status.tracking_error_rad is not None:
        tracking = math.degrees(status.tracking_error_rad)
    return LiveState(model.name, runner.activity, tuple(model.joint_names),
                     tuple(float(v) for v in rad_to_deg(runner.q)),
                     tuple((float(a), float(b)) for a, b in rad_to_deg(model.limits)),
                     xyz, rpy, runner.output_name, runner.output_text(), tracking,
                     runner.progress, frames.text, in_frame, in_frame_rpy)


def _pose_text(model, pose):
    """(x, y, z) [mm] and (roll, pitch, yaw) [deg] (None for a position-only robot)."""
    xyz = tuple(float(v) for v in m_to_mm(pose[:3, 3]))
    rpy = None if model.position_only else tuple(
        float(v) for v in rad_to_deg(matrix_to_rpy(pose[:3, :3])))
    return xyz, rpy
