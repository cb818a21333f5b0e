"""A robot's kinematic chain as MDH links between two fixed transforms.

The closed-form solver works on one convention. Any DH or MDH table becomes
``world -> pre -> L_1(q_1) ... L_n(q_n) -> post -> TCP`` with MDH links
``L_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``, ``theta_i = q_i + offset_i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kinematics.spec import Convention, RobotSpec


def rot_x_transform(alpha: float, a: float = 0.0) -> np.ndarray:
    """Rx(alpha) Tx(a) as a (4, 4) transform (the two commute)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    transform = np.eye(4)
    transform[:3, :3] = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
    transform[0, 3] = a
    return transform


@dataclass(frozen=True)
class MdhChain:
    alpha: np.ndarray  # (n,) alpha_{i-1} [rad]
    a: np.ndarray  # (n,) a_{i-1} [m]
    d: np.ndarray  # (n,) [m]
    offset: np.ndarray  # (n,) theta offsets [rad]
    pre: np.ndarray  # (4, 4) world -> frame 0
    post: np.ndarray  # (4, 4) frame n -> TCP

    @classmethod
    def from_spec(cls, spec: RobotSpec) -> MdhChain:
        """A standard DH link Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) regroups into MDH links
        with a_0 = alpha_0 = 0, and the last Tx(a_n) Rx(alpha_n) moves to the tool side."""
        joints = spec.joints
        alpha = np.array([j.alpha for j in joints])
        a = np.array([j.a for j in joints])
        d = np.array([j.d for j in joints])
        offset = np.array([j.theta_offset for j in joints])
        post = spec.tool
        if spec.convention is Convention.DH:
            post = rot_x_transform(alpha[-1], a[-1]) @ spec.tool
            alpha = np.concatenate([[0.0], alpha[:-1]])
            a = np.concatenate([[0.0], a[:-1]])
        return cls(alpha, a, d, offset, spec.base.copy(), post)

    @property
    def wrist_centre_in_frame3(self) -> np.ndarray:
        """Origin of frame 4 seen from frame 3: the wrist centre of a spherical wrist."""
        return np.array([self.a[3], -math.sin(self.alpha[3]) * self.d[3],
                         math.cos(self.alpha[3]) * self.d[3]])

    def first_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """A point on the first joint axis and its direction, in the world frame."""
        frame = self.pre @ rot_x_transform(self.alpha[0], self.a[0])
        return frame[:3, 3], frame[:3, 2]
