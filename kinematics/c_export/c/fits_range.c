/* fits_range.c: port of kinematics/joint_ranges.py's fits_range (wrist.c uses it; ranges.c,
 * the port of the rest of joint_ranges.py, includes this file and uses its constants).
 *
 *   static int fits_range(real value, const real *ranges, int n, int j);   fits_range
 *
 *   static int fits(const real *g, real value, int k, const real *ranges);  wrist._fits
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
    if (R_FABS(low) < R_SMALL && R_FABS(high) < R_SMALL) /* (the same test, as ints) */
        return R_CEIL_SMALL(low) <= R_FLOOR_SMALL(high);
    return R_CEIL(low) <= R_FLOOR(high);
}

/* Whether solver joint k at value has a 2*pi-equivalent in its range (the original
 * chain's, through G_SHIFT and G_PERM). inline: k is a constant at each call, and so
 * are G_SHIFT, G_PERM and the range's limits then. */
static inline int fits(const real *g, real value, int k, const real *ranges)
{
    return fits_range(value + g[G_SHIFT + k], ranges, (int)g[G_NJ], (int)g[G_PERM + k]);
}
