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
    # Solutions beyond the listing's cap (kinematics.joint_ranges.MAX_LISTED_SOLUTIONS): not in
    # ``solutions``, counted in the message; the chosen one is the nearest of all, listed or not.
    not_listed: int = 0


@dataclass(frozen=True)
class IKSolutionSet:
    """Solutions with their branch labels and in-limit flags.

    For a batch: q (N, m, n) NaN-padded, labels (N, m) (-1 absent), within
    (N, m), counts (N,), left_out (N, 2). For one target: q (k, n), labels (k,),
    within (k,), counts a scalar, left_out (2,). ``left_out``: the solutions that the
    listing's cap left out (:data:`kinematics.joint_ranges.MAX_LISTED_SOLUTIONS`), those
    within the limits and those outside; the listed ones hold each configuration's nearest
    equivalent to the reference.
    """

    q: np.ndarray
    labels: np.ndarray
    within: np.ndarray
    counts: np.ndarray
    left_out: np.ndarray | None = None  # None: nothing left out

    def __post_init__(self):
        if self.left_out is None:
            shape = (2,) if np.ndim(self.counts) == 0 else (len(self.counts), 2)
            object.__setattr__(self, "left_out", np.zeros(shape, np.int64))

    @property
    def count(self) -> int:
        return int(self.counts) if np.ndim(self.counts) == 0 else int(self.counts.sum())

    @property
    def not_listed(self):
        """How many solutions the cap left out: an int for one target, (N,) for a batch."""
        total = self.left_out.sum(axis=-1)
        return int(total) if np.ndim(total) == 0 else total


def solution_set(found, single: bool) -> IKSolutionSet:
    """A kernel's (q, labels, within, counts, left out) as one target's set or a batch's."""
    q, labels, within, counts, left_out = found
    if single:
        k = int(counts[0])
        return IKSolutionSet(q[0, :k], labels[0, :k], within[0, :k], np.array(k), left_out[0])
    width = max(int(counts.max(initial=0)), 1)
    return IKSolutionSet(q[:, :width], labels[:, :width], within[:, :width], counts, left_out)


@dataclass(frozen=True)
class IKBatchResult:
    """:meth:`RobotModel.ik` over N targets at once: per target its status and sentence,
    the chosen solution (NaN when there is none), how many solutions there are and how many
    lie within the limits (listed or not), its branch name and the Jacobian's condition
    number (NaN)."""

    status: tuple[IKStatus, ...]
    message: tuple[str, ...]
    q: np.ndarray  # (N, n) [rad]
    solutions: np.ndarray  # (N,)
    within_limits: np.ndarray  # (N,)
    configuration: tuple[str, ...]
    condition_number: np.ndarray  # (N,)
