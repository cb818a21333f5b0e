/* api.c: the public functions of an export (issue 21; NAME is the export's prefix, API(x)
 * pastes it). real is the build's type: double, or float throughout a float build (an MCU's
 * single-precision FPU sees no double). The generator defines, before this file, DOF, the robot's constants (RANGES,
 * HOME, MAX_SPEED, the MDH table, PRE, POST, the singularity constants, CONFIGURATIONS) and
 * the status values NAME_OK ... as macros of the header.
 *
 *   void NAME_fk(const real q[DOF], real T[16]);            RobotModel.fk (world -> TCP)
 *   int  NAME_ik(const real T[16], real q_out[][DOF], int max_solutions);
 *                                                                RobotModel.ik_all
 *   int  NAME_ik_left_out(const real T[16], int max_solutions);
 *                                                     how many NAME_ik's cap left out
 *   int  NAME_ik_detailed(const real T[16], const real q_ref[DOF], int respect_limits,
 *                         real q_out[][DOF], int labels[], int within[], int max_solutions,
 *                         int left_out[2]);                     RobotModel.ik_all_detailed
 *   int  NAME_ik_nearest(const real T[16], const real q_current[DOF], real q_out[DOF]);
 *                                                                RobotModel.ik (its status)
 *   int  NAME_ik_nearest_detailed(..., int *label, real *condition);
 *   real NAME_condition_number(const real q[DOF]);           RobotModel.condition_number
 *   const char *NAME_status_name(int status);                   IKStatus's value
 *   const char *NAME_status_text(int status);
 *   const char *NAME_configuration_name(int label);             explain.configuration_name
 *
 * Metres and radians; T row-major; NAME_ik* return -1 (nearest: NAME_INVALID) for a
 * target or reference with NaN or infinite entries. A leg (POSITION_ONLY) reads only T's translation.
 */

#define MAX_LISTED_SOLUTIONS 512 /* joint_ranges.MAX_LISTED_SOLUTIONS: the listing's cap */
#define NEAR_SINGULAR_CONDITION RL(30.0) /* explain.NEAR_SINGULAR_CONDITION */
#define SHOULDER_SINGULAR_M RL(0.05)     /* explain.SHOULDER_SINGULAR_M */
#define SIN_5_DEG RL(0.087155742747658166) /* sin of explain's WRIST_/ELBOW_SINGULAR_RAD */

/* Whether the n values (a T's 16, a joint vector's DOF) hold no NaN or infinity. A leg's
 * solver reads only T's translation, as model.ik takes a leg's pose (as_targets: the
 * point), and its whole T is checked all the same. */
NOINLINE static int all_finite(const real *values, int n)
{
    /* v - v is +0 for a finite v and NaN for NaN or infinity: one test of the sum instead
     * of a branch a value */
    real zero = RL(0.0);
    int i;
    for (i = 0; i < n; i++)
        zero += values[i] - values[i];
    return zero == RL(0.0);
}

/* The TCP in the world and, when axes is not NULL, each joint's axis and origin there
 * (z then origin of frame i): pre, then per link Rx(alpha) Tx(a) Rz(theta) Tz(d), then post
 * (kinematics/chain.py). fast: the cosines and sines by fast_trig.c (NAME_fk's), else the
 * library's (the condition number and the nearest rule's reach test, the numba kernels'
 * numbers to the bit). */
static void chain_frames(const real *q, real axes[][6], real tcp[16], int fast)
{
    /* the current frame's top three rows (x, y, z, origin columns), from PRE; each link's
     * Rx(alpha) Tx(a) Rz(theta) Tz(d) combines its columns in place, as chain.py's batch FK */
    real m[3][4];
    int i, k, j;
    for (k = 0; k < 12; k++)
        m[k / 4][k % 4] = PRE[k];
    for (i = 0; i < DOF; i++) {
        real theta = q[i] + RANGES[i];
        real c, s;
        real ca = MDH_CA[i], sa = MDH_SA[i];
        if (FAST_PATHS && fast) {
            TRIG_SINCOS(theta, &s, &c);
        } else {
            c = R_COS(theta);
            s = R_SIN(theta);
        }
        for (k = 0; k < 3; k++) {
            real x = m[k][0];
            real y = ca * m[k][1] + sa * m[k][2];
            real z = ca * m[k][2] - sa * m[k][1];
            real origin = MDH_A[i] * x + m[k][3];
            m[k][0] = c * x + s * y;
            m[k][1] = c * y - s * x;
            m[k][2] = z;
            m[k][3] = MDH_D[i] * z + origin;
            if (axes) {
                axes[i][k] = z;
                axes[i][3 + k] = m[k][3];
            }
        }
    }
    for (k = 0; k < 3; k++) {
        for (j = 0; j < 4; j++) {
            tcp[4 * k + j] = m[k][0] * POST[j] + m[k][1] * POST[4 + j]
                             + m[k][2] * POST[8 + j] + m[k][3] * POST[12 + j];
        }
    }
    tcp[12] = RL(0.0);
    tcp[13] = RL(0.0);
    tcp[14] = RL(0.0);
    tcp[15] = RL(1.0);
}

void API(fk)(const real q[DOF], real T[16])
{
    chain_frames(q, 0, T, 1);
}

static int capped(int max_solutions)
{
    if (max_solutions < 0)
        return 0;
    return max_solutions < MAX_LISTED_SOLUTIONS ? max_solutions : MAX_LISTED_SOLUTIONS;
}

int API(ik_detailed)(const real T[16], const real q_ref[DOF], int respect_limits,
                     real q_out[][DOF], int labels[], int within[], int max_solutions,
                     int left_out[2])
{
    real ref[DOF];
    const real *start = q_ref ? q_ref : HOME;
    int cut[2];
    int j;
    if (left_out) /* written whatever the answer */
        left_out[0] = left_out[1] = 0;
    if (!all_finite(T, 16) || (q_ref && !all_finite(q_ref, DOF)))
        return -1;
    for (j = 0; j < DOF; j++)
        ref[j] = start[j] + RANGES[j];
    /* (expand_pose writes both counts of left_out) */
    return solve_pose(G, T, ref, -1, RANGES, respect_limits != 0, q_out ? &q_out[0][0] : 0,
                      labels, within, capped(max_solutions), left_out ? left_out : cut);
}

int API(ik)(const real T[16], real q_out[][DOF], int max_solutions)
{
    return API(ik_detailed)(T, 0, 1, q_out, 0, 0, max_solutions, 0);
}

int API(ik_left_out)(const real T[16], int max_solutions)
{
    int cut[2]; /* (0 and 0 for a T with NaN or infinite entries) */
    API(ik_detailed)(T, 0, 1, 0, 0, 0, max_solutions, cut);
    return cut[0] + cut[1];
}

#if DOF == 3
/* The largest and smallest eigenvalue of the symmetric a (3, 3), in closed form (Smith,
 * "Eigenvalues of a symmetric 3x3 matrix", CACM 1961): fewer bytes than Jacobi rotations,
 * and the smallest to eps * largest, as those give it. */
static void eigen_range_3(real a[][DOF], real *largest, real *smallest)
{
    /* b = a - q I, symmetric: its upper triangle (a's lower one is the same numbers) */
    real q = (a[0][0] + a[1][1] + a[2][2]) / RL(3.0);
    real b01 = a[0][1], b02 = a[0][2], b12 = a[1][2];
    real off = b01 * b01 + b02 * b02 + b12 * b12;
    real b00 = a[0][0] - q, b11 = a[1][1] - q, b22 = a[2][2] - q;
    real p, r, phi;
    p = R_SQRT((b00 * b00 + b11 * b11 + b22 * b22 + RL(2.0) * off) / RL(6.0));
    if (!(p > RL(0.0))) { /* a multiple of the identity */
        *largest = *smallest = q;
        return;
    }
    r = (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
         + b02 * (b01 * b12 - b11 * b02)) / (RL(2.0) * p * p * p);
    phi = R_ACOS(R_FMIN(R_FMAX(r, RL(-1.0)), RL(1.0))) / RL(3.0);
    *largest = q + RL(2.0) * p * R_COS(phi);
    *smallest = q + RL(2.0) * p * R_COS(phi + RL(2.0) * R_PI / RL(3.0));
}
#else
/* Eigenvalues of the symmetric a (n, n) onto its diagonal: cyclic Jacobi rotations. */
static void symmetric_eigenvalues(real a[][DOF], int n)
{
    int sweep, p, r, k;
    for (sweep = 0; sweep < 30; sweep++) {
        real off = RL(0.0), total = RL(0.0);
        for (p = 0; p < n; p++) {
            for (r = 0; r < n; r++) {
                total += a[p][r] * a[p][r];
                if (p != r)
                    off += a[p][r] * a[p][r];
            }
        }
        if (off <= R_EPS * R_EPS * total)
            return;
        for (p = 0; p < n - 1; p++) {
            for (r = p + 1; r < n; r++) {
                real h, t, c, s;
                if (a[p][r] == RL(0.0))
                    continue;
                h = (a[r][r] - a[p][p]) / (RL(2.0) * a[p][r]);
                t = RL(1.0) / (R_FABS(h) + R_HYPOT(h, RL(1.0)));
                if (h < RL(0.0))
                    t = -t;
                c = RL(1.0) / R_SQRT(t * t + RL(1.0));
                s = t * c;
                for (k = 0; k < n; k++) {
                    real kp = a[k][p], kr = a[k][r];
                    a[k][p] = c * kp - s * kr;
                    a[k][r] = s * kp + c * kr;
                }
                for (k = 0; k < n; k++) {
                    real pk = a[p][k], rk = a[r][k];
                    a[p][k] = c * pk - s * rk;
                    a[r][k] = s * pk + c * rk;
                }
            }
        }
    }
}

#endif

/* sigma_max / sigma_min of the task Jacobian (the world frame's geometric Jacobian; its
 * translation rows for a leg), from the eigenvalues of J^T J; infinite when singular. */
static real condition_of(const real axes[][6], const real tcp[16])
{
#define JAC_ROWS (POSITION_ONLY ? 3 : 6)
    real jac[JAC_ROWS][DOF], jtj[DOF][DOF];
    real largest, smallest;
    int i, k, l;
    for (i = 0; i < DOF; i++) {
        real zx = axes[i][0], zy = axes[i][1], zz = axes[i][2];
        real lx = tcp[3] - axes[i][3], ly = tcp[7] - axes[i][4], lz = tcp[11] - axes[i][5];
        jac[0][i] = zy * lz - zz * ly;
        jac[1][i] = zz * lx - zx * lz;
        jac[2][i] = zx * ly - zy * lx;
#if !POSITION_ONLY
        jac[3][i] = zx;
        jac[4][i] = zy;
        jac[5][i] = zz;
#endif
    }
    for (k = 0; k < DOF; k++) {
        for (l = 0; l < DOF; l++) {
            real sum = RL(0.0);
            for (i = 0; i < JAC_ROWS; i++)
                sum += jac[i][k] * jac[i][l];
            jtj[k][l] = sum;
        }
    }
#if DOF == 3
    eigen_range_3(jtj, &largest, &smallest);
#else
    symmetric_eigenvalues(jtj, DOF);
    largest = smallest = jtj[0][0];
    for (k = 1; k < DOF; k++) {
        largest = R_FMAX(largest, jtj[k][k]);
        smallest = R_FMIN(smallest, jtj[k][k]);
    }
#endif
    if (!(smallest > RL(0.0)))
        return (real)INFINITY;
    return R_SQRT(largest / smallest);
}

real API(condition_number)(const real q[DOF])
{
    real axes[DOF][6], tcp[16];
    chain_frames(q, axes, tcp, 0);
    return condition_of((const real (*)[6])axes, tcp);
}

/* explain.near_singularity: a named singularity of the wrist-centre classes is close (elbow
 * or knee, shoulder or hip axis, wrist), or the condition number exceeds 30. */
static int near_singular(const real *q, const real tcp[16], real condition)
{
#if NAMED_SINGULARITIES
    real placed[3], radial[3], along = RL(0.0);
    int i;
    if (HAS_ELBOW && R_FABS(R_SIN(q[2] + RANGES[2] - ELBOW_STRAIGHT)) < SIN_5_DEG)
        return 1;
#if POSITION_ONLY
    for (i = 0; i < 3; i++)
        placed[i] = tcp[4 * i + 3];
#else
    for (i = 0; i < 3; i++) { /* the wrist centre: d6 back along the flange's z axis */
        real z = RL(0.0), origin = RL(0.0);
        int k;
        for (k = 0; k < 4; k++) { /* (tcp @ POST_INV)[i, 2] and [i, 3] */
            z += tcp[4 * i + k] * POST_INV[4 * k + 2];
            origin += tcp[4 * i + k] * POST_INV[4 * k + 3];
        }
        placed[i] = origin - WRIST_D * z;
    }
#endif
    for (i = 0; i < 3; i++)
        along += (placed[i] - AXIS_ORIGIN[i]) * AXIS_DIRECTION[i];
    for (i = 0; i < 3; i++)
        radial[i] = placed[i] - AXIS_ORIGIN[i] - along * AXIS_DIRECTION[i];
    if (R_SQRT(radial[0] * radial[0] + radial[1] * radial[1] + radial[2] * radial[2])
        < SHOULDER_SINGULAR_M)
        return 1;
    if (!POSITION_ONLY && DOF == 6 && R_FABS(R_SIN(q[DOF - 2] + RANGES[DOF - 2])) < SIN_5_DEG)
        return 1;
#else
    (void)q;
    (void)tcp;
#endif
    return condition > NEAR_SINGULAR_CONDITION;
}

/* The status of the chosen q, and its condition number. */
/* model.ik's final guard (kinematics/ik.py verified, ACCURACY_M / ACCURACY_RAD): whether
 * FK at q reaches T; a T that is no rigid transform (its rotation not orthonormal) is
 * reached by no solution. The float build's accuracy is the export's goal (0.05 mm, 0.01
 * degrees), what its solutions are verified to. */
#if REAL_IS_FLOAT
#define ACCURACY_M RL(5e-5)
#define ACCURACY_RAD RL(1.7453292519943296e-4)
#else
#define ACCURACY_M RL(1e-9)
#define ACCURACY_RAD RL(1e-9)
#endif
/* NOINLINE: its FK's frame then stays out of the nearest rule's, under which the solve runs */
NOINLINE static int reaches(const real q[DOF], const real T[16])
{
    real tcp[16], dx, dy, dz;
    chain_frames(q, 0, tcp, 0);
    dx = tcp[3] - T[3];
    dy = tcp[7] - T[7];
    dz = tcp[11] - T[11];
    if (!(R_SQRT(dx * dx + dy * dy + dz * dz) <= ACCURACY_M))
        return 0;
#if POSITION_ONLY
    return 1;
#else
    {   /* the angle of R_fk^T R_T: atan2 of its skew part's norm / 2 and its cosine */
        real rel[3][3], trace, sx, sy, sz;
        int i, j, k;
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) {
                rel[i][j] = RL(0.0);
                for (k = 0; k < 3; k++)
                    rel[i][j] += tcp[4 * k + i] * T[4 * k + j];
            }
        }
        trace = rel[0][0] + rel[1][1] + rel[2][2];
        sx = rel[2][1] - rel[1][2];
        sy = rel[0][2] - rel[2][0];
        sz = rel[1][0] - rel[0][1];
        return R_ATAN2(R_SQRT(sx * sx + sy * sy + sz * sz) / RL(2.0),
                       R_FMIN(R_FMAX((trace - RL(1.0)) / RL(2.0), RL(-1.0)), RL(1.0)))
               <= ACCURACY_RAD;
    }
#endif
}

static int chosen_status(const real q[DOF], real *condition)
{
    real axes[DOF][6], tcp[16];
    chain_frames(q, axes, tcp, 0);
    *condition = condition_of((const real (*)[6])axes, tcp);
    return near_singular(q, tcp, *condition) ? API(NEAR_SINGULAR) : API(OK);
}

int API(ik_nearest_detailed)(const real T[16], const real q_current[DOF],
                             real q_out[DOF], int *label, real *condition)
{
    int j, status;
    real cond;
    if (label)
        *label = -1;
    if (condition)
        *condition = R_NAN;
    for (j = 0; j < DOF; j++)
        q_out[j] = R_NAN;
    {   /* the solve's buffers end with this block: the status below reuses their stack */
        /* The listing's first pass, one row per distinct configuration: its equivalent
         * nearest q_current joint by joint, which the weighted distance (a sum over joints)
         * also ranks first of the configuration's; so model.ik's choice over every
         * equivalent is among these rows, in the listing's order. */
        real ref[DOF], ref_q[DOF], theta[MAX_RAW][MAX_J], row[MAX_J];
        int raw_labels[MAX_RAW], kept[MAX_RAW];
        int m, s, found = 0, best = -1, inside;
        real best_distance = RL(0.0);
        if (!all_finite(T, 16) || !all_finite(q_current, DOF))
            return API(INVALID);
        for (j = 0; j < DOF; j++) {
            ref[j] = q_current[j] + RANGES[j];
            ref_q[j] = ref[j] - RANGES[j]; /* as expand_pose takes it */
        }
        m = solve_checked(G, T, ref, -1, RANGES, 0, theta, raw_labels);
        for (s = 0; s < m; s++) {
            real sum = RL(0.0), distance;
            if (!nearest_row((const real (*)[MAX_J])theta, raw_labels, s, kept, DOF, RANGES, 0,
                             ref_q, row, &inside) || !reaches(row, T))
                continue;
            found++;
            if (!inside)
                continue;
            for (j = 0; j < DOF; j++) { /* RobotModel.joint_distance, in seconds */
                real delta = (row[j] - q_current[j]) / MAX_SPEED[j];
                sum += delta * delta;
            }
            distance = R_SQRT(sum);
            if (best < 0 || distance < best_distance) {
                best = s;
                best_distance = distance;
                for (j = 0; j < DOF; j++)
                    q_out[j] = row[j];
            }
        }
        if (found == 0)
            return API(UNREACHABLE);
        if (best < 0)
            return API(JOINT_LIMITS);
        if (label)
            *label = raw_labels[best];
    }
    status = chosen_status(q_out, &cond);
    if (condition)
        *condition = cond;
    return status;
}

int API(ik_nearest)(const real T[16], const real q_current[DOF], real q_out[DOF])
{
    return API(ik_nearest_detailed)(T, q_current, q_out, 0, 0);
}

/* Each status's name (IKStatus's value) and sentence, in the statuses' order (OK is 0). */
static const char *const STATUS_WORDS[5][2] = {
    {"ok", "reachable within the joint ranges"},
    {"near_singular", "reachable, near a singularity"},
    {"unreachable", "unreachable: out of reach"},
    {"joint_limits", "outside the joint ranges: each solution leaves one"},
    {"invalid", "invalid: NaN or infinite values given"},
};

NOINLINE static const char *status_words(int status, int which)
{
    if (status < API(OK) || status > API(INVALID))
        return "";
    return STATUS_WORDS[status - API(OK)][which];
}

const char *API(status_name)(int status)
{
    return status_words(status, 0);
}

const char *API(status_text)(int status)
{
    return status_words(status, 1);
}

const char *API(configuration_name)(int label)
{
    if (label < 0 || label >= (int)(sizeof CONFIGURATIONS / sizeof CONFIGURATIONS[0]))
        return "";
    return CONFIGURATIONS[label];
}
