"""Weld program benchmark: blend zones against fine stops, and planning time.

* The example fillet program (``config/programs/fillet.weld``, zones of 10 mm)
  against the same program with ``fine`` everywhere: cycle time, and how far
  the blended path passes from each programmed point (TCP through the
  toolbox's fkine and the tool).
* Planning a program of 200 linear moves with 10 mm zones (199 blended
  corners): the whole pre-check, and per blended corner.

Run: ``.venv/bin/python bench/program_bench.py``.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from programs.cell import load_cell  # noqa: E402
from programs.plan import plan_program  # noqa: E402
from programs.resolve import Move, resolve  # noqa: E402
from programs.syntax import parse_program  # noqa: E402
from robot_model import load_robot  # noqa: E402

FILLET = ROOT / "config" / "programs" / "fillet.weld"


def fine_everywhere(text: str) -> str:
    text = re.sub(r"zone=\d+(\.\d*)?", "zone=fine", text)
    return re.sub(r"^zone \S+", "zone fine", text, flags=re.MULTILINE)


def planned(model, text, cell):
    program = resolve(parse_program(text, "bench.weld"), "bench.weld", model, cell)
    start = time.perf_counter()
    plan = plan_program(model, program, model.home)
    elapsed = time.perf_counter() - start
    if not plan.ok:
        raise SystemExit(f"the bench program does not plan: {plan.message}")
    return program, plan, elapsed


def programmed_points(model, program) -> np.ndarray:
    """Every move's end point (and a MoveC's via) [m], world frame, the program's TCP."""
    points = []
    for step in program.steps:
        if not isinstance(step, Move):
            continue
        if step.target is not None:
            points.append(step.target[:3, 3])
        else:
            tcp = model.fk(step.joints) @ np.linalg.inv(step.flange_from_tcp)
            points.append(tcp[:3, 3])
        if step.via is not None:
            points.append(step.via)
    return np.array(points)


def path_distance_mm(model, program, plan) -> float:
    """The largest distance [mm] from a programmed point to the planned path."""
    from spatialmath import SE3

    trajectory, _ = plan.timeline(model)
    flange_from_tcp = next(s.flange_from_tcp for s in program.steps if isinstance(s, Move))
    tool = SE3(np.linalg.inv(flange_from_tcp), check=False)
    tcp = np.array([(model.robot.fkine(q) * tool).t for q in trajectory.q])
    points = programmed_points(model, program)
    distances = np.linalg.norm(tcp[None, :, :] - points[:, None, :], axis=2).min(axis=1)
    return float(distances.max() * 1000)


def long_program(count: int) -> str:
    """``count`` linear moves round a 150 mm square over the table, 10 mm zones."""
    corners = [(50, 100), (200, 100), (200, 250), (50, 250)]
    lines = ["robot er50", "tool torch", "wobj table", "speed 250", "zone 10",
             "movej p=[50, 100, 150, 180, 0, 180]"]
    for i in range(count):
        x, y = corners[(i + 1) % 4]
        lines.append(f"movel p=[{x}, {y}, {150 + 10 * ((i // 4) % 3)}, 180, 0, 180]")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    model = load_robot("er50")
    cell = load_cell()
    text = FILLET.read_text()
    planned(model, text, cell)  # warm-up: compiled kernels, caches
    blended_program, blended, _ = planned(model, text, cell)
    fine_program, fine, _ = planned(model, fine_everywhere(text), cell)
    saving = 1.0 - blended.cycle_time_s / fine.cycle_time_s
    print("| fillet program | cycle time [s] | farthest programmed point from the path [mm] |")
    print("|---|---|---|")
    print(f"| fine everywhere | {fine.cycle_time_s:.2f} | "
          f"{path_distance_mm(model, fine_program, fine):.3f} |")
    print(f"| zone 10 | {blended.cycle_time_s:.2f} | "
          f"{path_distance_mm(model, blended_program, blended):.3f} |")
    print(f"\nzone 10 is {saving * 100:.1f} % shorter (wanted >= 15 %)\n")
    source = long_program(args.moves)
    times = [planned(model, source, cell)[2] for _ in range(args.repeats)]
    corners = args.moves - 1
    best = float(np.median(times))
    print(f"| {args.moves} moves, {corners} blended corners | median of {args.repeats} |")
    print("|---|---|")
    print(f"| planning the program [s] | {best:.3f} (wanted <= 1 s) |")
    print(f"| per blended corner [ms] | {best / corners * 1000:.2f} (wanted <= 2 ms) |")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
