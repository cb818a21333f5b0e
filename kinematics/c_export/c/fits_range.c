/* fits_range.c: port of kinematics/joint_ranges.py's fits_range (wrist.c uses it; ranges.c,
 * the port of the rest of joint_ranges.py, includes this file and uses its constants).
 *
 *   static int fits_range(real value, const real *ranges, int n, int j);   fits_range
 *
 *   static int fits(const real *g, real value, int k, const real *ranges);  wrist._fits
 *   static int unit_verdict(const real *g, real c, real s, int k, const real *ranges);
 *       fits from (c, s) = (cos, sin) of the value where that decides: 1, 0; else -1
 *   fits_unit(g, value, c, s, k, ranges)   fits, through unit_verdict first
 *
 * Whether model angle value [rad] of joint j has a 2*pi-equivalent in its range.
 * ranges is (3, n) row-major as the model's _ranges: theta offsets, lower and upper
 * limits [rad] (q = theta - offset); n its columns (the original chain's joints).
 */

/* position.c, after this file in a spherical export, rejects joints out of range early */
#define FITS_RANGE_C 1
#define TWO_PI RL(6.283185307179586)
/* a product is cheaper than a division; the slack covers the ulp */
#define TURNS_PER_RAD RL(0.15915494309189535)
/* A value this far past a limit is rounding, not a violation [rad]: scaled in float. */
#define LIMIT_SLACK_RAD R_TOL(1e-9)

static int fits_range(real value, const real *ranges, int n, int j)
{
    real q = value - ranges[j];
    real low = (ranges[n + j] - LIMIT_SLACK_RAD - q) * TURNS_PER_RAD;
    real high = (ranges[2 * n + j] + LIMIT_SLACK_RAD - q) * TURNS_PER_RAD;
    /* ceil(low) <= floor(high): an integer k with low <= k <= high. With FAST_PATHS, k = 0
     * first (the value itself in range, the usual case: two compares), else the integer
     * ceil(low) <= high, the same test with one rounding instead of two. */
    if (FAST_PATHS && low <= RL(0.0) && RL(0.0) <= high)
        return 1;
    if (R_FABS(low) < R_SMALL && R_FABS(high) < R_SMALL) /* (the same test, as an int) */
        return FAST_PATHS ? (real)R_CEIL_SMALL(low) <= high
                          : R_CEIL_SMALL(low) <= R_FLOOR_SMALL(high);
    return R_CEIL(low) <= R_FLOOR(high);
}

/* Whether solver joint k at value has a 2*pi-equivalent in its range (the original
 * chain's, through G_SHIFT and G_PERM). inline: k is a constant at each call, and so
 * are G_SHIFT, G_PERM and the range's limits then. */
static inline int fits(const real *g, real value, int k, const real *ranges)
{
    return fits_range(value + g[G_SHIFT + k], ranges, (int)g[G_NJ], (int)g[G_PERM + k]);
}

/* fits, decided from the angle's unit vector (c, s) where that is certain (unit_verdict):
 * a double build reads the angle from atan2 (or acos), some 80 cycles whose result the
 * solve would wait on before each of its range tests, and which a dropped row needs not,
 * while (c, s), which the next joint needs, is there.
 * A range under a turn wide, [mid - half, mid + half] in the solver's angle, holds the
 * angle t exactly when cos(t - mid) >= cos(half), t - mid wrapped: c cos(mid) + s sin(mid)
 * - cos(half) beyond +-1e-8 (the sum's round-off is 1e-15; 1e-8, of cos at most 1e-8 rad,
 * exceeds LIMIT_SLACK_RAD and the exact test's own round-off) decides as fits would; within
 * it, or for a range of a turn or more (zeros in the table), fits decides from value.
 * UNIT_RANGE_OF(g, ranges), the generator's, is the table of cos(mid), sin(mid), cos(half)
 * per solver joint for the export's own G and RANGES, NULL for any other (a fragment's
 * test passes its own). A float build, or one without the table, keeps fits alone. */
#if REAL_IS_FLOAT || !defined(UNIT_RANGE_OF)
#define unit_verdict(g, c, s, k, ranges) \
    ((void)(g), (void)(c), (void)(s), (void)(k), (void)(ranges), -1)
#else
#define UNIT_MARGIN RL(1e-8)
/* 1: fits, 0: does not, -1: within the margin (or no table): ask fits. */
static inline int unit_verdict(const real *g, real c, real s, int k, const real *ranges)
{
    const real *unit = UNIT_RANGE_OF(g, ranges);
    if (unit) {
        real inside = c * unit[3 * k] + s * unit[3 * k + 1] - unit[3 * k + 2];
        if (inside > UNIT_MARGIN)
            return 1;
        if (inside < -UNIT_MARGIN)
            return 0;
    }
    return -1;
}
#endif

static inline int fits_unit(const real *g, real value, real c, real s, int k,
                            const real *ranges)
{
    int verdict = unit_verdict(g, c, s, k, ranges);
    return verdict >= 0 ? verdict : fits(g, value, k, ranges);
}
