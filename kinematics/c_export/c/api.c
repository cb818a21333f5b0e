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

/* T with no NaN or infinite entry, in the build's type. */
static int read_target(const real T[16], real target[16])
{
    int i;
    for (i = 0; i < 16; i++) {
        if (!R_ISFINITE(T[i]))
            return 0;
        target[i] = T[i];
    }
    if (POSITION_ONLY) { /* a leg's target is a point: the kernels see it as a pose */
        for (i = 0; i < 12; i++) {
            if (i % 4 != 3)
                target[i] = i % 5 == 0 ? RL(1.0) : RL(0.0);
        }
        target[12] = target[13] = target[14] = RL(0.0);
        target[15] = RL(1.0);
    }
    return 1;
}

static void multiply(const real a[16], const real b[16], real out[16])
{
    int i, j;
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            out[4 * i + j] = a[4 * i] * b[j] + a[4 * i + 1] * b[4 + j] + a[4 * i + 2] * b[8 + j]
                             + a[4 * i + 3] * b[12 + j];
        }
    }
}

/* World frames of the joints (frames may be NULL) and the TCP: pre, then per link
 * Rx(alpha) Tx(a) Rz(theta) Tz(d), then post (kinematics/chain.py). */
static void chain_frames(const real *q, real frames[][16], real tcp[16])
{
    real current[16], next[16];
    int i, k;
    for (k = 0; k < 16; k++)
        current[k] = PRE[k];
    for (i = 0; i < DOF; i++) {
        real theta = q[i] + RANGES[i];
        real c = R_COS(theta), s = R_SIN(theta);
        real ca = MDH_CA[i], sa = MDH_SA[i];
        real link[16];
        link[0] = c;        link[1] = -s;       link[2] = RL(0.0); link[3] = MDH_A[i];
        link[4] = ca * s;   link[5] = ca * c;   link[6] = -sa;     link[7] = -sa * MDH_D[i];
        link[8] = sa * s;   link[9] = sa * c;   link[10] = ca;     link[11] = ca * MDH_D[i];
        link[12] = RL(0.0); link[13] = RL(0.0); link[14] = RL(0.0); link[15] = RL(1.0);
        multiply(current, link, next);
        for (k = 0; k < 16; k++)
            current[k] = next[k];
        if (frames) {
            for (k = 0; k < 16; k++)
                frames[i][k] = current[k];
        }
    }
    multiply(current, POST, tcp);
}

void API(fk)(const real q[DOF], real T[16])
{
    real theta[DOF], tcp[16];
    int i;
    for (i = 0; i < DOF; i++)
        theta[i] = q[i];
    chain_frames(theta, 0, tcp);
    for (i = 0; i < 16; i++)
        T[i] = tcp[i];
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
    real target[16], ref[DOF];
    int cut[2];
    int j, count;
    if (!read_target(T, target))
        return -1;
    for (j = 0; j < DOF; j++) {
        if (q_ref && !R_ISFINITE(q_ref[j]))
            return -1;
        ref[j] = (q_ref ? q_ref[j] : HOME[j]) + RANGES[j];
    }
    count = solve_pose(G, target, ref, -1, RANGES, respect_limits != 0,
                       q_out ? &q_out[0][0] : 0, labels, within, capped(max_solutions), cut);
    if (left_out) {
        left_out[0] = cut[0];
        left_out[1] = cut[1];
    }
    return count;
}

int API(ik)(const real T[16], real q_out[][DOF], int max_solutions)
{
    return API(ik_detailed)(T, 0, 1, q_out, 0, 0, max_solutions, 0);
}

int API(ik_left_out)(const real T[16], int max_solutions)
{
    int cut[2];
    if (API(ik_detailed)(T, 0, 1, 0, 0, 0, max_solutions, cut) < 0)
        return 0;
    return cut[0] + cut[1];
}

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

/* sigma_max / sigma_min of the task Jacobian (the world frame's geometric Jacobian; its
 * translation rows for a leg), from the eigenvalues of J^T J; infinite when singular. */
static real condition_of(const real *q, const real frames[][16], const real tcp[16])
{
    real jac[6][DOF], jtj[DOF][DOF];
    real largest, smallest;
    int rows = POSITION_ONLY ? 3 : 6;
    int i, k, l;
    for (i = 0; i < DOF; i++) {
        real zx = frames[i][2], zy = frames[i][6], zz = frames[i][10];
        real lx = tcp[3] - frames[i][3], ly = tcp[7] - frames[i][7], lz = tcp[11] - frames[i][11];
        jac[0][i] = zy * lz - zz * ly;
        jac[1][i] = zz * lx - zx * lz;
        jac[2][i] = zx * ly - zy * lx;
        jac[3][i] = zx;
        jac[4][i] = zy;
        jac[5][i] = zz;
    }
    (void)q;
    for (k = 0; k < DOF; k++) {
        for (l = 0; l < DOF; l++) {
            real sum = RL(0.0);
            for (i = 0; i < rows; i++)
                sum += jac[i][k] * jac[i][l];
            jtj[k][l] = sum;
        }
    }
    symmetric_eigenvalues(jtj, DOF);
    largest = smallest = jtj[0][0];
    for (k = 1; k < DOF; k++) {
        largest = R_FMAX(largest, jtj[k][k]);
        smallest = R_FMIN(smallest, jtj[k][k]);
    }
    if (!(smallest > RL(0.0)))
        return (real)INFINITY;
    return R_SQRT(largest / smallest);
}

real API(condition_number)(const real q[DOF])
{
    real theta[DOF], frames[DOF][16], tcp[16];
    int i;
    for (i = 0; i < DOF; i++)
        theta[i] = q[i];
    chain_frames(theta, frames, tcp);
    return condition_of(theta, (const real (*)[16])frames, tcp);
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
    { /* the wrist centre: d6 back along the flange's z axis */
        real flange_pose[16];
        multiply(tcp, POST_INV, flange_pose);
        for (i = 0; i < 3; i++)
            placed[i] = flange_pose[4 * i + 3] - WRIST_D * flange_pose[4 * i + 2];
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

int API(ik_nearest_detailed)(const real T[16], const real q_current[DOF],
                             real q_out[DOF], int *label, real *condition)
{
    /* One row per distinct configuration comes first in the listing: its equivalent nearest
     * q_current joint by joint, which the weighted distance (a sum over joints) also ranks
     * first; so the nearest over every equivalent is among MAX_RAW rows. */
    real q[MAX_RAW][DOF];
    int labels[MAX_RAW], within[MAX_RAW];
    int count, best = -1, i, j;
    real best_distance = RL(0.0);
    if (label)
        *label = -1;
    if (condition)
        *condition = R_NAN;
    for (j = 0; j < DOF; j++)
        q_out[j] = R_NAN;
    count = API(ik_detailed)(T, q_current, 0, q, labels, within, MAX_RAW, 0);
    if (count < 0)
        return API(INVALID);
    if (count == 0)
        return API(UNREACHABLE);
    for (i = 0; i < count; i++) {
        real sum = RL(0.0), distance;
        if (!within[i])
            continue;
        for (j = 0; j < DOF; j++) { /* RobotModel.joint_distance, in seconds */
            real delta = (q[i][j] - q_current[j]) / MAX_SPEED[j];
            sum += delta * delta;
        }
        distance = R_SQRT(sum);
        if (best < 0 || distance < best_distance) {
            best = i;
            best_distance = distance;
        }
    }
    if (best < 0)
        return API(JOINT_LIMITS);
    {
        real theta[DOF], frames[DOF][16], tcp[16], cond;
        for (j = 0; j < DOF; j++) {
            q_out[j] = q[best][j];
            theta[j] = q[best][j];
        }
        chain_frames(theta, frames, tcp);
        cond = condition_of(theta, (const real (*)[16])frames, tcp);
        if (label)
            *label = labels[best];
        if (condition)
            *condition = cond;
        return near_singular(theta, tcp, cond) ? API(NEAR_SINGULAR) : API(OK);
    }
}

int API(ik_nearest)(const real T[16], const real q_current[DOF], real q_out[DOF])
{
    return API(ik_nearest_detailed)(T, q_current, q_out, 0, 0);
}

const char *API(status_name)(int status)
{
    switch (status) {
    case API(OK): return "ok";
    case API(NEAR_SINGULAR): return "near_singular";
    case API(UNREACHABLE): return "unreachable";
    case API(JOINT_LIMITS): return "joint_limits";
    case API(INVALID): return "invalid";
    default: return "";
    }
}

const char *API(status_text)(int status)
{
    switch (status) {
    case API(OK): return "reachable: the nearest solution within the joint ranges";
    case API(NEAR_SINGULAR):
        return "reachable, near a singularity: Cartesian motion near it is slow or impossible";
    case API(UNREACHABLE): return "unreachable: no solution, the target is out of reach";
    case API(JOINT_LIMITS):
        return "outside the ranges: solutions exist, each puts a joint outside its range";
    case API(INVALID): return "invalid: the target or the joints hold NaN or infinite values";
    default: return "";
    }
}

const char *API(configuration_name)(int label)
{
    if (label < 0 || label >= (int)(sizeof CONFIGURATIONS / sizeof CONFIGURATIONS[0]))
        return "";
    return CONFIGURATIONS[label];
}
