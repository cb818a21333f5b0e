"""Compiled multi-seed Levenberg-Marquardt IK on an MDH chain, joint limits kept throughout.

One numba loop runs the seeds in order and stops at the first one that
reaches the target within tolerance: a Python loop over seeds (and the
toolbox's per-call overhead) cost tens of milliseconds on a 7-joint arm. The
step is Sugihara's LM (T. Sugihara, "Solvability-unconcerned inverse
kinematics by the Levenberg-Marquardt method", IEEE T-RO 2011): damping
E + lambda_min with E the half squared error, so it is a damped step far from
the target and a Gauss-Newton step (quadratic convergence) near it. Each step
is clipped into the joint ranges, so the search never leaves them; a seed
whose error stops falling is dropped for the next. The work is bounded by a
total iteration budget, so a call ends in bounded time, and the result depends
only on its inputs (the seeds are drawn by the caller from a fixed seed).

Chains are ``pre . L_1(q_1) ... L_n(q_n) . post`` with
``L_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i + offset_i) Tz(d_i)`` (:mod:`kinematics.chain`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kinematics import kernel_cache  # noqa: F401  (before any @njit: the cache directory)

# Seeds whose error has not fallen by this factor over STALL_STEPS steps are dropped.
STALL_FACTOR = 0.999
STALL_STEPS = 12
LAMBDA_MIN = 1e-12  # keeps the normal matrix invertible at a singular configuration

STATUS_FOUND = 0
STATUS_NOT_FOUND = 1  # every seed tried, none converged
STATUS_BUDGET = 2  # the iteration budget ran out first


@numba.njit(cache=True, error_model="numpy")
def chain_fk(ca, sa, a, d, offset, pre, post, q, frames, tcp):
    """Fill frames (n, 4, 4) with each joint's frame (world) and tcp (4, 4)."""
    n = q.shape[0]
    for i in range(n):
        t = q[i] + offset[i]
        ct, st = math.cos(t), math.sin(t)
        # frame_i = frame_{i-1} Rx(alpha) Tx(a) Rz(t) Tz(d), written out: with
        # Rx Tx Rz = [[ct, -st, 0, a], [ca st, ca ct, -sa, 0], [sa st, sa ct, ca, 0]]
        # and Tz(d) adding d times the third column to the fourth.
        m00, m01, m02, m03 = ct, -st, 0.0, a[i]
        m10, m11, m12 = ca[i] * st, ca[i] * ct, -sa[i]
        m20, m21, m22 = sa[i] * st, sa[i] * ct, ca[i]
        m03 += m02 * d[i]
        m13 = m12 * d[i]
        m23 = m22 * d[i]
        for r in range(3):
            if i == 0:
                p0, p1, p2, p3 = pre[r, 0], pre[r, 1], pre[r, 2], pre[r, 3]
            else:
                p0, p1, p2, p3 = (frames[i - 1, r, 0], frames[i - 1, r, 1],
                                  frames[i - 1, r, 2], frames[i - 1, r, 3])
            frames[i, r, 0] = p0 * m00 + p1 * m10 + p2 * m20
            frames[i, r, 1] = p0 * m01 + p1 * m11 + p2 * m21
            frames[i, r, 2] = p0 * m02 + p1 * m12 + p2 * m22
            frames[i, r, 3] = p0 * m03 + p1 * m13 + p2 * m23 + p3
        frames[i, 3, 0], frames[i, 3, 1], frames[i, 3, 2], frames[i, 3, 3] = 0.0, 0.0, 0.0, 1.0
    last = frames[n - 1]
    for r in range(4):
        for c in range(4):
            tcp[r, c] = (last[r, 0] * post[0, c] + last[r, 1] * post[1, c]
                         + last[r, 2] * post[2, c] + last[r, 3] * post[3, c])


@numba.njit(cache=True, error_model="numpy")
def pose_error(target, tcp, rows, error):
    """error[:rows] = (position [m], rotation vector [rad]) from tcp to target; returns its norm."""
    for i in range(3):
        error[i] = target[i, 3] - tcp[i, 3]
    if rows == 6:
        rot = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                rot[r, c] = (target[r, 0] * tcp[c, 0] + target[r, 1] * tcp[c, 1]
                             + target[r, 2] * tcp[c, 2])
        vx, vy, vz = rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]
        sin2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin(angle)
        cos = 0.5 * (rot[0, 0] + rot[1, 1] + rot[2, 2] - 1.0)
        angle = math.atan2(0.5 * sin2, cos)
        if sin2 < 1e-6 and cos < 0.0:
            # near a half turn the skew part vanishes: the axis is the column of R + I
            # with the largest norm
            best, best_norm = 0, -1.0
            for c in range(3):
                norm = ((rot[0, c] + (c == 0)) ** 2 + (rot[1, c] + (c == 1)) ** 2
                        + (rot[2, c] + (c == 2)) ** 2)
                if norm > best_norm:
                    best, best_norm = c, norm
            scale = angle / math.sqrt(best_norm)
            vx = (rot[0, best] + (best == 0)) * scale
            vy = (rot[1, best] + (best == 1)) * scale
            vz = (rot[2, best] + (best == 2)) * scale
        else:
            scale = 0.5 if sin2 < 1e-12 else angle / sin2
            vx, vy, vz = vx * scale, vy * scale, vz * scale
        error[3], error[4], error[5] = vx, vy, vz
    total = 0.0
    for i in range(rows):
        total += error[i] * error[i]
    return math.sqrt(total)


@numba.njit(cache=True, error_model="numpy")
def jacobian(frames, tcp, rows, out):
    """Geometric Jacobian (world frame) of the TCP: rows vx vy vz [wx wy wz]."""
    for i in range(frames.shape[0]):
        zx, zy, zz = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        px, py, pz = (tcp[0, 3] - frames[i, 0, 3], tcp[1, 3] - frames[i, 1, 3],
                      tcp[2, 3] - frames[i, 2, 3])
        out[0, i] = zy * pz - zz * py
        out[1, i] = zz * px - zx * pz
        out[2, i] = zx * py - zy * px
        if rows == 6:
            out[3, i], out[4, i], out[5, i] = zx, zy, zz


@numba.njit(cache=True, error_model="numpy")
def solve_seeds(geometry, target, seeds, lower, upper, rows, tolerance, seed_iterations,
                budget):
    """LM from each seed in turn until one reaches ``target`` within ``tolerance``.

    geometry: (cos alpha, sin alpha, a, d, offset, pre, post); target (4, 4)
    world; seeds (S, n) [rad] inside [lower, upper]; rows 6 for a pose, 3 for a
    position; tolerance on the error norm (m and rad together);
    seed_iterations per seed, budget in all. Returns (q, status, seeds tried,
    iterations, error norm).
    """
    ca, sa, a, d, offset, pre, post = geometry
    n = seeds.shape[1]
    frames = np.empty((n, 4, 4))
    tcp = np.empty((4, 4))
    error = np.empty(6)
    jac = np.empty((rows, n))
    trial_error = np.empty(6)
    q = np.empty(n)
    trial = np.empty(n)
    best_q = seeds[0].copy()
    best_norm = np.inf
    used = 0
    for s in range(seeds.shape[0]):
        if used >= budget:
            return best_q, STATUS_BUDGET, s, used, best_norm
        q[:] = seeds[s]
        chain_fk(ca, sa, a, d, offset, pre, post, q, frames, tcp)
        norm = pose_error(target, tcp, rows, error)
        reference = norm
        for k in range(seed_iterations):
            if norm <= tolerance:
                break
            if used >= budget:
                break
            used += 1
            jacobian(frames, tcp, rows, jac)
            gradient = jac.T @ error[:rows]
            normal = jac.T @ jac
            damping = 0.5 * norm * norm + LAMBDA_MIN
            for i in range(n):
                normal[i, i] += damping
            step = np.linalg.solve(normal, gradient)
            for i in range(n):
                trial[i] = min(max(q[i] + step[i], lower[i]), upper[i])
            chain_fk(ca, sa, a, d, offset, pre, post, trial, frames, tcp)
            trial_norm = pose_error(target, tcp, rows, trial_error)
            if trial_norm < norm:
                q[:] = trial
                norm = trial_norm
                error[:] = trial_error
            else:
                # The clipped step made things worse (a limit in the way): a plain
                # gradient step, clipped, that cannot overshoot as far.
                for i in range(n):
                    trial[i] = min(max(q[i] + gradient[i] / (damping + 1.0), lower[i]),
                                   upper[i])
                chain_fk(ca, sa, a, d, offset, pre, post, trial, frames, tcp)
                trial_norm = pose_error(target, tcp, rows, trial_error)
                if trial_norm < norm:
                    q[:] = trial
                    norm = trial_norm
                    error[:] = trial_error
            chain_fk(ca, sa, a, d, offset, pre, post, q, frames, tcp)
            if (k + 1) % STALL_STEPS == 0:
                if norm > STALL_FACTOR * reference:
                    break  # stuck: a local minimum or against a limit
                reference = norm
        if norm < best_norm:
            best_norm = norm
            best_q[:] = q
        if norm <= tolerance:
            return best_q, STATUS_FOUND, s + 1, used, best_norm
    return best_q, STATUS_NOT_FOUND, seeds.shape[0], used, best_norm


@numba.njit(cache=True, error_model="numpy")
def polish_all(geometry, targets, q, labels, lower, upper, rows, tolerance, iterations):
    """Refine every present solution q[p, s] (labels >= 0) of targets[p] in place; a solution
    that does not reach ``tolerance`` within ``iterations`` LM steps is dropped (label -1)."""
    seed = np.empty((1, q.shape[2]))
    for p in range(q.shape[0]):
        for s in range(q.shape[1]):
            if labels[p, s] < 0:
                continue
            for j in range(q.shape[2]):
                seed[0, j] = min(max(q[p, s, j], lower[j]), upper[j])
            refined, status, _, _, _ = solve_seeds(geometry, targets[p], seed, lower, upper,
                                                   rows, tolerance, iterations, iterations)
            if status == STATUS_FOUND:
                q[p, s, :] = refined
            else:
                labels[p, s] = -1


@numba.njit(cache=True, error_model="numpy")
def solve_each(geometry, targets, seed, lower, upper, rows, tolerance, iterations):
    """LM from one seed (n,) for each of targets (N, 4, 4): q (N, n), NaN where it did not
    converge within ``iterations`` steps (a local search: the solution nearest the seed)."""
    n = seed.shape[0]
    out = np.full((targets.shape[0], n), np.nan)
    seeds = np.empty((1, n))
    for j in range(n):
        seeds[0, j] = min(max(seed[j], lower[j]), upper[j])
    for p in range(targets.shape[0]):
        q, status, _, _, _ = solve_seeds(geometry, targets[p], seeds, lower, upper, rows,
                                         tolerance, iterations, iterations)
        if status == STATUS_FOUND:
            out[p, :] = q
    return out


@numba.njit(cache=True, error_model="numpy")
def solve_sequence(geometry, targets, start, lower, upper, rows, tolerance, iterations):
    """LM along a sequence of targets, each from the previous solution (the first from
    ``start``): a path's joints that change as little as the step allows. Returns q (N, n),
    filled up to the first target that does not converge, and that index (N: all did)."""
    n = start.shape[0]
    out = np.full((targets.shape[0], n), np.nan)
    seed = np.empty((1, n))
    for j in range(n):
        seed[0, j] = min(max(start[j], lower[j]), upper[j])
    for p in range(targets.shape[0]):
        q, status, _, _, _ = solve_seeds(geometry, targets[p], seed, lower, upper, rows,
                                         tolerance, iterations, iterations)
        if status != STATUS_FOUND:
            return out, p
        out[p, :] = q
        seed[0, :] = q
    return out, targets.shape[0]
