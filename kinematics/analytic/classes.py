"""Which closed form a 6R (or 3R) chain has, from its joint axes as lines in space.

A chain is described by its joint axes at q = 0 (a point and a direction each,
world frame) and the TCP pose at q = 0: the product-of-exponentials view of
IK-Geo and EAIK (``H`` = the directions, ``P`` = the offsets between points on
consecutive axes). From an MDH/DH table it is read off the frames at q = 0
(:func:`lines_of_mdh`), so every table of the same robot gives the same class.

Classes with a closed form (Pieper: three consecutive axes meeting in a point,
at infinity for parallel axes), tried in this order:

* ``SPHERICAL_WRIST``: axes 4, 5, 6 meet (the ER50, Puma, KUKA KR, ABB IRB class).
* ``SPHERICAL_BASE``: axes 1, 2, 3 meet (the Panda's first three, a 7-DOF arm with
  its last joint frozen); solved as the reversed chain, whose wrist is spherical.
* ``THREE_PARALLEL``: axes 2, 3, 4 parallel (UR, Kinova Gen3 lite, Doosan class),
  any wrist offsets (:mod:`kinematics.analytic.three_parallel`).
* ``THREE_PARALLEL_REVERSED``: axes 3, 4, 5 parallel, as the reversed chain.

Not covered, because no closed form exists for them: a chain whose only
structure is two intersecting axes at the base (IK-Geo's "two intersecting",
a 1-D search there) or two parallel ones; those stay numeric. (Two
intersecting axes inside one of the classes above are just a case of it.)

:func:`prepare` turns a class into the flat ``geometry`` array the compiled
solvers read (:mod:`kinematics.analytic.layout`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from kinematics.analytic import layout
from kinematics.analytic.numbers import GEOMETRY_EPS
from kinematics.analytic.position_chain import PositionCase, classify_position_chain
from kinematics.chain import MdhChain, rot_x_transform

# Structural rank of the wrist-coupling matrix of the three-parallel class (relative).
RANK_EPS = 1e-9


class ChainClass(enum.Enum):
    POSITION_3R = "3R positioning"
    SPHERICAL_WRIST = "spherical wrist (axes 4, 5, 6 meet)"
    SPHERICAL_BASE = "spherical base (axes 1, 2, 3 meet)"
    THREE_PARALLEL = "three parallel axes (2, 3, 4)"
    THREE_PARALLEL_REVERSED = "three parallel axes (3, 4, 5)"


KIND_CODE = {ChainClass.POSITION_3R: layout.KIND_POSITION,
             ChainClass.SPHERICAL_WRIST: layout.KIND_SPHERICAL,
             ChainClass.SPHERICAL_BASE: layout.KIND_SPHERICAL,
             ChainClass.THREE_PARALLEL: layout.KIND_PARALLEL,
             ChainClass.THREE_PARALLEL_REVERSED: layout.KIND_PARALLEL}
REVERSED = {ChainClass.SPHERICAL_BASE, ChainClass.THREE_PARALLEL_REVERSED}


@dataclass(frozen=True)
class Lines:
    """Joint axes at q = 0 in the world frame and the TCP pose there."""

    origins: np.ndarray  # (n, 3) a point on each axis [m]
    directions: np.ndarray  # (n, 3) unit directions
    end: np.ndarray  # (4, 4) world -> TCP at q = 0

    @property
    def n(self) -> int:
        return len(self.origins)


@dataclass(frozen=True)
class PreparedChain:
    """A chain's closed form: its class and the flat array the kernels read."""

    kind: ChainClass
    geometry: np.ndarray  # (layout.SIZE,) float64


def lines_of_mdh(chain: MdhChain) -> Lines:
    frame = chain.pre.copy()
    origins, directions = [], []
    for alpha, a, d, offset in zip(chain.alpha, chain.a, chain.d, chain.offset):
        frame = frame @ rot_x_transform(alpha, a) @ _rz_tz(offset, d)
        origins.append(frame[:3, 3].copy())
        directions.append(frame[:3, 2].copy())
    return Lines(np.array(origins), np.array(directions), frame @ chain.post)


def lines_of_poe(H, P, R_6T=None) -> Lines:
    """H (3, n) unit axes, P (3, n + 1) offsets p_01 .. p_nT, R_6T the TCP rotation at q = 0."""
    H = np.asarray(H, float)
    P = np.asarray(P, float)
    n = H.shape[1]
    if H.shape != (3, n) or P.shape != (3, n + 1):
        raise ValueError(f"H must be (3, n) and P (3, n + 1), got {H.shape} and {P.shape}")
    origins = np.cumsum(P[:, :n].T, axis=0)
    end = np.eye(4)
    end[:3, :3] = np.eye(3) if R_6T is None else np.asarray(R_6T, float)
    end[:3, 3] = origins[-1] + P[:, n]
    directions = H.T / np.linalg.norm(H.T, axis=1, keepdims=True)
    return Lines(origins, directions, end)


def reversed_lines(lines: Lines) -> Lines:
    """The chain run backwards: T(q)^-1 = M^-1 exp(-xi_n q_n) ... exp(-xi_1 q_1), each axis
    seen from the TCP at q = 0 and turned round, so that the same q solves it."""
    inv = _rigid_inverse(lines.end)
    origins = lines.origins @ inv[:3, :3].T + inv[:3, 3]
    directions = -(lines.directions @ inv[:3, :3].T)
    return Lines(origins[::-1].copy(), directions[::-1].copy(), inv)


def poe_of_lines(lines: Lines) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """H (n, 3), P (n + 1, 3) and the TCP rotation at q = 0, with the point on each axis
    chosen where it meets the next (else the previous) axis, so that intersecting axes
    have zero offset between them (IK-Geo's and EAIK's remodelling)."""
    n = lines.n
    points = np.empty((n, 3))
    for i in range(n):
        o, z = lines.origins[i], lines.directions[i]
        found = None
        for j in (i + 1, i - 1):
            if 0 <= j < n:
                near, _, gap, parallel = closest_points(o, z, lines.origins[j],
                                                        lines.directions[j])
                if not parallel and gap < GEOMETRY_EPS:
                    found = near
                    break
        if found is None and i + 1 < n:
            near, _, _, parallel = closest_points(o, z, lines.origins[i + 1],
                                                  lines.directions[i + 1])
            if not parallel:
                found = near
        if found is None:  # parallel to the next axis: the foot of the previous point
            previous = points[i - 1] if i > 0 else np.zeros(3)
            found = o + np.dot(previous - o, z) * z
        points[i] = found
    P = np.empty((n + 1, 3))
    P[0] = points[0]
    P[1:n] = np.diff(points, axis=0)
    P[n] = lines.end[:3, 3] - points[-1]
    return lines.directions.copy(), P, lines.end[:3, :3].copy()


def closest_points(o1, z1, o2, z2):
    """Closest points of two lines, their distance, and whether the lines are parallel."""
    w = o1 - o2
    b = float(np.dot(z1, z2))
    denom = 1.0 - b * b
    if denom < GEOMETRY_EPS**2:
        foot = o2 + np.dot(o1 - o2, z2) * z2
        return o1.copy(), foot, float(np.linalg.norm(o1 - foot)), True
    d, e = float(np.dot(z1, w)), float(np.dot(z2, w))
    s = (b * e - d) / denom
    t = (e - b * d) / denom
    p1, p2 = o1 + s * z1, o2 + t * z2
    return p1, p2, float(np.linalg.norm(p1 - p2)), False


def lines_to_mdh(lines: Lines) -> MdhChain | None:
    """An MDH chain with the same FK (theta = q + offset), or None when two consecutive axes
    coincide. Frame i sits where the common normal to axis i + 1 leaves axis i (x_i along it);
    frame 0 is frame 1 at q = 0; the last frame takes the previous x axis."""
    n = lines.n
    z = lines.directions / np.linalg.norm(lines.directions, axis=1, keepdims=True)
    origin = np.empty((n, 3))
    x = np.empty((n, 3))
    hit = np.empty((n, 3))  # where the common normal from the previous axis lands
    hit[0] = lines.origins[0] + np.dot(-lines.origins[0], z[0]) * z[0]
    for i in range(n - 1):
        foot, other, gap, parallel = closest_points(hit[i], z[i], lines.origins[i + 1], z[i + 1])
        if parallel:
            foot = hit[i]
            other = lines.origins[i + 1] + np.dot(foot - lines.origins[i + 1], z[i + 1]) * z[i + 1]
            gap = float(np.linalg.norm(other - foot))
            if gap < GEOMETRY_EPS:
                return None  # coincident axes
        origin[i] = foot
        if gap < GEOMETRY_EPS:
            x[i] = np.cross(z[i], z[i + 1])
            other = foot
        else:
            x[i] = other - foot
        x[i] /= np.linalg.norm(x[i])
        hit[i + 1] = other
    origin[n - 1] = hit[n - 1]
    x[n - 1] = x[n - 2]
    alpha, a, d, offset = (np.zeros(n) for _ in range(4))
    for i in range(1, n):
        alpha[i] = math.atan2(np.dot(np.cross(z[i - 1], z[i]), x[i - 1]), np.dot(z[i - 1], z[i]))
        a[i] = np.dot(hit[i] - origin[i - 1], x[i - 1])
        d[i] = np.dot(origin[i] - hit[i], z[i])
        offset[i] = math.atan2(np.dot(np.cross(x[i - 1], x[i]), z[i]), np.dot(x[i - 1], x[i]))
    frames = [_frame(origin[i], x[i], z[i]) for i in range(n)]
    post = _rigid_inverse(frames[-1]) @ lines.end
    return MdhChain(alpha, a, d, offset, frames[0], post)


def classify(H, P) -> ChainClass | None:
    """The closed-form class of a 6R chain given as H (3, 6), P (3, 7), or None."""
    return classify_lines(lines_of_poe(H, P))


def classify_lines(lines: Lines) -> ChainClass | None:
    found = _classify(lines)
    return None if found is None else found[0]


def prepare(H, P, R_6T=None) -> PreparedChain | None:
    """The closed form of a 6R chain (H (3, 6), P (3, 7); angles are the POE ones)."""
    lines = lines_of_poe(H, P, R_6T)
    return prepare_lines(lines, np.zeros(lines.n))


def prepare_lines(lines: Lines, offsets, mdh: MdhChain | None = None) -> PreparedChain | None:
    """The closed form of a chain whose joint i turns by theta_i = q_i + offsets_i.

    ``mdh``: the robot's own MDH chain; a spherical wrist it already expresses
    (a4 = a5 = d5 = 0) is solved on it as given, so its labels read as written.
    """
    found = _classify(lines, mdh)
    if found is None:
        return None
    kind, solver = found
    return PreparedChain(kind, _geometry(kind, solver, lines, np.asarray(offsets, float)))


def why_not(lines: Lines) -> str:
    """What keeps a chain with no closed form from one (an operator sentence)."""
    if lines.n not in (3, 6):
        return f"a closed form is built for 3 or 6 joints, this chain has {lines.n}"
    if lines.n == 3:
        return ("the first three axes are degenerate (J1 and J2 coincide, or J3 does not move "
                "the point)")
    return ("no three consecutive axes meet in a point or are parallel (the spherical-wrist, "
            "spherical-base and three-parallel classes); only those have a closed form here")


# ------------------------------------------------------------------ internals

def _classify(lines: Lines, mdh: MdhChain | None = None):
    """(class, solver description) or None. The description is an MdhChain (spherical and
    3R classes) or the POE (H, P, R) of the chain the solver runs on."""
    if lines.n == 3:
        chain = mdh if mdh is not None else lines_to_mdh(lines)
        if chain is None or _position_case(chain, chain.post[:3, 3]) is PositionCase.DEGENERATE:
            return None
        return ChainClass.POSITION_3R, chain
    if lines.n != 6:
        return None
    if mdh is not None and _mdh_spherical(mdh):
        return ChainClass.SPHERICAL_WRIST, mdh
    backwards = reversed_lines(lines)
    for kind, chain_lines in ((ChainClass.SPHERICAL_WRIST, lines),
                              (ChainClass.SPHERICAL_BASE, backwards)):
        if _meet(chain_lines, 3, 4, 5):
            chain = lines_to_mdh(chain_lines)
            if chain is not None and _mdh_spherical(chain):
                return kind, chain
    for kind, chain_lines in ((ChainClass.THREE_PARALLEL, lines),
                              (ChainClass.THREE_PARALLEL_REVERSED, backwards)):
        poe = poe_of_lines(chain_lines)
        if _three_parallel_ok(*poe):
            return kind, poe
    return None


def _mdh_spherical(chain: MdhChain) -> bool:
    eps = GEOMETRY_EPS
    if abs(chain.a[4]) > eps or abs(chain.a[5]) > eps or abs(chain.d[4]) > eps:
        return False
    if abs(math.sin(chain.alpha[4])) < eps or abs(math.sin(chain.alpha[5])) < eps:
        return False
    return _position_case(chain, chain.wrist_centre_in_frame3) is not PositionCase.DEGENERATE


def _position_case(chain: MdhChain, point) -> PositionCase:
    return classify_position_chain(chain.alpha, chain.a, chain.d, point).case


def _meet(lines: Lines, i, j, k) -> bool:
    """Consecutive axes i, j, k pass through one point, neither pair parallel (i and k may
    be aligned at q = 0: that depends on joint j, not on the structure)."""
    o, z = lines.origins, lines.directions
    p_ij, _, gap_ij, par_ij = closest_points(o[i], z[i], o[j], z[j])
    p_jk, _, gap_jk, par_jk = closest_points(o[j], z[j], o[k], z[k])
    if par_ij or par_jk or gap_ij > GEOMETRY_EPS or gap_jk > GEOMETRY_EPS:
        return False
    return float(np.linalg.norm(p_ij - p_jk)) < GEOMETRY_EPS


def _three_parallel_ok(H, P, R) -> bool:
    """Axes 2, 3, 4 parallel, distinct, and the rest such that the equations determine
    theta1 and theta5 (axis 1 and axis 5 not parallel to them)."""
    h = H[1]
    if any(np.linalg.norm(np.cross(h, H[i])) > GEOMETRY_EPS for i in (2, 3)):
        return False
    if any(np.linalg.norm(np.cross(h, H[i])) < GEOMETRY_EPS for i in (0, 4)):
        return False
    across = [P[i] - np.dot(P[i], h) * h for i in (2, 3)]  # links 2-3, 3-4 across the axes
    if min(np.linalg.norm(v) for v in across) < GEOMETRY_EPS:
        return False
    return _coupling(H, P)[1] > 0


def _coupling(H, P):
    """The constant 2x2 matrix Q that couples theta5 into the theta1 equations, its rank,
    the constants of those equations, a left null vector and the row to solve theta5 from."""
    h, h5, h6 = H[1], H[4], H[5]

    def row(w):
        along = h5 * np.dot(h5, w)
        return [np.dot(h, w - along), np.dot(h, np.cross(h5, w))], np.dot(h, along)

    (qa, ca), (qb, cb) = row(P[5]), row(h6)
    q = np.array([qa, qb])
    ca += np.dot(h, P[1] + P[2] + P[3] + P[4])
    norms = np.linalg.norm(q, axis=1)
    scale_len = max(1.0, float(np.abs(P).max()))
    if norms.max() < GEOMETRY_EPS * scale_len:
        return q, 0, ca, cb, np.zeros(2), 0
    det = abs(np.linalg.det(q))
    if norms.min() > GEOMETRY_EPS * scale_len and det > RANK_EPS * norms[0] * norms[1]:
        return q, 2, ca, cb, np.zeros(2), 0
    m = int(np.argmax(norms))
    column = int(np.argmax(np.abs(q[m])))
    null = np.array([q[1, column], -q[0, column]])
    return q, 1, ca, cb, null / np.linalg.norm(null), m


def _geometry(kind: ChainClass, solver, lines: Lines, offsets) -> np.ndarray:
    L = layout
    n = lines.n
    g = np.zeros(L.SIZE)
    g[L.KIND] = KIND_CODE[kind]
    g[L.REVERSED] = 1.0 if kind in REVERSED else 0.0
    g[L.NJ] = n
    perm = np.arange(n)[::-1] if kind in REVERSED else np.arange(n)
    g[L.PERM:L.PERM + n] = perm
    g[L.OFFSET:L.OFFSET + n] = offsets
    # The FK check runs on the original chain, in joint values q.
    ch, cp, crm = poe_of_lines(lines)
    g[L.CH:L.CH + 3 * n] = ch.ravel()
    g[L.CP:L.CP + 3 * (n + 1)] = cp.ravel()
    g[L.CRM:L.CRM + 9] = crm.ravel()
    if isinstance(solver, MdhChain):
        point = solver.post[:3, 3] if n == 3 else solver.wrist_centre_in_frame3
        g[L.CASE] = int(_position_case(solver, point))
        g[L.CA:L.CA + n] = np.cos(solver.alpha)
        g[L.SA:L.SA + n] = np.sin(solver.alpha)
        g[L.A:L.A + n] = solver.a
        g[L.D:L.D + n] = solver.d
        g[L.POINT:L.POINT + 3] = point
        g[L.PRE_INV:L.PRE_INV + 16] = _rigid_inverse(solver.pre).ravel()
        g[L.POST_INV:L.POST_INV + 16] = _rigid_inverse(solver.post).ravel()
        plain = np.array_equal(solver.pre, np.eye(4)) and np.array_equal(solver.post, np.eye(4))
        g[L.PLAIN] = 1.0 if plain else 0.0
        # theta_original[perm[k]] = theta_solver[k] + shift[k]
        g[L.SHIFT:L.SHIFT + n] = offsets[perm] - solver.offset
        g[L.VERIFY] = 1.0 if g[L.CASE] == PositionCase.GENERAL else 0.0
    else:
        H, P, R = solver
        q, rank, ca, cb, null, m = _coupling(H, P)
        g[L.PLAIN] = 0.0
        g[L.SH:L.SH + 18] = H.ravel()
        g[L.SP:L.SP + 21] = P.ravel()
        g[L.SRM:L.SRM + 9] = R.ravel()
        g[L.RANK], g[L.QROW], g[L.CONST_A], g[L.CONST_B] = rank, m, ca, cb
        g[L.Q:L.Q + 4] = q.ravel()
        g[L.QN:L.QN + 2] = null
        if rank == 2:
            g[L.QINV:L.QINV + 4] = np.linalg.inv(q).ravel()
        g[L.VERIFY] = 1.0 if rank == 2 else 0.0
        h = H[1]
        g[L.SIGN:L.SIGN + 6] = np.sign(H @ h)
        e = np.cross(h, [1.0, 0.0, 0.0])
        if np.linalg.norm(e) < 0.5:
            e = np.cross(h, [0.0, 1.0, 0.0])
        g[L.E:L.E + 3] = e / np.linalg.norm(e)
        g[L.SHIFT:L.SHIFT + n] = offsets[perm]
    direct = np.array_equal(perm, np.arange(n)) and not np.any(g[L.SHIFT:L.SHIFT + n])
    g[L.DIRECT] = 1.0 if direct else 0.0
    return g


def _frame(origin, x, z) -> np.ndarray:
    frame = np.eye(4)
    frame[:3, 0], frame[:3, 1], frame[:3, 2] = x, np.cross(z, x), z
    frame[:3, 3] = origin
    return frame


def _rz_tz(theta: float, d: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    transform = np.eye(4)
    transform[:2, :2] = [[c, -s], [s, c]]
    transform[2, 3] = d
    return transform


def _rigid_inverse(transform) -> np.ndarray:
    inv = np.eye(4)
    inv[:3, :3] = transform[:3, :3].T
    inv[:3, 3] = -transform[:3, :3].T @ transform[:3, 3]
    return inv
