/* batch.c: port of kinematics/analytic/batch.py (one pose: the kind's solver, the FK check,
 * the expansion into the joint ranges). CHAIN_KIND selects the one solver the chain needs.
 *
 *   #if CHAIN_KIND != KIND_POSITION
static void rigid_inverse(const real t[16], real out[16]);            _rigid_inverse
 *   static void flange(const real *g, const real goal[16], real out[16]);  _flange
 *   static int  solve_chain(const real *g, const real target[16], const real *ref, int branch,
 *                           const real *ranges, int within_only, real theta[][MAX_J],
 *                           int labels[MAX_RAW]);                            solve_chain
 *   static int  fk_misses(const real *g, const real *theta, const real target[16]);
 *                                                      fk_misses (CHAIN_VERIFY only)
 *   static int  solve_checked(same arguments as solve_chain);
 *       solve_chain, then solve_pose's FK check (a solution that misses: label -1)
 *   static int  solve_pose(const real *g, const real target[16], const real *ref, int branch,
 *                          const real *ranges, int respect_limits, real *q, int *labels,
 *                          int *within, int capacity, int left_out[2]);      solve_pose
 *
 * 4x4 transforms are row-major real[16]; theta (MAX_RAW, MAX_J); ranges (3, n) as in
 * ranges.c; q (capacity, n) row-major. Needs ranges.c and the solver of
 * CHAIN_KIND (position.c, wrist.c or three_parallel.c). The generator defines
 * CHAIN_CASE, CHAIN_VERIFY and CHAIN_DIRECT (the geometry's G_CASE, G_VERIFY, G_DIRECT) as
 * constants: a chain's file holds only the case it solves, the FK check only where it runs,
 * the reordering of joints only where the solver's are not the chain's (CHAIN_DIRECT 0).
 * A 3R chain's G is read at constant indices only, so that the compiler folds its numbers
 * into the code and the export's flash holds no G at all.
 */

/* A returned solution reaches its target within these (FK on the original chain). */
#define CHECK_M R_TOL(1e-9)
#define CHECK_RAD R_TOL(1e-9)

#if CHAIN_KIND != KIND_POSITION
static void rigid_inverse(const real t[16], real out[16])
{
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++)
            out[4 * i + j] = t[4 * j + i];
        out[4 * i + 3] = -(t[i] * t[3] + t[4 + i] * t[7] + t[8 + i] * t[11]);
        out[12 + i] = RL(0.0);
    }
    out[15] = RL(1.0);
}
#endif

#if CHAIN_KIND == KIND_SPHERICAL
/* flange = PRE_INV @ goal @ POST_INV (rigid transforms; the last rows are 0 0 0 1). */
static void flange(const real *g, const real goal[16], real out[16])
{
    real partial[12];
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 4; j++) {
            int b = G_PRE_INV + 4 * i;
            partial[4 * i + j] = (g[b] * goal[j] + g[b + 1] * goal[4 + j]
                                  + g[b + 2] * goal[8 + j] + g[b + 3] * goal[12 + j]);
        }
    }
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 4; j++) {
            int b = G_POST_INV + j;
            out[4 * i + j] = (partial[4 * i] * g[b] + partial[4 * i + 1] * g[b + 4]
                              + partial[4 * i + 2] * g[b + 8] + partial[4 * i + 3] * g[b + 12]);
        }
    }
    out[12] = RL(0.0);
    out[13] = RL(0.0);
    out[14] = RL(0.0);
    out[15] = RL(1.0);
}
#endif

/* Every solution (unexpanded) of one world target; returns the count. theta receives the
 * original chain's theta in its joint order, labels the branch labels (-1 for one that
 * branch >= 0 excludes). ref (n,) is the theta that a singular target leaves free joints at. */
static int solve_chain(const real *g, const real target[16], const real *ref, int branch,
                       const real *ranges, int within_only, real theta[][MAX_J],
                       int labels[MAX_RAW])
{
#if CHAIN_KIND != KIND_POSITION
    int reverse = g[G_REVERSED] > RL(0.5);
    real inverted[16];
#else
    int reverse = 0; /* a 3R chain is never solved reversed */
#endif
    int own_branch = branch >= 0 && !reverse && CHAIN_KIND != KIND_PARALLEL;
    const real *goal = target;
#if CHAIN_DIRECT /* G_DIRECT, a constant of the export: the solver's joints are the chain's */
    const real *solver_ref = ref;
#else
    int n = (int)g[G_NJ];
    real solver_ref[MAX_J];
    int k;
#endif
    /* the solver's own angles go into theta too, each row reordered in place below (the
     * numba kernel's separate array would double the largest frame of an MCU's stack) */
    real (*raw)[MAX_J] = theta;
    int m, i;
#if CHAIN_KIND != KIND_POSITION
    if (reverse) {
        rigid_inverse(target, inverted);
        goal = inverted;
    }
#endif
#if !CHAIN_DIRECT
    for (k = 0; k < n; k++)
        solver_ref[k] = ref[(int)g[G_PERM + k]] - g[G_SHIFT + k];
#endif
#if CHAIN_KIND == KIND_POSITION
    {   /* MAX_J is 3 and MAX_RAW 4 (POSITION_SOLUTIONS): the solver writes into theta */
        real local[3];
        (void)ranges;
        (void)within_only;
        /* (row by row at constant indices: see the top) */
#define PRE_ROW(i) (g[G_PRE_INV + 4 * (i)] * goal[3] + g[G_PRE_INV + 4 * (i) + 1] * goal[7] \
                    + g[G_PRE_INV + 4 * (i) + 2] * goal[11] + g[G_PRE_INV + 4 * (i) + 3])
        local[0] = PRE_ROW(0);
        local[1] = PRE_ROW(1);
        local[2] = PRE_ROW(2);
#undef PRE_ROW
        m = solve_position(g, CHAIN_CASE, local, solver_ref[0], branch, 0, raw, labels, 0);
        own_branch = 0;
    }
#elif CHAIN_KIND == KIND_SPHERICAL
    {
        real placed[16];
        const real *flange_pose = goal; /* a table whose frames 0 and 6 are world and flange */
        if (g[G_PLAIN] < RL(0.5)) {
            flange(g, goal, placed);
            flange_pose = placed;
        }
        m = solve_arm(g, CHAIN_CASE, flange_pose, solver_ref, own_branch ? branch : -1,
                      ranges, within_only, raw, labels);
    }
#else
    (void)ranges;
    (void)within_only;
    m = solve_three_parallel(g, goal, solver_ref, raw, labels);
#endif
    for (i = 0; i < m; i++) {
        if (branch >= 0 && !own_branch && labels[i] != branch)
            labels[i] = -1;
#if !CHAIN_DIRECT
        {
            real row[MAX_J];
            for (k = 0; k < n; k++)
                row[k] = raw[i][k];
            for (k = 0; k < n; k++)
                theta[i][(int)g[G_PERM + k]] = row[k] + g[G_SHIFT + k];
        }
#endif
    }
    return m;
}

#if CHAIN_VERIFY
/* Whether the original chain's FK at theta misses target by more than the check.
 * NOINLINE: its frame then stays out of solve_checked's, under which the solve runs. */
NOINLINE static int fk_misses(const real *g, const real *theta, const real target[16])
{
    int n = (int)g[G_NJ];
    real r00 = RL(1.0), r01 = RL(0.0), r02 = RL(0.0), r10 = RL(0.0), r11 = RL(1.0),
         r12 = RL(0.0), r20 = RL(0.0), r21 = RL(0.0), r22 = RL(1.0);
    real px = g[G_CP], py = g[G_CP + 1], pz = g[G_CP + 2];
    real dx, dy, dz;
    int i;
    for (i = 0; i < n; i++) {
        int b = G_CH + 3 * i;
        real kx = g[b], ky = g[b + 1], kz = g[b + 2];
        real t = theta[i] - g[G_OFFSET + i];
        real c = R_COS(t), s = R_SIN(t);
        real v = RL(1.0) - c;
        /* rot(k, t), Rodrigues */
        real a00 = c + kx * kx * v, a01 = kx * ky * v - kz * s, a02 = kx * kz * v + ky * s;
        real a10 = ky * kx * v + kz * s, a11 = c + ky * ky * v, a12 = ky * kz * v - kx * s;
        real a20 = kz * kx * v - ky * s, a21 = kz * ky * v + kx * s, a22 = c + kz * kz * v;
        real n00 = r00 * a00 + r01 * a10 + r02 * a20, n01 = r00 * a01 + r01 * a11 + r02 * a21,
             n02 = r00 * a02 + r01 * a12 + r02 * a22, n10 = r10 * a00 + r11 * a10 + r12 * a20,
             n11 = r10 * a01 + r11 * a11 + r12 * a21, n12 = r10 * a02 + r11 * a12 + r12 * a22,
             n20 = r20 * a00 + r21 * a10 + r22 * a20, n21 = r20 * a01 + r21 * a11 + r22 * a21,
             n22 = r20 * a02 + r21 * a12 + r22 * a22;
        r00 = n00; r01 = n01; r02 = n02;
        r10 = n10; r11 = n11; r12 = n12;
        r20 = n20; r21 = n21; r22 = n22;
        b = G_CP + 3 * (i + 1);
        px += r00 * g[b] + r01 * g[b + 1] + r02 * g[b + 2];
        py += r10 * g[b] + r11 * g[b + 1] + r12 * g[b + 2];
        pz += r20 * g[b] + r21 * g[b + 1] + r22 * g[b + 2];
    }
    dx = px - target[3];
    dy = py - target[7];
    dz = pz - target[11];
    if (dx * dx + dy * dy + dz * dz > CHECK_M * CHECK_M)
        return 1;
#if CHAIN_KIND == KIND_POSITION
    return 0;
#else
    {
        real err = RL(0.0);
        int j;
        /* |R R_M - R_target|_F ~ sqrt(2) * angle for small angles */
        for (i = 0; i < 3; i++) {
            real ri0 = i == 0 ? r00 : (i == 1 ? r10 : r20);
            real ri1 = i == 0 ? r01 : (i == 1 ? r11 : r21);
            real ri2 = i == 0 ? r02 : (i == 1 ? r12 : r22);
            for (j = 0; j < 3; j++) {
                real value = (ri0 * g[G_CRM + j] + ri1 * g[G_CRM + 3 + j]
                              + ri2 * g[G_CRM + 6 + j] - target[4 * i + j]);
                err += value * value;
            }
        }
        return err > RL(2.0) * CHECK_RAD * CHECK_RAD;
    }
#endif
}
#endif

/* solve_chain, then each solution's FK checked where the kind's solver takes polynomial
 * roots (G_VERIFY): one that misses gets label -1. Returns the count. */
static int solve_checked(const real *g, const real target[16], const real *ref, int branch,
                         const real *ranges, int within_only, real theta[][MAX_J],
                         int labels[MAX_RAW])
{
    int m = solve_chain(g, target, ref, branch, ranges, within_only, theta, labels);
#if CHAIN_VERIFY /* G_VERIFY, a constant of the export */
    int i;
    for (i = 0; i < m; i++) {
        if (labels[i] >= 0 && fk_misses(g, theta[i], target))
            labels[i] = -1;
    }
#endif
    return m;
}

/* One target's distinct in-range solutions into q, labels, within (at most capacity rows);
 * returns their count and leaves in left_out how many did not fit ([within the limits,
 * outside]: expand_pose, nearest ref first). */
static int solve_pose(const real *g, const real target[16], const real *ref, int branch,
                      const real *ranges, int respect_limits, real *q, int *labels,
                      int *within, int capacity, int left_out[2])
{
    real theta[MAX_RAW][MAX_J];
    int raw_labels[MAX_RAW];
    int m = solve_checked(g, target, ref, branch, ranges, respect_limits, theta, raw_labels);
    return expand_pose((const real (*)[MAX_J])theta, raw_labels, m, DOF, ref, ranges,
                       respect_limits, q, labels, within, capacity, left_out);
}
