"""Three revolute joints placing a point: a leg's foot, an arm's wrist centre.

Following Craig (Introduction to Robotics, section 4.7), the target's distance
from the first axis and its height along it give two equations in theta2 and
theta3; eliminating theta2 leaves one equation in theta3 alone. It is affine in
(cos, sin) when a1 = 0 or sin(alpha1) = 0, quadratic in one sinusoid when J2 is
parallel to J3 (the industrial arms), and a trigonometric polynomial of degree
2 otherwise (:func:`kinematics.analytic.roots._trig2_roots`).

Angles are the model's theta (joint value plus offset), not yet wrapped into
joint ranges. Branch labels (bits of an int): bit 0 set = shoulder "back" (the
point behind the first axis, along the link-1 common normal); bit 1 set = elbow
"down" (sin(theta3 - theta3_straight) < 0). They change only where the arm
passes a singularity.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)
from kinematics.analytic import layout as L
from kinematics.analytic.numbers import (  # noqa: F401  (read here by callers, as before)
    DOMAIN_EPS,
    ELBOW_DOWN,
    FREE_AXIS_EPS,
    GEOMETRY_EPS,
    MAX_POSITION_SOLUTIONS,
    SHOULDER_BACK,
)
from kinematics.analytic.position_chain import (  # noqa: F401  (the chain's data, as before)
    PositionCase,
    PositionChain,
    _distance_coefficients,
    _height_coefficients,
    classify_position_chain,
)
from kinematics.analytic.roots import _clamped_sqrt, _mul_affine, _trig2_roots


@numba.njit(cache=True, error_model="numpy")
def _clearly_other(value, wanted_negative, scale):
    """True when the sign of ``value`` clearly (beyond rounding) contradicts the wanted one."""
    margin = 1e-12 * scale
    return value < -margin if not wanted_negative else value > margin


@numba.njit(cache=True, error_model="numpy")
def _rot_x_apply(ca, sa, v0, v1, v2):
    return v0, ca * v1 - sa * v2, sa * v1 + ca * v2


@numba.njit(cache=True, error_model="numpy", inline="always")
def _sinusoid_with_trig(c_cos, c_sin, rhs, out, cosines, sines, start):
    """:func:`kinematics.analytic.roots._solve_sinusoid` (the same roots, the same clamping),
    with each root's cosine and sine from those of the phase and the spread: no cos or sin
    call per root."""
    amplitude = math.hypot(c_cos, c_sin)
    if amplitude < GEOMETRY_EPS:
        return 0
    ratio = rhs / amplitude
    if not abs(ratio) <= 1.0:  # (NaN too)
        if not abs(ratio) < 1.0 + DOMAIN_EPS:
            return 0
        ratio = 1.0 if ratio > 0.0 else -1.0  # a target on the boundary, up to rounding
    spread = math.acos(ratio)
    phase = math.atan2(c_sin, c_cos)
    cp, sp = c_cos / amplitude, c_sin / amplitude
    sr = math.sqrt(max((1.0 - ratio) * (1.0 + ratio), 0.0))  # sin(spread), from its cosine
    out[start] = phase + spread
    cosines[start], sines[start] = cp * ratio - sp * sr, sp * ratio + cp * sr
    if spread == 0.0 or spread == math.pi:
        return 1
    out[start + 1] = phase - spread
    cosines[start + 1], sines[start + 1] = cp * ratio + sp * sr, sp * ratio - cp * sr
    return 2


@numba.njit(cache=True, error_model="numpy")
def solve_position(g, case, target, theta1_ref, branch, out, labels, trig, work):
    """All (theta1, theta2, theta3) placing ``point`` (frame 3) at ``target`` (frame 0).

    Writes up to four rows into ``out`` (4, 3), their shoulder/elbow label
    bits into ``labels`` and (cos, sin) of each angle into ``trig`` (4, 6), so
    the wrist solver needs no trigonometry to rebuild R03; returns the count.
    Angle differences are taken as one atan2 of a complex product. ``branch``
    >= 0 skips, as early as it shows, a solution whose shoulder or elbow label
    clearly differs from it (-1 keeps all). ``work`` is scratch space of 16 floats. The
    chain's alpha, a, d and point are read from the flat ``g`` (:mod:`.layout`), not passed
    as arrays: every array argument is copied and counted at each call.
    """
    ca = (g[L.CA], g[L.CA + 1], g[L.CA + 2])
    sa = (g[L.SA], g[L.SA + 1], g[L.SA + 2])
    a = (g[L.A], g[L.A + 1], g[L.A + 2])
    d = (g[L.D], g[L.D + 1], g[L.D + 2])
    point = (g[L.POINT], g[L.POINT + 1], g[L.POINT + 2])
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

    theta3, cos3, sin3 = work[0:4], work[8:12], work[12:16]
    n3 = 0
    if case == 1:  # a1 = 0: |v|^2 = |g|^2
        n3 = _sinusoid_with_trig(s_aff[1], s_aff[2], g2 - s_aff[0], theta3, cos3, sin3, 0)
    elif case == 2:  # sin(alpha1) = 0: ca1 v_z = gz
        n3 = _sinusoid_with_trig(vz[1], vz[2], gz * ca1 - vz[0], theta3, cos3, sin3, 0)
    elif case == 3:  # alpha2 = 0 or pi: v_z constant, quadratic in |v|^2
        y2 = (gz - ca1 * vz[0]) / sa1
        # Both as sums that do not cancel (the float build's accuracy): g2 - y2^2 as
        # rho2 + (gz - y2)(gz + y2), rho2 small near axis 1 and y2 = +-gz at alpha1 = +-90
        # deg; |v|^2 = g2 + a1^2 +- 2 |a1| root as (root +- |a1|)^2 + y2^2 + vz^2, whose
        # terms are |v|'s own, not |g|'s.
        root = _clamped_sqrt(rho2 + (gz - y2) * (gz + y2) - vz[0] * vz[0], scale)
        if root >= 0.0:
            c0 = y2 * y2 + vz[0] * vz[0]
            for sign in (1.0, -1.0):
                reach = root + sign * abs(a1)
                s_val = reach * reach + c0
                n3 += _sinusoid_with_trig(s_aff[1], s_aff[2], s_val - s_aff[0], theta3, cos3,
                                          sin3, n3)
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
        for i in range(n3):
            cos3[i], sin3[i] = math.cos(theta3[i]), math.sin(theta3[i])

    xs = work[4:6]
    ys = work[6:8]
    count = 0
    for i in range(n3):
        t3, c3, s3 = theta3[i], cos3[i], sin3[i]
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
