"""Timed joint trajectories: MoveJ, MoveL and paths (planner under construction).

A :class:`Trajectory` is what every output streams and every plot draws:
strictly increasing times [s], joints [rad] and joint velocities [rad/s] at a
fixed rate, plus the planned TCP positions [m]. Its last sample is at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_RATE_HZ = 100.0


@dataclass(frozen=True)
class Trajectory:
    times: np.ndarray  # (N,) [s], strictly increasing, times[0] == 0
    q: np.ndarray  # (N, n) [rad]
    qd: np.ndarray  # (N, n) [rad/s]
    joint_names: tuple[str, ...]
    rate_hz: float
    tcp: np.ndarray | None = None  # (N, 3) planned TCP positions [m], when known

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def __len__(self) -> int:
        return len(self.times)
