"""The tool's orientation along a chain of blended moves, continuous in its turn rate.

Each move turns by its own interpolation (a line's SLERP, an arc's mode), as a
function of the distance sigma along the programmed moves. In each corner an
orientation zone of radius r_o >= the position zone r (as RAPID's zonedata
pzone_ori; by default 1.5 r, as its predefined zN) leaves the first move's
orientation r_o before the corner and joins the second's r_o after it. Inside,
the first move's interpolation carried on, R_a(sigma), is corrected by E:

    R(sigma) = R_a(sigma) E(x),  E(x) cubic Bezier in SO(3) (De Casteljau with
    geodesics) from I, with I as its first handle, to D = R_a^T R_b at the zone's end,

its last handle carrying the rate of R_a^T R_b there: the orientation and its
rate in sigma are continuous, and where the two moves' interpolations agree
(two quarters of one circle in PATH mode, a turn about one axis carried on) E is
the identity and the zone follows them exactly (a Bezier through the
orientations themselves let a 20 deg tilt toward a circle's centre drift by
0.24 deg in a 20 mm zone). About one axis it is the parabolic blend of the two
turn rates. r_o is clamped to half of either move, so zones never overlap.

Along the chain the TCP's own arc length runs through the position blends,
which are shorter than the 2 r of the moves they replace; there sigma follows
the blend's length l on sigma = sigma_0 + l + (2 r - L)(3 x^2 - 2 x^3), x = l / L,
whose slope is 1 at both ends: the orientation is continuous in its rate along
the path too, so a joint's velocity has no step at any zone edge.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from motion.curves import LinePiece

# RAPID's predefined zones have an orientation zone about 1.5 times the TCP's (z10: 15 mm).
DEFAULT_ORI_ZONE_SHARE = 1.5
# The step [m of sigma] of the central differences giving a move's turn rate at a zone edge.
RATE_STEP_M = 1e-6


def orientation_radii(pieces, radii_m, ori_zones_m) -> np.ndarray:
    """(P - 1,) orientation zone radius [m] at each corner: the programmed one (None: 1.5 r),
    at least the position zone r, at most half of either move; 0 where r is 0 (a stop)."""
    lengths = np.array([p.length_m for p in pieces])
    half = 0.5 * np.minimum(lengths[:-1], lengths[1:])
    out = np.zeros(len(radii_m))
    for k, (r, wanted) in enumerate(zip(radii_m, ori_zones_m, strict=True)):
        if r > 0:
            wanted = DEFAULT_ORI_ZONE_SHARE * r if wanted is None else wanted
            out[k] = min(max(wanted, r), half[k])
    return out


def geodesic(a, b, x) -> np.ndarray:
    """(N, 3, 3): from rotations a to b ((N, 3, 3) or (3, 3)), the share x (N,) of the way."""
    turn = Rotation.from_matrix(np.swapaxes(a, -1, -2) @ b).as_rotvec()
    return a @ Rotation.from_rotvec(np.asarray(x, float)[:, None] * turn).as_matrix()


class OrientationProfile:
    """The orientation as a function of sigma [m] along the programmed moves of one run.

    Evaluated in batches (a run may have thousands of moves): the lines' SLERPs at once,
    every zone's De Casteljau at once; only arcs one by one."""

    def __init__(self, pieces, ori_radii_m):
        self.pieces = tuple(pieces)
        lengths = np.array([p.length_m for p in pieces])
        self.starts = np.concatenate([[0.0], np.cumsum(lengths)])
        self.radii = np.asarray(ori_radii_m, float)
        self._lines = np.array([isinstance(p, LinePiece) for p in pieces], bool)
        self._line_start = np.array([p.start[:3, :3] if isinstance(p, LinePiece) else np.eye(3)
                                     for p in pieces])
        self._line_turn = np.array([p.rotvec if isinstance(p, LinePiece) else np.zeros(3)
                                    for p in pieces])
        self._zoned = np.flatnonzero(self.radii > 0)
        self.handles = np.zeros((len(self.radii), 4, 3, 3))
        if self._zoned.size:
            self.handles[self._zoned] = self._handles(self._zoned)

    def _move_rotation(self, move, sigma) -> np.ndarray:
        """(N, 3, 3): move[j]'s own interpolation at sigma[j] (carried on past its ends)."""
        move, sigma = np.asarray(move, int), np.asarray(sigma, float)
        u = (sigma - self.starts[move]) / (self.starts[move + 1] - self.starts[move])
        out = np.zeros((len(sigma), 3, 3))
        lines = self._lines[move]
        if lines.any():
            m = move[lines]
            turn = Rotation.from_rotvec(u[lines, None] * self._line_turn[m]).as_matrix()
            out[lines] = self._line_start[m] @ turn
        for i in np.unique(move[~lines]):
            rows = move == i
            out[rows] = self.pieces[i].rotation(u[rows])
        return out

    def _handles(self, corners) -> np.ndarray:
        """(K, 4, 3, 3) the control rotations of the corrections E of the zones at these
        corners: I, I, D exp(-h rho), D; D = R_a^T R_b at the zone's end, rho its rate."""
        end = self.starts[corners + 1] + self.radii[corners]
        h = (2.0 * self.radii[corners] / 3.0)[:, None]

        def discrepancy(sigma):
            return _relative(self._move_rotation(corners, sigma),
                             self._move_rotation(corners + 1, sigma))

        d = discrepancy(end)
        rho = _log(discrepancy(end - RATE_STEP_M), discrepancy(end + RATE_STEP_M)) \
            / (2 * RATE_STEP_M)
        d1 = d @ Rotation.from_rotvec(-h * rho).as_matrix()
        eye = np.broadcast_to(np.eye(3), d.shape)
        return np.stack([eye, eye, d1, d], axis=1)

    def rotation(self, sigma) -> np.ndarray:
        """(N, 3, 3) for sigma (N,) [m], clamped to the run."""
        sigma = np.clip(np.asarray(sigma, float), 0.0, self.starts[-1])
        out = np.zeros((len(sigma), 3, 3))
        move = np.clip(np.searchsorted(self.starts, sigma, side="right") - 1, 0,
                       len(self.pieces) - 1)
        zoned = np.zeros(len(sigma), bool)
        nearest = np.zeros(len(sigma), int)
        if len(self.radii):
            # the corner each sigma is nearest: the zone it may lie in
            index = np.rint(np.interp(sigma, self.starts, np.arange(len(self.starts))))
            nearest = np.clip(index.astype(int) - 1, 0, len(self.radii) - 1)
            zoned = np.abs(sigma - self.starts[nearest + 1]) < self.radii[nearest]
        if (~zoned).any():
            out[~zoned] = self._move_rotation(move[~zoned], sigma[~zoned])
        if zoned.any():
            k = nearest[zoned]
            x = (sigma[zoned] - (self.starts[k + 1] - self.radii[k])) / (2 * self.radii[k])
            c = self.handles[k]
            p01, p12, p23 = (geodesic(c[:, j], c[:, j + 1], x) for j in range(3))
            correction = geodesic(geodesic(p01, p12, x), geodesic(p12, p23, x), x)
            out[zoned] = self._move_rotation(k, sigma[zoned]) @ correction
        return out


def _relative(a, b) -> np.ndarray:
    """(N, 3, 3) a^T b."""
    return np.swapaxes(a, -1, -2) @ b


def _log(a, b) -> np.ndarray:
    """(N, 3) the rotation vectors of a^T b, a and b (N, 3, 3)."""
    return Rotation.from_matrix(_relative(a, b)).as_rotvec()


def blend_sigma(length_m, span_m, x) -> np.ndarray:
    """Sigma gone along a piece of TCP length L replacing ``span_m`` of the moves, at the
    share x of its length: linear when they agree, else slope 1 per metre at both ends."""
    x = np.asarray(x, float)
    return length_m * x + (span_m - length_m) * (3 * x**2 - 2 * x**3)
