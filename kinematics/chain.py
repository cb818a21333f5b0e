"""A robot's kinematic chain as MDH links between two fixed transforms.

The closed-form solver works on one convention. Any DH or MDH table becomes
``world -> pre -> L_1(q_1) ... L_n(q_n) -> post -> TCP`` with MDH links
``L_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``, ``theta_i = q_i + offset_i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from kinematics.spec import Convention, RobotSpec

# Up to this many configurations FK multiplies stacked 4 x 4 matrices; beyond, it combines
# columns elementwise over the batch (numpy's stacked products cost ~1 us per matrix).
SMALL_BATCH = 32
CHUNK = 2048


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

    def frames(self, q) -> tuple[np.ndarray, np.ndarray]:
        """World frames of the joints and the TCP: q (..., n) [rad] -> (..., n, 4, 4), (..., 4, 4).

        Frame i's z axis is joint i's axis and its origin lies on it. A numpy product of
        the link transforms (tests/test_chain.py holds it to the toolbox's fkine and jacob0).
        """
        return self._product(q, keep_frames=True)

    def fk(self, q) -> np.ndarray:
        """World -> TCP, q (..., n) [rad] -> (..., 4, 4)."""
        return self._product(q, keep_frames=False)[1]

    def _product(self, q, keep_frames: bool):
        theta = np.asarray(q, dtype=float) + self.offset
        if theta.size <= SMALL_BATCH * theta.shape[-1]:
            return self._small_product(theta, keep_frames)
        if theta.size <= CHUNK * theta.shape[-1]:
            return self._large_product(theta, keep_frames)
        # In chunks: temporaries that stay in cache (a fresh 2 MB array per operation
        # costs its page faults; 60,000 configurations ran 3x slower in one piece).
        lead, n = theta.shape[:-1], theta.shape[-1]
        theta = theta.reshape(-1, n)
        parts = [self._large_product(theta[k:k + CHUNK], keep_frames)
                 for k in range(0, len(theta), CHUNK)]
        tcp = np.concatenate([part[1] for part in parts]).reshape(lead + (4, 4))
        if not keep_frames:
            return None, tcp
        return np.concatenate([part[0] for part in parts]).reshape(lead + (n, 4, 4)), tcp

    def _small_product(self, theta, keep_frames: bool):
        """A few configurations: stacked 4 x 4 products (fewer numpy calls than columns)."""
        lead, n = theta.shape[:-1], theta.shape[-1]
        theta = theta.reshape(-1, n)
        c, s = np.cos(theta), np.sin(theta)
        screws = np.zeros((len(theta), n, 4, 4))
        screws[..., 0, 0] = screws[..., 1, 1] = c
        screws[..., 1, 0] = s
        screws[..., 0, 1] = -s
        screws[..., 2, 2] = screws[..., 3, 3] = 1.0
        screws[..., 2, 3] = self.d
        links = self._twists @ screws
        frames = np.empty_like(links) if keep_frames else None
        current = self.pre
        for i in range(n):
            current = current @ links[:, i]
            if keep_frames:
                frames[:, i] = current
        tcp = (current @ self.post).reshape(lead + (4, 4))
        return (None if frames is None else frames.reshape(lead + (n, 4, 4))), tcp

    def _large_product(self, theta, keep_frames: bool):
        # Column by column: frame i's columns are linear combinations of frame i-1's, by
        # Rx(alpha) Tx(a) Rz(theta) Tz(d). Elementwise over the batch, so no BLAS call:
        # a (4N x 4) @ (4 x 4) product took 60 ms for N = 60,000 on the loaded 2-core
        # machine (OpenBLAS threads), a stack of 4 x 4 products longer still.
        lead, n = theta.shape[:-1], theta.shape[-1]
        theta = theta.reshape(-1, n)
        count = len(theta)
        cos, sin = np.cos(theta).T, np.sin(theta).T  # (n, N): rows broadcast over columns
        ca, sa = np.cos(self.alpha), np.sin(self.alpha)
        frames = np.empty((count, n, 4, 4)) if keep_frames else None
        # cols[k] is column k of the current frame for every configuration, as (4, N)
        cols = [np.repeat(self.pre[:, k, None], count, axis=1) for k in range(4)]
        for i in range(n):
            x = cols[0]
            y = ca[i] * cols[1] + sa[i] * cols[2]
            z = ca[i] * cols[2] - sa[i] * cols[1]
            origin = self.a[i] * cols[0] + cols[3]
            c, s = cos[i], sin[i]
            cols = [c * x + s * y, c * y - s * x, z, self.d[i] * z + origin]
            if keep_frames:
                for k in range(4):
                    frames[:, i, :, k] = cols[k].T
        tcp = np.empty((count, 4, 4))
        for k in range(4):
            post = self.post[:, k]
            tcp[:, :, k] = (post[0] * cols[0] + post[1] * cols[1] + post[2] * cols[2]
                            + post[3] * cols[3]).T
        tcp = tcp.reshape(lead + (4, 4))
        return (None if frames is None else frames.reshape(lead + (n, 4, 4))), tcp

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian of the TCP in the world frame, q (..., n) -> (..., 6, n):
        rows vx vy vz wx wy wz; column i is z_i x (p_tcp - o_i) over z_i."""
        frames, tcp = self.frames(q)
        axes = frames[..., :3, 2]  # (..., n, 3)
        lever = tcp[..., None, :3, 3] - frames[..., :3, 3]
        linear = np.cross(axes, lever)
        return np.swapaxes(np.concatenate([linear, axes], axis=-1), -1, -2)

    @cached_property
    def _twists(self) -> np.ndarray:
        """Rx(alpha_{i-1}) Tx(a_{i-1}) of every joint, (n, 4, 4)."""
        return np.stack([rot_x_transform(al, a) for al, a in zip(self.alpha, self.a, strict=True)])

    def first_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """A point on the first joint axis and its direction, in the world frame."""
        frame = self.pre @ rot_x_transform(self.alpha[0], self.a[0])
        return frame[:3, 3], frame[:3, 2]
