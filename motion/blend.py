"""Blend zones: rounding the corner between two moves instead of stopping there.

A zone of radius r at the end of move i leaves it r before its end point P and
joins move i + 1 r after P (lengths along the moves), r clamped to half the
shorter of the two. Between them runs a cubic Bezier curve whose handles lie
along the moves' tangents there: the path is tangent-continuous, and because
for two lines the four control points lie within r of P (the handles are
2r/3 long: the classic parabolic blend), so does the curve. Next to an arc the
handles are shortened until every sample of the blend lies within r of P. A
corner that turns back by more than 150 degrees is not blended (stops).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from motion.curves import (
    BLEND_TABLE,
    BLEND_W,
    Blend,
    Trimmed,
    arc_table,
    bezier,
    bezier_table,
    table_params,
)
from motion.piece_batch import LINE, PieceBatch

# Zones shorter than this are no zone: the moves stop at their point [m].
MIN_ZONE_M = 1e-5
# A corner that turns back by more than this [deg] stops: no curve within r turns the TCP
# round without stopping (a reversal has none at all).
MAX_BLEND_TURN_DEG = 150.0
HANDLE = 2.0 / 3.0
HANDLE_HALVINGS = 8


def effective_radii(pieces, zones_m, batch=None) -> np.ndarray:
    """(P - 1,) blend radius [m] at each corner: the zone, clamped to half of either move;
    0 (stop there) where it turns back by more than :data:`MAX_BLEND_TURN_DEG`. ``batch``:
    the pieces' :class:`motion.piece_batch.PieceBatch`, when made already."""
    lengths = np.array([p.length_m for p in pieces])
    zones = np.asarray(zones_m, float)
    radii = np.minimum(zones, 0.5 * np.minimum(lengths[:-1], lengths[1:]))
    batch = PieceBatch(pieces) if batch is None else batch
    corners = np.arange(len(pieces) - 1)
    turns = np.einsum("ij,ij->i", batch.evaluate(corners, np.ones(len(corners)), "tangent"),
                      batch.evaluate(corners + 1, np.zeros(len(corners)), "tangent"))
    sharp = turns < np.cos(np.radians(MAX_BLEND_TURN_DEG))
    return np.where((radii >= MIN_ZONE_M) & ~sharp, radii, 0.0)


def blended_pieces(pieces, radii_m, batch=None) -> tuple[list, list[int], list[np.ndarray]]:
    """The pieces trimmed at their zones with a blend in each corner.

    radii_m: (P - 1,) from :func:`effective_radii`, all > 0. Returns the pieces,
    the move each belongs to (a blend: the move it leads into) and the corner
    points P. ``batch``: the pieces' :class:`motion.piece_batch.PieceBatch`, when made
    already.
    """
    out, owners = [], []
    count = len(pieces)
    blends, corners = corner_blends(pieces, radii_m, batch)
    for i, piece in enumerate(pieces):
        before = radii_m[i - 1] if i > 0 else 0.0
        after = radii_m[i] if i < count - 1 else 0.0
        u0, u1 = before / piece.length_m if before else 0.0, 1.0 - (
            after / piece.length_m if after else 0.0)
        if u1 - u0 > 1e-12:
            out.append(piece if (u0, u1) == (0.0, 1.0) else Trimmed(piece, u0, u1))
            owners.append(i)
        if i < count - 1:
            out.append(blends[i])
            owners.append(i + 1)
    return out, owners, list(corners)


def corner_blend(first, second, radius_m) -> Blend:
    """The blend from the end of ``first`` to the start of ``second``, within r of the corner."""
    return corner_blends([first, second], [radius_m])[0][0]


def corner_blends(pieces, radii_m, batch=None) -> tuple[list[Blend], np.ndarray]:
    """The blend in every corner between consecutive ``pieces`` (radii_m (P - 1,), > 0),
    all at once, and the corner points (P - 1, 3): the Bezier curves whose handles are
    halved until every sample lies within r of the corner, the longest such. ``batch``: the
    pieces' PieceBatch, when made already."""
    radii = np.asarray(radii_m, float)
    count = len(radii)
    if count == 0:
        return [], np.zeros((0, 3))
    lengths = np.array([p.length_m for p in pieces])
    batch = PieceBatch(pieces) if batch is None else batch
    first = np.arange(count)
    ua, ub = 1.0 - radii / lengths[:-1], radii / lengths[1:]
    # both ends of every blend, and the corners, in one batch each
    index, u = np.concatenate([first, first + 1, first]), np.concatenate([ua, ub, np.ones(count)])
    a, b, corners = np.split(batch.evaluate(index, u, "position"), 3)
    ta, tb = np.split(batch.evaluate(index[:2 * count], u[:2 * count], "tangent"), 2)
    rot_a, rot_b = np.split(batch.evaluate(index[:2 * count], u[:2 * count], "rotation"), 2)
    turns = Rotation.from_matrix(np.swapaxes(rot_a, 1, 2) @ rot_b).as_rotvec()
    k = HANDLE * radii
    control = np.zeros((count, 4, 3))
    points = np.zeros((count, BLEND_TABLE, 3))

    def build(rows):
        kk = k[rows, None]
        control[rows] = np.stack([a[rows], a[rows] + ta[rows] * kk, b[rows] - tb[rows] * kk,
                                  b[rows]], axis=1)
        points[rows] = bezier_table(control[rows])

    build(first)
    # between two lines the control points lie within r of the corner, and so does the
    # curve (within their convex hull): only a corner next to an arc needs the check
    lines = batch.kinds == LINE
    pending = first[~(lines[:-1] & lines[1:])]
    for attempt in range(HANDLE_HALVINGS):
        if not pending.size:
            break
        reach = _reach(control[pending], points[pending], corners[pending])
        pending = pending[reach > radii[pending] * (1 + 1e-9)]
        if pending.size and attempt < HANDLE_HALVINGS - 1:
            k[pending] *= 0.5
            build(pending)
    arcs = arc_table(points)
    lengths = arcs[:, -1]
    # each table over its length, as Blend._set divides it (BLEND_W for a blend of none)
    tables = np.where(lengths[:, None] > 0, arcs / np.where(lengths > 0, lengths, 1.0)[:, None],
                      BLEND_W)
    angles = np.linalg.norm(turns, axis=1)
    return [Blend.made(c, r, t, length, table, angle) for c, r, t, length, table, angle in
            zip(control, rot_a, turns, lengths.tolist(), tables, angles.tolist(),
                strict=True)], corners


def _reach(control, points, corners) -> np.ndarray:
    """(K,) the largest distance from its corner of each blend's points evenly spread along
    its length (as Blend.points gives them), from its points along w (K, BLEND_TABLE, 3)."""
    tables = arc_table(points)
    ends = tables[:, -1:]
    tables = np.where(ends > 0, tables / np.where(ends > 0, ends, 1.0), BLEND_W)
    rows = np.repeat(np.arange(len(control)), BLEND_TABLE)
    w = table_params(tables, rows, np.tile(BLEND_W, len(control)))
    even = bezier(control[:, None], w.reshape(len(control), BLEND_TABLE))
    return np.linalg.norm(even - corners[:, None], axis=2).max(axis=1)
