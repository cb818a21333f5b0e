"""TCP curves that a program's moves are made of, and a chain of them planned as one motion.

Every piece offers ``length_m``, ``angle_rad`` and, for u in [0, 1]
proportional to its length, ``position(u)`` (N, 3) [m], ``tangent(u)`` (N, 3)
unit and ``rotation(u)`` (N, 3, 3): a straight line (:class:`LinePiece`), an
arc (:class:`motion.movec.Arc`), the part of a piece between two parameters
(:class:`Trimmed`) and a blend between two pieces (:class:`Blend`, see
:mod:`motion.blend`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial.transform import Rotation

# Samples of a blend's Bezier curve used to parametrize it by its length.
BLEND_TABLE = 129


@dataclass(frozen=True)
class LinePiece:
    start: np.ndarray  # (4, 4) [m]
    end: np.ndarray

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.end[:3, 3] - self.start[:3, 3]))

    @cached_property
    def rotvec(self) -> np.ndarray:
        return Rotation.from_matrix(self.start[:3, :3].T @ self.end[:3, :3]).as_rotvec()

    @cached_property
    def angle_rad(self) -> float:
        return float(np.linalg.norm(self.rotvec))

    def position(self, u) -> np.ndarray:
        p0, p1 = self.start[:3, 3], self.end[:3, 3]
        return p0 + np.asarray(u, float)[:, None] * (p1 - p0)

    def tangent(self, u) -> np.ndarray:
        d = self.end[:3, 3] - self.start[:3, 3]
        n = np.linalg.norm(d)
        return np.tile(d / n if n > 0 else np.zeros(3), (len(np.atleast_1d(u)), 1))

    def rotation(self, u) -> np.ndarray:
        return slerp(self.start[:3, :3], self.rotvec, u)


def slerp(rotation, rotvec, u) -> np.ndarray:
    """(N, 3, 3): ``rotation`` turned by u times ``rotvec`` (its own frame)."""
    u = np.asarray(u, float)
    if not rotvec.any():
        return np.broadcast_to(rotation, (len(u), 3, 3)).copy()
    return rotation @ Rotation.from_rotvec(u[:, None] * rotvec).as_matrix()


@dataclass(frozen=True)
class Trimmed:
    """The part u0..u1 of a piece, reparametrized to 0..1."""

    piece: object
    u0: float
    u1: float

    @property
    def length_m(self) -> float:
        return self.piece.length_m * (self.u1 - self.u0)

    @property
    def angle_rad(self) -> float:
        return self.piece.angle_rad * (self.u1 - self.u0)

    def _u(self, u):
        return self.u0 + np.asarray(u, float) * (self.u1 - self.u0)

    def position(self, u):
        return self.piece.position(self._u(u))

    def tangent(self, u):
        return self.piece.tangent(self._u(u))

    def rotation(self, u):
        return self.piece.rotation(self._u(u))


class Blend:
    """Cubic Bezier from ``a`` (tangent ``ta``) to ``b`` (tangent ``tb``), handles of length k,
    parametrized by length; orientation by SLERP from ``rot_a`` to ``rot_b``."""

    def __init__(self, a, ta, b, tb, k, rot_a, rot_b):
        self.control = np.array([a, a + ta * k, b - tb * k, b])
        self.rot_a = rot_a
        self.rotvec = Rotation.from_matrix(rot_a.T @ rot_b).as_rotvec()
        w = np.linspace(0.0, 1.0, BLEND_TABLE)
        points = self._bezier(w)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        self.length_m = float(arc[-1])
        self._w = w
        self._u = arc / arc[-1] if arc[-1] > 0 else w

    @property
    def angle_rad(self) -> float:
        return float(np.linalg.norm(self.rotvec))

    def _bezier(self, w):
        w = np.asarray(w, float)[:, None]
        c = self.control
        return ((1 - w) ** 3 * c[0] + 3 * (1 - w) ** 2 * w * c[1] + 3 * (1 - w) * w**2 * c[2]
                + w**3 * c[3])

    def _param(self, u):
        return np.interp(np.asarray(u, float), self._u, self._w)

    def position(self, u):
        return self._bezier(self._param(u))

    def tangent(self, u):
        w = self._param(u)[:, None]
        c = self.control
        d = 3 * ((1 - w) ** 2 * (c[1] - c[0]) + 2 * (1 - w) * w * (c[2] - c[1])
                 + w**2 * (c[3] - c[2]))
        return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-15)

    def rotation(self, u):
        return slerp(self.rot_a, self.rotvec, u)


@dataclass(frozen=True)
class Chain:
    """Pieces played one after another as one motion, s in [0, 1] over their extents.

    A piece's extent is its length (a turn on the spot, which has none: the distance
    its speed would cover while it turns at its orientation speed), so the position is
    continuous in its rate through the pieces; the TCP and orientation speeds are bounds
    of the time law (:mod:`motion.chain_plan`). ``orientation`` (an
    :class:`motion.orientation_zones.OrientationProfile`, with ``sigma_spans``: per piece
    the distance along the programmed moves where it starts and how much of it it
    replaces) turns the tool through the orientation zones; without it each piece's own
    rotation holds. ``flange_from_tcp`` (4, 4) turns a TCP pose into the model's target.
    """

    pieces: tuple
    speeds_m_s: np.ndarray  # (P,) programmed TCP speed per piece
    extents_m: np.ndarray  # (P,)
    flange_from_tcp: np.ndarray  # (4, 4): a TCP pose times this is the model's target
    owners: tuple[int, ...]  # per piece: the index of the move it belongs to
    omegas_rad_s: np.ndarray | None = None  # (P,) programmed orientation speed per piece
    orientation: object | None = None
    sigma_spans: np.ndarray | None = None  # (P, 2) [m]

    @classmethod
    def of(cls, pieces, speeds, owners, omega, flange_from_tcp=None, orientation=None,
           sigma_spans=None) -> Chain:
        """``omega`` [rad/s]: one orientation speed, or one per piece."""
        speeds = np.asarray(speeds, float)
        omegas = np.broadcast_to(np.asarray(omega, float), speeds.shape).copy()
        extents = np.array([p.length_m if p.length_m > 1e-12 else p.angle_rad * v / w
                            for p, v, w in zip(pieces, speeds, omegas, strict=True)])
        return cls(tuple(pieces), speeds, extents,
                   np.eye(4) if flange_from_tcp is None else flange_from_tcp, tuple(owners),
                   omegas, orientation, sigma_spans)

    @property
    def total_m(self) -> float:
        return float(self.extents_m.sum())

    @property
    def bounds(self) -> np.ndarray:
        """(P + 1,) s at the pieces' starts and the end."""
        return np.concatenate([[0.0], np.cumsum(self.extents_m)]) / self.total_m

    def locate(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Piece index and local u of each s."""
        bounds = self.bounds
        index = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(self.pieces) - 1)
        width = bounds[index + 1] - bounds[index]
        u = np.clip((np.asarray(s) - bounds[index]) / np.where(width > 0, width, 1.0), 0.0, 1.0)
        return index, u

    def _gather(self, s, what: str, shape) -> np.ndarray:
        index, u = self.locate(np.asarray(s, float))
        out = np.zeros((len(index), *shape))
        order = np.argsort(index, kind="stable")
        pieces, starts = np.unique(index[order], return_index=True)
        for i, begin, end in zip(pieces, starts, [*starts[1:], len(order)], strict=True):
            rows = order[begin:end]
            out[rows] = getattr(self.pieces[i], what)(u[rows])
        return out

    def position(self, s) -> np.ndarray:
        return self._gather(s, "position", (3,))

    def tangent(self, s) -> np.ndarray:
        return self._gather(s, "tangent", (3,))

    def rotation(self, s) -> np.ndarray:
        if self.orientation is None:
            return self._gather(s, "rotation", (3, 3))
        from motion.orientation_zones import blend_sigma

        index, u = self.locate(np.asarray(s, float))
        lengths = np.array([p.length_m for p in self.pieces])[index]
        start, span = self.sigma_spans[index, 0], self.sigma_spans[index, 1]
        return self.orientation.rotation(start + blend_sigma(lengths, span, u))

    def poses(self, s, offset=None) -> np.ndarray:
        """(N, 4, 4) TCP poses, moved by ``offset`` (N, 3) [m] when given."""
        s = np.asarray(s, float)
        poses = np.zeros((len(s), 4, 4))
        poses[:, 3, 3] = 1.0
        poses[:, :3, :3] = self.rotation(s)
        poses[:, :3, 3] = self.position(s) + (0.0 if offset is None else offset)
        return poses

    def targets(self, poses) -> np.ndarray:
        """The model's targets of TCP poses."""
        return poses @ self.flange_from_tcp
