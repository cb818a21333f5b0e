/* position.c: port of kinematics/analytic/position.py's kernels (three revolute joints
 * placing a point, Craig 4.7), line by line; needs roots.c. Also _clamped_sqrt and
 * _mul_affine of roots.py, whose only user this is.
 *
 *   static real clamped_sqrt(real x, real scale);                    roots._clamped_sqrt
 *   static void mul_affine(const real p[3], const real q[3],
 *                          real out[5]);                             roots._mul_affine
 *   static int  clearly_other(real value, int wanted_negative,
 *                             real scale);                           _clearly_other
 *   static void rot_x_apply(real ca, real sa, real v0, real v1, real v2,
 *                           real out[3]);                            _rot_x_apply
 *   static int  sinusoid_with_trig(real c_cos, real c_sin, real rhs, real *out,
 *                                  real *cosines, real *sines,
 *                                  int start);                       _sinusoid_with_trig
 *   static int  solve_position(const real *g, int chain_case, const real target[3],
 *                              real theta1_ref, int branch, const real *ranges,
 *                              real out[][3], int labels[], real trig[][6]);
 *                                                                    solve_position
 *
 * solve_position: every (theta1, theta2, theta3) placing G_POINT (frame 3) at target
 * (frame 0, metres), at most POSITION_SOLUTIONS rows of out, their label bits
 * (SHOULDER_BACK, ELBOW_DOWN) in labels, (cos, sin) of each angle in trig; returns the
 * count. chain_case is the PositionCase (G_CASE), branch >= 0 skips a solution whose
 * labels clearly differ (-1 keeps all). The numba kernel's 16-float work array is local.
 * trig may be NULL (a 3R chain's own solve needs not the cosines). ranges (a spherical
 * export's, with fits_range.c before this file; else ignored) drops a solution with a joint
 * that has no equivalent in its range as soon as that joint is known, before the atan2 and
 * square roots of the joints after it: solve_arm drops it anyway (within_only), so the rows
 * kept and their order are unchanged. NULL keeps all, as the numba kernel.
 */

#define POSITION_SOLUTIONS 4
#define SHOULDER_BACK 1
#define ELBOW_DOWN 2
/* scale's floor, so that it is never zero (1e-300 is zero in float: its smallest normal) */
#if REAL_IS_FLOAT
#define POSITION_TINY RL(1e-37)
#else
#define POSITION_TINY RL(1e-300)
#endif

static real clamped_sqrt(real x, real scale)
{
    if (x >= RL(0.0)) {
        return R_SQRT(x);
    }
    if (x > -DOMAIN_EPS * scale) {
        return RL(0.0);
    }
    return RL(-1.0); /* no real root */
}

/* (p0 + p1 c + p2 s)(q0 + q1 c + q2 s) as k0 + k1 c + k2 s + k3 c2 + k4 s2, added to out. */
static void mul_affine(const real p[3], const real q[3], real out[5])
{
    out[0] += p[0] * q[0] + RL(0.5) * (p[1] * q[1] + p[2] * q[2]);
    out[1] += p[0] * q[1] + p[1] * q[0];
    out[2] += p[0] * q[2] + p[2] * q[0];
    out[3] += RL(0.5) * (p[1] * q[1] - p[2] * q[2]);
    out[4] += RL(0.5) * (p[1] * q[2] + p[2] * q[1]);
}

/* True when the sign of value clearly (beyond rounding) contradicts the wanted one. */
static int clearly_other(real value, int wanted_negative, real scale)
{
    real margin = R_TOL(1e-12) * scale;
    return !wanted_negative ? value < -margin : value > margin;
}

static void rot_x_apply(real ca, real sa, real v0, real v1, real v2, real out[3])
{
    out[0] = v0;
    out[1] = ca * v1 - sa * v2;
    out[2] = sa * v1 + ca * v2;
}

/* solve_sinusoid's roots (the same clamping), with each root's cosine and sine from those
 * of the phase and the spread: no cos or sin call per root. */
static int sinusoid_with_trig(real c_cos, real c_sin, real rhs, real *out, real *cosines,
                              real *sines, int start)
{
    real amplitude = R_HYPOT(c_cos, c_sin);
    real ratio, spread, phase, cp, sp, sr;
    if (amplitude < GEOMETRY_EPS) {
        return 0;
    }
    ratio = rhs / amplitude;
    if (!(R_FABS(ratio) <= RL(1.0))) { /* (NaN too) */
        if (!(R_FABS(ratio) < RL(1.0) + DOMAIN_EPS)) {
            return 0;
        }
        ratio = ratio > RL(0.0) ? RL(1.0) : RL(-1.0); /* on the boundary, up to rounding */
    }
    spread = R_ACOS(ratio);
    phase = R_ATAN2(c_sin, c_cos);
    cp = c_cos / amplitude;
    sp = c_sin / amplitude;
    sr = (RL(1.0) - ratio) * (RL(1.0) + ratio);
    sr = R_SQRT(sr > RL(0.0) ? sr : RL(0.0)); /* sin(spread); (fmax(sr, 0) as maxsd, no call) */
    out[start] = phase + spread;
    cosines[start] = cp * ratio - sp * sr;
    sines[start] = sp * ratio + cp * sr;
    /* spread == 0 or pi, tested on ratio: acos is 0 only at 1 and pi only at -1 (its next
     * values are 1.5e-8 away, 3.5e-4 in float), and the count then waits not on acos */
    if (ratio == RL(1.0) || ratio == RL(-1.0)) {
        return 1;
    }
    out[start + 1] = phase - spread;
    cosines[start + 1] = cp * ratio + sp * sr;
    sines[start + 1] = sp * ratio - cp * sr;
    return 2;
}

/* A joint's range test in two steps: RANGE_VERDICT from the angle's (cos, sin), 1 kept, 0
 * dropped, -1 not decided (fits_range.c's unit_verdict), so that a row J2 drops takes no
 * atan2; then OUT_OF_RANGE on the angle where it was not. */
#ifdef FITS_RANGE_C
#define RANGE_VERDICT(c, s, k) (ranges ? unit_verdict(g, (c), (s), (k), ranges) : 1)
#define OUT_OF_RANGE(value, k) (!fits(g, (value), (k), ranges))
#else
#define RANGE_VERDICT(c, s, k) 1
#define OUT_OF_RANGE(value, k) 0
#endif

static int solve_position(const real *g, int chain_case, const real target[3],
                          real theta1_ref, int branch, const real *ranges, real out[][3],
                          int labels[], real trig[][6])
{
    const real *ca = g + G_CA, *sa = g + G_SA, *a = g + G_A, *d = g + G_D;
    const real *point = g + G_POINT;
    real p[3];
    real x, y, z, rho2, gz, g2, ca1, sa1, ca2, sa2, a1, a2, d2, u0, u1, u2, scale;
    real vx[3], vy[3], vz[3], s_aff[3];
    real theta3[4], cos3[4], sin3[4], xs[2], ys[2];
    int n3 = 0;
    int count = 0;
    int i, j;
#ifndef FITS_RANGE_C
    (void)ranges;
#endif
    /* Undo the fixed part of link 1: p1 = Rz(theta1) (g + d1 z), g = L1 L2 point. */
    rot_x_apply(ca[0], -sa[0], target[0], target[1], target[2], p);
    x = p[0];
    y = p[1];
    z = p[2];
    x -= a[0];
    rho2 = x * x + y * y;
    gz = z - d[0];
    g2 = rho2 + gz * gz;
    ca1 = ca[1];
    sa1 = sa[1];
    ca2 = ca[2];
    sa2 = sa[2];
    a1 = a[1];
    a2 = a[2];
    d2 = d[1];
    u0 = point[0];
    u1 = point[1];
    u2 = point[2] + d[2];
    /* v = f + d2 z in frame 2, affine in (cos theta3, sin theta3): (constant, cos, sin). */
    vx[0] = a2;
    vx[1] = u0;
    vx[2] = -u1;
    vy[0] = -sa2 * u2;
    vy[1] = ca2 * u1;
    vy[2] = ca2 * u0;
    vz[0] = ca2 * u2 + d2;
    vz[1] = sa2 * u1;
    vz[2] = sa2 * u0;
    s_aff[0] = a2 * a2 + u0 * u0 + u1 * u1 + u2 * u2 + d2 * d2 + RL(2.0) * d2 * ca2 * u2;
    s_aff[1] = RL(2.0) * a2 * u0 + RL(2.0) * d2 * sa2 * u1;
    s_aff[2] = -RL(2.0) * a2 * u1 + RL(2.0) * d2 * sa2 * u0;
    scale = g2 + s_aff[0] + a1 * a1 + POSITION_TINY;

    if (chain_case == 1) { /* a1 = 0: |v|^2 = |g|^2 */
        n3 = sinusoid_with_trig(s_aff[1], s_aff[2], g2 - s_aff[0], theta3, cos3, sin3, 0);
    } else if (chain_case == 2) { /* sin(alpha1) = 0: ca1 v_z = gz */
        n3 = sinusoid_with_trig(vz[1], vz[2], gz * ca1 - vz[0], theta3, cos3, sin3, 0);
    } else if (chain_case == 3) { /* alpha2 = 0 or pi: v_z constant, quadratic in |v|^2 */
        real y2 = (gz - ca1 * vz[0]) / sa1;
        /* Both as sums that do not cancel (the float build's accuracy): g2 - y2^2 as
         * rho2 + (gz - y2)(gz + y2), rho2 small near axis 1 and y2 = +-gz at alpha1 = +-90
         * deg; |v|^2 = g2 + a1^2 +- 2 |a1| root as (root +- |a1|)^2 + y2^2 + vz^2, whose
         * terms are |v|'s own, not |g|'s. */
        real root = clamped_sqrt(rho2 + (gz - y2) * (gz + y2) - vz[0] * vz[0], scale);
        if (root >= RL(0.0)) {
            real c0 = y2 * y2 + vz[0] * vz[0];
            int k;
            for (k = 0; k < 2; k++) {
                real sign = k == 0 ? RL(1.0) : RL(-1.0);
                real reach = root + sign * R_FABS(a1);
                real s_val = reach * reach + c0;
                n3 += sinusoid_with_trig(s_aff[1], s_aff[2], s_val - s_aff[0], theta3, cos3,
                                         sin3, n3);
                if (root == RL(0.0)) {
                    break;
                }
            }
        }
    } else if (chain_case == 4) {
        /* (g2 - a1^2 - S)^2 / (4 a1^2) + (gz - ca1 vz)^2 / sa1^2 - (S - vz^2) = 0 */
        real k[5] = {RL(0.0), RL(0.0), RL(0.0), RL(0.0), RL(0.0)};
        real h1 = RL(0.5) / a1, h2 = RL(1.0) / sa1;
        real r[3], w[3];
        r[0] = (g2 - a1 * a1 - s_aff[0]) * h1;
        r[1] = -s_aff[1] * h1;
        r[2] = -s_aff[2] * h1;
        w[0] = (gz - ca1 * vz[0]) * h2;
        w[1] = -ca1 * vz[1] * h2;
        w[2] = -ca1 * vz[2] * h2;
        mul_affine(r, r, k);
        mul_affine(w, w, k);
        mul_affine(vz, vz, k);
        k[0] -= s_aff[0];
        k[1] -= s_aff[1];
        k[2] -= s_aff[2];
        n3 = trig2_roots(k, theta3);
        for (i = 0; i < n3; i++) {
            cos3[i] = R_COS(theta3[i]);
            sin3[i] = R_SIN(theta3[i]);
        }
    }

    for (i = 0; i < n3; i++) {
        real t3 = theta3[i], c3 = cos3[i], s3 = sin3[i];
        /* sin(theta3 - phase) times |S1, S2|, phase = atan2(S2, S1): the straight arm */
        real elbow = s3 * s_aff[1] - c3 * s_aff[2];
        real fx, fy, fz, s_val, planar2;
        int n_x = 0, verdict;
        if (branch >= 0 && clearly_other(elbow, branch & ELBOW_DOWN, scale)) {
            continue;
        }
        verdict = RANGE_VERDICT(c3, s3, 2);
        if (verdict == 0) {
            continue;
        }
        if (verdict < 0 && OUT_OF_RANGE(t3, 2)) {
            continue;
        }
        fx = vx[0] + vx[1] * c3 + vx[2] * s3;
        fy = vy[0] + vy[1] * c3 + vy[2] * s3;
        fz = vz[0] + vz[1] * c3 + vz[2] * s3;
        s_val = s_aff[0] + s_aff[1] * c3 + s_aff[2] * s3;
        planar2 = fx * fx + fy * fy; /* X^2 + Y^2 with [X, Y] = Rz(theta2) [fx, fy] */
        if (chain_case == 1) {
            real yv = (gz - ca1 * fz) / sa1;
            real root = clamped_sqrt(planar2 - yv * yv, scale);
            if (root < RL(0.0)) {
                continue;
            }
            xs[0] = root;
            ys[0] = yv;
            xs[1] = -root;
            ys[1] = yv;
            n_x = root == RL(0.0) ? 1 : 2;
        } else if (chain_case == 2) {
            real xv = (g2 - a1 * a1 - s_val) / (RL(2.0) * a1);
            real root = clamped_sqrt(planar2 - xv * xv, scale);
            if (root < RL(0.0)) {
                continue;
            }
            xs[0] = xv;
            ys[0] = root;
            xs[1] = xv;
            ys[1] = -root;
            n_x = root == RL(0.0) ? 1 : 2;
        } else {
            xs[0] = (g2 - a1 * a1 - s_val) / (RL(2.0) * a1);
            ys[0] = (gz - ca1 * fz) / sa1;
            n_x = 1;
        }
        for (j = 0; j < n_x; j++) {
            real t2 = RL(0.0), c2, s2, t1, c1, s1, wx, wy, re = RL(0.0), im = RL(0.0), norm;
            real gv[3];
            int label, free2 = planar2 < FREE_AXIS_EPS * FREE_AXIS_EPS;
            if (free2) { /* the point lies on axis 2: theta2 is free (0) */
                c2 = RL(1.0);
                s2 = RL(0.0);
            } else { /* theta2 = angle(X + iY) - angle(fx + i fy), its atan2 once kept */
                re = xs[j] * fx + ys[j] * fy;
                im = ys[j] * fx - xs[j] * fy;
                norm = R_SQRT(re * re + im * im);
                c2 = re / norm;
                s2 = im / norm;
            }
            verdict = RANGE_VERDICT(c2, s2, 1);
            if (verdict == 0) {
                continue;
            }
            if (!free2) {
                t2 = R_ATAN2(im, re);
            }
            if (verdict < 0 && OUT_OF_RANGE(t2, 1)) {
                continue;
            }
            wx = a1 + c2 * fx - s2 * fy;
            wy = s2 * fx + c2 * fy;
            rot_x_apply(ca1, sa1, wx, wy, fz, gv);
            if (branch >= 0 && clearly_other(gv[0], branch & SHOULDER_BACK, R_SQRT(scale))) {
                continue;
            }
            if (gv[0] * gv[0] + gv[1] * gv[1] < FREE_AXIS_EPS * FREE_AXIS_EPS || rho2 == RL(0.0)) {
                t1 = theta1_ref; /* the point lies on axis 1: theta1 is free */
                c1 = R_COS(t1);
                s1 = R_SIN(t1);
            } else { /* angle(x + iy) - angle(gx + i gy) */
                re = x * gv[0] + y * gv[1];
                im = y * gv[0] - x * gv[1];
                t1 = R_ATAN2(im, re);
                norm = R_SQRT(re * re + im * im);
                c1 = re / norm;
                s1 = im / norm;
            }
            verdict = RANGE_VERDICT(c1, s1, 0);
            if (verdict == 0 || (verdict < 0 && OUT_OF_RANGE(t1, 0))) {
                continue;
            }
            out[count][0] = t1;
            out[count][1] = t2;
            out[count][2] = t3;
            if (trig) {
                trig[count][0] = c1;
                trig[count][1] = s1;
                trig[count][2] = c2;
                trig[count][3] = s2;
                trig[count][4] = c3;
                trig[count][5] = s3;
            }
            label = 0;
            if (gv[0] < RL(0.0)) {
                label |= SHOULDER_BACK;
            }
            if (elbow < RL(0.0)) {
                label |= ELBOW_DOWN;
            }
            labels[count] = label;
            count += 1;
        }
    }
    return count;
}

#undef OUT_OF_RANGE
