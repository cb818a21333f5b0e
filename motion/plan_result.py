"""What a planner returns: a status, a sentence for the operator, and the feasible motion."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from kinematics.ik_result import IKStatus
from motion.trajectory import Trajectory
from units import m_to_mm


class PlanStatus(enum.Enum):
    OK = "ok"
    UNREACHABLE = "unreachable"  # a sample lies outside the workspace
    JOINT_LIMITS = "joint_limits"  # a joint would leave its range
    SINGULAR = "singular"  # the path passes (too near) a singularity
    BRANCH_FLIP = "branch_flip"  # the start's configuration ceases to exist
    JOINT_JUMP = "joint_jump"  # consecutive samples are too far apart in joint space
    # Playing the motion slower does not bring every sampled joint speed and
    # acceleration within its limit: the joints step between two samples by an
    # amount that does not shrink with time (a jump below the JOINT_JUMP threshold).
    SPEED_LIMITS = "speed_limits"
    INVALID = "invalid"  # start or goal joints outside the ranges


@dataclass(frozen=True)
class PlanResult:
    status: PlanStatus
    message: str  # a sentence for the operator
    trajectory: Trajectory | None  # the feasible part (None if nothing), last sample at rest
    fraction: float  # 0..1 of the path achieved (1.0 when OK)
    # Where planning stopped: the waypoint a path could not reach, or the last sample of a
    # MoveL's (timed path's) returned trajectory; None when OK or INVALID (see each planner).
    failed_index: int | None
    slowed: bool = False  # the TCP was slowed locally to respect joint speeds

    @property
    def ok(self) -> bool:
        return self.status is PlanStatus.OK


def mm_text(position_m) -> str:
    """'(1200.0, 0.0, 950.5) mm': a TCP position [m] as the operator reads it."""
    return "(" + ", ".join(f"{v:.1f}" for v in m_to_mm(position_m)) + ") mm"


def unreachable_status(ik_status: IKStatus) -> PlanStatus:
    """The plan status of a target with no in-limit IK solution, from the IK's own status."""
    return PlanStatus.JOINT_LIMITS if ik_status is IKStatus.JOINT_LIMITS else PlanStatus.UNREACHABLE
