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

from motion.curves import BLEND_TABLE, Blend, Trimmed

# Zones shorter than this are no zone: the moves stop at their point [m].
MIN_ZONE_M = 1e-5
# A corner that turns back by more than this [deg] stops: no curve within r turns the TCP
# round without stopping (a reversal has none at all).
MAX_BLEND_TURN_DEG = 150.0
HANDLE = 2.0 / 3.0
HANDLE_HALVINGS = 8


def effective_radii(pieces, zones_m) -> np.ndarray:
    """(P - 1,) blend radius [m] at each corner: the zone, clamped to half of either move;
    0 (stop there) where it turns back by more than :data:`MAX_BLEND_TURN_DEG`."""
    lengths = np.array([p.length_m for p in pieces])
    zones = np.asarray(zones_m, float)
    radii = np.minimum(zones, 0.5 * np.minimum(lengths[:-1], lengths[1:]))
    one, zero = np.array([1.0]), np.array([0.0])
    turns = np.array([float(a.tangent(one)[0] @ b.tangent(zero)[0])
                      for a, b in zip(pieces, pieces[1:], strict=False)])
    sharp = turns < np.cos(np.radians(MAX_BLEND_TURN_DEG))
    return np.where((radii >= MIN_ZONE_M) & ~sharp, radii, 0.0)


def blended_pieces(pieces, radii_m) -> tuple[list, list[int], list[np.ndarray]]:
    """The pieces trimmed at their zones with a blend in each corner.

    radii_m: (P - 1,) from :func:`effective_radii`, all > 0. Returns the pieces,
    the move each belongs to (a blend: the move it leads into) and the corner
    points P.
    """
    out, owners, corners = [], [], []
    count = len(pieces)
    for i, piece in enumerate(pieces):
        before = radii_m[i - 1] if i > 0 else 0.0
        after = radii_m[i] if i < count - 1 else 0.0
        u0, u1 = before / piece.length_m if before else 0.0, 1.0 - (
            after / piece.length_m if after else 0.0)
        if u1 - u0 > 1e-12:
            out.append(piece if (u0, u1) == (0.0, 1.0) else Trimmed(piece, u0, u1))
            owners.append(i)
        if i < count - 1:
            nxt = pieces[i + 1]
            out.append(corner_blend(piece, nxt, radii_m[i]))
            owners.append(i + 1)
            corners.append(piece.position(np.array([1.0]))[0])
    return out, owners, corners


def corner_blend(first, second, radius_m) -> Blend:
    """The blend from the end of ``first`` to the start of ``second``, within r of the corner."""
    ua = np.array([1.0 - radius_m / first.length_m])
    ub = np.array([radius_m / second.length_m])
    a, ta, rot_a = first.position(ua)[0], first.tangent(ua)[0], first.rotation(ua)[0]
    b, tb, rot_b = second.position(ub)[0], second.tangent(ub)[0], second.rotation(ub)[0]
    corner = first.position(np.array([1.0]))[0]
    k = HANDLE * radius_m
    for _ in range(HANDLE_HALVINGS):
        blend = Blend(a, ta, b, tb, k, rot_a, rot_b)
        reach = np.linalg.norm(blend.position(np.linspace(0, 1, BLEND_TABLE)) - corner, axis=1)
        if reach.max() <= radius_m * (1 + 1e-9):
            return blend
        k *= 0.5
    return blend
