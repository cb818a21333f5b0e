"""Roots of the scalar equations the closed forms reduce to (compiled).

A sinusoid ``c cos t + s sin t = r`` (at most two roots) and a trigonometric
polynomial of degree 2 (at most four: the real roots of a quartic in tan(t/2),
isolated between its critical points, polished by Newton). Arguments just outside their domain by
rounding (a target on the workspace boundary) are clamped, never NaN.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)
from kinematics.analytic.numbers import (  # noqa: F401  (their meaning is written there)
    DOMAIN_EPS,
    FREE_AXIS_EPS,
    GEOMETRY_EPS,
)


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
def _trig2_value(k, t):
    return (k[0] + k[1] * math.cos(t) + k[2] * math.sin(t) + k[3] * math.cos(2.0 * t)
            + k[4] * math.sin(2.0 * t))


@numba.njit(cache=True, error_model="numpy")
def _horner(c, n, x):
    """c[0] x^n + c[1] x^(n-1) + ... + c[n]."""
    value = c[0]
    for i in range(1, n + 1):
        value = value * x + c[i]
    return value


@numba.njit(cache=True, error_model="numpy")
def _horner_slope(c, n, x):
    """The polynomial c and its derivative at x."""
    value, slope = c[0], 0.0
    for i in range(1, n + 1):
        slope = slope * x + value
        value = value * x + c[i]
    return value, slope


@numba.njit(cache=True, error_model="numpy")
def _monotone_roots(c, n, edges, n_edges, out):
    """The real roots of the degree-n polynomial c (c[0] != 0) that lie between
    consecutive ``edges`` (sorted; the polynomial is monotone between them), by
    Newton kept inside the shrinking bracket; returns how many were written."""
    count = 0
    for i in range(n_edges - 1):
        lo, hi = edges[i], edges[i + 1]
        f_lo, f_hi = _horner(c, n, lo), _horner(c, n, hi)
        if f_lo == 0.0:
            out[count] = lo
            count += 1
            continue
        if f_lo * f_hi > 0.0 or f_hi == 0.0:  # no crossing, or at the next edge
            continue
        x = 0.5 * (lo + hi)
        for _ in range(100):  # Newton, falling back to bisection outside the bracket
            f_x, df_x = _horner_slope(c, n, x)
            if f_x == 0.0:
                break
            if (f_x < 0.0) == (f_lo < 0.0):
                lo, f_lo = x, f_x
            else:
                hi = x
            step = f_x / df_x if df_x != 0.0 else 0.0
            newton = x - step
            if not (lo < newton < hi) or df_x == 0.0:
                newton = 0.5 * (lo + hi)
            if abs(newton - x) <= 1e-16 * abs(x) or not lo < newton < hi:
                break
            x = newton
        out[count] = x  # the last iterate: converged, or exactly a root
        count += 1
    if n_edges > 1 and _horner(c, n, edges[n_edges - 1]) == 0.0:
        out[count] = edges[n_edges - 1]
        count += 1
    return count


@numba.njit(cache=True, error_model="numpy")
def _edges(points, n_points, bound, edges):
    """-bound, the points inside (-bound, bound) in order, bound; returns how many."""
    edges[0] = -bound
    n = 1
    for i in range(n_points):
        if -bound < points[i] < bound:
            edges[n] = points[i]
            n += 1
    edges[n] = bound
    n += 1
    for i in range(2, n - 1):  # insertion sort of at most three points
        j = i
        while j > 1 and edges[j - 1] > edges[j]:
            edges[j - 1], edges[j] = edges[j], edges[j - 1]
            j -= 1
    return n


@numba.njit(cache=True, error_model="numpy")
def _quartic_candidates(b, out):
    """Real roots of u^4 + b[1] u^3 + b[2] u^2 + b[3] u + b[4] (b[0] = 1), each isolated
    between the critical points (the cubic derivative's real roots, themselves isolated
    between the quadratic second derivative's), plus every critical point whose two
    neighbouring intervals hold no root: a double root the rounding lifted off zero.
    The caller keeps what meets the equation. Returns how many were written."""
    bound = 1.0 + max(abs(b[1]), abs(b[2]), abs(b[3]), abs(b[4]))  # Cauchy: all roots inside
    scratch = np.empty(24)
    cubic, quadratic = scratch[0:4], scratch[4:7]
    cubic[0], cubic[1], cubic[2], cubic[3] = 4.0, 3.0 * b[1], 2.0 * b[2], b[3]
    quadratic[0], quadratic[1], quadratic[2] = 12.0, 6.0 * b[1], 2.0 * b[2]
    inflections = scratch[7:9]
    n_inflections = 0
    disc = quadratic[1] * quadratic[1] - 4.0 * quadratic[0] * quadratic[2]
    if disc >= 0.0:
        root = math.sqrt(disc)
        inflections[0] = (-quadratic[1] - root) / 24.0
        inflections[1] = (-quadratic[1] + root) / 24.0
        n_inflections = 2
    edges = np.empty(8)
    n_edges = _edges(inflections, n_inflections, bound, edges)
    critical = scratch[9:15]
    n_critical = _monotone_roots(cubic, 3, edges, n_edges, critical)
    n_edges = _edges(critical, n_critical, bound, edges)
    roots = scratch[15:22]
    n_roots = _monotone_roots(b, 4, edges, n_edges, roots)
    count = 0
    for i in range(n_roots):
        out[count] = roots[i]
        count += 1
    for i in range(1, n_edges - 1):  # touching points: extrema that turn towards zero
        lone = _horner(b, 4, edges[i]) * _horner(quadratic, 2, edges[i]) >= 0.0
        for j in range(n_roots):
            if edges[i - 1] <= roots[j] <= edges[i + 1]:
                lone = False
        if lone and count < 8:
            out[count] = edges[i]
            count += 1
    return count


@numba.njit(cache=True, error_model="numpy")
def _trig2_roots(k, out):
    """Real roots of k0 + k1 cos t + k2 sin t + k3 cos 2t + k4 sin 2t = 0 (at most four).

    With u = tan((t - phi) / 2) the equation times (1 + u^2)^2 is a real quartic in u.
    phi puts u = infinity at the largest of eight samples of the function, so that no
    root is near infinity and the leading coefficient is far from zero. Its real
    roots are isolated between critical points and found by bracketed Newton (no eigenvalues: no
    LAPACK, so no SciPy in a solve), then polished by Newton on the equation in t and
    kept when they meet it to 1e-9 of the coefficients' scale."""
    scale = abs(k[0]) + abs(k[1]) + abs(k[2]) + abs(k[3]) + abs(k[4])
    if scale == 0.0:
        return 0
    if math.hypot(k[3], k[4]) < 1e-14 * scale:  # no double-angle terms: a plain sinusoid
        return _solve_sinusoid(k[1], k[2], -k[0], out, 0)
    top, far = -1.0, 0.0
    for j in range(8):
        t = -math.pi + j * (math.pi / 4.0)
        value = abs(_trig2_value(k, t))
        if value > top:
            top, far = value, t
    phi = far - math.pi
    cp, sp = math.cos(phi), math.sin(phi)
    c2p, s2p = math.cos(2.0 * phi), math.sin(2.0 * phi)
    # the coefficients in tau = t - phi
    c1, s1 = k[1] * cp + k[2] * sp, k[2] * cp - k[1] * sp
    c2, s2 = k[3] * c2p + k[4] * s2p, k[4] * c2p - k[3] * s2p
    lead = k[0] - c1 + c2  # the value at tau = pi, the largest sample
    b = np.empty(5)
    b[0] = 1.0
    b[1] = (2.0 * s1 - 4.0 * s2) / lead
    b[2] = (2.0 * k[0] - 6.0 * c2) / lead
    b[3] = (2.0 * s1 + 4.0 * s2) / lead
    b[4] = (k[0] + c1 + c2) / lead
    us = np.empty(8)
    n_u = _quartic_candidates(b, us)
    count = 0
    for i in range(n_u):
        t = phi + 2.0 * math.atan(us[i])
        best, f_best = t, abs(_trig2_value(k, t))
        for _ in range(4):  # Newton on the real equation, keeping the best point
            f = _trig2_value(k, t)
            df = (-k[1] * math.sin(t) + k[2] * math.cos(t) - 2.0 * k[3] * math.sin(2.0 * t)
                  + 2.0 * k[4] * math.cos(2.0 * t))
            if df == 0.0:
                break
            t -= f / df
            f_t = abs(_trig2_value(k, t))
            if f_t < f_best:
                best, f_best = t, f_t
        if f_best <= 1e-9 * scale and count < 4:
            out[count] = math.atan2(math.sin(best), math.cos(best))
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
