"""A built-in step for a leg: swing forward through the air, push back along the ground.

The foot starts at its neutral position (where it is), moves back to the rear
end of the stride, then repeats ``steps`` times: a **swing** that lifts it and
places it at the front end (forward by the step length, up by the step
height), and a **stance** that pushes it straight back along the ground; it
ends back at the neutral position. Every phase starts and ends at rest with
zero acceleration (quintic blend along the ground, lift 64 h tau^3 (1 - tau)^3),
so the foot touches down and lifts off without a jolt.

Frame: the leg's world frame (x forward, y left, z up); the ground is the
horizontal plane through the neutral position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from errors import InputError
from motion import plan_checks
from trajectory_planner import DEFAULT_RATE_HZ, PlanResult, plan_timed_path

MAX_LENGTH_M = 1.0
MAX_HEIGHT_M = 0.5
MAX_STEPS = 1000
MAX_DURATION_S = 600.0
# A step's shortest phase is played slower until it gets 10 samples (see plan_timed_path):
# these keep that factor within a few million (1e-300 s asked for a 300-digit one).
MIN_DURATION_S = 0.001
MIN_SWING_FRACTION = 0.01
MAX_SWING_FRACTION = 0.99
DEFAULT_SWING_FRACTION = 0.5
FORWARD = np.array([1.0, 0.0, 0.0])
UP = np.array([0.0, 0.0, 1.0])


def _blend(tau):
    """Quintic 0 -> 1 with zero speed and acceleration at both ends."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _lift(tau):
    """0 -> 1 -> 0 over tau in [0, 1], peak 1 at 0.5, zero speed and acceleration at the ends."""
    tau = np.clip(tau, 0.0, 1.0)
    return 64.0 * tau**3 * (1.0 - tau) ** 3


@dataclass(frozen=True)
class StepGait:
    """One leg's stepping motion, as foot positions against time."""

    neutral_m: np.ndarray  # (3,) foot position at start and end [m]
    length_m: float  # stride along x [m]
    height_m: float  # lift of the swing [m]
    duration_s: float  # one step: swing + stance [s]
    steps: int = 1
    swing_fraction: float = DEFAULT_SWING_FRACTION

    def __post_init__(self):
        _check("step length", self.length_m * 1000, 0.0, MAX_LENGTH_M * 1000, "mm", open_low=True)
        _check("step height", self.height_m * 1000, 0.0, MAX_HEIGHT_M * 1000, "mm")
        _check("duration", self.duration_s, MIN_DURATION_S, MAX_DURATION_S, "s")
        _check("steps", self.steps, 1, MAX_STEPS, "")
        _check("swing fraction", self.swing_fraction, MIN_SWING_FRACTION, MAX_SWING_FRACTION, "")
        if np.shape(self.neutral_m) != (3,) or not np.all(np.isfinite(self.neutral_m)):
            raise InputError("the neutral foot position needs 3 finite values")
        if self.total_s > plan_checks.MAX_DURATION_S:
            raise InputError(f"{self.steps} steps of {self.duration_s:g} s take "
                             f"{self.total_s:g} s with the moves in and out: allowed at most "
                             f"{plan_checks.MAX_DURATION_S:g} s; take fewer or shorter steps")

    @property
    def swing_s(self) -> float:
        return self.duration_s * self.swing_fraction

    @property
    def stance_s(self) -> float:
        return self.duration_s - self.swing_s

    @property
    def settle_s(self) -> float:
        """Time to move between the neutral position and an end of the stride."""
        return self.stance_s / 2

    @property
    def shortest_phase_s(self) -> float:
        """The shortest of the swing, the stance and the moves in and out [s]."""
        return min(self.swing_s, self.settle_s)

    @property
    def total_s(self) -> float:
        return 2 * self.settle_s + self.steps * self.duration_s

    def position_at(self, times) -> np.ndarray:
        """(N, 3) foot positions [m] at times [s] from the start."""
        t = np.asarray(times, dtype=float)
        half = 0.5 * self.length_m
        along = np.empty_like(t)  # position along x relative to neutral
        up = np.zeros_like(t)
        start = t < self.settle_s
        along[start] = -half * _blend(t[start] / self.settle_s)
        cycle_t = t - self.settle_s
        cycling = (cycle_t >= 0) & (cycle_t < self.steps * self.duration_s)
        phase = np.mod(cycle_t[cycling], self.duration_s)
        swing = phase < self.swing_s
        cycle_along = np.empty_like(phase)
        cycle_up = np.zeros_like(phase)
        tau = phase[swing] / self.swing_s
        cycle_along[swing] = -half + self.length_m * _blend(tau)
        cycle_up[swing] = self.height_m * _lift(tau)
        tau = (phase[~swing] - self.swing_s) / self.stance_s
        cycle_along[~swing] = half - self.length_m * _blend(tau)
        along[cycling] = cycle_along
        up[cycling] = cycle_up
        end = cycle_t >= self.steps * self.duration_s
        tau = (cycle_t[end] - self.steps * self.duration_s) / self.settle_s
        along[end] = -half + half * _blend(tau)
        return self.neutral_m + along[:, None] * FORWARD + up[:, None] * UP


def _check(what, value, low, high, unit, open_low=False, open_high=False):
    if not math.isfinite(value):
        raise InputError(f"{what} must be a finite number")
    below = value <= low if open_low else value < low
    above = value >= high if open_high else value > high
    if below or above:
        lo_sign = "<" if open_low else "<="
        hi_sign = "<" if open_high else "<="
        unit = f" {unit}" if unit else ""
        raise InputError(f"{what} {value:g}{unit}: allowed {low:g} {lo_sign} {what} "
                         f"{hi_sign} {high:g}{unit}")


def _require_leg(model) -> None:
    if not model.position_only:
        raise InputError(f"the step generator moves a leg's foot; {model.name} is an arm")


def make_gait(model, length_m, height_m, duration_s, steps=1,
              swing_fraction=DEFAULT_SWING_FRACTION, neutral_m=None) -> StepGait:
    """A gait from the foot's current (default: home) position."""
    _require_leg(model)
    neutral = model.fk(model.home)[:3, 3] if neutral_m is None else np.asarray(neutral_m, float)
    return StepGait(neutral, float(length_m), float(height_m), float(duration_s), int(steps),
                    float(swing_fraction))


def step_waypoints(model, length_m, height_m, duration_s, steps=1,
                   swing_fraction=DEFAULT_SWING_FRACTION, neutral_m=None,
                   rate_hz=DEFAULT_RATE_HZ) -> list[np.ndarray]:
    """The foot's positions (3,) [m] at every sample of the gait, start and end included."""
    gait = make_gait(model, length_m, height_m, duration_s, steps, swing_fraction, neutral_m)
    count = max(math.ceil(gait.total_s * rate_hz - 1e-9), 1)
    times = np.linspace(0.0, gait.total_s, count + 1)
    return list(gait.position_at(times))


def plan_steps(model, q_start, gait: StepGait, rate_hz=DEFAULT_RATE_HZ,
               speed_override=1.0) -> PlanResult:
    """The gait as a joint trajectory from q_start (whose foot must be at the neutral position)."""
    _require_leg(model)
    foot = model.fk(np.asarray(q_start, float))[:3, 3]
    if np.linalg.norm(foot - gait.neutral_m) > 1e-6:
        raise InputError("the gait must start where the foot is: neutral position "
                         f"{np.round(gait.neutral_m * 1000, 1)} mm, foot at "
                         f"{np.round(foot * 1000, 1)} mm")
    return plan_timed_path(model, q_start, gait.position_at, gait.total_s, rate_hz,
                           speed_override, shortest_phase_s=gait.shortest_phase_s)
