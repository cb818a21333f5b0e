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
    bezier_rows,
    bezier_rows_tangent,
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
        eye, zero = np.eye(3), np.zeros(3)
        # a line: its ends, start rotation, turn, and the share u0..u1 of it (Trimmed);
        # a blend: its control points, start rotation, turn and length table
        lines = [p.piece if isinstance(p, Trimmed) else p for p in self.pieces]
        is_line = [isinstance(line, LinePiece) for line in lines]
        is_blend = [isinstance(p, Blend) for p in self.pieces]
        self.kinds = np.where(is_line, LINE, np.where(is_blend, BLEND, OTHER)) \
            if count else np.zeros(0, int)
        self.p0 = np.array([line.start[:3, 3] if y else zero
                            for line, y in zip(lines, is_line, strict=True)]).reshape(-1, 3)
        self.p1 = np.array([line.end[:3, 3] if y else zero
                            for line, y in zip(lines, is_line, strict=True)]).reshape(-1, 3)
        self.rot0 = np.array([line.start[:3, :3] if y else p.rot_a if b else eye
                              for p, line, y, b in zip(self.pieces, lines, is_line, is_blend,
                                                       strict=True)]).reshape(-1, 3, 3)
        self.turn = np.array([line.rotvec if y else p.rotvec if b else zero
                              for p, line, y, b in zip(self.pieces, lines, is_line, is_blend,
                                                       strict=True)]).reshape(-1, 3)
        trimmed = [isinstance(p, Trimmed) and y for p, y in zip(self.pieces, is_line,
                                                               strict=True)]
        self.u0 = np.array([p.u0 if t else 0.0 for p, t in zip(self.pieces, trimmed,
                                                               strict=True)])
        self.u1 = np.array([p.u1 if t else 1.0 for p, t in zip(self.pieces, trimmed,
                                                               strict=True)])
        blends = [p for p, b in zip(self.pieces, is_blend, strict=True) if b]
        self.control = np.zeros((count, 4, 3))
        self.row = np.full(count, -1)
        self.table_u = np.zeros((len(blends), len(BLEND_W)))
        if blends:
            at = np.flatnonzero(is_blend)
            self.control[at] = [blend.control for blend in blends]
            self.table_u[:] = [blend.table_u for blend in blends]
            self.row[at] = np.arange(len(blends))
        self._keys = table_keys(self.table_u)
        # the kinds there are: a chain's pieces are asked thousands of times, mostly in
        # small batches, where each numpy call on a kind that is not there costs as much
        self._present = tuple(kind for kind in (LINE, BLEND, OTHER)
                              if count and (self.kinds == kind).any())

    def evaluate(self, index, u, what: str) -> np.ndarray:
        """(N, *shape) piece index[j]'s ``what`` (position, tangent or rotation) at u[j]."""
        index, u = np.asarray(index, int), np.asarray(u, float)
        if self._present == (LINE,):  # lines only (the pieces before they are blended)
            return self._line(what, index, u)
        if what == "rotation" and OTHER not in self._present:
            # lines and blends turn by one formula (a blend's u0, u1 are 0, 1): one batch
            return self._line(what, index, u)
        out = np.zeros((len(index), *SHAPES[what]))
        kinds = self.kinds[index]
        for kind, part in ((LINE, self._line), (BLEND, self._blend)):
            if kind in self._present:
                rows = np.flatnonzero(kinds == kind)
                if rows.size:
                    out[rows] = part(what, index[rows], u[rows])
        rest = np.flatnonzero(kinds == OTHER) if OTHER in self._present else ()
        if len(rest):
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
            return bezier_rows(control, w)
        return bezier_rows_tangent(control, w)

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
