/* three_parallel.c: port of kinematics/analytic/three_parallel.py (6R, axes 2, 3, 4
 * parallel: the UR class and, on the reversed chain, its mirror). Needs roots.c.
 *
 * Functions (C signature <- Python original):
 *   static int solve_three_parallel(const real *g, const real *target, const real *ref,
 *                                   real out[][6], int labels[8])
 *       <- solve_three_parallel(g, target, ref, out, labels, r06, roots); target (4, 4)
 *       row-major in the solver chain's frame, ref (6,), out (8, 6), labels (8,); the
 *       scratch r06 (3, 3) and roots (8,) are locals. Returns the count (<= 8).
 *   static void polish(const real *g, real *theta, const real *target, const real *ref,
 *                      real *ep, real *er)
 *       <- polish(g, theta, target, ref); theta (6,) in place, (ep, er) the errors left.
 *   static void pose_error(const real *g, const real *theta, const real *target, real *jac,
 *                          real *err, real *ep, real *er)
 *       <- _pose_error(g, theta, target, jac, err); jac (6, 6) row-major, err (6,).
 *   static int near_double(real c_cos, real c_sin, real rhs)  <- _near_double
 *   static real wrap(real t)                                   <- _wrap
 *   const real *vec(g, start, row); real dot(u, v); void cross(u, v, out),
 *   add(u, v, f, out), rot(k, c, s, v, out), mat_vec(m, v, out), mat_t_vec(m, v, out)
 *       <- _vec, _dot, _cross, _add, _rot, _mat_vec, _mat_t_vec (the tuples as real[3],
 *       results written into out, which may be an input; a (3, 3) matrix as real[9])
 *   static void svd_rows(real *a, real *b0, real *b1), static void svd_solve(const real *a,
 *       const real *wb, real rcond, real *x)
 *       <- np.linalg.lstsq(a, b, rcond)[0] (LAPACK gelsd: the minimum-norm solution,
 *       singular values <= rcond * the largest counted as zero) by one-sided Jacobi.
 * Uses from roots.c: solve_sinusoid, trig2_roots and FREE_AXIS_EPS.
 *
 * Constants: those set against round-off are R_TOL (the Python's values in double),
 * SLIDE_RAD a plain angle; in float WRIST_FREE and POLISHED are values of their own, and
 * every quartic root is polished (each says why below).
 */

#define SHOULDER_BIT 1
#define ELBOW_BIT 2
#define WRIST_BIT 4

/* Below this |R5 h6 across h6| the wrist counts as singular and theta6 comes from the
 * reference first; every solution of such a pair is polished (WRIST_FREE^2 < NEAR_DOUBLE).
 * In double the Python's 1e-6, about 100 times the |a6p| that the double roots leave on an
 * exact singularity. In float that noise is ~1e-4 (measured on the offset-wrist table at
 * theta5 = 0 or pi: median 9e-5, 99th percentile 3.8e-3), and R_TOL's 2.3e-2 would read a
 * wrist 1.3 deg off singular as free, where the polish from the reference's theta6 lands
 * the wrist-flip branch on its twin (12 of 1500 random UR5 poses differed from the double's
 * set, 2 at 4e-3): 4e-3 keeps the singular targets (294 of 300) in a zone of 0.23 deg. */
#if REAL_IS_FLOAT
#define WRIST_FREE RL(4e-3)
#else
#define WRIST_FREE RL(1e-6)
#endif
#define NEAR_DOUBLE R_TOL(1e-8)
/* POLISH_QUARTIC_IN_FLOAT: in float the quartic's coefficients (through Q^-1) lose enough
 * digits that its roots miss by up to ~3e-4 rad away from any double root (measured on the
 * offset-wrist table: 8 of 19087 solutions beyond 0.05 mm, up to 0.3 mm), so a float build
 * polishes every solution of the rank-2 path; double keeps the Python's test. */
/* What a polished candidate must reach to keep theta6 from the reference [m, rad]: in double
 * the Python's 1e-11, some 1e5 round-offs of the pose. A float pose settles at 1e-7 to 3e-7
 * (measured), where R_TOL's 2.3e-7 failed the reference's theta6 on singular targets and the
 * computed one then had no elbow (28 of 600 singular targets of the random reversed arm gave
 * nothing): 2e-6, ten round-offs and still a tenth of KEPT. */
#if REAL_IS_FLOAT
#define POLISHED RL(2e-6)
#else
#define POLISHED RL(1e-11)
#endif
#define KEPT R_TOL(1e-9)
#define POLISH_STEPS 4
#define POLISH_RCOND R_TOL(1e-7)
#define SLIDE_RAD RL(1e-2)
#define SVD_SWEEPS 30

/* The Python's 3-tuples are real[3] here: each helper writes its result into out, computed
 * into locals first so that out may be one of the inputs (no struct temporaries on the
 * stack). */

/* _vec: the row-th 3-vector of g from start, in place. */
static const real *vec(const real *g, int start, int row)
{
    return g + start + 3 * row;
}

static real dot(const real *u, const real *v)
{
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
}

static void cross(const real *u, const real *v, real *out)
{
    real x = u[1] * v[2] - u[2] * v[1], y = u[2] * v[0] - u[0] * v[2];
    real z = u[0] * v[1] - u[1] * v[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/* out = u + f v */
static void add(const real *u, const real *v, real f, real *out)
{
    real x = u[0] + f * v[0], y = u[1] + f * v[1], z = u[2] + f * v[2];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/* Rodrigues: out = rot(k, t) v from c = cos t, s = sin t. */
static void rot(const real *k, real c, real s, const real *v, real *out)
{
    real f = (k[0] * v[0] + k[1] * v[1] + k[2] * v[2]) * (RL(1.0) - c);
    real x[3];
    real r0, r1, r2;
    cross(k, v, x);
    r0 = f * k[0] + c * v[0] + s * x[0];
    r1 = f * k[1] + c * v[1] + s * x[1];
    r2 = f * k[2] + c * v[2] + s * x[2];
    out[0] = r0;
    out[1] = r1;
    out[2] = r2;
}

/* out = m v, m (3, 3) row-major */
static void mat_vec(const real *m, const real *v, real *out)
{
    real x = m[0] * v[0] + m[1] * v[1] + m[2] * v[2];
    real y = m[3] * v[0] + m[4] * v[1] + m[5] * v[2];
    real z = m[6] * v[0] + m[7] * v[1] + m[8] * v[2];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/* out = m^T v */
static void mat_t_vec(const real *m, const real *v, real *out)
{
    real x = m[0] * v[0] + m[3] * v[1] + m[6] * v[2];
    real y = m[1] * v[0] + m[4] * v[1] + m[7] * v[2];
    real z = m[2] * v[0] + m[5] * v[1] + m[8] * v[2];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

static real wrap(real t)
{
    if (t > R_PI) {
        return t - RL(2.0) * R_PI;
    }
    if (t <= -R_PI) {
        return t + RL(2.0) * R_PI;
    }
    return t;
}

static int near_double(real c_cos, real c_sin, real rhs)
{
    real amplitude = R_HYPOT(c_cos, c_sin);
    return amplitude > RL(0.0) && RL(1.0) - R_FABS(rhs) / amplitude < NEAR_DOUBLE;
}

/* Entry (i, j) of R_T R_tcp^T with R_tcp = r R_M (r (3, 3) row-major), summed in the
 * Python's order. */
static real tcp_error_entry(const real *g, const real *r, const real *target, int i, int j)
{
    real value = RL(0.0);
    int k;
    for (k = 0; k < 3; k++) {
        real tcp_jk = (r[3 * j] * g[G_SRM + k] + r[3 * j + 1] * g[G_SRM + 3 + k]
                       + r[3 * j + 2] * g[G_SRM + 6 + k]);
        value += target[4 * i + k] * tcp_jk;
    }
    return value;
}

/* err (6,) = target - FK(theta) on the solver chain (position; rotation vector, small
 * angles) and, into jac (6, 6) row-major, the geometric Jacobian; (*ep, *er) = (|dp|, |dr|).
 * The Python's axes and origins (6, 3) live in jac's columns until the arms are known:
 * the axes are already jac's rows 3..5, the origins wait in rows 0..2. */
static void pose_error(const real *g, const real *theta, const real *target, real *jac,
                       real *err, real *ep, real *er)
{
    real r[9] = {RL(1.0), RL(0.0), RL(0.0), RL(0.0), RL(1.0), RL(0.0), RL(0.0), RL(0.0),
                 RL(1.0)};
    real p[3], w[3];
    int i, k, row;
    for (k = 0; k < 3; k++) {
        p[k] = g[G_SP + k];
    }
    for (i = 0; i < 6; i++) {
        const real *hi = vec(g, G_SH, i);
        real c, s;
        mat_vec(r, hi, w);
        for (k = 0; k < 3; k++) {
            jac[6 * (3 + k) + i] = w[k];
            jac[6 * k + i] = p[k];
        }
        c = R_COS(theta[i]);
        s = R_SIN(theta[i]);
        /* r = r rot(hi, theta_i): rotate each row of r (as r^T's columns) backwards */
        for (row = 0; row < 3; row++) {
            rot(hi, c, -s, r + 3 * row, r + 3 * row);
        }
        mat_vec(r, vec(g, G_SP, i + 1), w); /* the step to the next joint */
        for (k = 0; k < 3; k++) {
            p[k] += w[k];
        }
    }
    for (i = 0; i < 6; i++) { /* v = cross(w, arm), w the axis, arm = p - origin */
        real a0 = p[0] - jac[i], a1 = p[1] - jac[6 + i], a2 = p[2] - jac[12 + i];
        real w0 = jac[18 + i], w1 = jac[24 + i], w2 = jac[30 + i];
        jac[i] = w1 * a2 - w2 * a1;
        jac[6 + i] = w2 * a0 - w0 * a2;
        jac[12 + i] = w0 * a1 - w1 * a0;
    }
    for (k = 0; k < 3; k++) {
        err[k] = target[4 * k + 3] - p[k];
    }
    err[3] = RL(0.5) * (tcp_error_entry(g, r, target, 2, 1)
                        - tcp_error_entry(g, r, target, 1, 2));
    err[4] = RL(0.5) * (tcp_error_entry(g, r, target, 0, 2)
                        - tcp_error_entry(g, r, target, 2, 0));
    err[5] = RL(0.5) * (tcp_error_entry(g, r, target, 1, 0)
                        - tcp_error_entry(g, r, target, 0, 1));
    *ep = R_SQRT(err[0] * err[0] + err[1] * err[1] + err[2] * err[2]);
    *er = R_SQRT(err[3] * err[3] + err[4] * err[4] + err[5] * err[5]);
}

/* One-sided Jacobi (Hestenes) on the rows of a (6, 6) row-major: plane rotations W from the
 * left until the rows are orthogonal, W a_in = a (row i = s_i v_i^T, s_i a singular value),
 * each rotation applied to the right-hand sides b0 and b1 (6,) too, so that they become
 * W b = U^T b and no U or V is stored. Accurate to rounding even for small singular values. */
static void svd_rows(real *a, real *b0, real *b1)
{
    int sweep, p, q, col;
    for (sweep = 0; sweep < SVD_SWEEPS; sweep++) {
        int rotated = 0;
        for (p = 0; p < 5; p++) {
            for (q = p + 1; q < 6; q++) {
                real alpha = RL(0.0), beta = RL(0.0), gamma = RL(0.0);
                real zeta, t, c, s, x, y;
                for (col = 0; col < 6; col++) {
                    alpha += a[6 * p + col] * a[6 * p + col];
                    beta += a[6 * q + col] * a[6 * q + col];
                    gamma += a[6 * p + col] * a[6 * q + col];
                }
                if (R_FABS(gamma) <= R_EPS * R_SQRT(alpha * beta)) {
                    continue;
                }
                rotated = 1;
                zeta = (beta - alpha) / (RL(2.0) * gamma);
                t = (zeta >= RL(0.0) ? RL(1.0) : RL(-1.0))
                    / (R_FABS(zeta) + R_HYPOT(RL(1.0), zeta));
                c = RL(1.0) / R_SQRT(RL(1.0) + t * t);
                s = c * t;
                for (col = 0; col < 6; col++) {
                    x = a[6 * p + col];
                    y = a[6 * q + col];
                    a[6 * p + col] = c * x - s * y;
                    a[6 * q + col] = s * x + c * y;
                }
                x = b0[p];
                y = b0[q];
                b0[p] = c * x - s * y;
                b0[q] = s * x + c * y;
                x = b1[p];
                y = b1[q];
                b1[p] = c * x - s * y;
                b1[q] = s * x + c * y;
            }
        }
        if (!rotated) {
            break;
        }
    }
}

/* x (6,) = np.linalg.lstsq(a_in, b, rcond)[0], the minimum-norm least-squares solution, from
 * svd_rows' a and wb = W b: the sum over the singular values s_i > rcond * max s of
 * v_i (u_i . b) / s_i = row_i wb_i / |row_i|^2 (LAPACK gelsd's rule for rcond). */
static void svd_solve(const real *a, const real *wb, real rcond, real *x)
{
    real top = RL(0.0);
    int i, col;
    for (i = 0; i < 6; i++) {
        real norm2 = RL(0.0);
        for (col = 0; col < 6; col++) {
            norm2 += a[6 * i + col] * a[6 * i + col];
        }
        if (R_SQRT(norm2) > top) {
            top = R_SQRT(norm2);
        }
        x[i] = RL(0.0);
    }
    for (i = 0; i < 6; i++) {
        real norm2 = RL(0.0), f;
        for (col = 0; col < 6; col++) {
            norm2 += a[6 * i + col] * a[6 * i + col];
        }
        if (!(R_SQRT(norm2) > rcond * top)) {
            continue;
        }
        f = wb[i] / norm2;
        for (col = 0; col < 6; col++) {
            x[col] += f * a[6 * i + col];
        }
    }
}

/* Newton steps on the solver chain's FK from a closed-form candidate near a double root;
 * theta (6,) is updated in place. Each step is the minimum-norm correction plus, along the
 * Jacobian's null space (a singular chain's self-motion), the move towards ref.
 * (*ep, *er): the position and rotation errors left [m, rad]. */
static void polish(const real *g, real *theta, const real *target, const real *ref,
                   real *ep, real *er)
{
    real jac[36], err[6], toward[6], moved[6], step[6]; /* step: lstsq's result */
    int k, i, j;
    for (k = 0; k < POLISH_STEPS; k++) {
        real gap = RL(0.0);
        int slide;
        pose_error(g, theta, target, jac, err, ep, er);
        for (i = 0; i < 6; i++) {
            toward[i] = wrap(ref[i] - theta[i]);
            if (R_FABS(toward[i]) > gap) {
                gap = R_FABS(toward[i]);
            }
        }
        slide = gap < SLIDE_RAD && k < POLISH_STEPS - 1;
        /* jac @ toward (zero without a slide), before the SVD overwrites jac */
        for (i = 0; i < 6; i++) {
            moved[i] = RL(0.0);
            for (j = 0; slide && j < 6; j++) {
                moved[i] += jac[6 * i + j] * toward[j];
            }
        }
        svd_rows(jac, err, moved);
        svd_solve(jac, err, POLISH_RCOND, step);
        for (i = 0; i < 6; i++) {
            theta[i] += step[i];
        }
        if (slide) {
            /* (I - J+ J) toward: the part of the move that leaves the pose alone (to first
             * order; the next steps take out the rest) */
            svd_solve(jac, moved, POLISH_RCOND, step);
            for (i = 0; i < 6; i++) {
                theta[i] += toward[i] - step[i];
            }
        }
    }
    pose_error(g, theta, target, jac, err, ep, er);
}

/* a3 = p23 - (p23 . h) h and b3 = p34 - (p34 . h) h, the links of the elbow across the
 * parallel axes: recomputed where used (the same rounding) rather than held on the stack. */
static void elbow_links(const real *g, real *a3, real *b3)
{
    const real *h = vec(g, G_SH, 1), *p23 = vec(g, G_SP, 2), *p34 = vec(g, G_SP, 3);
    add(p23, h, -dot(p23, h), a3);
    add(p34, h, -dot(p34, h), b3);
}

/* All theta (up to 8 x 6, POE joint angles of the solver chain) reaching target (4, 4);
 * ref (6,) fills free angles. Returns the count. */
static int solve_three_parallel(const real *g, const real *target, const real *ref,
                                real out[][6], int labels[8])
{
    real r06[9];
    real pairs[8]; /* rows: t1 in [0:4], t5 in [4:8] */
    real t3s[2];
    int i, j, count = 0, n_pairs = 0;
    unsigned pair_labels = 0u; /* bits packed 2 per pair: shoulder, wrist */
    unsigned pair_near = 0u;   /* bit i: pair i comes from a double root (polish its solutions) */
    const real *h1 = vec(g, G_SH, 0), *h = vec(g, G_SH, 1), *h5 = vec(g, G_SH, 4);
    const real *h6 = vec(g, G_SH, 5), *p01 = vec(g, G_SP, 0), *p12 = vec(g, G_SP, 1);
    const real *p45 = vec(g, G_SP, 4);
    const real *p56 = vec(g, G_SP, 5), *e = vec(g, G_E, 0);
    real p16[3], u1[3], u2[3], u3[3];
    real t[3]; /* the nested calls' intermediate vector */
    real f;
    real pa0, pa1, ra, pb0, pb1, rb, q00, q01, q10, q11, scale, s3, s4;
    real cos_coeff, sin_coeff, base3;

    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            r06[3 * i + j] = (target[4 * i] * g[G_SRM + 3 * j]
                              + target[4 * i + 1] * g[G_SRM + 3 * j + 1]
                              + target[4 * i + 2] * g[G_SRM + 3 * j + 2]);
        }
    }
    mat_vec(r06, vec(g, G_SP, 6), t); /* tool */
    for (i = 0; i < 3; i++) {
        p16[i] = target[4 * i + 3] - p01[i] - t[i];
    }
    f = dot(h1, h);
    for (i = 0; i < 3; i++) {
        u1[i] = RL(0.0) + f * h1[i]; /* _add((0, 0, 0), h1, h1 . h) */
    }
    add(h, u1, RL(-1.0), u2);
    cross(h1, h, u3);
    mat_vec(r06, h6, t); /* v */
    /* P x + r = Q y */
    pa0 = dot(p16, u2);
    pa1 = dot(p16, u3);
    ra = dot(p16, u1) - g[G_CONST_A];
    pb0 = dot(t, u2);
    pb1 = dot(t, u3);
    rb = dot(t, u1) - g[G_CONST_B];
    q00 = g[G_Q];
    q01 = g[G_Q + 1];
    q10 = g[G_Q + 2];
    q11 = g[G_Q + 3];
    scale = RL(1.0) + R_SQRT(dot(p16, p16));
    s3 = g[G_SIGN + 2];
    s4 = g[G_SIGN + 3];

    if (g[G_RANK] > RL(1.5)) {
        real i00 = g[G_QINV], i01 = g[G_QINV + 1], i10 = g[G_QINV + 2], i11 = g[G_QINV + 3];
        real g00 = i00 * pa0 + i01 * pb0, g01 = i00 * pa1 + i01 * pb1;
        real g10 = i10 * pa0 + i11 * pb0, g11 = i10 * pa1 + i11 * pb1;
        real y0 = i00 * ra + i01 * rb, y1 = i10 * ra + i11 * rb;
        real a00 = g00 * g00 + g10 * g10;
        real a11 = g01 * g01 + g11 * g11;
        real a01 = g00 * g01 + g10 * g11;
        real k[5];
        real t1s[4];
        int n1;
        k[0] = RL(0.5) * (a00 + a11) + y0 * y0 + y1 * y1 - RL(1.0);
        k[1] = RL(2.0) * (g00 * y0 + g10 * y1);
        k[2] = RL(2.0) * (g01 * y0 + g11 * y1);
        k[3] = RL(0.5) * (a00 - a11);
        k[4] = a01;
        n1 = trig2_roots(k, t1s);
        for (i = 0; i < n1; i++) {
            real t1 = t1s[i];
            real c1 = R_COS(t1), s1 = R_SIN(t1);
            real slope = (-k[1] * s1 + k[2] * c1 - RL(2.0) * k[3] * R_SIN(RL(2.0) * t1)
                          + RL(2.0) * k[4] * R_COS(RL(2.0) * t1));
            real e0 = g00 * c1 + g01 * s1 + y0;
            real e1 = g10 * c1 + g11 * s1 + y1;
            pairs[n_pairs] = t1;
            pairs[4 + n_pairs] = R_ATAN2(e1, e0);
            if (slope < RL(0.0)) {
                pair_labels |= 1u << (2 * n_pairs);
            }
            if (R_FABS(slope) < R_SQRT(NEAR_DOUBLE) * (R_FABS(k[0]) + R_FABS(k[1])
                                                       + R_FABS(k[2]) + R_FABS(k[3])
                                                       + R_FABS(k[4]))
                || REAL_IS_FLOAT) {
                /* float: every quartic root (see POLISH_QUARTIC_IN_FLOAT above) */
                pair_near |= 1u << n_pairs;
            }
            n_pairs += 1;
        }
    } else {
        real n0 = g[G_QN], n1v = g[G_QN + 1];
        real c_cos = n0 * pa0 + n1v * pb0, c_sin = n0 * pa1 + n1v * pb1;
        real rhs = -(n0 * ra + n1v * rb);
        real t1s[2], t5s[2];
        real qm0, qm1, pm0, pm1, rm;
        int n1, m;
        if (R_HYPOT(c_cos, c_sin) < FREE_AXIS_EPS * scale) {
            /* theta1 free (shoulder singular): keep the reference where the equation holds */
            n1 = 0;
            if (R_FABS(rhs) < R_TOL(1e-9) * scale) {
                t1s[0] = ref[0];
                n1 = 1;
            }
        } else {
            n1 = solve_sinusoid(c_cos, c_sin, rhs, t1s, 0);
        }
        m = (int)g[G_QROW];
        qm0 = m == 0 ? q00 : q10;
        qm1 = m == 0 ? q01 : q11;
        pm0 = m == 0 ? pa0 : pb0;
        pm1 = m == 0 ? pa1 : pb1;
        rm = m == 0 ? ra : rb;
        for (i = 0; i < n1; i++) {
            real t1 = t1s[i];
            real c1 = R_COS(t1), s1 = R_SIN(t1);
            real slope = -c_cos * s1 + c_sin * c1;
            real rhs5 = pm0 * c1 + pm1 * s1 + rm;
            int near = near_double(c_cos, c_sin, rhs) || near_double(qm0, qm1, rhs5);
            int n5 = solve_sinusoid(qm0, qm1, rhs5, t5s, 0);
            for (j = 0; j < n5; j++) {
                pairs[n_pairs] = t1;
                pairs[4 + n_pairs] = t5s[j];
                if (slope < RL(0.0)) {
                    pair_labels |= 1u << (2 * n_pairs);
                }
                if (near) {
                    pair_near |= 1u << n_pairs;
                }
                n_pairs += 1;
            }
        }
    }

    {
        real a3[3], b3[3];
        elbow_links(g, a3, b3);
        cross(h, b3, t); /* hb */
        cos_coeff = RL(2.0) * dot(a3, b3);
        sin_coeff = RL(2.0) * s3 * dot(a3, t);
        base3 = dot(a3, a3) + dot(b3, b3);
    }
    for (i = 0; i < n_pairs; i++) {
        real t1 = pairs[i], t5 = pairs[4 + i];
        real c1 = R_COS(t1), s1 = R_SIN(t1), c5 = R_COS(t5), s5 = R_SIN(t5);
        int label = (pair_labels & (1u << (2 * i))) ? SHOULDER_BIT : 0;
        real a6p[3], b6p[3];
        real wrist;
        int near, attempts, first, attempt;
        if (-q10 * s5 + q11 * c5 < RL(0.0)) {
            label |= WRIST_BIT;
        }
        for (j = 0; j < 3; j++) {
            t[j] = u1[j] + c1 * u2[j] + s1 * u3[j]; /* R1 h */
        }
        mat_t_vec(r06, t, a6p);   /* a6 */
        rot(h5, c5, -s5, h, b6p); /* b6 */
        add(a6p, h6, -dot(a6p, h6), a6p);
        add(b6p, h6, -dot(b6p, h6), b6p);
        wrist = dot(a6p, a6p);
        near = ((pair_near >> i) & 1u) == 1u || wrist < NEAR_DOUBLE;
        /* On (or next to) the wrist singularity first theta6 from the reference: the
         * current configuration lies on the self-motion. Kept when every solution it gives
         * polishes onto the target; else theta6 as computed. */
        attempts = wrist < WRIST_FREE * WRIST_FREE ? 2 : 1;
        first = count;
        for (attempt = 0; attempt < attempts; attempt++) {
            real t6, c6, s6, t234, c234, s234, rhs3, amplitude3;
            real me[3], w[3], delta[3];
            int near3, n3, reached;
            count = first;
            if (attempt == 0 && attempts == 2) {
                t6 = ref[5];
            } else if (wrist < FREE_AXIS_EPS * FREE_AXIS_EPS) {
                t6 = ref[5]; /* R5 h6 along h: theta4 + theta6 fixed, theta6 free */
            } else {
                cross(a6p, b6p, t);
                t6 = R_ATAN2(dot(h6, t), dot(a6p, b6p));
            }
            c6 = R_COS(t6);
            s6 = R_SIN(t6);
            /* R234 = R1^T R06 R6^T R5^T, read as the angle it turns e by about h */
            rot(h5, c5, -s5, e, me);
            rot(h6, c6, -s6, me, me);
            mat_vec(r06, me, me);
            rot(h1, c1, -s1, me, me);
            cross(e, me, t);
            t234 = R_ATAN2(dot(h, t), dot(e, me));
            c234 = R_COS(t234);
            s234 = R_SIN(t234);
            rot(h5, c5, s5, p56, w);
            add(p45, w, RL(1.0), w);
            rot(h, c234, s234, w, w);
            rot(h1, c1, -s1, p16, delta);
            add(delta, p12, RL(-1.0), delta);
            add(delta, w, RL(-1.0), delta);
            add(delta, h, -dot(delta, h), delta);
            rhs3 = dot(delta, delta) - base3;
            near3 = near || near_double(cos_coeff, sin_coeff, rhs3);
            n3 = solve_sinusoid(cos_coeff, sin_coeff, rhs3, t3s, 0);
            amplitude3 = R_HYPOT(cos_coeff, sin_coeff);
            if (n3 == 0 && near
                && R_FABS(rhs3) < (RL(1.0) + R_SQRT(NEAR_DOUBLE)) * amplitude3) {
                /* the elbow stretched or folded, pushed just past it by the double roots'
                 * error: its one root, for the polish to settle */
                t3s[0] = R_ATAN2(sin_coeff, cos_coeff) + (rhs3 > RL(0.0) ? RL(0.0) : R_PI);
                n3 = 1;
            }
            reached = n3 > 0;
            for (j = 0; j < n3; j++) {
                real t3 = t3s[j];
                real c3 = R_COS(t3), s3v = R_SIN(t3);
                real t2;
                real *row = out[count];
                int lab = label;
                real v2[3], a3[3], b3[3];
                if (-cos_coeff * s3v + sin_coeff * c3 < RL(0.0)) {
                    lab |= ELBOW_BIT;
                }
                elbow_links(g, a3, b3);
                rot(h, c3, s3 * s3v, b3, v2);
                add(a3, v2, RL(1.0), v2);
                if (dot(v2, v2) < FREE_AXIS_EPS * FREE_AXIS_EPS) {
                    t2 = ref[1]; /* the arm folded onto axis 2 */
                } else {
                    cross(v2, delta, t);
                    t2 = R_ATAN2(dot(h, t), dot(v2, delta));
                }
                row[0] = t1;
                row[1] = t2;
                row[2] = t3;
                row[3] = s4 * (t234 - t2 - s3 * t3);
                row[4] = t5;
                row[5] = t6;
                if (near3) {
                    real ep, er;
                    polish(g, row, target, ref, &ep, &er);
                    if (!(ep < POLISHED && er < POLISHED)) {
                        reached = 0;
                    }
                    if (!(ep < KEPT && er < KEPT)) {
                        continue; /* the double roots' error did not settle: no solution */
                    }
                }
                row[0] = wrap(row[0]);
                row[3] = wrap(row[3]);
                labels[count] = lab;
                count += 1;
            }
            if (reached) {
                break;
            }
        }
    }
    return count;
}
