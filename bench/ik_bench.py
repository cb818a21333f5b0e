"""IK benchmark: the project's closed forms against py-opw-kinematics, EAIK and the toolbox.

All solvers get the same seeded targets (FK of configurations drawn uniformly
inside the joint limits) in one run, so the ratios hold on a loaded machine
even when absolute times drift. Baselines (dev dependencies, never imported by
the controller): py-opw-kinematics 1.3.0 (Rust, the OPW closed form of
spherical-wrist arms), EAIK 1.2.2 (C++, subproblem decomposition), the
toolbox's C++ ``ik_LM``; a 7-joint section (the Panda) after.
Run: ``.venv/bin/python bench/ik_bench.py``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from kinematics import analytic, ik_kernels  # noqa: E402
from robot_model import load_robot  # noqa: E402
from tests.robot_files import ur5_joints, write_robot  # noqa: E402

# py-opw-kinematics' model of the ER50 (shared/NOTES.md) and its joint zero against ours [deg].
OPW_ER50 = dict(a1=0.22, a2=-0.16, b=0, c1=0.603, c2=0.9, c3=1.004, c4=0.2195)
OPW_OFFSET_DEG = np.array([0.0, 90.0, -90.0, 0.0, 0.0, 0.0])


def within(model, q):
    return bool(np.all(q >= model.limits[:, 0] - 1e-9) and np.all(q <= model.limits[:, 1] + 1e-9))


def fk_error(model, q, target):
    q = np.atleast_2d(q)
    if len(q) == 0:
        return 0.0, 0.0
    err_p, err_r = model.pose_errors(q, target)
    return float(err_p.max()), float(err_r.max())


def time_each(function, items, repeats=1):
    """Per-item times [us] (the best of ``repeats`` passes per item) and the results."""
    times = np.full(len(items), np.inf)
    results = [None] * len(items)
    for _ in range(repeats):
        for i, item in enumerate(items):
            start = time.perf_counter()
            results[i] = function(item)
            times[i] = min(times[i], time.perf_counter() - start)
    return times * 1e6, results


def row_of(name, success, errors, times_us, solutions):
    err_p = max((e[0] for e in errors), default=float("nan"))
    err_r = max((e[1] for e in errors), default=float("nan"))
    return (name, f"{100 * success:.1f} %", f"{err_p:.1e}", f"{err_r:.1e}",
            f"{np.median(times_us):.2f}", f"{np.percentile(times_us, 95):.2f}", solutions)


def row(name, success, err_p, err_r, times_us, solutions_per_call):
    return (name, f"{100 * success:.1f} %", f"{err_p:.1e}", f"{err_r:.1e}",
            f"{np.median(times_us):.1f}", f"{np.percentile(times_us, 95):.1f}",
            solutions_per_call)


def closed_form_rows(label, model, targets, rows):
    times, results = time_each(model.ik_all, targets, repeats=3)
    ok = [len(r) > 0 and all(within(model, q) for q in r) for r in results]
    errors = [fk_error(model, r, t) for r, t in zip(results, targets)]
    method = model.ik_method.value
    rows.append(row_of(f"{label} closed form ({method}), single call", np.mean(ok),
                    errors, times, f"{np.mean([len(r) for r in results]):.1f}"))
    return float(np.median(times))


def eaik_rows(label, robot, to_eaik, from_eaik, model, targets, rows):
    def solve(target):
        return robot.IK(to_eaik(target))

    times, results = time_each(solve, targets, repeats=3)
    # EAIK also returns least-squares candidates (is_LS) for branches that do not reach.
    found = [from_eaik(np.asarray(r.Q).reshape(-1, 6)[~np.asarray(r.is_LS, bool)])
             for r in results]
    errors = [fk_error(model, q, t) for q, t in zip(found, targets)]
    ok = [len(q) > 0 for q in found]
    rows.append(row_of(f"{label} EAIK IK (C++, exact branches, no limits)", np.mean(ok), errors,
                    times, f"{np.mean([len(q) for q in found]):.1f}"))
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=10000)
    parser.add_argument("--rounds", type=int, default=5,
                        help="batch rounds (serial then parallel, 5 calls each)")
    parser.add_argument("--batch-only", action="store_true",
                        help="only the ER50 batch rounds (a quick idle-moment measurement)")
    parser.add_argument("--panda-targets", type=int, default=2000,
                        help="for the 7-joint section (0 skips it)")
    args = parser.parse_args()

    import py_opw_kinematics
    from eaik.IK_DH import DhRobot
    from eaik.IK_HP import HPRobot

    er50 = load_robot("er50")
    rng = np.random.default_rng(2026)
    q_batch = rng.uniform(er50.limits[:, 0], er50.limits[:, 1], size=(args.batch, er50.n))
    poses = er50.fk(q_batch)
    targets = list(poses[: args.targets])
    er50.ik_all(targets[0])  # compile / load the kernels before timing: one pose,
    er50.ik_all(poses)  # and a batch (the parallel kernel)
    if args.batch_only:
        print_batch_rounds(batch_section(er50, poses, args.rounds)[1], len(poses))
        return
    rows = []

    single = closed_form_rows("ER50", er50, targets, rows)
    with ik_kernels.jit_kernels():  # the same call on the JIT kernel: what the build costs
        er50.ik_all(targets[0])
        jit_single = closed_form_rows("ER50 JIT kernel:", er50, targets, rows)

    # py-opw-kinematics: all branches, no joint limits, degrees in its own joint zero.
    opw = py_opw_kinematics.Robot(py_opw_kinematics.KinematicModel(**OPW_ER50))._robot
    times, results = time_each(lambda t: opw.inverse(t, None, None), targets, repeats=3)
    found = [np.deg2rad(np.asarray(r).reshape(-1, 6) - OPW_OFFSET_DEG) for r in results]
    rows.append(row_of("ER50 py-opw-kinematics inverse (Rust, all branches, no limits)",
                    np.mean([len(q) > 0 for q in found]),
                    [fk_error(er50, q, t) for q, t in zip(found, targets)], times,
                    f"{np.mean([len(q) for q in found]):.1f}"))
    opw_median = float(np.median(times))

    # EAIK on the ER50's axes (H, P at q = 0, our reading of the MDH table).
    H, P, R = analytic.classes.poe_of_lines(analytic.lines_of_mdh(er50._chain))
    er50_eaik = HPRobot(H, P)  # rows: one axis, one offset each
    m_inv = np.eye(4)
    m_inv[:3, :3] = R.T

    def er50_to_eaik(target):
        return target @ m_inv

    eaik_er50 = eaik_rows("ER50", er50_eaik, er50_to_eaik, lambda q: q,
                          er50, targets, rows)

    # The same, one batch of all targets: on one numba thread and on every one.
    batch_per_pose, batch_rounds = batch_section(er50, poses, args.rounds)
    batch = er50.ik_all(poses)
    counts = np.sum(~np.isnan(batch[:, :, 0]), axis=1)
    flat = batch[~np.isnan(batch[:, :, 0])]
    owner = np.repeat(np.arange(len(poses)), counts)
    sample = rng.choice(len(flat), size=min(2000, len(flat)), replace=False)
    errors = [fk_error(er50, flat[i], poses[owner[i]]) for i in sample]
    parallel_times = np.array([r[3] for r in batch_rounds])
    rows.append(row_of(f"ER50 closed form, batch of {len(poses)} (per pose, "
                       f"{numba.get_num_threads()} threads)", np.mean(counts > 0), errors,
                       parallel_times, f"{counts.mean():.1f}"))

    # UR5: the three-parallel class against EAIK on the same DH table.
    with tempfile.TemporaryDirectory() as directory:
        ur5 = load_robot(write_robot(Path(directory), "ur5", ur5_joints(), convention="dh",
                                     home_deg=[0, -90, 90, 0, 90, 0]))
    q_ur5 = rng.uniform(ur5.limits[:, 0], ur5.limits[:, 1], size=(args.targets, 6))
    ur5_targets = list(ur5.fk(q_ur5))
    ur5.ik_all(ur5_targets[0])
    ur5_single = closed_form_rows("UR5", ur5, ur5_targets, rows)
    joints = ur5_joints()
    ur5_eaik = DhRobot(np.deg2rad([j["alpha_deg"] for j in joints]),
                       np.array([j["a_m"] for j in joints]), np.array([j["d_m"] for j in joints]))
    eaik_ur5 = eaik_rows("UR5", ur5_eaik, lambda t: t, lambda q: q, ur5, ur5_targets, rows)

    # The toolbox's C++ Levenberg-Marquardt, one solution per call, as called by default.
    ets = er50.ets
    lm_targets = targets[: len(targets) // 4]
    times, results = time_each(lambda t: ets.ik_LM(t), lm_targets, repeats=1)
    rows.append(row_of("ER50 toolbox ets().ik_LM (C++), default", np.mean(
        [r.success and within(er50, r.q) for r in results]),
        [fk_error(er50, r.q, t) for r, t in zip(results, lm_targets) if r.success], times, "1"))
    lm_median = float(np.median(times))

    header = ("solver", "success", "max pos err [m]", "max rot err [rad]", "median [us]",
              "p95 [us]", "solutions/call")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}; "
          f"{len(targets)} targets, batch {len(poses)} on {numba.get_num_threads()} numba "
          f"threads ({numba.threading_layer()} layer), seed 2026")
    print_table(rows, header)
    print(f"ER50 single all-branch call / py-opw-kinematics inverse: {single / opw_median:.2f} "
          f"(goal <= 1); / EAIK: {single / eaik_er50:.2f}; toolbox ik_LM / ours: "
          f"{lm_median / single:.1f}x; the kernel built ahead of time / the JIT's: "
          f"{single / jit_single:.2f}"
          + ("" if ik_kernels.AHEAD_OF_TIME else " (no build loaded: run make setup)"))
    print_batch_rounds(batch_rounds, len(poses))
    print(f"ER50 batch: {batch_per_pose:.2f} us per pose, the best round's parallel median "
          "(goal <= 1 us)")
    print(f"UR5 single all-branch call / EAIK: {ur5_single / eaik_ur5:.2f} (goal <= 2)")
    if args.panda_targets:
        print()
        redundant_section(args.panda_targets)


def batch_section(model, poses, rounds):
    """Rounds of ``model.ik_all(poses)`` on one numba thread, then on all of them (5 calls
    each, per pose [us]): (load average, serial best, serial median, parallel median,
    parallel best, serial CPU time best) per round, and the best round's parallel median.
    The serial call's CPU time (this thread's, ``time.thread_time``) leaves out the time
    other processes held the core: on a shared machine it is the arithmetic's own cost."""
    threads = numba.get_num_threads()
    found = []
    for _ in range(rounds):
        medians = []
        cpu = np.inf
        for count in (1, threads):
            numba.set_num_threads(count)
            model.ik_all(poses)  # the threads started
            times = []
            for _ in range(5):
                start, start_cpu = time.perf_counter(), time.thread_time()
                model.ik_all(poses)
                times.append((time.perf_counter() - start) / len(poses) * 1e6)
                if count == 1:
                    cpu = min(cpu, (time.thread_time() - start_cpu) / len(poses) * 1e6)
            medians.append((min(times), float(np.median(times))))
        numba.set_num_threads(threads)
        found.append((os.getloadavg()[0], *medians[0], medians[1][1], medians[1][0], cpu))
    return min(r[3] for r in found), found


def print_batch_rounds(found, count):
    print(f"ER50 batch of {count} through model.ik_all, per pose [us], "
          f"{numba.get_num_threads()} threads for the parallel one:")
    print_table([(f"{i + 1}", f"{r[0]:.2f}", f"{r[5]:.2f}", f"{r[1]:.2f}", f"{r[2]:.2f}",
                  f"{r[4]:.2f}", f"{r[3]:.2f}", f"{r[2] / r[3]:.2f}")
                 for i, r in enumerate(found)],
                ("round", "load avg (1 min)", "serial CPU best", "serial best", "serial median",
                 "parallel best", "parallel median", "serial / parallel"))


def print_table(rows, header):
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]
    print("| " + " | ".join(h.ljust(w) for h, w in zip(header, widths)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print("| " + " | ".join(str(v).ljust(w) for v, w in zip(r, widths)) + " |")


# ---------------------------------------------------------------------------------------------
# 7-joint arms (ik-redundant's section): the Franka Panda, random reachable targets (FK of
# configurations drawn uniformly inside the limits). Success = a solution inside the limits
# whose FK is within 1e-9 m and 1e-9 rad of the target.
# ---------------------------------------------------------------------------------------------
def redundant_section(count: int) -> None:
    from kinematics.chain import MdhChain
    from kinematics.numeric import NumericSolver

    model = load_robot("panda")
    rng = np.random.default_rng(2027)
    q_true = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(count, model.n))
    targets = model.fk(q_true)
    home = model.home

    def error(q, target):
        """FK error (m, rad) of a solution inside the limits; None for none."""
        if q is None or not within(model, q):
            return None
        return fk_error(model, q, target)

    def measure(name, solve, solutions_per_call="1"):
        solve(targets[0])  # compile / load the kernels
        times, found = time_each(solve, targets)
        errors = [error(q, t) for q, t in zip(found, targets)]
        loose = [e for e in errors if e is not None and max(e) <= 1e-5]
        good = [e for e in loose if max(e) <= 1e-9]
        worst = (max(e[0] for e in good), max(e[1] for e in good)) if good else (np.nan, np.nan)
        line = row(name, len(good) / count, *worst, times, solutions_per_call)
        rows.append((line[0], line[1], f"{100 * len(loose) / count:.1f} %", *line[2:]))
        return float(np.median(times))

    rows = []
    medians = {}
    ik_all_counts = []

    def nearest_of_all(target):
        solutions = model.ik_all(target)
        ik_all_counts.append(len(solutions))
        if not len(solutions):
            return None
        return solutions[int(np.argmin(model.joint_distance(solutions, home)))]

    medians["ik"] = measure("redundancy sweep: ik (nearest, explained)",
                            lambda t: model.ik(t, q_current=home).q)
    medians["ik_all"] = measure("redundancy sweep: ik_all (every branch)", nearest_of_all)
    rows[-1] = (*rows[-1][:-1], f"{np.mean(ik_all_counts[1:]):.1f}")
    numeric = NumericSolver(MdhChain.from_spec(model.spec), model.limits[:, 0],
                            model.limits[:, 1], home, position_only=False)
    medians["numeric"] = measure("compiled multi-seed LM (no structure used)",
                                 lambda t: numeric.solve(t, home).q)
    ets = model.ets
    for label, tol in (("default tol", None), ("tol=1e-20", 1e-20)):
        def ik_lm(target, tol=tol):
            result = ets.ik_LM(target) if tol is None else ets.ik_LM(target, tol=tol)
            return result.q if result.success else None

        medians[label] = measure(f"toolbox ets().ik_LM (C++), {label}", ik_lm)
    tracik = _tracik(model)
    if tracik is None:
        print("pytracik is not installed (a dev dependency: make setup): no TRAC-IK rows")
    else:
        for eps in (1e-5, 1e-9):
            solver = tracik(eps)
            medians[f"trac-ik {eps:g}"] = measure(
                f"TRAC-IK (pytracik), eps {eps:g}, 5 ms", lambda t, s=solver: s(t, home))
    print(f"Panda (7 joints): {count} random reachable targets within limits, seed 2027; "
          "success = within limits and FK within 1e-9 (1e-5) m and rad; errors of the 1e-9 ones")
    print_table(rows, ("solver", "success at 1e-9", "at 1e-5", "max pos err [m]",
                       "max rot err [rad]", "median [us]", "p95 [us]", "solutions/call"))
    ours = medians["ik"]
    for label in ("numeric", "default tol", "tol=1e-20", "trac-ik 1e-05", "trac-ik 1e-09"):
        if label in medians:
            print(f"median of {label} / median of ik (redundancy sweep): "
                  f"{medians[label] / ours:.2f}")
    print(f"goal: >= 99.5 % at 1e-9, median <= 1000 us (ik: {ours:.0f} us)")


def _tracik(model):
    """A TRAC-IK solve function factory for the model's URDF, or None without pytracik."""
    try:
        import pytracik
    except ImportError:
        return None
    from scipy.spatial.transform import Rotation

    from kinematics.urdf_export import link_names, urdf_text

    names = link_names(model.spec)
    text = urdf_text(model.spec)

    def factory(eps):
        solver = pytracik.TRAC_IK(names[0], names[-1], text, 0.005, eps,
                                  pytracik.SolveType.Speed)

        def solve(target, seed):
            x, y, z, w = Rotation.from_matrix(target[:3, :3]).as_quat()
            result = pytracik.ik(solver, seed, *target[:3, 3], x, y, z, w)
            return result[1:] if result[0] >= 0 else None

        return solve

    return factory


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
