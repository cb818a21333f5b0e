"""Weld language benchmark: a program unrolled to 10,000 instructions, planned.

* A ``for`` loop of 2,500 passes round a 20 mm square (4 MoveL each, 10 mm zones, so every
  corner blends) over the table: the front end (parse and unroll), resolve and the
  pre-check timed apart, and the pre-check profiled by module (where the time goes).
* The three-layer fillet by ``offs`` in a ``for`` loop against the same program written
  out by hand: the cycle times (equal, as the tests check sample by sample).

Run: ``.venv/bin/python bench/language_bench.py [--passes 2500] [--profile]``.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from programs.cell import load_cell  # noqa: E402
from programs.plan import plan_program  # noqa: E402
from programs.resolve import resolve  # noqa: E402
from programs.syntax import parse_program  # noqa: E402
from robot_model import load_robot  # noqa: E402


def looped_program(passes: int) -> str:
    return f"""robot er50
tool torch
wobj table
speed 250
zone 10
movej p=[50, 100, 150, 180, 0, 180]
target C = [50, 100, 150, 180, 0, 180]
for i from 1 to {passes}
  movel p=offs(C, 20, 0, 0)
  movel p=offs(C, 20, 20, 0)
  movel p=offs(C, 0, 20, 0)
  movel p=C
endfor
"""


LAYERS = """tool torch
wobj table
speed 200
zone 5
movej p=[100, 100, 100, 180, 0, 180]
target START = [100, 100, 5, 180, 0, 180]
for layer from 0 to 2
  movel p=offs(START, 0, 0, layer * 3) speed=50
  arc on
  movel p=offs(START, 0, 80, layer * 3) speed=10
  arc off
  movel p=offs(START, 0, 80, 40) speed=100 zone=fine
endfor
"""


def by_hand() -> str:
    text = "tool torch\nwobj table\nspeed 200\nzone 5\nmovej p=[100, 100, 100, 180, 0, 180]\n"
    for z in (5, 8, 11):
        text += (f"movel p=[100, 100, {z}, 180, 0, 180] speed=50\narc on\n"
                 f"movel p=[100, 180, {z}, 180, 0, 180] speed=10\narc off\n"
                 "movel p=[100, 180, 45, 180, 0, 180] speed=100 zone=fine\n")
    return text


def by_module(profile: cProfile.Profile, top: int = 8) -> list[tuple[str, float]]:
    """Own time [s] per source file, largest first."""
    stats = pstats.Stats(profile)
    own: dict[str, float] = defaultdict(float)
    for (filename, _, _), (_, _, tottime, _, _) in stats.stats.items():
        if "site-packages/" in filename:  # a library: by its package
            name = filename.split("site-packages/", 1)[1].split("/", 1)[0]
        else:
            try:
                name = str(Path(filename).relative_to(ROOT))
            except ValueError:
                name = "Python itself and compiled code"
        own[name] += tottime
    return sorted(own.items(), key=lambda item: -item[1])[:top]


def by_function(profile: cProfile.Profile, top: int = 10) -> list[tuple[str, float]]:
    """Cumulative time [s] of the project's own functions (motion/, programs/, ...)."""
    stats = pstats.Stats(profile)
    rows = []
    for (filename, _, function), (_, _, _, cumtime, _) in stats.stats.items():
        if "site-packages" in filename or not filename.startswith(str(ROOT)):
            continue
        rows.append((f"{Path(filename).relative_to(ROOT)}:{function}", cumtime))
    return sorted(rows, key=lambda row: -row[1])[1:top + 1]  # [0] is plan_program itself


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=2500)
    parser.add_argument("--profile", action="store_true",
                        help="also profile the pre-check by file and function (slows it)")
    args = parser.parse_args()
    model = load_robot("er50")
    cell = load_cell()
    plans = []
    for text in (LAYERS, by_hand()):  # also the warm-up: compiled kernels, caches
        program = resolve(parse_program(text, "bench.weld"), "bench.weld", model, cell)
        plans.append(plan_program(model, program, model.home))
    print("| three layers by offs in a for | cycle time [s] |")
    print("|---|---|")
    print(f"| the loop | {plans[0].cycle_time_s:.3f} |")
    print(f"| written out by hand | {plans[1].cycle_time_s:.3f} |\n")

    text = looped_program(args.passes)
    start = time.perf_counter()
    instructions = parse_program(text, "bench.weld")
    unrolled = time.perf_counter() - start
    start = time.perf_counter()
    program = resolve(instructions, "bench.weld", model, cell)
    resolved = time.perf_counter() - start
    start = time.perf_counter()
    plan = plan_program(model, program, model.home)
    planned = time.perf_counter() - start
    if not plan.ok:
        raise SystemExit(f"the bench program does not plan: {plan.message}")
    print(f"| {len(instructions):,} instructions unrolled ({args.passes:,} passes) | [s] |")
    print("|---|---|")
    print(f"| parse and unroll | {unrolled:.3f} |")
    print(f"| resolve | {resolved:.3f} |")
    print(f"| pre-check (plan_program) | {planned:.1f} (the issue's goal <= 2 s) |")
    print(f"| cycle time of the program | {plan.cycle_time_s:.1f} |\n")
    if not args.profile:
        return
    profile = cProfile.Profile()
    profile.enable()
    plan_program(model, program, model.home)
    profile.disable()
    print("| where the pre-check's time goes (own time per file) | [s] |")
    print("|---|---|")
    for name, seconds in by_module(profile):
        print(f"| {name} | {seconds:.1f} |")
    print("\n| the project's functions by cumulative time | [s] |")
    print("|---|---|")
    for name, seconds in by_function(profile):
        print(f"| {name} | {seconds:.1f} |")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
