"""Slow-down report benchmark: what finding the slow-downs adds to the pre-check.

* 10,000 MoveL with 5 mm zones round a 30 mm square near the ER50's home at 100 mm/s (no
  slow-down, no slow zone): the whole pre-check, and the time spent in
  :func:`programs.slowdowns.find_slow_downs`.
* 200 MoveL back and forth past the wrist singularity at 100 mm/s (fine points, one
  slow-down each): the same two times, and the slow-downs found.

Run: ``.venv/bin/python bench/slow_down_bench.py [--moves N] [--passes N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import programs.plan as planning  # noqa: E402
from programs.cell import parse_cell  # noqa: E402
from programs.resolve import resolve  # noqa: E402
from programs.syntax import parse_program  # noqa: E402
from robot_model import load_robot  # noqa: E402
from units import pose_to_operator  # noqa: E402

SINGULAR_Q_DEG = [0, -30, 170, 0, 0, 0]  # the ER50's wrist singular (q5 = 0)


def pose_text(xyz, rpy) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in (*xyz, *rpy)) + "]"


def square(model, count: int) -> str:
    """Round a 30 mm square near home: 90 degree corners that keep 99 % of 100 mm/s."""
    xyz, rpy = pose_to_operator(model.fk(model.home))
    corners = [[30, 0, 0], [30, 30, 0], [0, 30, 0], [0, 0, 0]]
    lines = ["speed 100", "zone 5"]
    lines += [f"movel p={pose_text(xyz + corners[i % 4], rpy)}" for i in range(count)]
    return "\n".join(lines) + "\n"


def singular_passes(model, count: int) -> str:
    xyz, rpy = pose_to_operator(model.fk(np.radians(SINGULAR_Q_DEG)))
    ends = [xyz + [0, -150, 10], xyz + [0, 150, 10]]
    lines = ["speed 100", f"movej p={pose_text(ends[0], rpy)} speed=50%"]
    lines += [f"movel p={pose_text(ends[(i + 1) % 2], rpy)}" for i in range(count)]
    return "\n".join(lines) + "\n"


def timed(model, text):
    """(plan, seconds planning, seconds in find_slow_downs)."""
    spent = [0.0]
    original = planning.find_slow_downs

    def counted(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - start

    program = resolve(parse_program(text, "bench.weld"), "bench.weld", model,
                      parse_cell({}, "cell"))
    planning.find_slow_downs = counted
    try:
        start = time.perf_counter()
        plan = planning.plan_program(model, program, model.home)
        total = time.perf_counter() - start
    finally:
        planning.find_slow_downs = original
    if not plan.ok:
        raise SystemExit(f"the bench program does not plan: {plan.message}")
    return plan, total, spent[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=10_000)
    parser.add_argument("--passes", type=int, default=200)
    args = parser.parse_args()
    model = load_robot("er50")
    timed(model, singular_passes(model, 2))  # warm-up: compiled kernels, caches
    print("| program | samples | slow-downs | pre-check [s] | finding slow-downs [s] | share |")
    print("|---|---|---|---|---|---|")
    for name, text in ((f"{args.moves} MoveL, 5 mm zones", square(model, args.moves)),
                       (f"{args.passes} singular passes", singular_passes(model, args.passes))):
        plan, total, spent = timed(model, text)
        samples = sum(len(m.trajectory) for m in plan.motions)
        print(f"| {name} | {samples} | {len(plan.slow_downs)} | {total:.2f} | {spent:.3f} | "
              f"{spent / total * 100:.1f} % |")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
