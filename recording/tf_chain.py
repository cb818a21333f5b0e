"""The robot's URDF frames: the joints' transforms for ``/tf``, the fixed ones for ``/tf_static``.

Frames and transforms are the generated URDF's (:mod:`kinematics.urdf_export`):
``base_link`` (the model's world frame) -> ``link_1`` ... ``link_n`` (each
revolute joint turning about z of its child frame after its fixed origin: they
move with q) -> ``flange`` -> ``tool0`` (the TCP; fixed joints, the same at
every sample, so published once, as robot_state_publisher does). Composed, they
give ``model.fk(q)``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from kinematics.urdf_export import joint_origins, link_names


class UrdfChain:
    """The link frames of a robot spec, evaluated for batches of joints."""

    def __init__(self, spec):
        origins, flange, tool = joint_origins(spec)
        self.links = link_names(spec)
        self.n = spec.n
        self._origins = np.array(origins)  # (n, 4, 4)
        self._fixed = (flange, tool)  # link_n -> flange, flange -> tool0

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """(parent, child) frame names of the joints' transforms, in chain order."""
        return list(zip(self.links[:self.n], self.links[1:self.n + 1]))

    @property
    def static_pairs(self) -> list[tuple[str, str]]:
        """(parent, child) of the fixed transforms: link_n -> flange, flange -> tool0."""
        return list(zip(self.links[self.n:-1], self.links[self.n + 1:]))

    def transforms(self, q) -> tuple[np.ndarray, np.ndarray]:
        """For q (N, n) [rad]: translations (N, n, 3) [m] and quaternions (N, n, 4)
        (x, y, z, w) of each joint's parent -> child transform."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        count = len(q)
        c, s = np.cos(q), np.sin(q)
        rz = np.zeros((count, self.n, 4, 4))
        rz[..., 0, 0], rz[..., 0, 1], rz[..., 1, 0], rz[..., 1, 1] = c, -s, s, c
        rz[..., 2, 2] = rz[..., 3, 3] = 1.0
        frames = self._origins[None] @ rz  # (N, n, 4, 4)
        quaternions = Rotation.from_matrix(frames[..., :3, :3].reshape(-1, 3, 3)).as_quat()
        return frames[..., :3, 3], quaternions.reshape(count, -1, 4)

    def static_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Translations (2, 3) [m] and quaternions (2, 4) of :attr:`static_pairs`."""
        frames = np.array(self._fixed)
        return frames[:, :3, 3], Rotation.from_matrix(frames[:, :3, :3]).as_quat()
