"""Roots of the scalar equations the closed forms reduce to (compiled).

A sinusoid ``c cos t + s sin t = r`` (at most two roots) and a trigonometric
polynomial of degree 2 (at most four, the unit-circle eigenvalues of a
companion matrix, polished by Newton). Arguments just outside their domain by
rounding (a target on the workspace boundary) are clamped, never NaN.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)

# Structural tolerance on geometry (m or unitless sines).
GEOMETRY_EPS = 1e-9
# Relative tolerance for accepting a square root / arccos argument just outside
# its domain (a target on the workspace boundary, up to rounding).
DOMAIN_EPS = 1e-10
# Distance below which an axis is taken to pass through the target (the angle
# about it is then free and taken from the reference configuration).
FREE_AXIS_EPS = 1e-10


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
