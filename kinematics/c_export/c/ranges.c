/* ranges.c: port of kinematics/joint_ranges.py's kernels (the 2*pi-equivalents of each
 * solution inside the joint ranges, and the listing's order and cap).
 *
 *   static int  only_itself(real q, real low, real high, real lower, real upper,
 *                           real *value);
 *       joint_candidates' usual case, the value itself (FAST_PATHS: a double build's)
 *   static int  joint_candidates(real q, real lower, real upper, real out[CANDIDATES]);
 *       _joint_candidates (out is a joint's row of struct options' value)
 *   static real nearest_to_range(real q, real lower, real upper);     _nearest_to_range
 *   static int  joint_options(const real *theta, const real *ranges, int n, const real *ref_q,
 *                             int respect_limits, struct options *o);
 *       _joint_options: returns usable; per_joint, per_count, nearest, inside and
 *       combinations into *o
 *   static int  same_turns(const real *a, const real *b, int n);      _same_turns
 *   static int  nearest_row(const real theta[][MAX_J], const int *labels, int s, int *kept,
 *                           int n, const real *ranges, int respect_limits,
 *                           const real *ref_q, real *row, int *inside);
 *       expand_pose's first pass for one solution (NAME_ik_nearest runs it alone)
 *   static void put_row(const real *row, int n, int label, int inside, real *q_out,
 *                       int *label_out, int *within, int count);
 *       one row of a listing (both passes of expand_pose write through it)
 *   static int  expand_pose(const real theta[][MAX_J], const int *labels, int m, int n,
 *                           const real *ref, const real *ranges, int respect_limits,
 *                           real *q_out, int *label_out, int *within, int capacity,
 *                           int left_out[2]);
 *       expand_pose: q_out (capacity, n) row-major; q_out, label_out and within may be
 *       NULL (NAME_ik keeps no room for labels; counting what a cap cuts writes no rows).
 *
 * ranges (3, n) row-major: theta offsets, lower and upper limits [rad].
 */

#ifndef MAX_J
#define MAX_J 6   /* joints of a closed-form chain at most */
#define MAX_RAW 8 /* solutions of one pose before the expansion (MAX_ARM_SOLUTIONS) */
#endif

#ifndef TWO_PI
#define TWO_PI RL(6.283185307179586)
#define TURNS_PER_RAD RL(0.15915494309189535) /* 1 / TWO_PI, as joint_ranges computes it */
#endif
/* A value this far past a limit is rounding, not a violation; it is clipped. */
#ifndef LIMIT_SLACK_RAD
#define LIMIT_SLACK_RAD R_TOL(1e-9)
#endif
/* Solutions closer than this (max over joints) are one configuration. Float: 1e-3 rad,
 * three times the split of a double root (sqrt(eps) = 3.5e-4); R_TOL's 2.3e-2 merged true
 * twins up to 1.3 deg apart (0.7 % of random poses' listings, measured). */
#if REAL_IS_FLOAT
#define DUPLICATE_RAD RL(1e-3)
#else
#define DUPLICATE_RAD R_TOL(1e-6)
#endif
/* A function the stack's depth needs apart: its frame then starts only after the solver's
 * has ended (an MCU's stack budget is the deepest path's sum of frames). */
#ifndef NOINLINE
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif
#endif

/* Equivalents of one joint angle in its range at most: the generator sets the robot's
 * (fewer bytes of stack); 8 bounds every robot file (its ranges allow at most 4). */
#ifndef CANDIDATES
#define CANDIDATES 8
#endif

/* joint_candidates' usual case, its turns low and high with ceil(low) = floor(high) = 0:
 * the value itself the one equivalent (k = 0 below, -0 becoming +0 as there), clipped into
 * the range, with no rounding; returns 0 where that is not the case. */
static inline int only_itself(real q, real low, real high, real lower, real upper,
                              real *value)
{
    real v;
    if (!(RL(-1.0) < low && low <= RL(0.0) && RL(0.0) <= high && high < RL(1.0)))
        return 0;
    v = q + RL(0.0) * TWO_PI;
    v = v > lower ? v : lower;
    *value = v < upper ? v : upper;
    return 1;
}

static int joint_candidates(real q, real lower, real upper, real out[CANDIDATES])
{
    real low = (lower - LIMIT_SLACK_RAD - q) * TURNS_PER_RAD;
    real high = (upper + LIMIT_SLACK_RAD - q) * TURNS_PER_RAD;
    int k_low, k_high, count = 0, k;
    if (FAST_PATHS && only_itself(q, low, high, lower, upper, &out[0]))
        return 1;
    /* A NaN, or an angle beyond a million turns (a free joint left at a glitched
     * reference's 1e30): no equivalent counted; converting such a turn to int is UB.
     * |ceil(low)| < 1e6 and |floor(high)| < 1e6, as tests of low and high themselves: then
     * both are under R_SMALL, and their ceil and floor are ints without a rounding call. */
    if (!(low > -R_SMALL && low <= R_SMALL - RL(1.0) && high >= RL(1.0) - R_SMALL
          && high < R_SMALL))
        return 0;
    k_low = R_CEIL_SMALL(low);
    k_high = R_FLOOR_SMALL(high);
    if (k_high > k_low + CANDIDATES - 1)
        k_high = k_low + CANDIDATES - 1;
    for (k = k_low; k <= k_high; k++) {
        real value = q + (real)k * TWO_PI;
        /* clipped as fmin(fmax(value, lower), upper) (value is finite here): compares, as
         * x86's maxsd and minsd take them, instead of two library calls */
        value = value > lower ? value : lower;
        out[count] = value < upper ? value : upper;
        count++;
    }
    return count;
}

static real nearest_to_range(real q, real lower, real upper)
{
    real below = q + R_CEIL((lower - q) / TWO_PI) * TWO_PI; /* first one above lower */
    real above = below - TWO_PI;                            /* last one below lower */
    if (below - upper < lower - above)
        return below;
    return above;
}

/* One solution's equivalents, joint by joint: the candidates (a joint without one in its
 * range, when the limits are not respected: its nearest value outside), their count, the
 * one nearest the reference; whether all lie within the limits, and how many rows. */
struct options {
    real value[MAX_J][CANDIDATES];
    int count[MAX_J], nearest[MAX_J];
    int inside, combinations;
};

static int joint_options(const real *theta, const real *ranges, int n, const real *ref_q,
                         int respect_limits, struct options *o)
{
    int j;
    o->inside = 1;
    o->combinations = 1;
    for (j = 0; j < n; j++) {
        real lower = ranges[n + j], upper = ranges[2 * n + j];
        real q = theta[j] - ranges[j];
        int c = joint_candidates(q, lower, upper, o->value[j]);
        o->nearest[j] = 0;
        if (c == 0) {
            o->inside = 0;
            if (respect_limits) {
                o->combinations = 0;
                return 0;
            }
            o->value[j][0] = nearest_to_range(q, lower, upper);
            c = 1;
        }
#if CANDIDATES == 1 /* the one candidate is the nearest */
        (void)ref_q;
#else
        else if (c > 1) { /* |q + k 2pi - ref| is convex in k: the rounded turn, clamped to
                           * the list (one candidate is the nearest: no rounding for it) */
            real k_low = R_CEIL((lower - LIMIT_SLACK_RAD - q) * TURNS_PER_RAD);
            /* rint: halves to even, as Python's round; clamped as a real, so that a
             * reference of any finite size (a glitched encoder's 1e30) never overflows int */
            real best = R_RINT((ref_q[j] - q) * TURNS_PER_RAD) - k_low;
            o->nearest[j] = best < RL(0.0) ? 0 : (best > (real)(c - 1) ? c - 1 : (int)best);
        }
#endif
        o->count[j] = c;
        o->combinations *= c;
    }
    return 1;
}

static int same_turns(const real *a, const real *b, int n)
{
    int j;
    for (j = 0; j < n; j++) {
        real d = a[j] - b[j], turns;
        /* (FAST_PATHS) |d| under DUPLICATE_RAD, or |turns| <= 0.5: rint(turns) is 0 and d is
         * left as it is, so no rounding (the wrist's two flips share three joints, which the first
         * test passes, and differ by about pi in the fourth, which the second decides) */
        if (FAST_PATHS && R_FABS(d) < DUPLICATE_RAD)
            continue;
        turns = d * TURNS_PER_RAD;
        if (FAST_PATHS && R_FABS(turns) <= RL(0.5))
            return 0;
        d -= R_RINT(turns) * TWO_PI;
        if (R_FABS(d) >= DUPLICATE_RAD)
            return 0;
    }
    return 1;
}

/* Pass 1 of expand_pose for solution s: whether it is kept (not excluded, not a twin of a
 * kept one modulo whole turns, usable under respect_limits), its equivalent nearest ref_q
 * joint by joint into row, and whether that lies within the limits. kept[s]: 0, or its
 * number of equivalents (pass 2 skips a solution that has one, without its options). */
static int nearest_row(const real theta[][MAX_J], const int *labels, int s, int *kept, int n,
                       const real *ranges, int respect_limits, const real *ref_q, real *row,
                       int *inside)
{
    struct options o;
    int t, j;
    kept[s] = 0;
    if (labels[s] < 0)
        return 0;
    for (t = 0; t < s; t++) {
        if (kept[t] && same_turns(theta[s], theta[t], n))
            return 0;
    }
    /* (FAST_PATHS) the usual case, every joint's one equivalent its value itself:
     * joint_options' answer (inside, one combination, that row) without its options */
    for (j = 0; j < n && FAST_PATHS; j++) {
        real lower = ranges[n + j], upper = ranges[2 * n + j];
        real q = theta[s][j] - ranges[j];
        if (!only_itself(q, (lower - LIMIT_SLACK_RAD - q) * TURNS_PER_RAD,
                         (upper + LIMIT_SLACK_RAD - q) * TURNS_PER_RAD, lower, upper, &row[j]))
            break;
    }
    if (FAST_PATHS && j == n) {
        kept[s] = 1;
        *inside = 1;
        return 1;
    }
    if (!joint_options(theta[s], ranges, n, ref_q, respect_limits, &o)) {
        *inside = 0;
        return 0;
    }
    kept[s] = o.combinations;
    *inside = o.inside;
    for (j = 0; j < n; j++)
        row[j] = o.value[j][o.nearest[j]];
    return 1;
}

/* Row count of a listing: q_out (count + 1, n), label_out and within, each unless NULL. */
static void put_row(const real *row, int n, int label, int inside, real *q_out,
                    int *label_out, int *within, int count)
{
    int j;
    if (q_out) {
        for (j = 0; j < n; j++)
            q_out[count * n + j] = row[j];
    }
    if (label_out)
        label_out[count] = label;
    if (within)
        within[count] = inside;
}

/* The rows come in one order, which the cap cuts: first, per distinct solution, its
 * equivalent nearest ref joint by joint; then the other equivalents, solution by solution. */
NOINLINE static int expand_pose(const real theta[][MAX_J], const int *labels, int m, int n,
                                const real *ref, const real *ranges, int respect_limits,
                                real *q_out, int *label_out, int *within, int capacity,
                                int left_out[2])
{
#if CANDIDATES > 1
    struct options o;
    int odometer[MAX_J];
#endif
    real ref_q[MAX_J], row[MAX_J];
    int kept[MAX_RAW];
    int count = 0;
    int s, j;
    left_out[0] = 0;
    left_out[1] = 0;
    for (j = 0; j < n; j++)
        ref_q[j] = ref[j] - ranges[j];
    /* Pass 1: one row per distinct solution, its nearest equivalent. */
    for (s = 0; s < m; s++) {
        int inside;
        if (!nearest_row(theta, labels, s, kept, n, ranges, respect_limits, ref_q, row,
                         &inside))
            continue;
        if (count == capacity) {
            left_out[inside ? 0 : 1] += 1;
            continue;
        }
        put_row(row, n, labels[s], inside, q_out, label_out, within, count);
        count++;
    }
#if CANDIDATES > 1 /* (ranges under a turn wide: each solution has no other equivalent) */
    /* Pass 2: the other equivalents, an odometer over the joints' candidates. */
    for (s = 0; s < m; s++) {
        int inside, rest, written = 0;
        if (kept[s] <= 1) /* not kept, or no equivalent but its nearest */
            continue;
        joint_options(theta[s], ranges, n, ref_q, respect_limits, &o);
        inside = o.inside;
        rest = o.combinations - 1;
        if (rest == 0)
            continue;
        if (count == capacity) {
            left_out[inside ? 0 : 1] += rest;
            continue;
        }
        for (j = 0; j < n; j++)
            odometer[j] = 0;
        while (count < capacity) {
            int same = 1;
            for (j = 0; j < n; j++) {
                if (odometer[j] != o.nearest[j]) {
                    same = 0;
                    break;
                }
            }
            if (!same) {
                for (j = 0; j < n; j++)
                    row[j] = o.value[j][odometer[j]];
                put_row(row, n, labels[s], inside, q_out, label_out, within, count);
                count++;
                written++;
            }
            j = 0;
            while (j < n) {
                odometer[j]++;
                if (odometer[j] < o.count[j])
                    break;
                odometer[j] = 0;
                j++;
            }
            if (j == n)
                break;
        }
        left_out[inside ? 0 : 1] += rest - written;
    }
#endif
    return count;
}
