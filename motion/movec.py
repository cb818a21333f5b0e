"""MoveC: the TCP on the circular arc through the start, a via point and the end.

Orientation turns by SLERP from the start's to the end's; the via point's
orientation is not used (as RAPID's MoveC). Three points that are collinear
or coincide define no circle: :class:`ArcError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from errors import InputError

# Points closer than this define no circle [m]; collinearity is judged by the sine of the
# angle at the start between the chords to the via and to the end.
MIN_CHORD_M = 1e-4
MIN_SINE = 1e-4


class ArcError(InputError):
    """Three points that define no circle; ``move``: the index of the move, when known."""

    def __init__(self, message: str, move: int | None = None):
        super().__init__(message)
        self.move = move


@dataclass(frozen=True)
class Arc:
    """A circular arc, u in [0, 1] proportional to its length, SLERP orientation."""

    centre: np.ndarray  # (3,) [m]
    radius_m: float
    e1: np.ndarray  # unit, centre -> start
    e2: np.ndarray  # unit, in the plane, 90 deg ahead of e1 along the arc
    sweep_rad: float  # 0 < sweep < 2 pi
    start_rotation: np.ndarray  # (3, 3)
    rotvec: np.ndarray  # start -> end rotation, start frame [rad]

    @classmethod
    def through(cls, start, via, end) -> Arc:
        """The arc from pose ``start`` through position ``via`` to pose ``end`` ((4, 4) [m])."""
        a, b, c = start[:3, 3], np.asarray(via, float)[:3], end[:3, 3]
        u, v = b - a, c - a
        for name, chord in (("via", u), ("end", v), ("via to end", c - b)):
            if np.linalg.norm(chord) < MIN_CHORD_M:
                raise ArcError(f"the arc's {name} points coincide (closer than "
                               f"{MIN_CHORD_M * 1000:g} mm): a circle needs three distinct points")
        w = np.cross(u, v)
        if np.linalg.norm(w) < MIN_SINE * np.linalg.norm(u) * np.linalg.norm(v):
            raise ArcError("the start, via and end points are collinear: a circle needs three "
                           "points not on one line")
        centre = a + np.cross(u.dot(u) * v - v.dot(v) * u, w) / (2.0 * w.dot(w))
        radius = float(np.linalg.norm(a - centre))
        e1 = (a - centre) / radius
        e2 = np.cross(w / np.linalg.norm(w), e1)
        d = c - centre
        sweep = math.atan2(d.dot(e2), d.dot(e1)) % (2 * math.pi)
        rotvec = Rotation.from_matrix(start[:3, :3].T @ end[:3, :3]).as_rotvec()
        return cls(centre, radius, e1, e2, sweep, start[:3, :3].copy(), rotvec)

    @property
    def length_m(self) -> float:
        return self.radius_m * self.sweep_rad

    @property
    def angle_rad(self) -> float:
        return float(np.linalg.norm(self.rotvec))

    def position(self, u) -> np.ndarray:
        theta = np.asarray(u, float)[:, None] * self.sweep_rad
        return self.centre + self.radius_m * (np.cos(theta) * self.e1 + np.sin(theta) * self.e2)

    def tangent(self, u) -> np.ndarray:
        theta = np.asarray(u, float)[:, None] * self.sweep_rad
        return -np.sin(theta) * self.e1 + np.cos(theta) * self.e2

    def rotation(self, u) -> np.ndarray:
        from motion.curves import slerp

        return slerp(self.start_rotation, self.rotvec, u)
