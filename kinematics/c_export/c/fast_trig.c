/* fast_trig.c: sin and cos for the double build's NAME_fk, within 4 ulp of glibc's (an
 * absolute error below 1.2e-16) in some 60 % of its time: glibc's sincos took 60 % of an
 * ER50 FK, which the all-branch bench's FK check of each solution calls.
 *
 *   TRIG_SINCOS(x, s, c)    *s = sin(x), *c = cos(x)
 *
 * Only NAME_fk uses it: the solvers, NAME_condition_number and the nearest rule keep the
 * library's atan2, acos, sin and cos, so that their numbers stay the numba kernels' to the
 * bit (tests/test_lean_solve.py). The kernels are fdlibm's k_sin.c and k_cos.c (as FreeBSD
 * has them), with their coefficients: "Copyright (C) 1993 by Sun Microsystems, Inc. All
 * rights reserved. Developed at SunPro, a Sun Microsystems, Inc. business. Permission to
 * use, copy, modify, and distribute this software is freely granted, provided that this
 * notice is preserved." |x| < 1e5 is reduced by the two-part pi/2 of fdlibm's "medium"
 * case without its second round (an absolute error below 1e-21, where only the absolute
 * one matters: FK); a larger |x|, or NaN, goes to the library. A float build keeps the
 * library's calls: its MCU's flash holds no second copy of them.
 */

#if REAL_IS_FLOAT
#define TRIG_SINCOS(x, s, c) (*(s) = R_SIN(x), *(c) = R_COS(x))
#else
#define TRIG_SINCOS(x, s, c) trig_sincos(x, s, c)

static inline void trig_sincos(real x, real *s, real *c)
{
    /* 2/pi; pi/2 as its first 33 bits (n times it is exact for |n| < 2^20) and the next 53 */
    const real inv_pio2 = RL(6.36619772367581382433e-01);
    const real pio2_1 = RL(1.57079632673412561417e+00), pio2_1t = RL(6.07710050650619224932e-11);
    const real rounder = RL(6755399441055744.0); /* 1.5 * 2^52: adding it rounds to an int */
    real fn, r, w, y0, y1, z, zz, v, rs, rc, hz, sr, cr, odd;
    int n;
    if (!(R_FABS(x) < RL(1e5))) { /* (NaN too) */
        *s = R_SIN(x);
        *c = R_COS(x);
        return;
    }
    if (R_FABS(x) < RL(7.450580596923828125e-9)) { /* 2^-27: sin rounds to x, cos to 1 */
        *s = x;
        *c = RL(1.0);
        return;
    }
    fn = (x * inv_pio2 + rounder) - rounder;
    n = (int)fn;
    r = x - fn * pio2_1;
    w = fn * pio2_1t;
    y0 = r - w; /* the reduced argument y0 + y1, |y0| <= pi/4 */
    y1 = (r - y0) - w;
    z = y0 * y0;
    zz = z * z;
    v = z * y0;
    rs = (RL(8.33333333332248946124e-03) + z * (RL(-1.98412698298579493134e-04)
          + z * RL(2.75573137070700676789e-06))
          + z * zz * (RL(-2.50507602534068634195e-08) + z * RL(1.58969099521155010221e-10)));
    sr = y0 - ((z * (RL(0.5) * y1 - v * rs) - y1) - v * RL(-1.66666666666666324348e-01));
    rc = (z * (RL(4.16666666666666019037e-02) + z * (RL(-1.38888888888741095749e-03)
          + z * RL(2.48015872894767294178e-05)))
          + zz * zz * (RL(-2.75573143513906633035e-07) + z * (RL(2.08757232129817482790e-09)
          + z * RL(-1.13596475577881948265e-11))));
    hz = RL(0.5) * z;
    w = RL(1.0) - hz;
    cr = w + (((RL(1.0) - w) - hz) + (z * rc - y0 * y1));
    /* the quadrant n mod 4: (sin, cos) = (sr, cr), (cr, -sr), (-sr, -cr), (-cr, sr), as
     * products by 0 and +-1 (exact; sr is not zero here, cr not either): no branch */
    odd = (real)(n & 1);
    *s = ((RL(1.0) - odd) * sr + odd * cr) * (RL(1.0) - (real)(n & 2));
    *c = ((RL(1.0) - odd) * cr + odd * sr) * (RL(1.0) - (real)((n + 1) & 2));
}
#endif
