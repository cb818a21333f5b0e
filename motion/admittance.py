"""Hand guiding's admittance law: a force on the TCP in, the next joint sample out.

The TCP behaves as a virtual mass M [kg] with viscous damping D [N s/m] pushed
by the measured force F (world frame, less a deadband that keeps a sensor's
noise and the tool's unmodelled inertia from creeping the arm):

    M dv/dt + D v = F        (steady speed F / D; after release v decays with M / D)

integrated semi-implicitly each period (stable for any M, D, dt). The TCP
speed is capped at T1's 250 mm/s; the orientation is held where guiding
started (a lead-through of the position, as a pendant's linear hand guiding).
The velocity becomes joint velocities by the damped least squares of the
geometric Jacobian, which is bounded near a singularity, then the joints are
kept within what the robot file allows, in this order:

1. a uniform scale (the direction kept) to T1's share of each joint's speed,
   and so that no joint runs faster towards an end of its range than it can
   brake from at half its acceleration limit (sqrt(a d), d the distance left):
   a push towards a range comes to rest at it;
2. the change of speed within every joint's acceleration limit per period, one share
   of the change for all joints (the result mixes two velocities that keep 1.);
3. the TCP's speed at most the cap (a uniform scale again) and the sample
   clipped into the ranges (round-off only: 1. brakes before them).

When the joints could not follow the law's velocity, the law takes the
velocity they did give (no wind-up: a released push does not spring back).

A caller that sees an obstacle ahead (:mod:`outputs.hand_guiding` looks a stopping
distance ahead in the scene) lowers the speed for one sample with ``step(force,
speed_limit_m_s=...)``: the law's velocity is capped there (and keeps the cap: no
wind-up either), and :meth:`Admittance.tcp_deceleration` gives the deceleration along
a direction that keeps every joint within half its acceleration limit, the share the
braking before a range uses.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from errors import InputError
from motion.cartesian_step import joints_for_twist, rotation_error
from motion.speed_cap import T1_JOINT_SHARE, T1_TCP_SPEED_M_S, OperatingMode

# The orientation held: its drift corrected at this rate [1/s] (a few samples' time).
ORIENTATION_GAIN_1_S = 20.0
# The share of each joint's acceleration limit the law uses: the rest absorbs the
# small rescaling of step 3 and the Jacobian's change between samples.
ACCEL_SHARE = 0.95
# Below this TCP speed [m/s] and with no force, the arm is at rest.
REST_SPEED_M_S = 1e-4
# The share of each joint's acceleration limit a braking before an obstacle plans with
# (as before a range): the law's own steps 2 and 3 keep the rest in reserve.
BRAKE_SHARE = 0.5


@dataclass(frozen=True)
class AdmittanceParams:
    """The virtual dynamics of hand guiding. A 100 N push settles at (100 - 5) / 400 =
    0.24 m/s, any harder one at the 250 mm/s cap; released, the TCP's speed falls with
    the time constant M / D = 50 ms, a stop within 0.25 x 0.05 = 12.5 mm from the cap."""

    mass_kg: float = 20.0
    damping_n_s_m: float = 400.0
    deadband_n: float = 5.0
    max_speed_m_s: float = T1_TCP_SPEED_M_S

    def __post_init__(self):
        for name in ("mass_kg", "damping_n_s_m", "max_speed_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"admittance {name} {value!r}: allowed a positive number")
        if not (math.isfinite(self.deadband_n) and self.deadband_n >= 0):
            raise InputError(f"admittance deadband_n {self.deadband_n!r}: allowed >= 0")
        if self.max_speed_m_s > T1_TCP_SPEED_M_S:
            raise InputError(f"admittance max_speed_m_s {self.max_speed_m_s:g}: allowed up to "
                             f"T1's {T1_TCP_SPEED_M_S:g} m/s")


def t1_only_refusal(mode: OperatingMode) -> str | None:
    """Why hand guiding is refused in ``mode`` (None in T1): one sentence for the CLI and the
    window, each adding how its operator chooses T1."""
    if mode is OperatingMode.T1:
        return None
    return (f"hand guiding runs in T1 only (manual reduced speed, 250 mm/s); the mode is "
            f"{mode.value}")


class Limiter(enum.Enum):
    """What held the joints back at a sample (the law's own velocity otherwise)."""

    NONE = "none"
    JOINT_SPEED = "joint speed"
    JOINT_RANGE = "joint range"
    JOINT_ACCEL = "joint acceleration"
    OBSTACLE = "obstacle ahead"  # the caller's speed limit (an obstacle a stop away)


@dataclass(frozen=True)
class AdmittanceStep:
    q: np.ndarray  # (n,) the next joint sample [rad]
    tcp_velocity_m_s: np.ndarray  # (3,) the TCP's velocity that sample gives [m/s]
    limiter: Limiter
    joint: int | None  # the joint that limited it (range, speed), else None


class Admittance:
    """The law's state between samples: the TCP velocity, the joints' velocities."""

    def __init__(self, model, q_start, mode: OperatingMode, period_s: float,
                 params: AdmittanceParams | None = None):
        refusal = t1_only_refusal(mode)
        if refusal is not None:
            raise InputError(f"{refusal}: choose t1")
        if model.position_only:
            raise InputError(f"hand guiding guides an arm's TCP; {model.name} is a leg")
        if not (math.isfinite(period_s) and 0 < period_s <= 0.1):
            raise InputError(f"hand guiding period {period_s!r} s: allowed 0 < period <= 0.1")
        self.model = model
        self.params = params or AdmittanceParams()
        self.period_s = float(period_s)
        self.q = model.check_joints(q_start, "hand guiding's start joints").copy()
        self._rotation = model.fk(self.q)[:3, :3]  # the orientation held
        self._velocity = np.zeros(3)  # the law's TCP velocity [m/s]
        self._qd = np.zeros(model.n)  # the last sample's joint velocities [rad/s]
        self._max_qd = T1_JOINT_SHARE * np.asarray(model.max_speed, dtype=float)
        self._max_qdd = np.asarray(model.max_accel, dtype=float)

    @property
    def at_rest(self) -> bool:
        """The law's velocity is zero (released and slowed down) and the joints follow it."""
        return not self._velocity.any() and bool(
            np.linalg.norm(self.model.jacobian(self.q)[:3] @ self._qd) < REST_SPEED_M_S)

    def velocity_for(self, force_world_n) -> np.ndarray:
        """The TCP velocity [m/s] (3,) the law asks for this sample from the force [N] (world
        frame), before the joints' limits and any caller's speed limit; the state unchanged."""
        p, dt = self.params, self.period_s
        force = np.asarray(force_world_n, dtype=float).reshape(3)
        magnitude = float(np.linalg.norm(force))
        if not math.isfinite(magnitude):
            raise InputError("hand guiding's force must be finite")
        if magnitude > p.deadband_n:
            force = force * (magnitude - p.deadband_n) / magnitude
        else:
            force = np.zeros(3)
        previous = self._velocity
        if not force.any() and np.linalg.norm(previous) < REST_SPEED_M_S:
            previous = np.zeros(3)  # released and slow: at rest from here
        velocity = (previous + dt / p.mass_kg * force) / (1 + dt * p.damping_n_s_m / p.mass_kg)
        speed = float(np.linalg.norm(velocity))
        if speed > p.max_speed_m_s:
            velocity *= p.max_speed_m_s / speed
        return velocity

    def tcp_deceleration(self, direction) -> float:
        """The TCP's deceleration [m/s^2] along the unit ``direction`` (world frame) that keeps
        every joint within BRAKE_SHARE of its acceleration limit at the joints now (the
        orientation held): what a brake before an obstacle may plan with."""
        twist = np.concatenate([np.asarray(direction, dtype=float).reshape(3), np.zeros(3)])
        per_unit = np.abs(joints_for_twist(self.model.jacobian(self.q), twist).qd)
        return BRAKE_SHARE * float(np.min(self._max_qdd / np.maximum(per_unit, 1e-12)))

    def step(self, force_world_n, speed_limit_m_s: float | None = None) -> AdmittanceStep:
        """The next sample from the force [N] on the TCP now, in the world frame;
        ``speed_limit_m_s`` [m/s]: a lower cap on the TCP's speed for this sample (an obstacle
        ahead), None for the law's own."""
        p, dt = self.params, self.period_s
        velocity = self.velocity_for(force_world_n)
        capped = False
        if speed_limit_m_s is not None:
            speed, limit = float(np.linalg.norm(velocity)), max(float(speed_limit_m_s), 0.0)
            if speed > limit:
                velocity = velocity * (limit / speed)
                capped = True
        qd, limiter, joint = self._joint_velocities(velocity)
        if capped and limiter is Limiter.NONE:
            limiter = Limiter.OBSTACLE
        q_next = np.clip(self.q + qd * dt, self.model.limits[:, 0], self.model.limits[:, 1])
        here = self.model.fk(self.q)[:3, 3]
        actual = (self.model.fk(q_next)[:3, 3] - here) / dt
        chord = float(np.linalg.norm(actual))
        if chord > p.max_speed_m_s:  # the Jacobian's first order missed a curve's chord
            q_next = self.q + (q_next - self.q) * (0.999 * p.max_speed_m_s / chord)
            actual = (self.model.fk(q_next)[:3, 3] - here) / dt
        self._velocity = velocity if limiter in (Limiter.NONE, Limiter.OBSTACLE) else actual
        self._qd = (q_next - self.q) / dt
        self.q = q_next
        return AdmittanceStep(q_next.copy(), actual, limiter, joint)

    def _joint_velocities(self, velocity) -> tuple[np.ndarray, Limiter, int | None]:
        model, dt = self.model, self.period_s
        pose = model.fk(self.q)
        turn = rotation_error(self._rotation, pose[:3, :3])
        twist = np.concatenate([velocity, ORIENTATION_GAIN_1_S * turn])
        jacobian = np.asarray(model.jacobian(self.q))
        qd = joints_for_twist(jacobian, twist).qd
        limiter, joint = Limiter.NONE, None
        # 1. Speed and braking before a range: one scale for all joints.
        lower, upper = model.limits[:, 0], model.limits[:, 1]
        room = np.where(qd > 0, upper - self.q, self.q - lower)
        brake = np.sqrt(np.maximum(self._max_qdd * np.maximum(room, 0.0), 0.0))
        bound = np.minimum(self._max_qd, brake)
        ratio = np.abs(qd) / np.maximum(bound, 1e-12)
        worst = int(np.argmax(ratio))
        if ratio[worst] > 1.0:
            qd = qd / ratio[worst]
            joint = worst
            limiter = Limiter.JOINT_RANGE if brake[worst] < self._max_qd[worst] \
                else Limiter.JOINT_SPEED
        # 2. The change of speed within every joint's acceleration limit: the same share of
        #    the change for all (a mix of the last sample's and the new velocity, each of
        #    them within the speed limits and the TCP's cap).
        change = qd - self._qd
        allowed = ACCEL_SHARE * self._max_qdd * dt
        share = float(np.min(allowed / np.maximum(np.abs(change), 1e-15)))
        if share < 1.0:
            qd = self._qd + share * change
            if limiter is Limiter.NONE:
                limiter = Limiter.JOINT_ACCEL
        # 3. The TCP within the cap (the linear velocity the joints give).
        tcp = float(np.linalg.norm(jacobian[:3] @ qd))
        if tcp > self.params.max_speed_m_s:
            qd = qd * self.params.max_speed_m_s / tcp
        return qd, limiter, joint
