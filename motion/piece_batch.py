"""Many pieces of a chain evaluated at once: lines and blends in numpy batches.

A chain of thousands of blended moves is mostly lines, trimmed lines and blends;
evaluated piece by piece, each costs a few Python calls and a scipy Rotation,
which for 10,000 moves was most of the pre-check. Here the same formulas as the
pieces' own methods (:mod:`motion.curves`) run over arrays of pieces, so the
numbers agree with them to rounding; any other piece (an arc) is still asked
itself, one call per piece.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from motion.curves import (
    BLEND_W,
    Blend,
    LinePiece,
    Trimmed,
    bezier,
    bezier_tangent,
    table_keys,
    table_params,
)

OTHER, LINE, BLEND = 0, 1, 2
SHAPES = {"position": (3,), "tangent": (3,), "rotation": (3, 3)}


class PieceBatch:
    """The lines' and blends' parameters of ``pieces`` as arrays, indexed by piece."""

    def __init__(self, pieces):
        self.pieces = tuple(pieces)
        count = len(self.pieces)
        self.kinds = np.full(count, OTHER)
        # a line: its ends, start rotation, turn, and the share u0..u1 of it (Trimmed)
        self.p0, self.p1 = np.zeros((count, 3)), np.zeros((count, 3))
        self.rot0 = np.broadcast_to(np.eye(3), (count, 3, 3)).copy()
        self.turn = np.zeros((count, 3))
        self.u0, self.u1 = np.zeros(count), np.ones(count)
        # a blend: its Bezier control points and its length table (w of each u)
        blends = [i for i, p in enumerate(self.pieces) if isinstance(p, Blend)]
        self.control = np.zeros((count, 4, 3))
        self.table_u = np.zeros((len(blends), len(BLEND_W)))
        self.row = np.full(count, -1)
        for i, piece in enumerate(self.pieces):
            line, u0, u1 = piece, 0.0, 1.0
            if isinstance(piece, Trimmed):
                line, u0, u1 = piece.piece, piece.u0, piece.u1
            if isinstance(line, LinePiece):
                self.kinds[i] = LINE
                self.p0[i], self.p1[i] = line.start[:3, 3], line.end[:3, 3]
                self.rot0[i], self.turn[i] = line.start[:3, :3], line.rotvec
                self.u0[i], self.u1[i] = u0, u1
        for r, i in enumerate(blends):
            blend = self.pieces[i]
            self.kinds[i] = BLEND
            self.control[i], self.table_u[r], self.row[i] = blend.control, blend.table_u, r
            self.rot0[i], self.turn[i] = blend.rot_a, blend.rotvec
        self._keys = table_keys(self.table_u)

    def evaluate(self, index, u, what: str) -> np.ndarray:
        """(N, *shape) piece index[j]'s ``what`` (position, tangent or rotation) at u[j]."""
        index, u = np.asarray(index, int), np.asarray(u, float)
        out = np.zeros((len(index), *SHAPES[what]))
        kinds = self.kinds[index]
        lines, blends = kinds == LINE, kinds == BLEND
        if lines.any():
            out[lines] = self._line(what, index[lines], u[lines])
        if blends.any():
            out[blends] = self._blend(what, index[blends], u[blends])
        rest = np.flatnonzero(kinds == OTHER)
        if rest.size:
            order = rest[np.argsort(index[rest], kind="stable")]
            pieces, starts = np.unique(index[order], return_index=True)
            for i, begin, end in zip(pieces, starts, [*starts[1:], len(order)], strict=True):
                rows = order[begin:end]
                out[rows] = getattr(self.pieces[i], what)(u[rows])
        return out

    def _line(self, what, index, u):
        u = self.u0[index] + u * (self.u1[index] - self.u0[index])  # as Trimmed._u
        p0, p1 = self.p0[index], self.p1[index]
        if what == "position":
            return p0 + u[:, None] * (p1 - p0)
        if what == "tangent":
            d = p1 - p0
            n = np.linalg.norm(d, axis=1, keepdims=True)
            return np.where(n > 0, d / np.where(n > 0, n, 1.0), 0.0)
        return _slerp(self.rot0[index], self.turn[index], u)

    def _blend(self, what, index, u):
        if what == "rotation":
            return _slerp(self.rot0[index], self.turn[index], u)
        w = self._param(self.row[index], u)
        control = self.control[index]
        if what == "position":
            return bezier(control, w)
        return bezier_tangent(control, w)

    def _param(self, row, u):
        return table_params(self.table_u, row, u, self._keys)


def _slerp(start, turn, u) -> np.ndarray:
    """(N, 3, 3) per row as :func:`motion.curves.slerp`: start turned by u times turn."""
    out = start.copy()
    moving = turn.any(axis=1)
    if moving.any():
        out[moving] = start[moving] @ Rotation.from_rotvec(
            u[moving, None] * turn[moving]).as_matrix()
    return out
