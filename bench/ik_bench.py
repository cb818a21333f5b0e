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


if __name__ == "__main__":
    main()
