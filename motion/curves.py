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
BLEND_W = np.linspace(0.0, 1.0, BLEND_TABLE)  # their Bezier parameters


@dataclass(frozen=True)
class LinePiece:
    start: np.ndarray  # (4, 4) [m]
    end: np.ndarray

    @cached_property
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


def measure(lines) -> None:
    """Find the lengths and turns (rotvec, angle) of many LinePieces at once: a scipy
    Rotation and a few norms per line cost more than all the rest a line does."""
    lines = [line for line in lines if "rotvec" not in vars(line)]
    if lines:
        starts = np.array([line.start for line in lines])
        ends = np.array([line.end for line in lines])
        turns = Rotation.from_matrix(np.swapaxes(starts[:, :3, :3], 1, 2)
                                     @ ends[:, :3, :3]).as_rotvec()
        lengths = np.linalg.norm(ends[:, :3, 3] - starts[:, :3, 3], axis=1)
        angles = np.linalg.norm(turns, axis=1)
        for line, turn, length, angle in zip(lines, turns, lengths, angles, strict=True):
            # where cached_property keeps them
            vars(line).update(rotvec=turn, length_m=float(length), angle_rad=float(angle))


def slerp(rotation, rotvec, u) -> np.ndarray:
    """(N, 3, 3): ``rotation`` turned by u times ``rotvec`` (its own frame)."""
    u = np.asarray(u, float)
    if not rotvec.any():
        return np.broadcast_to(rotation, (len(u), 3, 3)).copy()
    return rotation @ Rotation.from_rotvec(u[:, None] * rotvec).as_matrix()


@dataclass(frozen=True, slots=True)  # slots: a chain of thousands holds one object each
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


def bezier(control, w) -> np.ndarray:
    """Cubic Bezier points (..., 3): control (..., 4, 3), w broadcasting against its leading
    dimensions (one blend (4, 3) with w (N,); a row each (N, 4, 3) with w (N,); tables of K
    blends (K, 1, 4, 3) with w (M,): (K, M, 3))."""
    c, w = np.moveaxis(np.asarray(control, float), -2, 0), np.asarray(w, float)[..., None]
    return ((1 - w) ** 3 * c[0] + 3 * (1 - w) ** 2 * w * c[1] + 3 * (1 - w) * w**2 * c[2]
            + w**3 * c[3])


def _bernstein(w) -> np.ndarray:
    """(..., 4) the cubic Bernstein weights of w (...)."""
    w = np.asarray(w, float)
    v = 1.0 - w
    return np.stack([v**3, 3.0 * v**2 * w, 3.0 * v * w**2, w**3], axis=-1)


def _bernstein_slope(w) -> np.ndarray:
    """(..., 4) the weights of the control points in d bezier / dw (any scale)."""
    w = np.asarray(w, float)
    v = 1.0 - w
    return np.stack([-v**2, v**2 - 2.0 * v * w, 2.0 * v * w - w**2, w**2], axis=-1)


# the Bernstein weights of BLEND_W: a table of K blends is one product (BLEND_TABLE, 4) @ (K, 4, 3)
BLEND_BASIS = _bernstein(BLEND_W)


def bezier_table(control) -> np.ndarray:
    """(K, BLEND_TABLE, 3) :func:`bezier` of K blends' control points (K, 4, 3) at BLEND_W,
    as one matrix product (the same sums, to rounding)."""
    return BLEND_BASIS @ np.asarray(control, float)


def bezier_rows(control, w) -> np.ndarray:
    """(N, 3) :func:`bezier` of a row each: control (N, 4, 3) at w (N,), to rounding."""
    return np.einsum("nj,njd->nd", _bernstein(w), control)


def bezier_rows_tangent(control, w) -> np.ndarray:
    """(N, 3) :func:`bezier_tangent` of a row each, to rounding."""
    d = np.einsum("nj,njd->nd", _bernstein_slope(w), control)
    return d / np.maximum(np.sqrt(np.einsum("nd,nd->n", d, d))[:, None], 1e-15 / 3.0)


def bezier_tangent(control, w) -> np.ndarray:
    """Unit tangents of :func:`bezier`, shaped as it."""
    c, w = np.moveaxis(np.asarray(control, float), -2, 0), np.asarray(w, float)[..., None]
    d = 3 * ((1 - w) ** 2 * (c[1] - c[0]) + 2 * (1 - w) * w * (c[2] - c[1])
             + w**2 * (c[3] - c[2]))
    return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-15)


def arc_table(points) -> np.ndarray:
    """(..., M) the length along sampled points (..., M, 3) from their first."""
    steps = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
    return np.concatenate([np.zeros((*steps.shape[:-1], 1)), np.cumsum(steps, axis=-1)],
                          axis=-1)


def table_params(tables, rows, u, keys=None) -> np.ndarray:
    """np.interp(u[j], tables[rows[j]], BLEND_W) for every j at once: the Bezier parameter
    w of the share u of a blend's length, tables (K, BLEND_TABLE) increasing from 0 to 1.
    ``keys``: :func:`table_keys` of tables, when already made."""
    keys = table_keys(tables) if keys is None else keys
    rows, u = np.asarray(rows, int), np.clip(np.asarray(u, float), 0.0, 1.0)
    last = tables.shape[1] - 1
    at = np.searchsorted(keys, u + 2.0 * rows, side="right") - 1 - rows * (last + 1)
    at = np.minimum(np.maximum(at, 0), last - 1)  # np.clip, without its checks on ints
    lo, hi = tables[rows, at], tables[rows, at + 1]
    width = hi - lo
    share = np.where(width > 0, (u - lo) / np.where(width > 0, width, 1.0), 0.0)
    return np.clip(BLEND_W[at] + share * (BLEND_W[at + 1] - BLEND_W[at]), 0.0, 1.0)


def table_keys(tables) -> np.ndarray:
    """Every table shifted by 2 per row (each lies in [0, 1]): one sorted array to search."""
    return (tables + 2.0 * np.arange(len(tables))[:, None]).ravel()


class Blend:
    """Cubic Bezier from ``a`` (tangent ``ta``) to ``b`` (tangent ``tb``), handles of length k,
    parametrized by length; orientation by SLERP from ``rot_a`` to ``rot_b``."""

    # one object a blend, no __dict__ beside it: a chain of 10,000 corners holds fewer objects
    # for the collector to walk
    __slots__ = ("control", "rot_a", "rotvec", "angle_rad", "length_m", "table_u")

    def __init__(self, a, ta, b, tb, k, rot_a, rot_b):
        control = np.array([a, a + ta * k, b - tb * k, b])
        self._set(control, rot_a, Rotation.from_matrix(rot_a.T @ rot_b).as_rotvec(),
                  arc_table(bezier(control, BLEND_W)))

    @classmethod
    def made(cls, control, rot_a, rotvec, length_m, table_u, angle_rad) -> Blend:
        """A blend from its control points (4, 3), start rotation, turn (its rotation
        vector, its norm), length and its table of shares of it (BLEND_TABLE,) along
        BLEND_W, found elsewhere (:func:`motion.blend.corner_blends`, for many corners at
        once, as :meth:`_set` finds them)."""
        blend = cls.__new__(cls)
        blend.control, blend.rot_a, blend.rotvec = control, rot_a, rotvec
        blend.angle_rad, blend.length_m, blend.table_u = angle_rad, length_m, table_u
        return blend

    def _set(self, control, rot_a, rotvec, arc, angle_rad=None):
        self.control, self.rot_a, self.rotvec = control, rot_a, rotvec
        self.angle_rad = float(np.linalg.norm(rotvec)) if angle_rad is None else angle_rad
        self.length_m = float(arc[-1])
        self.table_u = arc / arc[-1] if arc[-1] > 0 else BLEND_W

    def _param(self, u):
        return np.interp(np.asarray(u, float), self.table_u, BLEND_W)

    def points(self) -> np.ndarray:
        """(BLEND_TABLE, 3) points evenly spread along its length."""
        return self.position(BLEND_W)

    def position(self, u):
        return bezier(self.control, self._param(u))

    def tangent(self, u):
        return bezier_tangent(self.control, self._param(u))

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

    @cached_property
    def total_m(self) -> float:
        return float(self.extents_m.sum())

    @cached_property
    def bounds(self) -> np.ndarray:
        """(P + 1,) s at the pieces' starts and the end (found once: read only)."""
        bounds = np.concatenate([[0.0], np.cumsum(self.extents_m)]) / self.total_m
        bounds.flags.writeable = False
        return bounds

    def locate(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Piece index and local u of each s."""
        bounds = self.bounds
        # np.clip, without its checks on ints (a few µs a call, and a chain asks thousands)
        index = np.minimum(np.maximum(np.searchsorted(bounds, s, side="right") - 1, 0),
                           len(self.pieces) - 1)
        width = bounds[index + 1] - bounds[index]
        u = np.clip((np.asarray(s) - bounds[index]) / np.where(width > 0, width, 1.0), 0.0, 1.0)
        return index, u

    @cached_property
    def _batch(self):
        from motion.piece_batch import PieceBatch

        return PieceBatch(self.pieces)

    @cached_property
    def _lengths(self) -> np.ndarray:
        return np.array([p.length_m for p in self.pieces])

    def _gather(self, s, what: str) -> np.ndarray:
        index, u = self.locate(np.asarray(s, float))
        return self._batch.evaluate(index, u, what)

    def position(self, s) -> np.ndarray:
        return self._gather(s, "position")

    def tangent(self, s) -> np.ndarray:
        return self._gather(s, "tangent")

    def rotation(self, s) -> np.ndarray:
        return self._rotation(*self.locate(np.asarray(s, float)))

    def _rotation(self, index, u) -> np.ndarray:
        if self.orientation is None:
            return self._batch.evaluate(index, u, "rotation")
        from motion.orientation_zones import blend_sigma

        start, span = self.sigma_spans[index, 0], self.sigma_spans[index, 1]
        return self.orientation.rotation(start + blend_sigma(self._lengths[index], span, u))

    def poses(self, s, offset=None) -> np.ndarray:
        """(N, 4, 4) TCP poses, moved by ``offset`` (N, 3) [m] when given."""
        return self.placed(s, offset)[0]

    def placed(self, s, offset=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(:meth:`poses`, each s's piece index (N,) as :meth:`locate` gives it, the
        positions (N, 3) [m] without the offset as :meth:`position` gives them): one
        locate and one evaluation for all three (a planner asks them of every sample)."""
        index, u = self.locate(np.asarray(s, float))
        centre = self._batch.evaluate(index, u, "position")
        poses = np.zeros((len(index), 4, 4))
        poses[:, 3, 3] = 1.0
        poses[:, :3, :3] = self._rotation(index, u)
        poses[:, :3, 3] = centre + (0.0 if offset is None else offset)
        return poses, index, centre

    def targets(self, poses) -> np.ndarray:
        """The model's targets of TCP poses."""
        return poses @ self.flange_from_tcp
