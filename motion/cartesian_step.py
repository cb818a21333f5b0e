"""Cartesian steps of an arm's TCP: the joints for a twist, a rotation's error, the flange's turn.

Written once for every law that moves the TCP in Cartesian space sample by sample:
hand guiding (:mod:`motion.admittance`, :mod:`outputs.hand_guiding`), the constant contact
force (:mod:`outputs.contact_force`) and the streamed samples' corrections
(:mod:`outputs.correction`: seam tracking and contact force) use it:

- :func:`joints_for_twist`: the joint velocities [rad/s] that give a TCP twist (linear
  [m/s] and angular [rad/s], world frame) by the damped least squares of the geometric
  Jacobian, ``qd = J^T (J J^T + lambda^2 I)^-1 twist``: bounded near a singularity, where
  the joints then give less than asked. The result carries that shortfall (the residual
  ``|J qd - twist|``, linear and angular apart) so a caller can tell a damped step from
  an exact one;
- :func:`rotation_error`: the small-angle rotation vector taking one orientation to
  another (world frame), what a Cartesian correction turns by;
- :func:`flange_to_world`: the rotation world <- flange at joints q (a sensor at the flange
  reports in the flange frame; ``model.fk`` gives the TCP's, the tool's rotation removed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Damped least squares of the Jacobian: lambda^2 [m^2], small against a reach of metres
# (far from a singularity the step is exact to ~1e-4 of the smallest singular value's
# square; at one, the joints' speed stays bounded).
DLS_DAMPING_M2 = 1e-4


@dataclass(frozen=True)
class TwistJoints:
    """The joint velocities for a twist, and what they miss of it."""

    qd: np.ndarray  # (n,) [rad/s]
    linear_residual_m_s: float  # |J_v qd - v| [m/s]
    angular_residual_rad_s: float  # |J_w qd - w| [rad/s]

    def within(self, linear_m_s: float, angular_rad_s: float) -> bool:
        """Whether the joints give the twist within these shortfalls."""
        return (self.linear_residual_m_s <= linear_m_s
                and self.angular_residual_rad_s <= angular_rad_s)


def joints_for_twist(jacobian, twist, damping_m2: float = DLS_DAMPING_M2) -> TwistJoints:
    """The joint velocities [rad/s] for ``twist`` (6,) (linear [m/s], then angular [rad/s],
    world frame) by the damped least squares of the geometric ``jacobian`` (6, n) at the
    joints the step starts from (see the module docstring)."""
    jacobian = np.asarray(jacobian, dtype=float)
    twist = np.asarray(twist, dtype=float).reshape(6)
    qd = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping_m2 * np.eye(6), twist)
    miss = jacobian @ qd - twist
    return TwistJoints(qd, float(np.linalg.norm(miss[:3])), float(np.linalg.norm(miss[3:])))


def rotation_error(target, current) -> np.ndarray:
    """The rotation vector [rad] (3,) taking ``current`` to ``target`` (3x3 rotations, world
    frame), small angles: exact to second order, as a correction of a few degrees needs."""
    r = np.asarray(target, dtype=float) @ np.asarray(current, dtype=float).T
    return 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])


def flange_to_world(model, q) -> np.ndarray:
    """The rotation world <- flange (3x3) at joints ``q`` [rad]: the TCP's turn, the tool's
    own (``model.spec.tool``) taken off. A flange sensor's vector v reads
    ``flange_to_world(model, q) @ v`` in the world frame."""
    return model.fk(q)[:3, :3] @ model.spec.tool[:3, :3].T
