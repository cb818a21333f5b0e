"""The live state panel: joints against their ranges, the TCP, the output, the motion's progress."""

from __future__ import annotations

import math
from dataclasses import dataclass

from er50_gui.controllers.motion_runner import Activity, MotionRunner
from units import m_to_mm, matrix_to_rpy, rad_to_deg


@dataclass(frozen=True)
class LiveState:
    robot: str
    activity: Activity
    joint_names: tuple[str, ...]  # from the robot file
    joints_deg: tuple[float, ...]
    limits_deg: tuple[tuple[float, float], ...]
    tcp_mm: tuple[float, float, float]
    tcp_rpy_deg: tuple[float, float, float] | None  # None for a position-only robot
    output: str
    output_text: str  # "sim: streaming, 100 Hz"
    tracking_error_deg: float | None
    progress: float | None  # 0..1 of the running trajectory, None when idle


def live_state(runner: MotionRunner) -> LiveState | None:
    model = runner.model
    if model is None:
        return None
    tcp = model.fk(runner.q)
    xyz = tuple(float(v) for v in m_to_mm(tcp[:3, 3]))
    rpy = None if model.position_only else tuple(
        float(v) for v in rad_to_deg(matrix_to_rpy(tcp[:3, :3])))
    status = runner.output_status
    tracking = None
    if status is not None and status.tracking_error_rad is not None:
        tracking = math.degrees(status.tracking_error_rad)
    return LiveState(model.name, runner.activity, tuple(model.joint_names),
                     tuple(float(v) for v in rad_to_deg(runner.q)),
                     tuple((float(a), float(b)) for a, b in rad_to_deg(model.limits)),
                     xyz, rpy, runner.output_name, runner.output_text(), tracking,
                     runner.progress)
