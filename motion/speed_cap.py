"""Operating modes (ISO 10218-1) and the speed cap of manual reduced speed.

**T1** (manual reduced speed) caps every motion: the TCP at most 250 mm/s, and every joint
at most :data:`T1_JOINT_SHARE` of its speed limit, so that no link far from the TCP (an
elbow swinging in a MoveJ) outruns the TCP's cap. **T2** (manual full speed) runs at the
programmed speed. Both are hold-to-run in the window: an automatic motion moves only while
its enabling key or button is held. **Auto** runs as programmed.

A trajectory over the cap is played on its own joint path (:class:`JointPath`) at a uniform
slower pace, by a factor f >= 1: the same path, every speed divided by f and every
acceleration by f^2, so a plan within the joints' limits stays within them, and its end
stays at rest. A trajectory within the cap is returned as it is.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from motion.trajectory import JointPath, Trajectory, central_velocities

# ISO 10218-1, 5.7.3: the TCP's speed in manual reduced speed [m/s].
T1_TCP_SPEED_M_S = 0.25
# A joint's speed in T1, as a share of its limit (an assumption of this product, not the
# standard's: real controllers limit the joints too, each in its own way).
T1_JOINT_SHARE = 0.25
# Speeds are measured between samples; a factor below this is round-off, not a cap.
_NO_CAP = 1.0 + 1e-9
# Refinements of the factor on the capped samples: a curved path's 10 ms chords understate
# its speed, which the denser capped samples then show; one or two rounds suffice.
_ROUNDS = 6


class OperatingMode(enum.Enum):
    T1 = "t1"  # manual reduced speed: capped, hold-to-run
    T2 = "t2"  # manual full speed: hold-to-run
    AUTO = "auto"  # automatic: as programmed

    @property
    def hold_to_run(self) -> bool:
        """Whether an automatic motion runs only while its enabling key is held."""
        return self is not OperatingMode.AUTO

    @property
    def title(self) -> str:
        return {OperatingMode.T1: "T1 (reduced speed, hold to run)",
                OperatingMode.T2: "T2 (full speed, hold to run)",
                OperatingMode.AUTO: "Auto"}[self]


@dataclass(frozen=True)
class CappedTrajectory:
    trajectory: Trajectory  # the one to stream (the given one when within the cap)
    factor: float  # how much slower it plays (1: not capped)
    tcp_speed_m_s: float  # its fastest TCP speed [m/s]

    @property
    def capped(self) -> bool:
        return self.factor > 1.0

    def path_time(self, times) -> np.ndarray:
        """The given trajectory's time [s] at times of the capped one."""
        return np.asarray(times, dtype=float) / self.factor


def tcp_speed_m_s(trajectory) -> float:
    """The fastest TCP speed between the trajectory's samples [m/s] (0 without TCP)."""
    if trajectory.tcp is None or len(trajectory) < 2:
        return 0.0
    step = np.linalg.norm(np.diff(np.asarray(trajectory.tcp, dtype=float), axis=0), axis=1)
    return float(step.max() * trajectory.rate_hz)


def cap_speed(model, trajectory: Trajectory, mode: OperatingMode) -> CappedTrajectory:
    """``trajectory`` within the mode's cap (only T1 caps; see the module docstring)."""
    tcp = tcp_speed_m_s(trajectory)
    if mode is not OperatingMode.T1 or len(trajectory) < 2:
        return CappedTrajectory(trajectory, 1.0, tcp)
    over = _over_the_cap(model, trajectory)
    if over <= _NO_CAP:
        return CappedTrajectory(trajectory, 1.0, tcp)
    path = JointPath(trajectory.times, trajectory.q, trajectory.qd)
    factor = over
    for _ in range(_ROUNDS):
        capped, factor = _played_slower(model, trajectory, path, factor)
        over = _over_the_cap(model, capped)
        if over <= 1.0:
            break
        factor *= over * (1 + 1e-9)
    return CappedTrajectory(capped, factor, tcp_speed_m_s(capped))


def _over_the_cap(model, trajectory) -> float:
    """How many times over T1's cap the trajectory's samples move (<= 1: within it)."""
    dt = 1.0 / trajectory.rate_hz
    joints = np.abs(np.diff(np.asarray(trajectory.q, dtype=float), axis=0)).max(axis=0) / dt
    return max(tcp_speed_m_s(trajectory) / T1_TCP_SPEED_M_S,
               float((joints / (T1_JOINT_SHARE * np.asarray(model.max_speed))).max()))


def _played_slower(model, trajectory, path: JointPath, factor: float):
    """The trajectory's path played ``factor`` times slower (rounded up so that its end lands
    on a sample), and the factor used."""
    dt = 1.0 / trajectory.rate_hz
    samples = math.ceil(trajectory.duration * factor / dt - 1e-9)
    factor = samples * dt / trajectory.duration
    times = np.arange(samples + 1) * dt
    q = path.at(times / factor)
    q[-1] = trajectory.q[-1]  # exactly the plan's end
    return Trajectory(times, q, central_velocities(q, dt), trajectory.joint_names,
                      trajectory.rate_hz, model.fk(q)[:, :3, 3]), factor
