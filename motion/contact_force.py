"""Constant contact force along a path: the law that moves the TCP off its path to hold it.

The path's samples (a MoveL's joints) are followed with the TCP displaced by
s [m] along the pressing direction d (unit, world frame, into the surface);
s follows the force error through a damper, an admittance along d only:

    ds/dt = (F_set - F_n) / D        F_n = -(F . d), the surface's push against d

so that on a contact of stiffness k the force settles with the time constant
D / k (2000 N s/m on 1e5 N/m: 20 ms; the loop's one-sample delay keeps it
stable while k dt / D < 1). Before the contact F_n = 0 and the TCP approaches at
F_set / D, at most ``max_speed_m_s``; s stays within ``max_offset_m`` of the path.
The displaced pose (orientation as on the path) becomes joints by two damped
least-squares corrections from the path's joints (first order, then its residual).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from errors import InputError

DLS_DAMPING_M2 = 1e-4  # as hand guiding's (motion/admittance.py)


@dataclass(frozen=True)
class ContactParams:
    damping_n_s_m: float = 10000.0
    max_speed_m_s: float = 0.05  # the correction's speed along d
    max_offset_m: float = 0.02  # how far from the path the correction may take the TCP

    def __post_init__(self):
        for name in ("damping_n_s_m", "max_speed_m_s", "max_offset_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"contact {name} {value!r}: allowed a positive number")


class ContactForceLaw:
    """The offset's state between samples; :meth:`step` each period."""

    def __init__(self, model, force_n: float, direction, period_s: float,
                 params: ContactParams | None = None):
        if not (math.isfinite(force_n) and 0 < force_n <= 1000):
            raise InputError(f"contact force {force_n!r} N: allowed 0 < force <= 1000 N")
        direction = np.asarray(direction, dtype=float).reshape(3)
        norm = float(np.linalg.norm(direction))
        if not (math.isfinite(norm) and norm > 1e-9):
            raise InputError("contact dir must be a non-zero vector")
        if model.position_only:
            raise InputError(f"contact force control needs an arm; {model.name} is a leg")
        self.model = model
        self.force_n = float(force_n)
        self.direction = direction / norm
        self.period_s = float(period_s)
        self.params = params or ContactParams()
        self.offset_m = 0.0

    def normal_force(self, force_world_n) -> float:
        """The surface's push against the pressing direction [N] from the tool's force."""
        return -float(np.asarray(force_world_n, dtype=float) @ self.direction)

    def step(self, q_path, normal_force_n: float) -> np.ndarray:
        """The joints of the path's sample ``q_path`` [rad] moved to hold the force."""
        p = self.params
        speed = float(np.clip((self.force_n - normal_force_n) / p.damping_n_s_m,
                              -p.max_speed_m_s, p.max_speed_m_s))
        self.offset_m = float(np.clip(self.offset_m + speed * self.period_s,
                                      -p.max_offset_m, p.max_offset_m))
        q_path = np.asarray(q_path, dtype=float)
        target = self.model.fk(q_path)
        target[:3, 3] += self.offset_m * self.direction
        q = q_path
        for _ in range(2):
            pose = self.model.fk(q)
            error = np.concatenate([target[:3, 3] - pose[:3, 3],
                                    _rotation_error(target[:3, :3], pose[:3, :3])])
            jacobian = np.asarray(self.model.jacobian(q))
            q = q + jacobian.T @ np.linalg.solve(jacobian @ jacobian.T
                                                 + DLS_DAMPING_M2 * np.eye(6), error)
        return q


def _rotation_error(target, current) -> np.ndarray:
    """Small-angle rotation vector taking ``current`` to ``target`` (world frame)."""
    r = target @ current.T
    return 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
