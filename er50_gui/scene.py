"""What the 3D view draws, as plain arrays: the robot's links and frames at given joints.

The links join the origins of the intermediate frames (:func:`link_frames`: the base and
every link's frame, as the toolbox's ``fkine_all`` gives them, computed with numpy so the
window never imports the toolbox) and end at the TCP from the model's FK, so a tool or a
leg's shank past the last joint frame is drawn too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.spec import Convention


@dataclass(frozen=True)
class RobotPicture:
    points: np.ndarray  # (k, 3) link polyline [m], base first, TCP last
    frames: np.ndarray  # (k, 4, 4) world -> each drawn frame
    tcp: np.ndarray  # (4, 4) world -> TCP


def link_frames(spec, q) -> np.ndarray:
    """World -> the base and each link's frame in the robot file's own convention, (n + 1,
    4, 4): DH links Rz(theta) Tz(d) Tx(a) Rx(alpha), MDH links Rx(alpha) Tx(a) Rz(theta)
    Tz(d), theta = q + offset [rad]; the tool is not applied (the toolbox's ``fkine_all``)."""
    frames = [np.asarray(spec.base, dtype=float)]
    for joint, angle in zip(spec.joints, np.asarray(q, dtype=float), strict=True):
        theta = angle + joint.theta_offset
        rz = _transform(_rot_z(theta), [0.0, 0.0, joint.d])
        rx = _transform(_rot_x(joint.alpha), [joint.a, 0.0, 0.0])
        link = rz @ rx if spec.convention is Convention.DH else rx @ rz
        frames.append(frames[-1] @ link)
    return np.stack(frames)


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _transform(rotation, translation) -> np.ndarray:
    """[R | t]: each half of a link is one, Rz(theta) Tz(d) = [Rz | (0, 0, d)] since Rz keeps
    the z axis, Tx(a) Rx(alpha) = Rx(alpha) Tx(a) = [Rx | (a, 0, 0)] since Rx keeps x."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def robot_picture(model, q) -> RobotPicture:
    q = np.asarray(q, dtype=float)
    frames = link_frames(model.spec, q)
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
