/* three_parallel.c: port of kinematics/analytic/three_parallel.py (6R, axes 2, 3, 4
 * parallel: the UR class and, on the reversed chain, its mirror). Needs roots.c.
 *
 * Functions (C signature <- Python original):
 *   static int solve_three_parallel(const real *g, const real *target, const real *ref,
 *                                   real out[][6], int labels[8])
 *       <- solve_three_parallel(g, target, ref, out, labels, r06, roots); target (4, 4)
 *       row-major in the solver chain's frame, ref (6,), out (8, 6), labels (8,). Returns
 *       the count (<= 8). Its body is split in stages, each a NOINLINE function whose frame
 *       has ended before the next one's starts (the MCU's stack holds the deepest stage, not
 *       their sum), the numba scratch in out's unused rows (PAIR_ROW, rows 0 and 2):
 *       pair_terms(g, target, out)             P x + r = Q y's terms into out[0], out[2][0]
 *       find_pairs(g, ref, out)                the (theta1, theta5) pairs; count and bits
 *       pair_rows(g, target, ref, t1, t5, label, near, attempt, out, labels)
 *                                              one pair's rows for one theta6 attempt
 *       target_terms(g, target, r06, p16, u)   r06, p16 and R1 h's basis, for both
 *   static int polish(const real *g, real *theta, const real *target, const real *ref)
 *       <- polish(g, theta, target, ref); theta (6,) in place; returns whether the errors
 *       left pass KEPT and POLISHED (POLISH_KEPT, POLISH_SETTLED) instead of (ep, er).
 *   static void pose_error(const real *g, const real *theta, const real *target, real *jac,
 *                          real *err, real *ep, real *er)
 *       <- _pose_error(g, theta, target, jac, err); jac (6, 6) row-major, err (6,).
 *   static int near_double(real c_cos, real c_sin, real rhs)  <- _near_double
 *   static real wrap(real t)                                   <- _wrap
 *   const real *vec(g, start, row); real dot(u, v); void cross(u, v, out),
 *   add(u, v, f, out), rot(k, c, s, v, out), mat_vec(m, v, out), mat_t_vec(m, v, out)
 *       <- _vec, _dot, _cross, _add, _rot, _mat_vec, _mat_t_vec (the tuples as real[3],
 *       results written into out, which may be an input; a (3, 3) matrix as real[9])
 *   static void svd_rows(real *a, real *b0), static void svd_apply(const real *a, real *wb,
 *       real rcond, const real *base, real *theta)
 *       <- np.linalg.lstsq(a, b, rcond)[0] (LAPACK gelsd: the minimum-norm solution,
 *       singular values <= rcond * the largest counted as zero) by one-sided Jacobi, added
 *       into theta as polish adds it; lstsq(J, J toward) as (W J) toward after the SVD.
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
/* A function the stack's depth needs apart (ranges.c defines the same): its frame then
 * starts only after its caller's siblings' have ended. */
#ifndef NOINLINE
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif
#endif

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
    /* k x v written out: cross's frame would sit on the polish's deepest path */
    real r0 = f * k[0] + c * v[0] + s * (k[1] * v[2] - k[2] * v[1]);
    real r1 = f * k[1] + c * v[1] + s * (k[2] * v[0] - k[0] * v[2]);
    real r2 = f * k[2] + c * v[2] + s * (k[0] * v[1] - k[1] * v[0]);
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
    /* err[3 + k] = (m[b][a] - m[a][b]) / 2 with (a, b) = (k + 1, k + 2) mod 3 and m = R_T
     * R_tcp^T, R_tcp = r R_M, each entry summed in the Python's order (in place: a helper's
     * frame would sit at the deepest point of the polish) */
    for (k = 0; k < 3; k++) {
        int a = (k + 1) % 3, b = (k + 2) % 3;
        real m_ba = RL(0.0), m_ab = RL(0.0);
        for (row = 0; row < 3; row++) {
            m_ba += target[4 * b + row] * (r[3 * a] * g[G_SRM + row]
                                           + r[3 * a + 1] * g[G_SRM + 3 + row]
                                           + r[3 * a + 2] * g[G_SRM + 6 + row]);
            m_ab += target[4 * a + row] * (r[3 * b] * g[G_SRM + row]
                                           + r[3 * b + 1] * g[G_SRM + 3 + row]
                                           + r[3 * b + 2] * g[G_SRM + 6 + row]);
        }
        err[3 + k] = RL(0.5) * (m_ba - m_ab);
    }
    *ep = R_SQRT(err[0] * err[0] + err[1] * err[1] + err[2] * err[2]);
    *er = R_SQRT(err[3] * err[3] + err[4] * err[4] + err[5] * err[5]);
}

/* One-sided Jacobi (Hestenes) on the rows of a (6, 6) row-major: plane rotations W from the
 * left until the rows are orthogonal, W a_in = a (row i = s_i v_i^T, s_i a singular value),
 * each rotation applied to the right-hand side b0 (6,) too, so that it becomes
 * W b = U^T b and no U or V is stored. Accurate to rounding even for small singular values. */
static NOINLINE void svd_rows(real *a, real *b0)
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
            }
        }
        if (!rotated) {
            break;
        }
    }
}

/* theta (6,) += x, or with base theta += base - x, where x = np.linalg.lstsq(a_in, b,
 * rcond)[0], the minimum-norm least-squares solution, from svd_rows' a and wb = W b: the sum
 * over the
 * singular values s_i > rcond * max s of v_i (u_i . b) / s_i = row_i wb_i / |row_i|^2
 * (LAPACK gelsd's rule for rcond). wb becomes those coefficients (zero for the rows cut),
 * so no x is stored: each x[col] is summed over i in lstsq's order, then added. */
static NOINLINE void svd_apply(const real *a, real *wb, real rcond, const real *base,
                               real *theta)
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
    }
    for (i = 0; i < 6; i++) {
        real norm2 = RL(0.0);
        for (col = 0; col < 6; col++) {
            norm2 += a[6 * i + col] * a[6 * i + col];
        }
        wb[i] = R_SQRT(norm2) > rcond * top ? wb[i] / norm2 : RL(0.0);
    }
    for (col = 0; col < 6; col++) {
        real x = RL(0.0);
        for (i = 0; i < 6; i++) {
            if (wb[i] != RL(0.0)) {
                x += wb[i] * a[6 * i + col];
            }
        }
        theta[col] += base ? base[col] - x : x;
    }
}

/* Newton steps on the solver chain's FK from a closed-form candidate near a double root;
 * theta (6,) is updated in place. Each step is the minimum-norm correction plus, along the
 * Jacobian's null space (a singular chain's self-motion), the move towards ref. Returns
 * what the position and rotation errors left [m, rad] (the Python's (ep, er)) reach:
 * POLISH_KEPT when both are below KEPT, plus 2 (POLISH_SETTLED in all) when below POLISHED,
 * else 0: one value, no addresses of the caller's locals. */
#define POLISH_KEPT 1
#define POLISH_SETTLED 3
static NOINLINE int polish(const real *g, real *theta, const real *target, const real *ref)
{
    real jac[36], err[6], toward[6];
    real ep, er;
    int k, i, j;
    for (k = 0; k < POLISH_STEPS; k++) {
        real gap = RL(0.0);
        int slide;
        pose_error(g, theta, target, jac, err, &ep, &er);
        for (i = 0; i < 6; i++) {
            toward[i] = wrap(ref[i] - theta[i]);
            if (R_FABS(toward[i]) > gap) {
                gap = R_FABS(toward[i]);
            }
        }
        slide = gap < SLIDE_RAD && k < POLISH_STEPS - 1;
        svd_rows(jac, err);
        svd_apply(jac, err, POLISH_RCOND, 0, theta); /* the step; err is spent */
        if (slide) {
            /* (I - J+ J) toward: the part of the move that leaves the pose alone (to first
             * order; the next steps take out the rest). lstsq(J, J toward) from the rotated
             * rows: W (J toward) = (W J) toward, so err takes it and no third vector is
             * kept through the SVD. */
            for (i = 0; i < 6; i++) {
                err[i] = RL(0.0);
                for (j = 0; j < 6; j++) {
                    err[i] += jac[6 * i + j] * toward[j];
                }
            }
            svd_apply(jac, err, POLISH_RCOND, toward, theta);
        }
    }
    pose_error(g, theta, target, jac, err, &ep, &er);
    return (ep < KEPT && er < KEPT ? POLISH_KEPT : 0) | (ep < POLISHED && er < POLISHED ? 2 : 0);
}

/* Pair k's row of out: the rows of pairs 0..k-1 (at most 2 each) end before it, so the
 * candidates need no array of their own on the stack. */
#define PAIR_ROW(k) (2 * (k) + 1)

/* a3 = p23 - (p23 . h) h and b3 = p34 - (p34 . h) h, the links of the elbow across the
 * parallel axes: recomputed where used (the same rounding) rather than held on the stack. */
static void elbow_links(const real *g, real *a3, real *b3)
{
    const real *h = vec(g, G_SH, 1), *p23 = vec(g, G_SP, 2), *p34 = vec(g, G_SP, 3);
    add(p23, h, -dot(p23, h), a3);
    add(p34, h, -dot(p34, h), b3);
}

/* The target's terms both stages read: r06 (3, 3), p16 and u = (u1, u2, u3), the basis
 * R1 h is affine in (cos, sin of theta1). Each stage computes them in its own frame (the
 * same operations, the same values), so that neither holds them while the polish runs. */
static void target_terms(const real *g, const real *target, real r06[9], real p16[3],
                         real u[9])
{
    const real *h1 = vec(g, G_SH, 0), *h = vec(g, G_SH, 1), *p01 = vec(g, G_SP, 0);
    real t[3];
    real f;
    int i, j;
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
        u[i] = RL(0.0) + f * h1[i]; /* _add((0, 0, 0), h1, h1 . h) */
    }
    add(h, u, RL(-1.0), u + 3);
    cross(h1, h, u + 6);
}

/* P x + r = Q y's terms (pa0, pa1, ra, pb0, pb1, rb) into out[0] and the scale 1 + |p16|
 * into out[2][0], rows no pair or solution uses yet: the root finding's frame then holds
 * none of the target's terms (find_pairs reads them first). */
static NOINLINE void pair_terms(const real *g, const real *target, real out[][6])
{
    real r06[9], p16[3], u[9], t[3];
    target_terms(g, target, r06, p16, u);
    mat_vec(r06, vec(g, G_SH, 5), t); /* v */
    out[0][0] = dot(p16, u + 3);
    out[0][1] = dot(p16, u + 6);
    out[0][2] = dot(p16, u) - g[G_CONST_A];
    out[0][3] = dot(t, u + 3);
    out[0][4] = dot(t, u + 6);
    out[0][5] = dot(t, u) - g[G_CONST_B];
    out[2][0] = RL(1.0) + R_SQRT(dot(p16, p16));
}

/* The (theta1, theta5) candidates, at most 4, pair k in row PAIR_ROW(k) of out (its
 * entries 0 and 1), where no solution of an earlier pair is written. Returns the count,
 * and above it (from bit PAIR_BITS) bit 2 k of the pair's shoulder label and bit 2 k + 1
 * whether it comes from a double root (its solutions are polished): one value. */
#define PAIR_BITS 4
static NOINLINE unsigned find_pairs(const real *g, const real *ref, real out[][6])
{
    /* P x + r = Q y, from pair_terms */
    real pa0 = out[0][0], pa1 = out[0][1], ra = out[0][2];
    real pb0 = out[0][3], pb1 = out[0][4], rb = out[0][5], scale = out[2][0];
    unsigned pair_labels = 0u;
    int i, j, n_pairs = 0;

    if (g[G_RANK] > RL(1.5)) {
        real i00 = g[G_QINV], i01 = g[G_QINV + 1], i10 = g[G_QINV + 2], i11 = g[G_QINV + 3];
        real g00 = i00 * pa0 + i01 * pb0, g01 = i00 * pa1 + i01 * pb1;
        real g10 = i10 * pa0 + i11 * pb0, g11 = i10 * pa1 + i11 * pb1;
        real y0 = i00 * ra + i01 * rb, y1 = i10 * ra + i11 * rb;
        real a00 = g00 * g00 + g10 * g10;
        real a11 = g01 * g01 + g11 * g11;
        real a01 = g00 * g01 + g10 * g11;
        /* the quartic's coefficients and roots in rows 0 and 2 of out, whose terms are read
         * and which no pair uses: not on the stack under the root finding's */
        real *k = out[0], *t1s = out[2];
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
            out[PAIR_ROW(n_pairs)][0] = t1;
            out[PAIR_ROW(n_pairs)][1] = R_ATAN2(e1, e0);
            if (slope < RL(0.0)) {
                pair_labels |= 1u << (2 * n_pairs);
            }
            if (R_FABS(slope) < R_SQRT(NEAR_DOUBLE) * (R_FABS(k[0]) + R_FABS(k[1])
                                                       + R_FABS(k[2]) + R_FABS(k[3])
                                                       + R_FABS(k[4]))
                || REAL_IS_FLOAT) {
                /* float: every quartic root (see POLISH_QUARTIC_IN_FLOAT above) */
                pair_labels |= 2u << (2 * n_pairs);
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
        qm0 = m == 0 ? g[G_Q] : g[G_Q + 2];
        qm1 = m == 0 ? g[G_Q + 1] : g[G_Q + 3];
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
                out[PAIR_ROW(n_pairs)][0] = t1;
                out[PAIR_ROW(n_pairs)][1] = t5s[j];
                if (slope < RL(0.0)) {
                    pair_labels |= 1u << (2 * n_pairs);
                }
                if (near) {
                    pair_labels |= 2u << (2 * n_pairs);
                }
                n_pairs += 1;
            }
        }
    }
    return (unsigned)n_pairs | pair_labels << PAIR_BITS;
}

/* The solutions of one pair (t1, t5) for one attempt at theta6 (attempt 0 takes it from
 * the reference when the wrist is singular), unpolished and theta1, theta4 not yet wrapped:
 * at most 2 rows into out and their labels. Returns their count (bits ROWS_COUNT), whether
 * the pair's wrist allows a second attempt (ROWS_RETRY) and whether the rows come from a
 * double root (ROWS_POLISH), as one value. */
#define ROWS_COUNT 3
#define ROWS_RETRY 4
#define ROWS_POLISH 8
static NOINLINE int pair_rows(const real *g, const real *target, const real *ref, real t1,
                              real t5, int label, int near, int attempt, real out[][6],
                              int labels[])
{
    const real *h1 = vec(g, G_SH, 0), *h = vec(g, G_SH, 1), *h5 = vec(g, G_SH, 4);
    const real *h6 = vec(g, G_SH, 5), *p12 = vec(g, G_SP, 1), *p45 = vec(g, G_SP, 4);
    const real *p56 = vec(g, G_SP, 5), *e = vec(g, G_E, 0);
    real r06[9], p16[3], u[9], t[3], a6p[3], b6p[3], me[3], w[3], delta[3], t3s[2];
    real c1 = R_COS(t1), s1 = R_SIN(t1), c5 = R_COS(t5), s5 = R_SIN(t5);
    real s3 = g[G_SIGN + 2], s4 = g[G_SIGN + 3];
    real cos_coeff, sin_coeff, wrist, t6, c6, s6, t234, c234, s234, rhs3, amplitude3;
    int j, n3, near3, retry;
    target_terms(g, target, r06, p16, u);
    {
        real a3[3], b3[3];
        elbow_links(g, a3, b3);
        cross(h, b3, t); /* hb */
        cos_coeff = RL(2.0) * dot(a3, b3);
        sin_coeff = RL(2.0) * s3 * dot(a3, t);
        rhs3 = dot(a3, a3) + dot(b3, b3); /* base3, until rhs3 is known */
    }
    if (-g[G_Q + 2] * s5 + g[G_Q + 3] * c5 < RL(0.0)) {
        label |= WRIST_BIT;
    }
    for (j = 0; j < 3; j++) {
        t[j] = u[j] + c1 * u[3 + j] + s1 * u[6 + j]; /* R1 h */
    }
    mat_t_vec(r06, t, a6p);   /* a6 */
    rot(h5, c5, -s5, h, b6p); /* b6 */
    add(a6p, h6, -dot(a6p, h6), a6p);
    add(b6p, h6, -dot(b6p, h6), b6p);
    wrist = dot(a6p, a6p);
    near = near || wrist < NEAR_DOUBLE;
    /* On (or next to) the wrist singularity first theta6 from the reference: the current
     * configuration lies on the self-motion. Kept when every solution it gives polishes
     * onto the target; else theta6 as computed. */
    retry = wrist < WRIST_FREE * WRIST_FREE;
    if (attempt == 0 && retry) {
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
    rhs3 = dot(delta, delta) - rhs3;
    near3 = near || near_double(cos_coeff, sin_coeff, rhs3);
    n3 = solve_sinusoid(cos_coeff, sin_coeff, rhs3, t3s, 0);
    amplitude3 = R_HYPOT(cos_coeff, sin_coeff);
    if (n3 == 0 && near && R_FABS(rhs3) < (RL(1.0) + R_SQRT(NEAR_DOUBLE)) * amplitude3) {
        /* the elbow stretched or folded, pushed just past it by the double roots' error:
         * its one root, for the polish to settle */
        t3s[0] = R_ATAN2(sin_coeff, cos_coeff) + (rhs3 > RL(0.0) ? RL(0.0) : R_PI);
        n3 = 1;
    }
    for (j = 0; j < n3; j++) {
        real t3 = t3s[j];
        real c3 = R_COS(t3), s3v = R_SIN(t3);
        real t2;
        real *row = out[j];
        real v2[3], a3[3], b3[3];
        labels[j] = label;
        if (-cos_coeff * s3v + sin_coeff * c3 < RL(0.0)) {
            labels[j] |= ELBOW_BIT;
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
    }
    return n3 | (retry ? ROWS_RETRY : 0) | (near3 ? ROWS_POLISH : 0);
}

/* All theta (up to 8 x 6, POE joint angles of the solver chain) reaching target (4, 4);
 * ref (6,) fills free angles. Returns the count. The stages are functions of their own
 * (find_pairs, pair_rows, polish), each frame ended before the next starts: an MCU's stack
 * holds the deepest of them, not their sum. */
static int solve_three_parallel(const real *g, const real *target, const real *ref,
                                real out[][6], int labels[8])
{
    unsigned pairs;
    int n_pairs, i, count = 0;
    pair_terms(g, target, out);
    pairs = find_pairs(g, ref, out);
    n_pairs = (int)(pairs & ((1u << PAIR_BITS) - 1u));
    for (i = 0; i < n_pairs; i++) {
        /* read before the pair's own rows (at most 2 i + 1) may overwrite it */
        real t1 = out[PAIR_ROW(i)][0], t5 = out[PAIR_ROW(i)][1];
        unsigned bits = pairs >> (PAIR_BITS + 2 * i);
        int label = (bits & 1u) ? SHOULDER_BIT : 0;
        int near = (bits & 2u) != 0u;
        int first = count, attempts = 1, attempt;
        for (attempt = 0; attempt < attempts; attempt++) {
            int rows = pair_rows(g, target, ref, t1, t5, label, near, attempt, out + first,
                                 labels + first);
            int n = rows & ROWS_COUNT, reached = n > 0, j, k;
            if (rows & ROWS_RETRY) {
                attempts = 2;
            }
            count = first;
            for (j = 0; j < n; j++) {
                real *row = out[first + j];
                if (rows & ROWS_POLISH) {
                    int verdict = polish(g, row, target, ref);
                    if (verdict != POLISH_SETTLED) {
                        reached = 0;
                    }
                    if (!(verdict & POLISH_KEPT)) {
                        continue; /* the double roots' error did not settle: no solution */
                    }
                }
                row[0] = wrap(row[0]);
                row[3] = wrap(row[3]);
                for (k = 0; count != first + j && k < 6; k++) {
                    out[count][k] = row[k];
                }
                labels[count] = labels[first + j];
                count += 1;
            }
            if (reached) {
                break;
            }
        }
    }
    return count;
}
