"""What IK returns: a status an operator can act on, the solutions, and the raw solution sets."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class IKStatus(enum.Enum):
    OK = "ok"
    NEAR_SINGULAR = "near_singular"  # a solution, but close to a singularity
    UNREACHABLE = "unreachable"  # outside the workspace, no solution at all
    JOINT_LIMITS = "joint_limits"  # solutions exist, every one outside a joint range
    NOT_FOUND = "not_found"  # the numeric search found nothing (not a proof)

    @property
    def has_solution(self) -> bool:
        return self in (IKStatus.OK, IKStatus.NEAR_SINGULAR)


@dataclass(frozen=True)
class Solution:
    """One IK solution with what an operator needs to choose it."""

    q: np.ndarray  # (n,) [rad]
    within_limits: bool
    blocked_by: tuple[str, ...]  # joints outside their range
    configuration: str  # e.g. "front / up / noflip"; "" for numeric robots
    distance: float  # weighted joint distance from the current joints [s]


@dataclass(frozen=True)
class IKResult:
    status: IKStatus
    message: str
    q: np.ndarray | None  # the chosen solution [rad], None when there is none
    solutions: tuple[Solution, ...] = ()
    best: int | None = None  # index into solutions
    manipulability: float | None = None
    condition_number: float | None = None
    singularities: tuple[str, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class IKSolutionSet:
    """Solutions with their branch labels and in-limit flags.

    For a batch: q (N, m, n) NaN-padded, labels (N, m) (-1 absent), within
    (N, m), counts (N,). For one target: q (k, n), labels (k,), within (k,),
    counts a scalar.
    """

    q: np.ndarray
    labels: np.ndarray
    within: np.ndarray
    counts: np.ndarray

    @property
    def count(self) -> int:
        return int(self.counts) if np.ndim(self.counts) == 0 else int(self.counts.sum())


def solution_set(found, single: bool) -> IKSolutionSet:
    """A kernel's (q, labels, within, counts) as one target's set or a batch's."""
    q, labels, within, counts = found
    if single:
        k = int(counts[0])
        return IKSolutionSet(q[0, :k], labels[0, :k], within[0, :k], np.array(k))
    width = max(int(counts.max(initial=0)), 1)
    return IKSolutionSet(q[:, :width], labels[:, :width], within[:, :width], counts)


@dataclass(frozen=True)
class IKBatchResult:
    """:meth:`RobotModel.ik` over N targets at once: per target its status and sentence,
    the chosen solution (NaN when there is none), how many solutions there are and how many
    lie within the limits, its branch name and the Jacobian's condition number (NaN)."""

    status: tuple[IKStatus, ...]
    message: tuple[str, ...]
    q: np.ndarray  # (N, n) [rad]
    solutions: np.ndarray  # (N,)
    within_limits: np.ndarray  # (N,)
    configuration: tuple[str, ...]
    condition_number: np.ndarray  # (N,)
