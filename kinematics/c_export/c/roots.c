/* roots.c: port of kinematics/analytic/roots.py (sinusoids and degree-2 trigonometric
 * polynomials), line by line: the same branches, epsilons and order of roots.
 *
 *   static real clamped_acos(real x);                                 _clamped_acos
 *   static int  solve_sinusoid(real c_cos, real c_sin, real rhs,
 *                              real *out, int start);                 _solve_sinusoid
 *   static real trig2_value(const real k[5], real t);                 _trig2_value
 *   static real horner(const real *c, int n, real x);                 _horner
 *   static real horner_slope(const real *c, int n, real x,
 *                            real *slope);                            _horner_slope
 *   static int  monotone_roots(const real *c, int n, const real *edges,
 *                              int n_edges, real *out);               _monotone_roots
 *   static int  edges_of(const real *points, int n_points, real bound,
 *                        real edges[8]);                              _edges
 *   static int  quartic_candidates(const real b[5], real out[8]);     _quartic_candidates
 *   static int  trig2_roots(const real k[5], real out[4]);            _trig2_roots
 *
 * (_edges is edges_of here: quartic_candidates has a local array named edges.)
 * _clamped_sqrt and _mul_affine are in position.c, their only user: here a three-parallel
 * export would hold them unused, which -Werror=unused-function refuses.
 * Returns are counts of roots written; scratch arrays are small locals (no heap).
 */

/* Structural tolerance on geometry (m or unitless sines): a geometric constant. */
#define GEOMETRY_EPS RL(1e-9)
/* A square root / arccos argument this far (relative) outside its domain is rounding
 * (a target on the workspace boundary): set against round-off, so scaled in float. */
#define DOMAIN_EPS R_TOL(1e-10)
/* Distance below which an axis is taken to pass through the target [m]: rounding of a
 * point on the axis, so scaled in float too. */
#define FREE_AXIS_EPS R_TOL(1e-10)

static real clamped_acos(real x)
{
    if (RL(-1.0) <= x && x <= RL(1.0)) {
        return R_ACOS(x);
    }
    if (RL(1.0) < x && x < RL(1.0) + DOMAIN_EPS) {
        return RL(0.0);
    }
    if (RL(-1.0) - DOMAIN_EPS < x && x < RL(-1.0)) {
        return R_PI;
    }
    return R_NAN;
}

/* Roots of c_cos cos(t) + c_sin sin(t) = rhs into out[start..]; returns how many. */
static int solve_sinusoid(real c_cos, real c_sin, real rhs, real *out, int start)
{
    real amplitude = R_HYPOT(c_cos, c_sin);
    real ratio, spread, phase;
    if (amplitude < GEOMETRY_EPS) {
        return 0;
    }
    ratio = rhs / amplitude;
    spread = clamped_acos(ratio);
    if (isnan(spread)) {
        return 0;
    }
    phase = R_ATAN2(c_sin, c_cos);
    out[start] = phase + spread;
    if (spread == RL(0.0) || spread == R_PI) {
        return 1;
    }
    out[start + 1] = phase - spread;
    return 2;
}

static real trig2_value(const real k[5], real t)
{
    return (k[0] + k[1] * R_COS(t) + k[2] * R_SIN(t) + k[3] * R_COS(RL(2.0) * t)
            + k[4] * R_SIN(RL(2.0) * t));
}

/* c[0] x^n + c[1] x^(n-1) + ... + c[n]. */
static real horner(const real *c, int n, real x)
{
    real value = c[0];
    int i;
    for (i = 1; i < n + 1; i++) {
        value = value * x + c[i];
    }
    return value;
}

/* The polynomial c at x (returned) and its derivative (into *slope). */
static real horner_slope(const real *c, int n, real x, real *slope)
{
    real value = c[0];
    real s = RL(0.0);
    int i;
    for (i = 1; i < n + 1; i++) {
        s = s * x + value;
        value = value * x + c[i];
    }
    *slope = s;
    return value;
}

/* The real roots of the degree-n polynomial c (c[0] != 0) between consecutive edges
 * (sorted; monotone between them), by Newton kept inside the shrinking bracket. */
static int monotone_roots(const real *c, int n, const real *edges, int n_edges, real *out)
{
    int count = 0;
    int i, it;
    for (i = 0; i < n_edges - 1; i++) {
        real lo = edges[i], hi = edges[i + 1];
        real f_lo = horner(c, n, lo), f_hi = horner(c, n, hi);
        real x;
        if (f_lo == RL(0.0)) {
            out[count] = lo;
            count += 1;
            continue;
        }
        if (f_lo * f_hi > RL(0.0) || f_hi == RL(0.0)) { /* no crossing, or at the next edge */
            continue;
        }
        x = RL(0.5) * (lo + hi);
        for (it = 0; it < 100; it++) { /* Newton, falling back to bisection outside the bracket */
            real df_x;
            real f_x = horner_slope(c, n, x, &df_x);
            real step, newton;
            if (f_x == RL(0.0)) {
                break;
            }
            if ((f_x < RL(0.0)) == (f_lo < RL(0.0))) {
                lo = x;
                f_lo = f_x;
            } else {
                hi = x;
            }
            step = df_x != RL(0.0) ? f_x / df_x : RL(0.0);
            newton = x - step;
            if (!(lo < newton && newton < hi) || df_x == RL(0.0)) {
                newton = RL(0.5) * (lo + hi);
            }
            /* converged: the step below the type's resolution (in float, R_TOL's scaling
             * of 1e-16 would lie below float's epsilon: a bisection to the end instead) */
#if REAL_IS_FLOAT
            if (R_FABS(newton - x) <= R_EPS * RL(0.5) * R_FABS(x) || !(lo < newton && newton < hi)) {
#else
            if (R_FABS(newton - x) <= RL(1e-16) * R_FABS(x) || !(lo < newton && newton < hi)) {
#endif
                break;
            }
            x = newton;
        }
        out[count] = x; /* the last iterate: converged, or exactly a root */
        count += 1;
    }
    if (n_edges > 1 && horner(c, n, edges[n_edges - 1]) == RL(0.0)) {
        out[count] = edges[n_edges - 1];
        count += 1;
    }
    return count;
}

/* -bound, the points inside (-bound, bound) in order, bound; returns how many. */
static int edges_of(const real *points, int n_points, real bound, real edges[8])
{
    int n = 1;
    int i, j;
    edges[0] = -bound;
    for (i = 0; i < n_points; i++) {
        if (-bound < points[i] && points[i] < bound) {
            edges[n] = points[i];
            n += 1;
        }
    }
    edges[n] = bound;
    n += 1;
    for (i = 2; i < n - 1; i++) { /* insertion sort of at most three points */
        j = i;
        while (j > 1 && edges[j - 1] > edges[j]) {
            real swap = edges[j - 1];
            edges[j - 1] = edges[j];
            edges[j] = swap;
            j -= 1;
        }
    }
    return n;
}

/* Real roots of u^4 + b[1] u^3 + b[2] u^2 + b[3] u + b[4] (b[0] = 1), each isolated
 * between the critical points, plus every critical point whose two neighbouring
 * intervals hold no root (a double root the rounding lifted off zero); the caller
 * keeps what meets the equation. Returns how many were written. */
static int quartic_candidates(const real b[5], real out[8])
{
    /* Cauchy: all roots inside */
    real bound = RL(1.0) + R_FMAX(R_FMAX(R_FABS(b[1]), R_FABS(b[2])),
                                  R_FMAX(R_FABS(b[3]), R_FABS(b[4])));
    real cubic[4], quadratic[3], inflections[2], critical[6], roots[7], edges[8];
    int n_inflections = 0;
    int n_edges, n_critical, n_roots;
    int count = 0;
    int i, j;
    real disc;
    cubic[0] = RL(4.0);
    cubic[1] = RL(3.0) * b[1];
    cubic[2] = RL(2.0) * b[2];
    cubic[3] = b[3];
    quadratic[0] = RL(12.0);
    quadratic[1] = RL(6.0) * b[1];
    quadratic[2] = RL(2.0) * b[2];
    disc = quadratic[1] * quadratic[1] - RL(4.0) * quadratic[0] * quadratic[2];
    if (disc >= RL(0.0)) {
        real root = R_SQRT(disc);
        inflections[0] = (-quadratic[1] - root) / RL(24.0);
        inflections[1] = (-quadratic[1] + root) / RL(24.0);
        n_inflections = 2;
    }
    n_edges = edges_of(inflections, n_inflections, bound, edges);
    n_critical = monotone_roots(cubic, 3, edges, n_edges, critical);
    n_edges = edges_of(critical, n_critical, bound, edges);
    n_roots = monotone_roots(b, 4, edges, n_edges, roots);
    for (i = 0; i < n_roots; i++) {
        out[count] = roots[i];
        count += 1;
    }
    for (i = 1; i < n_edges - 1; i++) { /* touching points: extrema that turn towards zero */
        int lone = horner(b, 4, edges[i]) * horner(quadratic, 2, edges[i]) >= RL(0.0);
        for (j = 0; j < n_roots; j++) {
            if (edges[i - 1] <= roots[j] && roots[j] <= edges[i + 1]) {
                lone = 0;
            }
        }
        if (lone && count < 8) {
            out[count] = edges[i];
            count += 1;
        }
    }
    return count;
}

/* Real roots of k0 + k1 cos t + k2 sin t + k3 cos 2t + k4 sin 2t = 0 (at most four), in
 * (-pi, pi]: the quartic in u = tan((t - phi) / 2), phi putting u = infinity at the
 * largest of eight samples, its roots polished by Newton on the equation in t and kept
 * when they meet it to 1e-9 of the coefficients' scale. */
static int trig2_roots(const real k[5], real out[4])
{
    real scale = R_FABS(k[0]) + R_FABS(k[1]) + R_FABS(k[2]) + R_FABS(k[3]) + R_FABS(k[4]);
    real top = RL(-1.0), far = RL(0.0);
    real phi, cp, sp, c2p, s2p, c1, s1, c2, s2, lead;
    real b[5], us[8];
    int n_u, count = 0;
    int i, j, it;
    if (scale == RL(0.0)) {
        return 0;
    }
    if (R_HYPOT(k[3], k[4]) < R_TOL(1e-14) * scale) { /* no double-angle terms: a sinusoid */
        return solve_sinusoid(k[1], k[2], -k[0], out, 0);
    }
    for (j = 0; j < 8; j++) {
        real t = -R_PI + (real)j * (R_PI / RL(4.0));
        real value = R_FABS(trig2_value(k, t));
        if (value > top) {
            top = value;
            far = t;
        }
    }
    phi = far - R_PI;
    cp = R_COS(phi);
    sp = R_SIN(phi);
    c2p = R_COS(RL(2.0) * phi);
    s2p = R_SIN(RL(2.0) * phi);
    /* the coefficients in tau = t - phi */
    c1 = k[1] * cp + k[2] * sp;
    s1 = k[2] * cp - k[1] * sp;
    c2 = k[3] * c2p + k[4] * s2p;
    s2 = k[4] * c2p - k[3] * s2p;
    lead = k[0] - c1 + c2; /* the value at tau = pi, the largest sample */
    b[0] = RL(1.0);
    b[1] = (RL(2.0) * s1 - RL(4.0) * s2) / lead;
    b[2] = (RL(2.0) * k[0] - RL(6.0) * c2) / lead;
    b[3] = (RL(2.0) * s1 + RL(4.0) * s2) / lead;
    b[4] = (k[0] + c1 + c2) / lead;
    n_u = quartic_candidates(b, us);
    for (i = 0; i < n_u; i++) {
        real t = phi + RL(2.0) * R_ATAN(us[i]);
        real best = t, f_best = R_FABS(trig2_value(k, t));
        for (it = 0; it < 4; it++) { /* Newton on the real equation, keeping the best point */
            real f = trig2_value(k, t);
            real df = (-k[1] * R_SIN(t) + k[2] * R_COS(t) - RL(2.0) * k[3] * R_SIN(RL(2.0) * t)
                       + RL(2.0) * k[4] * R_COS(RL(2.0) * t));
            real f_t;
            if (df == RL(0.0)) {
                break;
            }
            t -= f / df;
            f_t = R_FABS(trig2_value(k, t));
            if (f_t < f_best) {
                best = t;
                f_best = f_t;
            }
        }
        if (f_best <= R_TOL(1e-9) * scale && count < 4) {
            out[count] = R_ATAN2(R_SIN(best), R_COS(best));
            count += 1;
        }
    }
    return count;
}
