/* wrist.c: port of kinematics/analytic/wrist.py (6R with a spherical wrist: position, then
 * the wrist), line by line; needs roots.c, fits_range.c and position.c.
 *
 *   static void rx_rz(const real r[9], real ca, real sa, real ct, real st,
 *                     real out[9]);                                    _rx_rz
 *   static real half_turn(real t);                                     _half_turn
 *   static int  solve_arm(const real *g, int chain_case, const real flange[16],
 *                         const real ref[6], int branch, const real *ranges,
 *                         int within_only, real out[][6], int labels[]);   solve_arm
 *
 * solve_arm: every theta (at most ARM_SOLUTIONS rows of out, solver joints) placing the
 * flange (frame 6) at flange ((4, 4) row-major, frame 0, metres), their labels
 * (SHOULDER_BACK, ELBOW_DOWN, WRIST_FLIP bits); returns the count. chain_case is G_CASE,
 * ref (6) the solver's theta that a singular target leaves free joints at, branch >= 0
 * keeps only that label (-1 all). With within_only, a position solution whose first three
 * joints fit no range gets no wrist: ranges (3, G_NJ) row-major as fits_range reads them,
 * the original chain's joints, which G_SHIFT and G_PERM map the solver's onto. The numba
 * scratch (position solutions, their labels and cosines, the wrist centre) is local.
 */

#define ARM_SOLUTIONS 8
#define WRIST_FLIP 4
/* |cos alpha| below this: a right-angle wrist twist (cos(pi / 2) is 6e-17 in doubles). */
#define ORTHOGONAL_EPS R_TOL(1e-14)
/* |cos t5| past 1 that is rounding: DOMAIN_EPS in double; in float, cos t5 comes out of a
 * chain of some thirty products (R03 and W), whose round-off reaches R_TOL(1e-10) = 2.3e-6
 * and lost the singular wrist of a skew-twist arm (t5 = pi); t5 itself is read from atan2
 * with |sin t5| from W's column, so a wider window costs no accuracy. */
#if REAL_IS_FLOAT
#define WRIST_DOMAIN_EPS RL(1e-4)
#else
#define WRIST_DOMAIN_EPS DOMAIN_EPS
#endif

/* out = r Rx(alpha) Rz(theta), r a 3x3 rotation (rows), from the cosines and sines; out
 * may be r. inline: at each call the twist's cosine and sine are G's constants, which an
 * -O2 build otherwise loads through an out-of-line call (0.09 us of the ER50's 0.72). */
static inline void rx_rz(const real r[9], real ca, real sa, real ct, real st, real out[9])
{
    real y0 = ca * r[1] + sa * r[2], z0 = -sa * r[1] + ca * r[2];
    real y1 = ca * r[4] + sa * r[5], z1 = -sa * r[4] + ca * r[5];
    real y2 = ca * r[7] + sa * r[8], z2 = -sa * r[7] + ca * r[8];
    real r0 = r[0], r3 = r[3], r6 = r[6];
    out[0] = ct * r0 + st * y0;
    out[1] = -st * r0 + ct * y0;
    out[2] = z0;
    out[3] = ct * r3 + st * y1;
    out[4] = -st * r3 + ct * y1;
    out[5] = z1;
    out[6] = ct * r6 + st * y2;
    out[7] = -st * r6 + ct * y2;
    out[8] = z2;
}

/* t + pi folded into (-pi, pi]: t - pi or t + pi, as t plus a product by 1 or -1 (exact),
 * no branch on the sign of an atan2's result, random and waiting on its latency. */
static real half_turn(real t)
{
    return t + (RL(1.0) - RL(2.0) * (real)(t > RL(0.0))) * R_PI;
}

static int solve_arm(const real *g, int chain_case, const real flange[16], const real ref[6],
                     int branch, const real *ranges, int within_only, real out[][6],
                     int labels[])
{
    const real *ca = g + G_CA, *sa = g + G_SA;
    real d5 = g[G_D + 5];
    real wrist_centre[3];
    real pos[POSITION_SOLUTIONS][3], trig[POSITION_SOLUTIONS][6];
    int pos_labels[POSITION_SOLUTIONS];
    real sa4, ca4, sa5, ca5, f00, f10, f20, f02, f12, f22;
    int n_pos, orthogonal, i, j, s;
    int count = 0;
    for (i = 0; i < 3; i++) {
        wrist_centre[i] = flange[4 * i + 3] - d5 * flange[4 * i + 2];
    }
    /* (within_only: the position solve drops a row whose first three joints fit no range) */
    n_pos = solve_position(g, chain_case, wrist_centre, ref[0], branch,
                           within_only ? ranges : 0, pos, pos_labels, trig);
    sa4 = sa[4];
    ca4 = ca[4];
    sa5 = sa[5];
    ca5 = ca[5];
    /* An orthogonal wrist (alpha4, alpha5 = +-90 deg, the industrial arms): the flipped
     * solution is (t4 + pi, -t5, t6 + pi), no trigonometry of its own. */
    orthogonal = R_FABS(ca4) < ORTHOGONAL_EPS && R_FABS(ca5) < ORTHOGONAL_EPS;
    f00 = flange[0]; /* its first and third columns */
    f10 = flange[4];
    f20 = flange[8];
    f02 = flange[2];
    f12 = flange[6];
    f22 = flange[10];
    for (i = 0; i < n_pos; i++) {
        real rot[9] = {RL(1.0), RL(0.0), RL(0.0), RL(0.0), RL(1.0), RL(0.0),
                       RL(0.0), RL(0.0), RL(1.0)};
        real w02, w12, w22, w00, w10, w20, c5, k, s5_abs, t5, norm5;
        real t4_first = RL(0.0), t6_first = RL(0.0);
        int have_first = 0;
        if (branch >= 0 && (pos_labels[i] & 3) != (branch & 3)) {
            continue;
        }
        for (j = 0; j < 3; j++) {
            rx_rz(rot, ca[j], sa[j], trig[i][2 * j], trig[i][2 * j + 1], rot);
        }
        rx_rz(rot, ca[3], sa[3], RL(1.0), RL(0.0), rot);
        /* W = rot^T flange: the third column and the first are all the wrist needs. */
        w02 = rot[0] * f02 + rot[3] * f12 + rot[6] * f22;
        w12 = rot[1] * f02 + rot[4] * f12 + rot[7] * f22;
        w22 = rot[2] * f02 + rot[5] * f12 + rot[8] * f22;
        w00 = rot[0] * f00 + rot[3] * f10 + rot[6] * f20;
        w10 = rot[1] * f00 + rot[4] * f10 + rot[7] * f20;
        w20 = rot[2] * f00 + rot[5] * f10 + rot[8] * f20;
        c5 = (ca4 * ca5 - w22) / (sa4 * sa5);
        if (R_FABS(c5) > RL(1.0) + WRIST_DOMAIN_EPS) {
            continue;
        }
        /* |sin t5| from the length of W[:2, 2] rather than from arccos(c5), which loses
         * half the digits near t5 = 0 (the wrist singularity). */
        k = ca4 * sa5 * c5 + sa4 * ca5;
        s5_abs = w02 * w02 + w12 * w12 - k * k; /* (fmax(., 0) as maxsd: no call) */
        s5_abs = R_SQRT(s5_abs > RL(0.0) ? s5_abs : RL(0.0)) / R_FABS(sa5);
        t5 = R_ATAN2(s5_abs, c5);
        norm5 = R_SQRT(c5 * c5 + s5_abs * s5_abs); /* unit (cos, sin) without two more calls */
        c5 = c5 / norm5;
        s5_abs = s5_abs / norm5;
        for (s = 0; s < 2; s++) {
            real sign = s == 0 ? RL(1.0) : RL(-1.0);
            real t5s, s5, tx, ty, t4, t6, c4 = RL(1.0), s4 = RL(0.0);
            int singular, label;
            if (branch >= 0 && s5_abs != RL(0.0) && (sign < RL(0.0)) != ((branch & WRIST_FLIP) != 0)) {
                continue;
            }
            t5s = sign * t5;
            s5 = sign * s5_abs;
            if (within_only && !fits_unit(g, t5s, c5, s5, 4, ranges)) {
                continue; /* J5 out of range: no need for J4 and J6 */
            }
            tx = sa5 * s5; /* W[:, 2] = Rz(t4) (tx, ty, .) */
            ty = -ca4 * sa5 * c5 - sa4 * ca5;
            singular = tx * tx + ty * ty < FREE_AXIS_EPS * FREE_AXIS_EPS;
            if (sign < RL(0.0) && have_first && orthogonal && !singular) {
                t4 = half_turn(t4_first);
                t6 = half_turn(t6_first);
            } else {
                real rest[9];
                if (singular) {
                    /* Wrist singular (axes 4 and 6 aligned): t4 is free, take the reference. */
                    t4 = ref[3];
                    c4 = R_COS(t4);
                    s4 = R_SIN(t4);
                } else { /* angle(W[:2, 2]) - angle(t) */
                    real re = w02 * tx + w12 * ty, im = w12 * tx - w02 * ty;
                    real norm;
                    t4 = R_ATAN2(im, re);
                    norm = R_SQRT(re * re + im * im);
                    c4 = re / norm;
                    s4 = im / norm;
                }
                /* t6 from the first column of Rz(t6) = (Rz(t4) Rx(a4) Rz(t5) Rx(a5))^T W:
                 * consistent with t4 even where t4 is nearly free. */
                rest[0] = c4;
                rest[1] = -s4;
                rest[2] = RL(0.0);
                rest[3] = s4;
                rest[4] = c4;
                rest[5] = RL(0.0);
                rest[6] = RL(0.0);
                rest[7] = RL(0.0);
                rest[8] = RL(1.0);
                rx_rz(rest, ca4, sa4, c5, s5, rest);
                rx_rz(rest, ca5, sa5, RL(1.0), RL(0.0), rest); /* Rz(t4) Rx(a4) Rz(t5) Rx(a5) */
                t6 = R_ATAN2(rest[1] * w00 + rest[4] * w10 + rest[7] * w20,
                             rest[0] * w00 + rest[3] * w10 + rest[6] * w20);
                if (sign > RL(0.0) && !singular) {
                    have_first = 1;
                    t4_first = t4;
                    t6_first = t6;
                }
            }
            out[count][0] = pos[i][0];
            out[count][1] = pos[i][1];
            out[count][2] = pos[i][2];
            out[count][3] = t4;
            out[count][4] = t5s;
            out[count][5] = t6;
            label = pos_labels[i];
            if (s5 < RL(0.0) || (s5 == RL(0.0) && branch >= 0 && (branch & WRIST_FLIP))) {
                label |= WRIST_FLIP; /* exactly singular: both wrist labels fit */
            }
            labels[count] = label;
            count += 1;
            if (s5_abs == RL(0.0)) {
                break; /* both signs give the same wrist */
            }
        }
    }
    return count;
}
