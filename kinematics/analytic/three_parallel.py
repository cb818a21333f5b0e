"""6R with axes 2, 3, 4 parallel (UR, Kinova Gen3 lite, Doosan class), any wrist offsets.

Product of exponentials (H, P at q = 0, IK-Geo's notation), h the common
direction of axes 2..4, R06 = R_T R_M^T and p16 = p_T - p_01 - R06 p_6T. Rotations
about h leave h^T unchanged, so projecting on h removes theta2..theta4:

  (A)  h^T R1^T p16     = h^T (p12 + p23 + p34 + p45) + h^T R5 p56
  (B)  h^T R1^T R06 h6  = h^T R5 h6

Each side is affine in (cos, sin) of its angle: P x + r = Q y with x, y the
unit vectors of theta1, theta5 and Q constant for the robot (IK-Geo's
subproblem 6). Q of rank 2 (offset wrists): y = Q^-1 (P x + r) and |y| = 1 is a
degree-2 trigonometric polynomial in theta1 (up to four roots). Rank 1 (the UR
class, whose axes 5 and 6 meet): a left null vector of Q leaves a sinusoid in
theta1 (subproblem 4), then a row of Q a sinusoid in theta5. Then theta6 by
subproblem 1 (h^T R1^T R06 = h^T R5 R6), theta2 + theta3 + theta4 from the
rotation about h, theta3 from the planar distance (subproblem 3) and theta2 by
subproblem 1. Up to 8 solutions. Where the target leaves an angle free (theta6
when R5 h6 is along h, theta2 with the arm folded onto axis 2, theta1 on the
shoulder singularity) it is taken from the reference, as the wrist class does.

Singular targets (theta5 = 0 or pi: axis 6 parallel to axes 2..4, a self-motion; the
elbow stretched or folded) make theta1, theta5 or theta3 double roots, accurate only to
~sqrt(eps): the wrist is then read as singular below WRIST_FREE (theta6 from the reference
first), and such candidates get a few Newton steps on the chain's FK (:func:`polish`),
whose null-space part slides a candidate next to the reference onto it.

Labels: bit 0 the sign of the theta1 equation's slope at its root, bit 1 elbow
(sin of theta3 from straight, as the other classes), bit 2 the sign of the
slope of h^T R5 h6 in theta5.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)
from kinematics.analytic import layout as L
from kinematics.analytic.roots import FREE_AXIS_EPS, _solve_sinusoid, _trig2_roots

SHOULDER_BIT = 1
ELBOW_BIT = 2
WRIST_BIT = 4


@numba.njit(cache=True, error_model="numpy", inline="always")
def _vec(g, start, row):
    i = start + 3 * row
    return g[i], g[i + 1], g[i + 2]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _cross(u, v):
    return u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _add(u, v, f):
    """u + f v"""
    return u[0] + f * v[0], u[1] + f * v[1], u[2] + f * v[2]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _rot(k, c, s, v):
    """Rodrigues: rot(k, t) v from c = cos t, s = sin t."""
    f = (k[0] * v[0] + k[1] * v[1] + k[2] * v[2]) * (1.0 - c)
    x = _cross(k, v)
    return (f * k[0] + c * v[0] + s * x[0], f * k[1] + c * v[1] + s * x[1],
            f * k[2] + c * v[2] + s * x[2])


@numba.njit(cache=True, error_model="numpy", inline="always")
def _mat_vec(m, v):
    return (m[0, 0] * v[0] + m[0, 1] * v[1] + m[0, 2] * v[2],
            m[1, 0] * v[0] + m[1, 1] * v[1] + m[1, 2] * v[2],
            m[2, 0] * v[0] + m[2, 1] * v[1] + m[2, 2] * v[2])


@numba.njit(cache=True, error_model="numpy", inline="always")
def _mat_t_vec(m, v):
    return (m[0, 0] * v[0] + m[1, 0] * v[1] + m[2, 0] * v[2],
            m[0, 1] * v[0] + m[1, 1] * v[1] + m[2, 1] * v[2],
            m[0, 2] * v[0] + m[1, 2] * v[1] + m[2, 2] * v[2])


@numba.njit(cache=True, error_model="numpy")
def _wrap(t):
    if t > math.pi:
        return t - 2.0 * math.pi
    if t <= -math.pi:
        return t + 2.0 * math.pi
    return t


# Below this |R5 h6 across h6| the wrist counts as singular (axis 6 parallel to axes 2..4,
# a self-motion): theta6 is taken from the reference first. Near such a target theta1 and
# theta5 come from double roots, good only to ~sqrt(eps), so the computed |a6p| is ~1e-8
# even on the exact singularity: FREE_AXIS_EPS would read noise as an angle.
WRIST_FREE = 1e-6
# A candidate this close to a double root (a sinusoid's ratio within NEAR_DOUBLE of +-1, the
# wrist within sqrt(NEAR_DOUBLE) of singular) is polished by Newton on the chain's FK.
NEAR_DOUBLE = 1e-8
# What a polished candidate must reach to keep theta6 from the reference [m, rad], and to be
# returned at all (batch's check asks for the same 1e-9).
POLISHED = 1e-11
KEPT = 1e-9
POLISH_STEPS = 4
POLISH_RCOND = 1e-7
# Only a candidate this close to the reference slides along the null space towards it (one
# that drifted along a self-motion); a far branch's null direction is no self-motion.
SLIDE_RAD = 1e-2


@numba.njit(cache=True, error_model="numpy")
def _near_double(c_cos, c_sin, rhs):
    amplitude = math.hypot(c_cos, c_sin)
    return amplitude > 0.0 and 1.0 - abs(rhs) / amplitude < NEAR_DOUBLE


@numba.njit(cache=True, error_model="numpy")
def _pose_error(g, theta, target, jac, err):
    """err (6,) = target - FK(theta) on the solver chain (position; rotation vector, small
    angles) and, into jac (6, 6), the geometric Jacobian. Returns (|dp|, |dr|)."""
    r = np.eye(3)
    p = np.empty(3)
    for k in range(3):
        p[k] = g[L.SP + k]
    axes = np.empty((6, 3))
    origins = np.empty((6, 3))
    for i in range(6):
        hi = _vec(g, L.SH, i)
        w = _mat_vec(r, hi)
        for k in range(3):
            axes[i, k] = w[k]
            origins[i, k] = p[k]
        c, s = math.cos(theta[i]), math.sin(theta[i])
        # r = r rot(hi, theta_i): rotate each row of r (as r^T's columns) backwards
        for row in range(3):
            v = _rot(hi, c, -s, (r[row, 0], r[row, 1], r[row, 2]))
            r[row, 0], r[row, 1], r[row, 2] = v[0], v[1], v[2]
        step = _mat_vec(r, _vec(g, L.SP, i + 1))
        for k in range(3):
            p[k] += step[k]
    for i in range(6):
        arm = (p[0] - origins[i, 0], p[1] - origins[i, 1], p[2] - origins[i, 2])
        w = (axes[i, 0], axes[i, 1], axes[i, 2])
        v = _cross(w, arm)
        for k in range(3):
            jac[k, i] = v[k]
            jac[3 + k, i] = w[k]
    # R_tcp = r R_M; rotation error from R_T R_tcp^T
    m = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            value = 0.0
            for k in range(3):
                tcp_jk = (r[j, 0] * g[L.SRM + k] + r[j, 1] * g[L.SRM + 3 + k]
                          + r[j, 2] * g[L.SRM + 6 + k])
                value += target[i, k] * tcp_jk
            m[i, j] = value
    for k in range(3):
        err[k] = target[k, 3] - p[k]
    err[3] = 0.5 * (m[2, 1] - m[1, 2])
    err[4] = 0.5 * (m[0, 2] - m[2, 0])
    err[5] = 0.5 * (m[1, 0] - m[0, 1])
    return (math.sqrt(err[0] ** 2 + err[1] ** 2 + err[2] ** 2),
            math.sqrt(err[3] ** 2 + err[4] ** 2 + err[5] ** 2))


@numba.njit(cache=True, error_model="numpy")
def polish(g, theta, target, ref):
    """Newton steps on the solver chain's FK from a closed-form candidate near a double root;
    theta (6,) is updated in place. Each step is the minimum-norm correction plus, along the
    Jacobian's null space (a singular chain's self-motion), the move towards ``ref``: on a
    self-motion a candidate next to the reference slides to the reference's point of it.
    Directions weaker than POLISH_RCOND count as null (a candidate off a singular target by
    ~sqrt(eps) has one).
    Returns the position and rotation errors left [m, rad]."""
    jac = np.empty((6, 6))
    err = np.empty(6)
    toward = np.empty(6)
    for k in range(POLISH_STEPS):
        _pose_error(g, theta, target, jac, err)
        gap = 0.0
        for i in range(6):
            toward[i] = _wrap(ref[i] - theta[i])
            gap = max(gap, abs(toward[i]))
        step = np.linalg.lstsq(jac, err, POLISH_RCOND)[0]
        for i in range(6):
            theta[i] += step[i]
        if gap < SLIDE_RAD and k < POLISH_STEPS - 1:
            # (I - J+ J) toward: the part of the move that leaves the pose alone (to first
            # order; the next steps take out the rest)
            back = np.linalg.lstsq(jac, jac @ toward, POLISH_RCOND)[0]
            for i in range(6):
                theta[i] += toward[i] - back[i]
    return _pose_error(g, theta, target, jac, err)


@numba.njit(cache=True, error_model="numpy")
def solve_three_parallel(g, target, ref, out, labels, r06, roots):
    """All q (up to 8 x 6, POE joint angles of the solver chain) reaching ``target`` (4, 4).

    ``ref`` (6,) fills free angles; ``r06`` (3, 3) and ``roots`` (8,) are scratch.
    Returns the count.
    """
    for i in range(3):
        for j in range(3):
            r06[i, j] = (target[i, 0] * g[L.SRM + 3 * j] + target[i, 1] * g[L.SRM + 3 * j + 1]
                         + target[i, 2] * g[L.SRM + 3 * j + 2])
    h1, h, h5, h6 = _vec(g, L.SH, 0), _vec(g, L.SH, 1), _vec(g, L.SH, 4), _vec(g, L.SH, 5)
    p01, p12 = _vec(g, L.SP, 0), _vec(g, L.SP, 1)
    p23, p34, p45, p56 = _vec(g, L.SP, 2), _vec(g, L.SP, 3), _vec(g, L.SP, 4), _vec(g, L.SP, 5)
    tool = _mat_vec(r06, _vec(g, L.SP, 6))
    p16 = (target[0, 3] - p01[0] - tool[0], target[1, 3] - p01[1] - tool[1],
           target[2, 3] - p01[2] - tool[2])
    v = _mat_vec(r06, h6)
    u1 = _add((0.0, 0.0, 0.0), h1, _dot(h1, h))
    u2 = _add(h, u1, -1.0)
    u3 = _cross(h1, h)
    # P x + r = Q y
    pa0, pa1, ra = _dot(p16, u2), _dot(p16, u3), _dot(p16, u1) - g[L.CONST_A]
    pb0, pb1, rb = _dot(v, u2), _dot(v, u3), _dot(v, u1) - g[L.CONST_B]
    q00, q01, q10, q11 = g[L.Q], g[L.Q + 1], g[L.Q + 2], g[L.Q + 3]
    scale = 1.0 + math.sqrt(_dot(p16, p16))
    s3, s4 = g[L.SIGN + 2], g[L.SIGN + 3]

    count = 0
    # (theta1, theta5, labels) candidates, at most 4
    n_pairs = 0
    pairs = roots  # rows: t1 in [0:4], t5 in [4:8]
    pair_labels = 0  # bits packed 2 per pair: shoulder, wrist
    pair_near = 0  # bit i: pair i comes from a double root (polish its solutions)
    if g[L.RANK] > 1.5:
        i00, i01, i10, i11 = g[L.QINV], g[L.QINV + 1], g[L.QINV + 2], g[L.QINV + 3]
        g00, g01 = i00 * pa0 + i01 * pb0, i00 * pa1 + i01 * pb1
        g10, g11 = i10 * pa0 + i11 * pb0, i10 * pa1 + i11 * pb1
        y0, y1 = i00 * ra + i01 * rb, i10 * ra + i11 * rb
        a00 = g00 * g00 + g10 * g10
        a11 = g01 * g01 + g11 * g11
        a01 = g00 * g01 + g10 * g11
        k = np.empty(5)
        k[0] = 0.5 * (a00 + a11) + y0 * y0 + y1 * y1 - 1.0
        k[1] = 2.0 * (g00 * y0 + g10 * y1)
        k[2] = 2.0 * (g01 * y0 + g11 * y1)
        k[3] = 0.5 * (a00 - a11)
        k[4] = a01
        t1s = np.empty(4)
        n1 = _trig2_roots(k, t1s)
        for i in range(n1):
            t1 = t1s[i]
            c1, s1 = math.cos(t1), math.sin(t1)
            slope = (-k[1] * s1 + k[2] * c1 - 2.0 * k[3] * math.sin(2.0 * t1)
                     + 2.0 * k[4] * math.cos(2.0 * t1))
            e0 = g00 * c1 + g01 * s1 + y0
            e1 = g10 * c1 + g11 * s1 + y1
            pairs[n_pairs] = t1
            pairs[4 + n_pairs] = math.atan2(e1, e0)
            if slope < 0.0:
                pair_labels |= 1 << (2 * n_pairs)
            if abs(slope) < math.sqrt(NEAR_DOUBLE) * (abs(k[0]) + abs(k[1]) + abs(k[2])
                                                      + abs(k[3]) + abs(k[4])):
                pair_near |= 1 << n_pairs
            n_pairs += 1
    else:
        n0, n1v = g[L.QN], g[L.QN + 1]
        c_cos, c_sin = n0 * pa0 + n1v * pb0, n0 * pa1 + n1v * pb1
        rhs = -(n0 * ra + n1v * rb)
        t1s = np.empty(2)
        if math.hypot(c_cos, c_sin) < FREE_AXIS_EPS * scale:
            # theta1 free (shoulder singular): keep the reference where the equation holds
            n1 = 0
            if abs(rhs) < 1e-9 * scale:
                t1s[0] = ref[0]
                n1 = 1
        else:
            n1 = _solve_sinusoid(c_cos, c_sin, rhs, t1s, 0)
        m = int(g[L.QROW])
        qm0, qm1 = (q00, q01) if m == 0 else (q10, q11)
        pm0, pm1, rm = (pa0, pa1, ra) if m == 0 else (pb0, pb1, rb)
        t5s = np.empty(2)
        for i in range(n1):
            t1 = t1s[i]
            c1, s1 = math.cos(t1), math.sin(t1)
            slope = -c_cos * s1 + c_sin * c1
            rhs5 = pm0 * c1 + pm1 * s1 + rm
            near = _near_double(c_cos, c_sin, rhs) or _near_double(qm0, qm1, rhs5)
            n5 = _solve_sinusoid(qm0, qm1, rhs5, t5s, 0)
            for j in range(n5):
                pairs[n_pairs] = t1
                pairs[4 + n_pairs] = t5s[j]
                if slope < 0.0:
                    pair_labels |= 1 << (2 * n_pairs)
                if near:
                    pair_near |= 1 << n_pairs
                n_pairs += 1

    a3 = _add(p23, h, -_dot(p23, h))
    b3 = _add(p34, h, -_dot(p34, h))
    hb = _cross(h, b3)
    cos_coeff = 2.0 * _dot(a3, b3)
    sin_coeff = 2.0 * s3 * _dot(a3, hb)
    base3 = _dot(a3, a3) + _dot(b3, b3)
    e = _vec(g, L.E, 0)
    t3s = np.empty(2)
    for i in range(n_pairs):
        t1, t5 = pairs[i], pairs[4 + i]
        c1, s1, c5, s5 = math.cos(t1), math.sin(t1), math.cos(t5), math.sin(t5)
        label = SHOULDER_BIT if pair_labels & (1 << (2 * i)) else 0
        if -q10 * s5 + q11 * c5 < 0.0:
            label |= WRIST_BIT
        r1h = (u1[0] + c1 * u2[0] + s1 * u3[0], u1[1] + c1 * u2[1] + s1 * u3[1],
               u1[2] + c1 * u2[2] + s1 * u3[2])
        a6 = _mat_t_vec(r06, r1h)
        b6 = _rot(h5, c5, -s5, h)
        a6p = _add(a6, h6, -_dot(a6, h6))
        b6p = _add(b6, h6, -_dot(b6, h6))
        wrist = _dot(a6p, a6p)
        near = (pair_near >> i) & 1 == 1 or wrist < NEAR_DOUBLE
        # On (or next to) the wrist singularity first theta6 from the reference: the
        # current configuration lies on the self-motion. Kept when every solution it gives
        # polishes onto the target; else theta6 as computed.
        attempts = 2 if wrist < WRIST_FREE * WRIST_FREE else 1
        first = count
        for attempt in range(attempts):
            count = first
            if attempt == 0 and attempts == 2:
                t6 = ref[5]
            elif wrist < FREE_AXIS_EPS * FREE_AXIS_EPS:
                t6 = ref[5]  # R5 h6 along h: theta4 + theta6 fixed, theta6 free
            else:
                t6 = math.atan2(_dot(h6, _cross(a6p, b6p)), _dot(a6p, b6p))
            c6, s6 = math.cos(t6), math.sin(t6)
            # R234 = R1^T R06 R6^T R5^T, read as the angle it turns e by about h
            me = _rot(h1, c1, -s1, _mat_vec(r06, _rot(h6, c6, -s6, _rot(h5, c5, -s5, e))))
            t234 = math.atan2(_dot(h, _cross(e, me)), _dot(e, me))
            c234, s234 = math.cos(t234), math.sin(t234)
            w = _rot(h, c234, s234, _add(p45, _rot(h5, c5, s5, p56), 1.0))
            delta = _add(_add(_rot(h1, c1, -s1, p16), p12, -1.0), w, -1.0)
            delta = _add(delta, h, -_dot(delta, h))
            rhs3 = _dot(delta, delta) - base3
            near3 = near or _near_double(cos_coeff, sin_coeff, rhs3)
            n3 = _solve_sinusoid(cos_coeff, sin_coeff, rhs3, t3s, 0)
            amplitude3 = math.hypot(cos_coeff, sin_coeff)
            if n3 == 0 and near and abs(rhs3) < (1.0 + math.sqrt(NEAR_DOUBLE)) * amplitude3:
                # the elbow stretched or folded, pushed just past it by the double roots'
                # error: its one root, for the polish to settle
                t3s[0] = math.atan2(sin_coeff, cos_coeff) + (0.0 if rhs3 > 0.0 else math.pi)
                n3 = 1
            reached = n3 > 0
            for j in range(n3):
                t3 = t3s[j]
                c3, s3v = math.cos(t3), math.sin(t3)
                lab = label
                if -cos_coeff * s3v + sin_coeff * c3 < 0.0:
                    lab |= ELBOW_BIT
                v2 = _add(a3, _rot(h, c3, s3 * s3v, b3), 1.0)
                if _dot(v2, v2) < FREE_AXIS_EPS * FREE_AXIS_EPS:
                    t2 = ref[1]  # the arm folded onto axis 2
                else:
                    t2 = math.atan2(_dot(h, _cross(v2, delta)), _dot(v2, delta))
                out[count, 0] = t1
                out[count, 1] = t2
                out[count, 2] = t3
                out[count, 3] = s4 * (t234 - t2 - s3 * t3)
                out[count, 4] = t5
                out[count, 5] = t6
                if near3:
                    ep, er = polish(g, out[count], target, ref)
                    if not (ep < POLISHED and er < POLISHED):
                        reached = False
                    if not (ep < KEPT and er < KEPT):
                        continue  # the double roots' error did not settle: no solution
                out[count, 0] = _wrap(out[count, 0])
                out[count, 3] = _wrap(out[count, 3])
                labels[count] = lab
                count += 1
            if reached:
                break
    return count

