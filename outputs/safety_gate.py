"""The safety gate: every joint sample passes it before any output sees it.

A sample is accepted only when it has one finite value per joint, in the
model's joint order, inside the joint limits, and moved from the previous
accepted sample by no more than the joint's speed limit allows for the time
step between the two:

    |q_k - q_{k-1}| <= max_speed * (t_k - t_{k-1}) * (1 + SPEED_MARGIN) + STEP_TOLERANCE_RAD

SPEED_MARGIN (5 %) absorbs the discretisation of a velocity profile that runs
exactly at the limit (a sample period's average speed of a profile touching the
limit is at most the limit; 5 % leaves room for round-off in the planner's
timing); STEP_TOLERANCE_RAD and LIMIT_TOLERANCE_RAD absorb floating-point
round-off only. A rejected sample raises :class:`SafetyError` naming the
joint, the value and what was allowed; the gate keeps the last accepted sample.

The gate never starts from an unknown position: until :meth:`SafetyGate.start_at`
(or an accepted sample) tells it where the robot is, :meth:`SafetyGate.check`
refuses every sample (``UNKNOWN_START``). ``max_dt`` caps the time step the
step limit is computed from: a sample delivered at once (``Output.send``) may
move no more than one nominal period allows, whatever time the caller claims.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from errors import ControllerError, InputError

SPEED_MARGIN = 0.05
MAX_SPEED_MARGIN = 0.2  # beyond this the margin would hide a planner that ignores the limits
STEP_TOLERANCE_RAD = 1e-9
LIMIT_TOLERANCE_RAD = 1e-9
# A trajectory starts at rest where the robot is: its first sample may differ
# from the held position by this much only (round-off of the planner's start).
START_TOLERANCE_RAD = 1e-6


class GateReason(enum.Enum):
    WRONG_NAMES = "wrong_names"
    WRONG_COUNT = "wrong_count"
    NOT_FINITE = "not_finite"
    OUT_OF_LIMITS = "out_of_limits"
    TOO_FAST = "too_fast"
    TIME_NOT_INCREASING = "time_not_increasing"
    UNKNOWN_START = "unknown_start"
    COLLISION = "collision"  # raised by Output.send for a colliding step
    WRONG_START = "wrong_start"


class SafetyError(ControllerError):
    """The gate refused a sample; ``reason`` says which check, ``index`` which sample."""

    def __init__(self, reason: GateReason, message: str, index: int | None = None):
        super().__init__(message)
        self.reason = reason
        self.index = index


class SafetyGate:
    """Checks samples against one robot's joints; remembers the last accepted one."""

    def __init__(self, model, speed_margin: float = SPEED_MARGIN):
        self.joint_names = tuple(model.joint_names)
        self.lower = model.limits[:, 0] - LIMIT_TOLERANCE_RAD
        self.upper = model.limits[:, 1] + LIMIT_TOLERANCE_RAD
        self.max_speed = np.asarray(model.max_speed, dtype=float)
        if isinstance(speed_margin, bool) or not isinstance(speed_margin, (int, float)) or \
                not 0.0 <= speed_margin <= MAX_SPEED_MARGIN:
            raise InputError(f"speed margin {speed_margin!r}: allowed 0 <= margin <= "
                             f"{MAX_SPEED_MARGIN:g} (a fraction of the joint speed limits)")
        self.speed_margin = float(speed_margin)
        self.last_time: float | None = None
        self.last_q: np.ndarray | None = None

    def reset(self) -> None:
        """Forget where the robot is: every sample is refused until :meth:`start_at`."""
        self.last_time = None
        self.last_q = None

    def check_start(self, q) -> np.ndarray:
        """A declared start position as a float array, if finite, in limits, one per joint."""
        return self._checked_values(0.0, q, None, "the start position")

    def start_at(self, q, time_s: float = 0.0) -> None:
        """Declare where the robot is now [rad] (checked: finite, in limits, right count)."""
        self.reset()
        self.accept(time_s, self._checked_values(time_s, q, None, "the start position"))

    def check_names(self, names) -> None:
        names = tuple(names)
        if names != self.joint_names:
            raise SafetyError(GateReason.WRONG_NAMES,
                              f"the trajectory's joints are {', '.join(names) or 'none'}; "
                              f"this robot's are {', '.join(self.joint_names)}, in that order")

    def check(self, time_s: float, q, index: int | None = None,
              max_dt: float | None = None) -> np.ndarray:
        """The sample as a float array if it passes every check; raises SafetyError otherwise.

        ``max_dt`` [s] caps the time step the step limit allows for.
        """
        where = f"sample {index} (t = {time_s:.3f} s)" if index is not None else \
            f"the sample at t = {time_s:.3f} s"
        q = self._checked_values(time_s, q, index, where)
        if self.last_q is None:
            raise SafetyError(GateReason.UNKNOWN_START,
                              f"{where}: the robot's position is unknown, so no step can be "
                              "checked; declare the start position first", index)
        dt = time_s - self.last_time
        if not dt > 0:
            raise SafetyError(GateReason.TIME_NOT_INCREASING,
                              f"{where}: time does not increase (previous sample at "
                              f"t = {self.last_time:.3f} s)", index)
        if max_dt is not None:
            dt = min(dt, max_dt)
        allowed = self.max_speed * dt * (1 + self.speed_margin) + STEP_TOLERANCE_RAD
        step = np.abs(q - self.last_q)
        fast = step > allowed
        if fast.any():
            j = int(np.argmax(step / allowed))
            raise SafetyError(
                GateReason.TOO_FAST,
                f"{where}: {self.joint_names[j]} steps {math.degrees(step[j]):.3f} deg in "
                f"{dt * 1000:.1f} ms ({math.degrees(step[j] / dt):.0f} deg/s); allowed "
                f"{math.degrees(allowed[j]):.3f} deg (its speed limit "
                f"{math.degrees(self.max_speed[j]):.0f} deg/s + {self.speed_margin:.0%})",
                index)
        return q

    def _checked_values(self, time_s: float, q, index: int | None, where: str) -> np.ndarray:
        """Count, finiteness and limits of one sample (no step check)."""
        try:
            q = np.array(q, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise SafetyError(GateReason.NOT_FINITE, f"{where}: joint values are not numbers",
                              index) from None
        if q.shape != (len(self.joint_names),):
            raise SafetyError(GateReason.WRONG_COUNT,
                              f"{where}: {q.size} joint values; this robot needs "
                              f"{len(self.joint_names)}", index)
        if not math.isfinite(time_s):
            raise SafetyError(GateReason.NOT_FINITE, f"{where}: the time is not finite", index)
        bad = ~np.isfinite(q)
        if bad.any():
            j = int(np.argmax(bad))
            raise SafetyError(GateReason.NOT_FINITE,
                              f"{where}: {self.joint_names[j]} is {q[j]}; joint values must be "
                              "finite", index)
        outside = (q < self.lower) | (q > self.upper)
        if outside.any():
            j = int(np.argmax(outside))
            raise SafetyError(
                GateReason.OUT_OF_LIMITS,
                f"{where}: {self.joint_names[j]} = {math.degrees(q[j]):.3f} deg; allowed "
                f"{math.degrees(self.lower[j] + LIMIT_TOLERANCE_RAD):.3f} <= "
                f"{self.joint_names[j]} <= {math.degrees(self.upper[j] - LIMIT_TOLERANCE_RAD):.3f}",
                index)
        return q

    def accept(self, time_s: float, q: np.ndarray) -> None:
        """Remember a sample that was checked and delivered."""
        self.last_time = float(time_s)
        self.last_q = np.array(q, dtype=float)

    def check_trajectory(self, joint_names, times, q) -> None:
        """Every sample of a trajectory, from the gate's current state, without accepting any.

        The first sample must be the held position (within START_TOLERANCE_RAD):
        a trajectory is sent as soon as it starts, so it may not begin with a
        step. Raises the SafetyError of the first failing sample, so a bad
        trajectory is refused before its first sample moves anything.
        """
        self.check_names(joint_names)
        q = np.asarray(q, dtype=float)
        times = np.asarray(times, dtype=float)
        if q.ndim != 2 or q.shape[0] != times.shape[0]:
            raise SafetyError(GateReason.WRONG_COUNT,
                              f"the trajectory has {times.shape[0]} times but joint values of "
                              f"shape {q.shape}")
        if len(q) == 0:
            return
        if self.last_q is None:
            raise SafetyError(GateReason.UNKNOWN_START,
                              "the robot's position is unknown, so the trajectory's start cannot "
                              "be checked; declare the start position first", 0)
        first = self._checked_values(float(times[0]), q[0], 0, "sample 0")
        off = np.abs(first - self.last_q)
        if (off > START_TOLERANCE_RAD).any():
            raise SafetyError(
                GateReason.WRONG_START,
                f"the robot is at {_degrees(self.last_q)} deg but the trajectory starts at "
                f"{_degrees(first)} deg; a trajectory must start where the robot is "
                f"(within {math.degrees(START_TOLERANCE_RAD):.1e} deg)", 0)
        saved = self.last_time, self.last_q
        try:
            for k in range(len(times)):
                self.accept(float(times[k]), self.check(float(times[k]), q[k], index=k))
        finally:
            self.last_time, self.last_q = saved


def _degrees(q) -> str:
    return "(" + ", ".join(f"{math.degrees(v):.3f}" for v in q) + ")"
