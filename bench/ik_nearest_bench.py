"""The 7-joint nearest-to-current choice against a dense sweep: how many random targets get a
solution more than 1 % farther from the current joints than the nearest a 3,000-sample sweep
of the swept joint finds (far current joints: both drawn uniformly inside the limits).
Run: ``.venv/bin/python bench/ik_nearest_bench.py [--robot panda] [--targets 400] [--seeds 1 2 3]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from robot_model import load_robot  # noqa: E402
from tests.dense_sweep import dense_nearest, dense_sweep  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--targets", type=int, default=400)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args()
    model = load_robot(args.robot, toolbox=False)
    dense = dense_sweep(model)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    print(f"{args.robot}, {args.targets} targets per seed, load average "
          f"{os.getloadavg()[0]:.2f}")
    print("seed  farther than 1 %  worst ratio  ik median [us]")
    for seed in args.seeds:
        rng = np.random.default_rng(seed)
        ratios, times = [], []
        for _ in range(args.targets):
            q_current, q_goal = rng.uniform(lower, upper), rng.uniform(lower, upper)
            target = model.fk(q_goal)
            started = time.perf_counter()
            result = model.ik(target, q_current=q_current)
            times.append(time.perf_counter() - started)
            best = dense_nearest(dense, model, target, q_current)
            ratios.append(model.joint_distance(result.q, q_current) / best)
        ratios = np.array(ratios)
        print(f"{seed:<5} {int(np.sum(ratios > 1.01)):>16}  {ratios.max():11.3f}  "
              f"{np.median(times) * 1e6:14.0f}")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
