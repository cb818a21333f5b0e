"""MoveC: the TCP on the circular arc through the start, a via point and the end.

The orientation along the arc follows one of three modes (:class:`ArcMode`,
as RAPID's CirPathMode): ``PATH`` (the default of a program, as RAPID's
PathFrame) keeps the tool's orientation relative to the path frame, the frame
that turns with the tangent about the circle's normal n, interpolating that
relative orientation from the start's to the end's:

    R(u) = Rot(n, u sweep) R_start exp(u w),  w = log(R_start^T Rot(n, -sweep) R_end)

(so an end orientation that is the start's turned about n by the sweep is kept
exactly: a tilt toward the centre stays constant; of w's whole-turn aliases the one
nearest -sweep R_start^T n, which a tool fixed in the work object needs, so that an arc
of more than 180 deg whose ends agree keeps the tool still). ``OBJECT`` turns by SLERP
from the start's to the end's in the work object, constant when they agree.
``VIA`` passes the via point's orientation: R(u) = R_start exp(L(u)), L the
quadratic through 0, log(R_start^T R_via) and log(R_start^T R_end) at u = 0,
u_via and 1 (smooth, so the turn rate has no step at the via; SLERP when the
via's orientation lies on it). Three points that are collinear or coincide
define no circle: :class:`ArcError`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from errors import InputError

# Points closer than this define no circle [m]; collinearity is judged by the sine of the
# angle at the start between the chords to the via and to the end.
MIN_CHORD_M = 1e-4
MIN_SINE = 1e-4
# A via anchor this close to an end of the arc (share of the sweep) leaves nothing to
# interpolate through: SLERP (a MoveC resumed past its via point).
MIN_VIA_SHARE = 1e-6


class ArcMode(enum.Enum):
    PATH = "path"  # constant relative to the path frame (RAPID's PathFrame)
    OBJECT = "object"  # SLERP in the work object (RAPID's ObjectFrame)
    VIA = "via"  # through the via point's orientation (RAPID's CirPointOri)


class ArcError(InputError):
    """Three points that define no circle; ``move``: the index of the move, when known."""

    def __init__(self, message: str, move: int | None = None):
        super().__init__(message)
        self.move = move


@dataclass(frozen=True)
class Arc:
    """A circular arc, u in [0, 1] proportional to its length; orientation by ``mode``.

    ``rotation(u)`` is defined for u outside [0, 1] too (the same formula carried on),
    which the orientation zones use to read the rate at a zone's edge."""

    centre: np.ndarray  # (3,) [m]
    radius_m: float
    e1: np.ndarray  # unit, centre -> start
    e2: np.ndarray  # unit, in the plane, 90 deg ahead of e1 along the arc
    sweep_rad: float  # 0 < sweep < 2 pi
    start_rotation: np.ndarray  # (3, 3)
    rotvec: np.ndarray  # start -> end rotation, start frame [rad]
    mode: ArcMode = ArcMode.OBJECT
    turn_rotvec: np.ndarray | None = None  # PATH: w; VIA: log(R_start^T R_via) [rad]
    via_share: float = 0.0  # VIA: u of the via orientation's anchor

    @classmethod
    def through(cls, start, via, end, mode: ArcMode = ArcMode.OBJECT,
                via_pose=None) -> Arc:
        """The arc from pose ``start`` through position ``via`` to pose ``end`` ((4, 4) [m]).

        ``via_pose`` (4, 4): the pose whose orientation a VIA arc passes, at the point of
        the arc nearest its position (default: ``via`` with no orientation, which VIA needs).
        """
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
        r_start, r_end = start[:3, :3], end[:3, :3]
        rotvec = Rotation.from_matrix(r_start.T @ r_end).as_rotvec()
        turn, share = None, 0.0
        if mode is ArcMode.PATH:
            normal = np.cross(e1, e2)
            back = Rotation.from_rotvec(-sweep * normal).as_matrix()
            turn = _nearest_alias(Rotation.from_matrix(r_start.T @ back @ r_end).as_rotvec(),
                                  -sweep * (r_start.T @ normal))
        elif mode is ArcMode.VIA:
            if via_pose is None:
                raise ArcError("a MoveC through its via orientation needs the via's pose")
            p = via_pose[:3, 3] - centre
            share = (math.atan2(p.dot(e2), p.dot(e1)) % (2 * math.pi)) / sweep
            if MIN_VIA_SHARE < share < 1.0 - MIN_VIA_SHARE:
                turn = Rotation.from_matrix(r_start.T @ via_pose[:3, :3]).as_rotvec()
            else:  # the anchor is behind the start (resumed past it) or off the arc
                mode, share = ArcMode.OBJECT, 0.0
        return cls(centre, radius, e1, e2, sweep, r_start.copy(), rotvec, mode, turn, share)

    @property
    def length_m(self) -> float:
        return self.radius_m * self.sweep_rad

    @property
    def angle_rad(self) -> float:
        """The turn from the start's orientation to the end's (VIA: or to the via's, when
        larger: an arc whose ends agree may still turn)."""
        angle = float(np.linalg.norm(self.rotvec))
        if self.mode is ArcMode.VIA:
            angle = max(angle, float(np.linalg.norm(self.turn_rotvec)))
        return angle

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.e1, self.e2)

    def position(self, u) -> np.ndarray:
        theta = np.asarray(u, float)[:, None] * self.sweep_rad
        return self.centre + self.radius_m * (np.cos(theta) * self.e1 + np.sin(theta) * self.e2)

    def tangent(self, u) -> np.ndarray:
        theta = np.asarray(u, float)[:, None] * self.sweep_rad
        return -np.sin(theta) * self.e1 + np.cos(theta) * self.e2

    def rotation(self, u) -> np.ndarray:
        from motion.curves import slerp

        u = np.asarray(u, float)
        if self.mode is ArcMode.PATH:
            frame = Rotation.from_rotvec(u[:, None] * self.sweep_rad * self.normal).as_matrix()
            return frame @ slerp(self.start_rotation, self.turn_rotvec, u)
        if self.mode is ArcMode.VIA:
            m = self.via_share
            # Lagrange basis on the nodes 0, m, 1 (the node at 0 carries the zero vector)
            at_via = u * (u - 1.0) / (m * (m - 1.0))
            at_end = u * (u - m) / (1.0 - m)
            log = at_via[:, None] * self.turn_rotvec + at_end[:, None] * self.rotvec
            return self.start_rotation @ Rotation.from_rotvec(log).as_matrix()
        return slerp(self.start_rotation, self.rotvec, u)


def _nearest_alias(rotvec, reference) -> np.ndarray:
    """Of the rotation vectors of one rotation (``rotvec`` plus whole turns about its axis)
    the one nearest ``reference``: in PATH mode the turn relative to the path frame that a
    tool fixed in the work object would need (-sweep about n), so that an arc of more than
    180 deg whose ends agree keeps the tool still instead of spinning it a whole turn."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return rotvec
    axis = rotvec / angle
    candidates = [rotvec + 2 * math.pi * k * axis for k in (-2, -1, 0, 1, 2)]
    return min(candidates, key=lambda c: float(np.linalg.norm(c - reference)))
