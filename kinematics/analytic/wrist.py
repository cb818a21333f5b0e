"""6R with a spherical wrist (a4 = a5 = d5 = 0 in MDH): position, then the wrist.

The wrist centre is placed by the first three joints
(:func:`kinematics.analytic.position.solve_position`), then theta4..theta6
follow from the wrist rotation, for any twist angles alpha3..alpha5. Bit 2 of a
label set = wrist "flip" (sin(theta5) < 0).
"""

from __future__ import annotations

import math

import numba

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)
from kinematics.analytic import layout as L
from kinematics.analytic.numbers import (  # noqa: F401  (read here by callers, as before)
    DOMAIN_EPS,
    ELBOW_DOWN,
    FREE_AXIS_EPS,
    MAX_ARM_SOLUTIONS,
    SHOULDER_BACK,
    WRIST_FLIP,
)
from kinematics.analytic.position import solve_position
from kinematics.joint_ranges import fits_range

# |cos alpha| below this: a right-angle wrist twist (cos(pi / 2) is 6e-17 in floats).
ORTHOGONAL_EPS = 1e-14


@numba.njit(cache=True, error_model="numpy", inline="always")
def _rx_rz(r, ca, sa, ct, st):
    """r @ Rx(alpha) @ Rz(theta) for r a 3x3 rotation as a 9-tuple (rows), from the cosines
    and sines. Scalars, not arrays: no array is passed, so nothing is reference-counted in
    the per-pose loop."""
    y0, z0 = ca * r[1] + sa * r[2], -sa * r[1] + ca * r[2]
    y1, z1 = ca * r[4] + sa * r[5], -sa * r[4] + ca * r[5]
    y2, z2 = ca * r[7] + sa * r[8], -sa * r[7] + ca * r[8]
    return (ct * r[0] + st * y0, -st * r[0] + ct * y0, z0,
            ct * r[3] + st * y1, -st * r[3] + ct * y1, z1,
            ct * r[6] + st * y2, -st * r[6] + ct * y2, z2)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _half_turn(t):
    """t + pi folded into (-pi, pi]."""
    return t - math.pi if t > 0.0 else t + math.pi


@numba.njit(cache=True, error_model="numpy", inline="always")
def _fits(g, value, k, ranges):
    """Whether solver joint ``k`` at ``value`` has a 2*pi-equivalent in its range. The ranges
    are the original chain's, in its joint order and theta convention; the solver's chain may
    be a re-derived one (other offsets: SHIFT) or the reversed one (PERM)."""
    return fits_range(value + g[L.SHIFT + k], ranges, int(g[L.PERM + k]))


@numba.njit(cache=True, error_model="numpy")
def solve_arm(g, case, flange, ref, branch, ranges, within_only, out, labels, scratch):
    """All theta (up to 8 x 6) placing the flange (frame 6) at ``flange`` (4, 4, frame 0).

    ``branch`` >= 0 keeps only the solution with that label (a path that holds
    its configuration needs no other); -1 keeps all. With ``within_only``, a
    position solution whose first three joints fit no range (``ranges`` as in
    :func:`kinematics.joint_ranges.expand_pose`: the original chain's joints and theta, which
    ``g``'s SHIFT and PERM map the solver's onto) gets no wrist solved. ``scratch`` comes from
    :func:`make_scratch`.

    With W = (R03 Rx(alpha3))^T R06 = Rz(t4) Rx(a4) Rz(t5) Rx(a5) Rz(t6):
    W[2, 2] = cos a4 cos a5 - sin a4 sin a5 cos t5 gives t5 (two signs); the
    third column of W is Rz(t4) applied to a vector known from t5, which gives
    t4; what remains of W is Rz(t6).
    """
    work, pos, pos_labels, trig, _, wrist_centre = scratch[:6]
    ca = (g[L.CA], g[L.CA + 1], g[L.CA + 2], g[L.CA + 3], g[L.CA + 4], g[L.CA + 5])
    sa = (g[L.SA], g[L.SA + 1], g[L.SA + 2], g[L.SA + 3], g[L.SA + 4], g[L.SA + 5])
    d5 = g[L.D + 5]
    for i in range(3):
        wrist_centre[i] = flange[i, 3] - d5 * flange[i, 2]
    n_pos = solve_position(g, case, wrist_centre, ref[0], branch, pos,
                           pos_labels, trig, work)
    sa4, ca4, sa5, ca5 = sa[4], ca[4], sa[5], ca[5]
    # An orthogonal wrist (alpha4, alpha5 = +-90 deg, the industrial arms): the flipped
    # solution is (t4 + pi, -t5, t6 + pi), no trigonometry of its own.
    orthogonal = abs(ca4) < ORTHOGONAL_EPS and abs(ca5) < ORTHOGONAL_EPS
    f00, f10, f20 = flange[0, 0], flange[1, 0], flange[2, 0]  # its first and third columns
    f02, f12, f22 = flange[0, 2], flange[1, 2], flange[2, 2]
    count = 0
    for i in range(n_pos):
        if branch >= 0 and (pos_labels[i] & 3) != (branch & 3):
            continue
        if within_only and not (_fits(g, pos[i, 0], 0, ranges) and _fits(g, pos[i, 1], 1, ranges)
                                and _fits(g, pos[i, 2], 2, ranges)):
            continue
        rot = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        for j in range(3):
            rot = _rx_rz(rot, ca[j], sa[j], trig[i, 2 * j], trig[i, 2 * j + 1])
        rot = _rx_rz(rot, ca[3], sa[3], 1.0, 0.0)
        # W = rot^T flange: the third column and the first are all the wrist needs.
        w02 = rot[0] * f02 + rot[3] * f12 + rot[6] * f22
        w12 = rot[1] * f02 + rot[4] * f12 + rot[7] * f22
        w22 = rot[2] * f02 + rot[5] * f12 + rot[8] * f22
        w00 = rot[0] * f00 + rot[3] * f10 + rot[6] * f20
        w10 = rot[1] * f00 + rot[4] * f10 + rot[7] * f20
        w20 = rot[2] * f00 + rot[5] * f10 + rot[8] * f20
        c5 = (ca4 * ca5 - w22) / (sa4 * sa5)
        if abs(c5) > 1.0 + DOMAIN_EPS:
            continue
        # |sin t5| from the length of W[:2, 2] rather than from arccos(c5), which
        # loses half the digits near t5 = 0 (the wrist singularity).
        k = ca4 * sa5 * c5 + sa4 * ca5
        s5_abs = math.sqrt(max(w02 * w02 + w12 * w12 - k * k, 0.0)) / abs(sa5)
        t5 = math.atan2(s5_abs, c5)
        norm5 = math.sqrt(c5 * c5 + s5_abs * s5_abs)  # unit (cos, sin) without two more calls
        c5, s5_abs = c5 / norm5, s5_abs / norm5
        have_first = False
        t4_first, t6_first = 0.0, 0.0
        for sign in (1.0, -1.0):
            if branch >= 0 and s5_abs != 0.0 and (sign < 0.0) != bool(branch & WRIST_FLIP):
                continue
            t5s, s5 = sign * t5, sign * s5_abs
            if within_only and not _fits(g, t5s, 4, ranges):
                continue  # J5 out of range: no need for J4 and J6
            tx = sa5 * s5  # W[:, 2] = Rz(t4) (tx, ty, .)
            ty = -ca4 * sa5 * c5 - sa4 * ca5
            singular = tx * tx + ty * ty < FREE_AXIS_EPS * FREE_AXIS_EPS
            if sign < 0.0 and have_first and orthogonal and not singular:
                t4, t6 = _half_turn(t4_first), _half_turn(t6_first)
            else:
                if singular:
                    # Wrist singular (axes 4 and 6 aligned): t4 is free, take the reference.
                    t4 = ref[3]
                    c4, s4 = math.cos(t4), math.sin(t4)
                else:
                    # angle(W[:2, 2]) - angle(t)
                    re, im = w02 * tx + w12 * ty, w12 * tx - w02 * ty
                    t4 = math.atan2(im, re)
                    norm = math.sqrt(re * re + im * im)
                    c4, s4 = re / norm, im / norm
                # t6 from the first column of Rz(t6) = (Rz(t4) Rx(a4) Rz(t5) Rx(a5))^T W: it
                # is consistent with t4 even where t4 is nearly free.
                rest = _rx_rz(_rx_rz((c4, -s4, 0.0, s4, c4, 0.0, 0.0, 0.0, 1.0), ca4, sa4, c5, s5),
                              ca5, sa5, 1.0, 0.0)  # Rz(t4) Rx(a4) Rz(t5) Rx(a5)
                t6 = math.atan2(rest[1] * w00 + rest[4] * w10 + rest[7] * w20,
                                rest[0] * w00 + rest[3] * w10 + rest[6] * w20)
                if sign > 0.0 and not singular:
                    have_first, t4_first, t6_first = True, t4, t6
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
