"""Constant contact force along a path: the law that moves the TCP off its path to hold it.

The path's samples (a MoveL's joints) are followed with the TCP displaced by
s [m] along the pressing direction d (unit, world frame, into the surface);
s follows the force error through a damper, an admittance along d only:

    ds/dt = (F_set - F_n) / D        F_n = -(F . d), the surface's push against d

so that on a contact of stiffness k the force settles with the time constant
D / k (10,000 N s/m on 1e5 N/m: 0.1 s; the loop's one-sample delay keeps it
stable while k dt / D < 1). Before the contact F_n = 0 and the TCP approaches at
F_set / D. The offset is bounded three ways: |s| <= ``max_offset_m``, its speed
within ``max_speed_m_s`` and its change of speed within ``max_accel_m_s2``
(numpy only; :mod:`outputs.contact_force` moves the joints). At the offset's
bound with (almost) no force the contact is LOST: the surface is not within reach
(it ended, or was never there). :meth:`ContactForceLaw.release` brings s back to
zero within the same bounds, braking in time (a stop's release at rest).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from errors import InputError

MIN_FORCE_N, MAX_FORCE_N = 1.0, 500.0  # a set force outside is refused
# At the offset's bound with less than this share of the set force: no contact within reach.
LOST_SHARE = 0.1


class ContactState(enum.Enum):
    APPROACHING = "approaching"  # less than LOST_SHARE of the force, within reach
    PRESSING = "pressing"
    LIMITED = "limited"  # at the offset's bound, still in contact
    LOST = "lost"  # at the bound with no contact: stop
    RELEASING = "releasing"  # after the stream, back to the path
    RELEASED = "released"  # released at rest, on the path again


@dataclass(frozen=True)
class ContactParams:
    damping_n_s_m: float = 10000.0
    max_speed_m_s: float = 0.05  # the correction's speed along d
    max_offset_m: float = 0.02  # how far from the path the correction may take the TCP
    max_accel_m_s2: float = 2.0  # the correction's change of speed

    def __post_init__(self):
        for name in ("damping_n_s_m", "max_speed_m_s", "max_offset_m", "max_accel_m_s2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"contact {name} {value!r}: allowed a positive number")


class ContactForceLaw:
    """The offset's state between samples; :meth:`step` each period."""

    def __init__(self, force_n: float, direction, period_s: float,
                 params: ContactParams | None = None):
        if not (math.isfinite(force_n) and MIN_FORCE_N <= force_n <= MAX_FORCE_N):
            raise InputError(f"contact force {force_n!r} N: allowed {MIN_FORCE_N:g} <= force "
                             f"<= {MAX_FORCE_N:g} N")
        direction = np.asarray(direction, dtype=float).reshape(3)
        norm = float(np.linalg.norm(direction))
        if not (math.isfinite(norm) and norm > 1e-9):
            raise InputError("contact dir must be a non-zero vector")
        self.force_n = float(force_n)
        self.direction = direction / norm
        self.period_s = float(period_s)
        self.params = params or ContactParams()
        self.offset_m = 0.0
        self.speed_m_s = 0.0

    def normal_force(self, force_world_n) -> float:
        """The surface's push against the pressing direction [N] from the tool's force."""
        return -float(np.asarray(force_world_n, dtype=float) @ self.direction)

    def step(self, normal_force_n: float) -> ContactState:
        """The offset one period on from the normal force measured now [N]."""
        p = self.params
        wanted = (self.force_n - normal_force_n) / p.damping_n_s_m
        self._move(float(np.clip(wanted, -p.max_speed_m_s, p.max_speed_m_s)))
        if abs(self.offset_m) >= p.max_offset_m - 1e-12:
            return ContactState.LOST if normal_force_n < LOST_SHARE * self.force_n \
                else ContactState.LIMITED
        return ContactState.APPROACHING if normal_force_n < LOST_SHARE * self.force_n \
            else ContactState.PRESSING

    def hold(self) -> None:
        """The offset's speed brought to rest within the acceleration bound (a stop)."""
        self._move(0.0)

    def release(self) -> bool:
        """One period back towards the path (s = 0), braking in time to end there;
        False once there, at rest."""
        if self.offset_m == 0.0 and self.speed_m_s == 0.0:
            return False
        p, dt = self.params, self.period_s
        left = -self.offset_m
        # the fastest speed from which braking at the bound, sample by sample, stops in time
        brake = math.sqrt(2 * p.max_accel_m_s2 * abs(left))
        wanted = math.copysign(min(p.max_speed_m_s, brake, abs(left) / dt), left)
        self._move(wanted)
        if abs(self.offset_m) < 1e-9 and abs(self.speed_m_s) <= p.max_accel_m_s2 * dt:
            self.offset_m = self.speed_m_s = 0.0
        return True

    def _move(self, wanted_speed: float) -> None:
        p, dt = self.params, self.period_s
        a = p.max_accel_m_s2
        if wanted_speed:  # towards a bound: braking in time, sample by sample, to stop there
            # v dt (this step) + v^2 / 2a + v dt / 2 (braking at a, in steps) <= the room left
            room = max(p.max_offset_m - math.copysign(self.offset_m, wanted_speed), 0.0)
            brake = a * (math.sqrt(2.25 * dt * dt + 2 * room / a) - 1.5 * dt)
            wanted_speed = math.copysign(min(abs(wanted_speed), brake), wanted_speed)
        change = a * dt
        self.speed_m_s = float(np.clip(wanted_speed, self.speed_m_s - change,
                                       self.speed_m_s + change))
        offset = self.offset_m + self.speed_m_s * dt
        if abs(offset) > p.max_offset_m:  # at the bound: stopped there
            offset, self.speed_m_s = math.copysign(p.max_offset_m, offset), 0.0
        self.offset_m = float(offset)
