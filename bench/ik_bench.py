"""IK benchmark on the ER50: the project's closed form against the toolbox's solvers.

All solvers get the same seeded targets (FK of configurations drawn uniformly
inside the joint limits) in one run, so the ratios hold on a loaded machine
even when absolute times drift. Run: ``.venv/bin/python bench/ik_bench.py``.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot_model import load_robot  # noqa: E402


def within(model, q):
    return bool(np.all(q >= model.limits[:, 0] - 1e-9) and np.all(q <= model.limits[:, 1] + 1e-9))


def fk_error(model, q, target):
    err_p, err_r = model.pose_errors(np.atleast_2d(q), target)
    return float(err_p.max()), float(err_r.max())


def time_each(function, items):
    times = []
    results = []
    for item in items:
        start = time.perf_counter()
        results.append(function(item))
        times.append(time.perf_counter() - start)
    return np.array(times) * 1e6, results


def row(name, success, err_p, err_r, times_us, solutions_per_call):
    return (name, f"{100 * success:.1f} %", f"{err_p:.1e}", f"{err_r:.1e}",
            f"{np.median(times_us):.1f}", f"{np.percentile(times_us, 95):.1f}", solutions_per_call)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=10000)
    parser.add_argument("--python-targets", type=int, default=100, help="for the slow ikine_LM")
    parser.add_argument("--panda-targets", type=int, default=2000,
                        help="for the 7-joint section (0 skips it)")
    args = parser.parse_args()

    model = load_robot("er50")
    rng = np.random.default_rng(2026)
    q_batch = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(args.batch, model.n))
    poses = model.fk(q_batch)
    targets = poses[: args.targets]
    mid = model.limits.mean(axis=1)
    model.ik_all(targets[0])  # compile / load the kernels before timing: one pose,
    model.ik_all(poses)  # and a batch (the parallel kernel)

    rows = []
    # The project's closed form, one call per target, all branches.
    times, results = time_each(model.ik_all, targets)
    ok = [len(r) > 0 and all(within(model, q) for q in r) for r in results]
    errors = [fk_error(model, r, t) for r, t in zip(results, targets) if len(r)]
    single_median = np.median(times)
    rows.append(row("closed form, single call", np.mean(ok), max(e[0] for e in errors),
                    max(e[1] for e in errors), times, f"{np.mean([len(r) for r in results]):.1f}"))

    # The same, one batch of all targets.
    batch_times = []
    for _ in range(5):
        start = time.perf_counter()
        batch = model.ik_all(poses)
        batch_times.append((time.perf_counter() - start) / len(poses) * 1e6)
    counts = np.sum(~np.isnan(batch[:, :, 0]), axis=1)
    flat = batch[~np.isnan(batch[:, :, 0])]
    owner = np.repeat(np.arange(len(poses)), counts)
    sample = rng.choice(len(flat), size=min(20000, len(flat)), replace=False)
    err = [fk_error(model, flat[i], poses[owner[i]]) for i in sample[:2000]]
    batch_per_pose = float(np.median(batch_times))
    rows.append(row(f"closed form, batch of {len(poses)}", np.mean(counts > 0),
                    max(e[0] for e in err), max(e[1] for e in err), np.array(batch_times),
                    f"{counts.mean():.1f}"))

    # The toolbox's C++ Levenberg-Marquardt, one solution per call: as called by default
    # (random start, the figure the goals refer to) and from mid-range (its faster case).
    ets = model.ets
    medians = {}
    for label, seed in (("default", None), ("q0 = mid-range", mid)):
        times_lm, results_lm = time_each(lambda t, s=seed: ets.ik_LM(t, q0=s), targets)
        ok_lm = [r.success and within(model, r.q) for r in results_lm]
        err_lm = [fk_error(model, r.q, t) for r, t in zip(results_lm, targets) if r.success]
        medians[label] = np.median(times_lm)
        rows.append(row(f"toolbox ets().ik_LM (C++), {label}", np.mean(ok_lm),
                        max(e[0] for e in err_lm), max(e[1] for e in err_lm), times_lm, "1"))

    # The toolbox's Python ikine_LM on a subset (it is slow).
    subset = targets[: args.python_targets]
    from spatialmath import SE3

    def ikine_lm(target):
        return model.robot.ikine_LM(SE3(target, check=False))

    times_py, results_py = time_each(ikine_lm, subset)
    ok_py = [r.success and within(model, r.q) for r in results_py]
    err_py = [fk_error(model, r.q, t) for r, t in zip(results_py, subset) if r.success]
    rows.append(row(f"toolbox ikine_LM (Python, {len(subset)})", np.mean(ok_py),
                    max(e[0] for e in err_py), max(e[1] for e in err_py), times_py, "1"))

    header = ("solver", "success in limits", "max pos err [m]", "max rot err [rad]",
              "median [us]", "p95 [us]", "solutions/call")
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]
    line = "| " + " | ".join(h.ljust(w) for h, w in zip(header, widths)) + " |"
    print(f"machine: {platform.processor() or platform.machine()}, {platform.python_version()}, "
          f"{len(targets)} targets (batch {len(poses)}), seed 2026")
    print(line)
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print("| " + " | ".join(str(v).ljust(w) for v, w in zip(r, widths)) + " |")
    for label, median in medians.items():
        print(f"vs ik_LM {label}: single all-branch call {median / single_median:.1f}x faster "
              f"(goal 4x), batch per pose {median / batch_per_pose:.1f}x faster (goal 40x)")
    if args.panda_targets:
        print()
        redundant_section(args.panda_targets)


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
    main()
