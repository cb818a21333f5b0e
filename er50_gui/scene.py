"""What the 3D view draws, as plain arrays: the robot's links and frames at given joints.

The links join the origins of the intermediate frames from the toolbox's
``fkine_all`` (base, every joint frame) and end at the TCP from the model's
FK, so a tool or a leg's shank past the last joint frame is drawn too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RobotPicture:
    points: np.ndarray  # (k, 3) link polyline [m], base first, TCP last
    frames: np.ndarray  # (k, 4, 4) world -> each drawn frame
    tcp: np.ndarray  # (4, 4) world -> TCP


def robot_picture(model, q) -> RobotPicture:
    q = np.asarray(q, dtype=float)
    frames = np.asarray(model.robot.fkine_all(q).A)
    tcp = model.fk(q)
    if not np.allclose(frames[-1], tcp, atol=1e-12):
        frames = np.concatenate([frames, tcp[None]], axis=0)
    return RobotPicture(frames[:, :3, 3].copy(), frames, tcp)


def frame_segments(transform, length_m: float) -> np.ndarray:
    """The x, y, z axes of a frame as three segments, (3, 2, 3) [m]."""
    transform = np.asarray(transform, dtype=float)
    origin = transform[:3, 3]
    return np.stack([np.stack([origin, origin + length_m * transform[:3, axis]])
                     for axis in range(3)])


def view_limits(model) -> tuple[np.ndarray, float]:
    """Centre [m] and half-width [m] of a cube that holds the robot's whole workspace."""
    from er50_gui.controllers.target_form import reach_m

    reach = reach_m(model.spec)
    centre = model.spec.base[:3, 3].copy()
    if model.position_only:
        return centre, reach * 1.05
    centre[2] += reach * 0.3
    return centre, reach * 0.6
