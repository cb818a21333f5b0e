"""Operating modes (ISO 10218-1) and the speed cap of manual reduced speed.

**T1** (manual reduced speed) caps every motion: the TCP at most 250 mm/s, and every joint
at most :data:`T1_JOINT_SHARE` of its speed limit, so that no link far from the TCP (an
elbow swinging in a MoveJ) outruns the TCP's cap. **T2** (manual full speed) runs at the
programmed speed. Both are hold-to-run in the window: an automatic motion moves only while
its enabling key or button is held. **Auto** runs as programmed.

A trajectory over the cap is played on its own joint path (:class:`JointPath`), slower
where it is too fast: its path time s advances at ds/dt = min(1, the cap's allowance at s),
so the plan's own ramps play as planned while they are slow enough and the rest cruises at
the cap (a pendant's T1 MoveJ: a normal ramp, then 250 mm/s), and its end stays at rest.
Every such timing is checked on its samples against the joints' acceleration limits; where
it would exceed one (a path whose own speed varies quickly), the whole path is played at a
uniform slower pace instead (every speed divided by f, every acceleration by f^2: within
the limits whenever the plan is). A trajectory within the cap is returned as it is.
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
# Refinements of the cap on the capped samples: a curved path's 10 ms chords understate its
# speed, which the denser capped samples then show; one or two rounds suffice.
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
    path_times: np.ndarray  # (M,) the given trajectory's time of each of its samples [s]
    tcp_speed_m_s: float  # its fastest TCP speed [m/s]
    slowdown: float  # its duration over the given one's (1: not capped)

    @property
    def capped(self) -> bool:
        return self.slowdown > 1.0


def joint_jog_speed(model, q, joint: int, speed: float, mode: OperatingMode) -> float:
    """A jog of one joint at ``speed`` [rad/s] from q, as fast as the mode allows: in T1 at
    most its share of the joint's limit and the speed that moves the TCP at 250 mm/s.
    Turning about one axis keeps the TCP's distance from it, so the bound holds for the
    whole jog."""
    if mode is not OperatingMode.T1:
        return speed
    lever = float(np.linalg.norm(np.asarray(model.jacobian(q))[:3, joint]))
    tcp_bound = T1_TCP_SPEED_M_S / lever if lever > 0 else math.inf
    return min(speed, T1_JOINT_SHARE * float(model.max_speed[joint]), tcp_bound)


def tcp_speed_m_s(trajectory) -> float:
    """The fastest TCP speed between the trajectory's samples [m/s] (0 without TCP)."""
    if trajectory.tcp is None or len(trajectory) < 2:
        return 0.0
    step = np.linalg.norm(np.diff(np.asarray(trajectory.tcp, dtype=float), axis=0), axis=1)
    return float(step.max() * trajectory.rate_hz)


def cap_speed(model, trajectory: Trajectory, mode: OperatingMode) -> CappedTrajectory:
    """``trajectory`` within the mode's cap (only T1 caps; see the module docstring)."""
    tcp = tcp_speed_m_s(trajectory)
    as_planned = CappedTrajectory(trajectory, np.asarray(trajectory.times, dtype=float), tcp,
                                  1.0)
    if mode is not OperatingMode.T1 or len(trajectory) < 2 or \
            max(_over_the_cap(model, trajectory)) <= _NO_CAP:
        return as_planned
    path = JointPath(trajectory.times, trajectory.q, trajectory.qd)
    cruising = _refined(model, trajectory, path, _cruising)
    if cruising is not None and _within_accelerations(model, cruising.trajectory):
        return cruising
    return _refined(model, trajectory, path, _uniform)  # within the limits by its scaling


def _refined(model, trajectory, path, retime) -> CappedTrajectory | None:
    """``retime(model, trajectory, path, cap)`` with the cap lowered until its samples keep
    it (a curved path's 10 ms chords understate its speed: the denser slow samples show it);
    None if they never do."""
    cap = 1.0  # a share of the mode's caps
    for _ in range(_ROUNDS):
        capped = retime(model, trajectory, path, cap)
        over = float(max(_over_the_cap(model, capped.trajectory)))
        if over <= 1.0:
            return capped
        cap /= over * (1 + 1e-9)
    return None


def _over_the_cap(model, trajectory) -> np.ndarray:
    """Per sample interval, how many times over T1's cap it moves (<= 1: within)."""
    dt = 1.0 / trajectory.rate_hz
    q = np.asarray(trajectory.q, dtype=float)
    joints = np.abs(np.diff(q, axis=0)) / dt / (T1_JOINT_SHARE * np.asarray(model.max_speed))
    over = joints.max(axis=1)
    if trajectory.tcp is not None:
        tcp = np.linalg.norm(np.diff(np.asarray(trajectory.tcp, dtype=float), axis=0), axis=1)
        over = np.maximum(over, tcp / dt / T1_TCP_SPEED_M_S)
    return over


def _cruising(model, trajectory, path, cap: float) -> CappedTrajectory:
    """ds/dt = min(1, allowance(s)): the plan's pace where it is within the cap, the cap's
    elsewhere. The allowance at each of the plan's samples is 1 / (how far over the cap it
    moves there, the larger of its two intervals')."""
    over = _over_the_cap(model, trajectory) / cap
    at_samples = np.maximum(np.concatenate([[over[0]], over]), np.concatenate([over,
                                                                               [over[-1]]]))
    pace = np.minimum(1.0, 1.0 / np.maximum(at_samples, 1e-12))
    plan_times = np.asarray(trajectory.times, dtype=float)
    # time to cross each plan interval at the mean of its ends' paces (ds = pace dt)
    crossing = np.diff(plan_times) * 2.0 / (pace[:-1] + pace[1:])
    times = np.concatenate([[0.0], np.cumsum(crossing)])
    return _sampled(model, trajectory, path, times, plan_times)


def _uniform(model, trajectory, path, cap: float) -> CappedTrajectory:
    """The whole path at one slower pace: its fastest interval at the cap."""
    factor = max(float(max(_over_the_cap(model, trajectory))) / cap, 1.0)
    plan_times = np.asarray(trajectory.times, dtype=float)
    return _sampled(model, trajectory, path, plan_times * factor, plan_times)


def _sampled(model, trajectory, path, times, plan_times) -> CappedTrajectory:
    """The path sampled at the trajectory's rate along a new timing: the plan's time
    ``plan_times[k]`` is reached at ``times[k]`` (increasing); the whole timing stretched a
    little so that its end lands on a sample."""
    dt = 1.0 / trajectory.rate_hz
    samples = math.ceil(times[-1] / dt - 1e-9)
    new_times = np.arange(samples + 1) * dt
    at = np.interp(new_times * times[-1] / (samples * dt), times, plan_times)
    q = path.at(at)
    q[-1] = trajectory.q[-1]  # exactly the plan's end
    capped = Trajectory(new_times, q, central_velocities(q, dt), trajectory.joint_names,
                        trajectory.rate_hz, model.fk(q)[:, :3, 3])
    return CappedTrajectory(capped, at, tcp_speed_m_s(capped),
                            capped.duration / max(trajectory.duration, 1e-12))


def _within_accelerations(model, trajectory) -> bool:
    """Every joint's second difference over the period squared within its limit."""
    q = np.asarray(trajectory.q, dtype=float)
    q = np.vstack([q[:1], q, q[-1:]])  # at rest before and after
    accel = np.abs(np.diff(q, 2, axis=0)) * trajectory.rate_hz ** 2
    return bool((accel <= np.asarray(model.max_accel) * (1 + 1e-6)).all())
