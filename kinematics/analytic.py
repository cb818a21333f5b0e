"""Closed-form inverse kinematics, derived from a robot's MDH table.

Two classes of robot are solved exactly, with every branch:

* **3R positioning** (a leg's foot, an arm's wrist centre): any three revolute
  joints whose first two axes are not coincident. Following Craig (Introduction
  to Robotics, section 4.7), the target's distance from the first axis and its
  height along it give two equations in theta2 and theta3; eliminating theta2
  leaves one equation in theta3 alone. It is affine in (cos, sin) when a1 = 0 or
  sin(alpha1) = 0, quadratic in one sinusoid when J2 is parallel to J3 (the
  industrial arms), and a trigonometric polynomial of degree 2 otherwise, whose
  (at most four) roots are the unit-circle eigenvalues of its companion matrix.
* **6R with a spherical wrist** (a4 = a5 = d5 = 0 in MDH): the wrist centre is
  placed by the first three joints as above, then theta4..theta6 follow from
  the wrist rotation, for any twist angles alpha3..alpha5.

Angles here are the model's theta (joint value plus offset), not yet wrapped
into joint ranges; :mod:`kinematics.joint_ranges` does that. The kernels are
compiled with numba so that one call with all branches, and a batch of
thousands of poses, run without a Python loop per pose.

Branch labels (bits of an int): bit 0 set = shoulder "back" (the wrist centre
behind the first axis, along the link-1 common normal); bit 1 set = elbow
"down" (sin(theta3 - theta3_straight) < 0); bit 2 set = wrist "flip"
(sin(theta5) < 0). They change only where the arm passes a singularity.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)
from kinematics.joint_ranges import expand_pose, fits_ranges

# Structural tolerance on MDH parameters (m or unitless sines).
GEOMETRY_EPS = 1e-9
# Relative tolerance for accepting a square root / arccos argument just outside
# its domain (a target on the workspace boundary, up to rounding).
DOMAIN_EPS = 1e-10
# Distance below which an axis is taken to pass through the target (the angle
# about it is then free and taken from the reference configuration).
FREE_AXIS_EPS = 1e-10

MAX_POSITION_SOLUTIONS = 4
MAX_ARM_SOLUTIONS = 8

SHOULDER_BACK = 1
ELBOW_DOWN = 2
WRIST_FLIP = 4


class PositionCase(enum.IntEnum):
    """How the theta3 equation of the 3R positioning problem reduces."""

    DEGENERATE = 0  # J1 and J2 coincide, or theta3 does not move the point
    INTERSECTING_J1_J2 = 1  # a1 = 0: distance fixes theta3
    PARALLEL_J1_J2 = 2  # sin(alpha1) = 0: height fixes theta3
    PARALLEL_J2_J3 = 3  # sin(alpha2) = 0: quadratic in one sinusoid
    GENERAL = 4  # degree-2 trigonometric polynomial


@dataclass(frozen=True)
class PositionChain:
    """The first three MDH links and the point they place, in frame 3."""

    alpha: np.ndarray  # (3,) alpha_{i-1} [rad]
    a: np.ndarray  # (3,) a_{i-1} [m]
    d: np.ndarray  # (3,) [m]
    point: np.ndarray  # (3,) the placed point in frame 3 [m]
    case: PositionCase


def classify_position_chain(alpha, a, d, point) -> PositionChain:
    alpha = np.asarray(alpha, float)[:3]
    a = np.asarray(a, float)[:3]
    d = np.asarray(d, float)[:3]
    point = np.asarray(point, float)
    s1 = math.sin(alpha[1])
    s2 = math.sin(alpha[2])
    coeffs = _distance_coefficients(alpha, a, d, point)
    height = _height_coefficients(alpha, a, d, point)
    if abs(a[1]) < GEOMETRY_EPS and abs(s1) < GEOMETRY_EPS:
        case = PositionCase.DEGENERATE
    elif abs(a[1]) < GEOMETRY_EPS:
        case = PositionCase.INTERSECTING_J1_J2
        if math.hypot(coeffs[1], coeffs[2]) < GEOMETRY_EPS:
            case = PositionCase.DEGENERATE
    elif abs(s1) < GEOMETRY_EPS:
        case = PositionCase.PARALLEL_J1_J2
        if math.hypot(height[1], height[2]) < GEOMETRY_EPS:
            case = PositionCase.DEGENERATE
    elif abs(s2) < GEOMETRY_EPS:
        case = PositionCase.PARALLEL_J2_J3
        if math.hypot(coeffs[1], coeffs[2]) < GEOMETRY_EPS:
            case = PositionCase.DEGENERATE
    else:
        case = PositionCase.GENERAL
    return PositionChain(alpha, a, d, point, case)


def _distance_coefficients(alpha, a, d, point):
    """|v|^2 = S0 + S1 cos(theta3) + S2 sin(theta3), v the point seen from frame 2."""
    u = point + np.array([0.0, 0.0, d[2]])
    sa2, ca2 = math.sin(alpha[2]), math.cos(alpha[2])
    fz = np.array([ca2 * u[2], sa2 * u[1], sa2 * u[0]])
    s = np.array([a[2] ** 2 + u @ u + d[1] ** 2, 2 * a[2] * u[0], -2 * a[2] * u[1]])
    return s + 2 * d[1] * fz


def _height_coefficients(alpha, a, d, point):
    """v_z = Z0 + Z1 cos(theta3) + Z2 sin(theta3)."""
    u = point + np.array([0.0, 0.0, d[2]])
    sa2, ca2 = math.sin(alpha[2]), math.cos(alpha[2])
    return np.array([ca2 * u[2] + d[1], sa2 * u[1], sa2 * u[0]])


# --------------------------------------------------------------------------
# Compiled kernels. Arrays in, arrays out; NaN marks an absent solution.
# --------------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def _clamped_sqrt(x, scale):
    if x >= 0.0:
        return math.sqrt(x)
    if x > -DOMAIN_EPS * scale:
        return 0.0
    return -1.0  # no real root


@numba.njit(cache=True, error_model="numpy")
def _clamped_acos(x):
    if -1.0 <= x <= 1.0:
        return math.acos(x)
    if 1.0 < x < 1.0 + DOMAIN_EPS:
        return 0.0
    if -1.0 - DOMAIN_EPS < x < -1.0:
        return math.pi
    return math.nan


@numba.njit(cache=True, error_model="numpy")
def _solve_sinusoid(c_cos, c_sin, rhs, out, start):
    """Roots of c_cos cos(t) + c_sin sin(t) = rhs; returns how many were written."""
    amplitude = math.hypot(c_cos, c_sin)
    if amplitude < GEOMETRY_EPS:
        return 0
    ratio = rhs / amplitude
    spread = _clamped_acos(ratio)
    if math.isnan(spread):
        return 0
    phase = math.atan2(c_sin, c_cos)
    out[start] = phase + spread
    if spread == 0.0 or spread == math.pi:
        return 1
    out[start + 1] = phase - spread
    return 2


@numba.njit(cache=True, error_model="numpy")
def _trig2_roots(k, out):
    """Real roots of k0 + k1 cos t + k2 sin t + k3 cos 2t + k4 sin 2t = 0."""
    scale = abs(k[0]) + abs(k[1]) + abs(k[2]) + abs(k[3]) + abs(k[4])
    if scale == 0.0:
        return 0
    # z^2 F(t) with z = exp(i t) is a quartic in z; its unit-circle roots are the t.
    lead = 0.5 * complex(k[3], -k[4])
    if abs(lead) < 1e-14 * scale:  # no double-angle terms: a plain sinusoid
        return _solve_sinusoid(k[1], k[2], -k[0], out, 0)
    companion = np.zeros((4, 4), dtype=np.complex128)
    poly = np.empty(4, dtype=np.complex128)
    poly[0] = 0.5 * complex(k[1], -k[2]) / lead
    poly[1] = complex(k[0], 0.0) / lead
    poly[2] = 0.5 * complex(k[1], k[2]) / lead
    poly[3] = 0.5 * complex(k[3], k[4]) / lead
    for i in range(4):
        companion[0, i] = -poly[i]
    for i in range(1, 4):
        companion[i, i - 1] = 1.0
    roots = np.linalg.eigvals(companion)
    count = 0
    for z in roots:
        if abs(abs(z) - 1.0) > 1e-3:
            continue
        t = math.atan2(z.imag, z.real)
        for _ in range(4):  # Newton on the real equation
            c, s = math.cos(t), math.sin(t)
            c2, s2 = math.cos(2 * t), math.sin(2 * t)
            f = k[0] + k[1] * c + k[2] * s + k[3] * c2 + k[4] * s2
            df = -k[1] * s + k[2] * c - 2 * k[3] * s2 + 2 * k[4] * c2
            if df == 0.0:
                break
            t -= f / df
        c, s = math.cos(t), math.sin(t)
        f = k[0] + k[1] * c + k[2] * s + k[3] * math.cos(2 * t) + k[4] * math.sin(2 * t)
        if abs(f) <= 1e-9 * scale:
            out[count] = t
            count += 1
    return count


@numba.njit(cache=True, error_model="numpy")
def _mul_affine(p, q, out):
    """(p0 + p1 c + p2 s)(q0 + q1 c + q2 s) as k0 + k1 c + k2 s + k3 c2 + k4 s2, added to out."""
    out[0] += p[0] * q[0] + 0.5 * (p[1] * q[1] + p[2] * q[2])
    out[1] += p[0] * q[1] + p[1] * q[0]
    out[2] += p[0] * q[2] + p[2] * q[0]
    out[3] += 0.5 * (p[1] * q[1] - p[2] * q[2])
    out[4] += 0.5 * (p[1] * q[2] + p[2] * q[1])


@numba.njit(cache=True, error_model="numpy")
def _clearly_other(value, wanted_negative, scale):
    """True when the sign of ``value`` clearly (beyond rounding) contradicts the wanted one."""
    margin = 1e-12 * scale
    return value < -margin if not wanted_negative else value > margin


@numba.njit(cache=True, error_model="numpy")
def _rot_x_apply(ca, sa, v0, v1, v2):
    return v0, ca * v1 - sa * v2, sa * v1 + ca * v2


@numba.njit(cache=True, error_model="numpy")
def solve_position(ca, sa, a, d, point, case, target, theta1_ref, branch, out, labels, trig,
                   work):
    """All (theta1, theta2, theta3) placing ``point`` (frame 3) at ``target`` (frame 0).

    Writes up to four rows into ``out`` (4, 3), their shoulder/elbow label
    bits into ``labels`` and (cos, sin) of each angle into ``trig`` (4, 6), so
    the wrist solver needs no trigonometry to rebuild R03; returns the count.
    Angle differences are taken as one atan2 of a complex product. ``branch``
    >= 0 skips, as early as it shows, a solution whose shoulder or elbow label
    clearly differs from it (-1 keeps all). ``work`` is scratch space of 8 floats.
    """
    # Undo the fixed part of link 1: p1 = Rz(theta1) (g + d1 z), g = L1 L2 point.
    x, y, z = _rot_x_apply(ca[0], -sa[0], target[0], target[1], target[2])
    x -= a[0]
    rho2 = x * x + y * y
    gz = z - d[0]
    g2 = rho2 + gz * gz
    ca1, sa1, ca2, sa2 = ca[1], sa[1], ca[2], sa[2]
    a1, a2, d2 = a[1], a[2], d[1]
    u0, u1, u2 = point[0], point[1], point[2] + d[2]
    # v = f + d2 z in frame 2, affine in (cos theta3, sin theta3).
    # (constant, cos, sin) coefficient triples, as tuples: no allocation.
    vx = (a2, u0, -u1)
    vy = (-sa2 * u2, ca2 * u1, ca2 * u0)
    vz = (ca2 * u2 + d2, sa2 * u1, sa2 * u0)
    s_aff = (a2 * a2 + u0 * u0 + u1 * u1 + u2 * u2 + d2 * d2 + 2 * d2 * ca2 * u2,
             2 * a2 * u0 + 2 * d2 * sa2 * u1, -2 * a2 * u1 + 2 * d2 * sa2 * u0)
    scale = g2 + s_aff[0] + a1 * a1 + 1e-300

    theta3 = work[0:4]
    n3 = 0
    if case == 1:  # a1 = 0: |v|^2 = |g|^2
        n3 = _solve_sinusoid(s_aff[1], s_aff[2], g2 - s_aff[0], theta3, 0)
    elif case == 2:  # sin(alpha1) = 0: ca1 v_z = gz
        n3 = _solve_sinusoid(vz[1], vz[2], gz * ca1 - vz[0], theta3, 0)
    elif case == 3:  # alpha2 = 0 or pi: v_z constant, quadratic in |v|^2
        y2 = (gz - ca1 * vz[0]) / sa1
        root = _clamped_sqrt(g2 - y2 * y2 - vz[0] * vz[0], scale)
        if root >= 0.0:
            c0 = g2 - a1 * a1
            for sign in (1.0, -1.0):
                s_val = c0 + 2 * a1 * a1 + sign * 2 * abs(a1) * root
                n3 += _solve_sinusoid(s_aff[1], s_aff[2], s_val - s_aff[0], theta3, n3)
                if root == 0.0:
                    break
    elif case == 4:
        # (g2 - a1^2 - S)^2 / (4 a1^2) + (gz - ca1 vz)^2 / sa1^2 - (S - vz^2) = 0
        k = np.zeros(5)
        h1, h2 = 0.5 / a1, 1.0 / sa1
        r = ((g2 - a1 * a1 - s_aff[0]) * h1, -s_aff[1] * h1, -s_aff[2] * h1)
        w = ((gz - ca1 * vz[0]) * h2, -ca1 * vz[1] * h2, -ca1 * vz[2] * h2)
        _mul_affine(r, r, k)
        _mul_affine(w, w, k)
        _mul_affine(vz, vz, k)
        k[0] -= s_aff[0]
        k[1] -= s_aff[1]
        k[2] -= s_aff[2]
        n3 = _trig2_roots(k, theta3)

    xs = work[4:6]
    ys = work[6:8]
    count = 0
    for i in range(n3):
        t3 = theta3[i]
        c3, s3 = math.cos(t3), math.sin(t3)
        # sin(theta3 - phase) times |S1, S2|, phase = atan2(S2, S1): the straight-arm angle
        elbow = s3 * s_aff[1] - c3 * s_aff[2]
        if branch >= 0 and _clearly_other(elbow, branch & ELBOW_DOWN, scale):
            continue
        fx = vx[0] + vx[1] * c3 + vx[2] * s3
        fy = vy[0] + vy[1] * c3 + vy[2] * s3
        fz = vz[0] + vz[1] * c3 + vz[2] * s3
        s_val = s_aff[0] + s_aff[1] * c3 + s_aff[2] * s3
        planar2 = fx * fx + fy * fy  # X^2 + Y^2 with [X, Y] = Rz(theta2) [fx, fy]
        n_x = 0
        if case == 1:
            yv = (gz - ca1 * fz) / sa1
            root = _clamped_sqrt(planar2 - yv * yv, scale)
            if root < 0.0:
                continue
            xs[0], ys[0] = root, yv
            xs[1], ys[1] = -root, yv
            n_x = 1 if root == 0.0 else 2
        elif case == 2:
            xv = (g2 - a1 * a1 - s_val) / (2 * a1)
            root = _clamped_sqrt(planar2 - xv * xv, scale)
            if root < 0.0:
                continue
            xs[0], ys[0] = xv, root
            xs[1], ys[1] = xv, -root
            n_x = 1 if root == 0.0 else 2
        else:
            xs[0] = (g2 - a1 * a1 - s_val) / (2 * a1)
            ys[0] = (gz - ca1 * fz) / sa1
            n_x = 1
        for j in range(n_x):
            if planar2 < FREE_AXIS_EPS * FREE_AXIS_EPS:
                t2, c2, s2 = 0.0, 1.0, 0.0  # the point lies on axis 2: theta2 is free
            else:
                # theta2 = angle(X + iY) - angle(fx + i fy)
                re, im = xs[j] * fx + ys[j] * fy, ys[j] * fx - xs[j] * fy
                t2 = math.atan2(im, re)
                norm = math.sqrt(re * re + im * im)
                c2, s2 = re / norm, im / norm
            wx = a1 + c2 * fx - s2 * fy
            wy = s2 * fx + c2 * fy
            gx, gy, _ = _rot_x_apply(ca1, sa1, wx, wy, fz)
            if branch >= 0 and _clearly_other(gx, branch & SHOULDER_BACK, math.sqrt(scale)):
                continue
            if gx * gx + gy * gy < FREE_AXIS_EPS * FREE_AXIS_EPS or rho2 == 0.0:
                t1 = theta1_ref  # the point lies on axis 1: theta1 is free
                c1, s1 = math.cos(t1), math.sin(t1)
            else:
                re, im = x * gx + y * gy, y * gx - x * gy  # angle(x + iy) - angle(gx + i gy)
                t1 = math.atan2(im, re)
                norm = math.sqrt(re * re + im * im)
                c1, s1 = re / norm, im / norm
            out[count, 0] = t1
            out[count, 1] = t2
            out[count, 2] = t3
            trig[count, 0], trig[count, 1] = c1, s1
            trig[count, 2], trig[count, 3] = c2, s2
            trig[count, 4], trig[count, 5] = c3, s3
            label = 0
            if gx < 0.0:
                label |= SHOULDER_BACK
            if elbow < 0.0:
                label |= ELBOW_DOWN
            labels[count] = label
            count += 1
    return count


@numba.njit(cache=True, error_model="numpy")
def _times_rx_rz(rot, ca, sa, ct, st):
    """rot <- rot @ Rx(alpha) @ Rz(theta), in place, from the cosines and sines."""
    for i in range(3):
        r0, r1, r2 = rot[i, 0], rot[i, 1], rot[i, 2]
        y = ca * r1 + sa * r2  # row times the columns of Rx(alpha)
        z = -sa * r1 + ca * r2
        rot[i, 0] = ct * r0 + st * y
        rot[i, 1] = -st * r0 + ct * y
        rot[i, 2] = z


@numba.njit(cache=True, error_model="numpy")
def _set_identity(rot):
    for i in range(3):
        for j in range(3):
            rot[i, j] = 1.0 if i == j else 0.0


@numba.njit(cache=True, error_model="numpy")
def _column_dot(left, i, right, j):
    """left[:, i] . right[:, j]"""
    return left[0, i] * right[0, j] + left[1, i] * right[1, j] + left[2, i] * right[2, j]


@numba.njit(cache=True, error_model="numpy")
def solve_arm(ca, sa, a, d, chain_point, case, flange, ref, branch, ranges, within_only, out,
              labels, scratch):
    """All theta (up to 8 x 6) placing the flange (frame 6) at ``flange`` (4, 4, frame 0).

    ``branch`` >= 0 keeps only the solution with that label (a path that holds
    its configuration needs no other); -1 keeps all. With ``within_only``, a
    position solution whose first three joints fit no range (``ranges`` as in
    :func:`kinematics.joint_ranges.expand_pose`) gets no wrist solved. ``scratch`` comes from
    :func:`make_scratch`.

    With W = (R03 Rx(alpha3))^T R06 = Rz(t4) Rx(a4) Rz(t5) Rx(a5) Rz(t6):
    W[2, 2] = cos a4 cos a5 - sin a4 sin a5 cos t5 gives t5 (two signs); the
    third column of W is Rz(t4) applied to a vector known from t5, which gives
    t4; what remains of W is Rz(t6).
    """
    work, pos, pos_labels, trig, frames, wrist_centre = scratch[:6]
    for i in range(3):
        wrist_centre[i] = flange[i, 3] - d[5] * flange[i, 2]
    n_pos = solve_position(ca, sa, a, d, chain_point, case, wrist_centre, ref[0], branch, pos,
                           pos_labels, trig, work)
    sa4, ca4, sa5, ca5 = sa[4], ca[4], sa[5], ca[5]
    rot, wrist, rest = frames[0], frames[1], frames[2]
    count = 0
    for i in range(n_pos):
        if branch >= 0 and (pos_labels[i] & 3) != (branch & 3):
            continue
        if within_only and not fits_ranges(pos[i], ranges, 3):
            continue
        _set_identity(rot)
        for j in range(3):
            _times_rx_rz(rot, ca[j], sa[j], trig[i, 2 * j], trig[i, 2 * j + 1])
        _times_rx_rz(rot, ca[3], sa[3], 1.0, 0.0)
        for r in range(3):
            for c in range(3):
                wrist[r, c] = _column_dot(rot, r, flange, c)
        c5 = (ca4 * ca5 - wrist[2, 2]) / (sa4 * sa5)
        if abs(c5) > 1.0 + DOMAIN_EPS:
            continue
        # |sin t5| from the length of W[:2, 2] rather than from arccos(c5), which
        # loses half the digits near t5 = 0 (the wrist singularity).
        w02, w12 = wrist[0, 2], wrist[1, 2]
        k = ca4 * sa5 * c5 + sa4 * ca5
        s5_abs = math.sqrt(max(w02 * w02 + w12 * w12 - k * k, 0.0)) / abs(sa5)
        t5 = math.atan2(s5_abs, c5)
        c5, s5_abs = math.cos(t5), math.sin(t5)
        for sign in (1.0, -1.0):
            if branch >= 0 and s5_abs != 0.0 and (sign < 0.0) != bool(branch & WRIST_FLIP):
                continue
            t5s, s5 = sign * t5, sign * s5_abs
            tx = sa5 * s5  # W[:, 2] = Rz(t4) (tx, ty, .)
            ty = -ca4 * sa5 * c5 - sa4 * ca5
            if tx * tx + ty * ty < FREE_AXIS_EPS * FREE_AXIS_EPS:
                # Wrist singular (axes 4 and 6 aligned): t4 is free, take the reference.
                t4 = ref[3]
                c4, s4 = math.cos(t4), math.sin(t4)
            else:
                re, im = w02 * tx + w12 * ty, w12 * tx - w02 * ty  # angle(W[:2, 2]) - angle(t)
                t4 = math.atan2(im, re)
                norm = math.sqrt(re * re + im * im)
                c4, s4 = re / norm, im / norm
            # t6 from the first column of Rz(t6) = (Rz(t4) Rx(a4) Rz(t5) Rx(a5))^T W: it is
            # consistent with t4 even where t4 is nearly free.
            _set_identity(rest)
            _times_rx_rz(rest, 1.0, 0.0, c4, s4)
            _times_rx_rz(rest, ca4, sa4, c5, s5)
            _times_rx_rz(rest, ca5, sa5, 1.0, 0.0)
            t6 = math.atan2(_column_dot(rest, 1, wrist, 0), _column_dot(rest, 0, wrist, 0))
            out[count, 0] = pos[i, 0]
            out[count, 1] = pos[i, 1]
            out[count, 2] = pos[i, 2]
            out[count, 3] = t4
            out[count, 4] = t5s
            out[count, 5] = t6
            label = pos_labels[i]
            if s5 < 0.0 or (s5 == 0.0 and branch >= 0 and branch & WRIST_FLIP):
                label |= WRIST_FLIP  # exactly singular: both wrist labels fit
            labels[count] = label
            count += 1
            if s5_abs == 0.0:
                break  # both signs give the same wrist
    return count


# --------------------------------------------------------------------------
# Solve and expand into the joint ranges, for a batch of world targets in one
# call. ``geometry`` is (cos alpha, sin alpha, a, d, placed point, world -> frame 0,
# frame 6 -> TCP inverted); ``ranges`` is (3, n): theta offsets, lower and upper
# limits [rad].
# --------------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def make_scratch(n):
    """Working arrays for one pose at a time, allocated once per batch (or per chunk)."""
    return (np.empty(8),  # theta3 candidates, X and Y of theta2
            np.empty((MAX_POSITION_SOLUTIONS, 3)), np.empty(MAX_POSITION_SOLUTIONS, np.int64),
            np.empty((MAX_POSITION_SOLUTIONS, 6)),  # position solutions, labels, cos/sin
            np.empty((3, 3, 3)), np.empty(3),  # R03 Rx(a3), W, rest of the wrist; wrist centre
            np.empty((MAX_ARM_SOLUTIONS, 6)), np.empty(MAX_ARM_SOLUTIONS, np.int64),  # raw
            np.empty((n, 8)), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n),
            np.empty((4, 4)), np.empty((4, 4)))  # the target in the chain's frame, a product


@numba.njit(cache=True, error_model="numpy")
def _product(left, right, out):
    """out = left @ right for 4x4 arrays."""
    for i in range(4):
        for j in range(4):
            out[i, j] = (left[i, 0] * right[0, j] + left[i, 1] * right[1, j]
                         + left[i, 2] * right[2, j] + left[i, 3] * right[3, j])


@numba.njit(cache=True, error_model="numpy")
def _arm_pose(geometry, case, target, ref, branch, ranges, respect_limits, q, labels, within,
              scratch):
    ca, sa, a, d, point, pre_inv, post_inv = geometry
    theta, raw_labels, flange, partial = scratch[6], scratch[7], scratch[12], scratch[13]
    _product(pre_inv, target, partial)
    _product(partial, post_inv, flange)
    m = solve_arm(ca, sa, a, d, point, case, flange, ref, branch, ranges, respect_limits, theta,
                  raw_labels, scratch)
    return expand_pose(theta[:m], raw_labels[:m], ranges, respect_limits, q, labels, within,
                       scratch[8:12])


@numba.njit(cache=True, error_model="numpy")
def _position_pose(geometry, case, target, ref, branch, ranges, respect_limits, q, labels,
                   within, scratch):
    ca, sa, a, d, point, pre_inv, _ = geometry
    work, theta, raw_labels, trig = scratch[0], scratch[1], scratch[2], scratch[3]
    local = scratch[5]
    for i in range(3):
        local[i] = (pre_inv[i, 0] * target[0] + pre_inv[i, 1] * target[1]
                    + pre_inv[i, 2] * target[2] + pre_inv[i, 3])
    m = solve_position(ca, sa, a, d, point, case, local, ref[0], branch, theta, raw_labels, trig,
                       work)
    if branch >= 0:
        for i in range(m):
            if raw_labels[i] != branch:
                raw_labels[i] = -1  # expand_pose skips absent rows
    return expand_pose(theta[:m], raw_labels[:m], ranges, respect_limits, q, labels, within,
                       scratch[8:12])


@numba.njit(cache=True, error_model="numpy")
def _outputs(n_pose, capacity, n):
    return (np.full((n_pose, capacity, n), np.nan), np.full((n_pose, capacity), -1, np.int64),
            np.zeros((n_pose, capacity), np.bool_), np.zeros(n_pose, np.int64))


@numba.njit(cache=True, error_model="numpy")
def arm_ik(geometry, case, flanges, ref, branch, ranges, respect_limits, capacity):
    """(N, 4, 4) TCP poses (world) -> q (N, capacity, 6), labels, in-limit flags, counts (N,)."""
    q, labels, within, counts = _outputs(flanges.shape[0], capacity, 6)
    scratch = make_scratch(6)
    for k in range(flanges.shape[0]):
        counts[k] = _arm_pose(geometry, case, flanges[k], ref, branch, ranges, respect_limits,
                              q[k], labels[k], within[k], scratch)
    return q, labels, within, counts


@numba.njit(cache=True, parallel=True, error_model="numpy")
def arm_ik_parallel(geometry, case, flanges, ref, branch, ranges, respect_limits, capacity,
                    chunks):
    """:func:`arm_ik` in ``chunks`` spread over the cores."""
    n_pose = flanges.shape[0]
    q, labels, within, counts = _outputs(n_pose, capacity, 6)
    for c in numba.prange(chunks):
        scratch = make_scratch(6)
        for k in range(c * n_pose // chunks, (c + 1) * n_pose // chunks):
            counts[k] = _arm_pose(geometry, case, flanges[k], ref, branch, ranges,
                                  respect_limits, q[k], labels[k], within[k], scratch)
    return q, labels, within, counts


@numba.njit(cache=True, error_model="numpy")
def position_ik(geometry, case, targets, ref, branch, ranges, respect_limits, capacity):
    """(N, 3) TCP points (world) -> q (N, capacity, 3), labels, in-limit flags, counts (N,)."""
    q, labels, within, counts = _outputs(targets.shape[0], capacity, 3)
    scratch = make_scratch(3)
    for k in range(targets.shape[0]):
        counts[k] = _position_pose(geometry, case, targets[k], ref, branch, ranges,
                                   respect_limits, q[k], labels[k], within[k], scratch)
    return q, labels, within, counts


@numba.njit(cache=True, parallel=True, error_model="numpy")
def position_ik_parallel(geometry, case, targets, ref, branch, ranges, respect_limits, capacity,
                         chunks):
    n_pose = targets.shape[0]
    q, labels, within, counts = _outputs(n_pose, capacity, 3)
    for c in numba.prange(chunks):
        scratch = make_scratch(3)
        for k in range(c * n_pose // chunks, (c + 1) * n_pose // chunks):
            counts[k] = _position_pose(geometry, case, targets[k], ref, branch, ranges,
                                       respect_limits, q[k], labels[k], within[k], scratch)
    return q, labels, within, counts


# Batches from this size (a planned line of a few seconds, a workspace grid) use
# every core; smaller ones (a single pose, a jog) run on the calling thread, where
# starting the threads would cost more than it saves. A parallel region waits for
# its slowest thread: on a machine whose cores are busy with other work it gains
# little (bench/path_bench.py measures both cases).
PARALLEL_FROM = 512
