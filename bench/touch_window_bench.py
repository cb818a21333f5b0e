"""Touch sensing where the window's sim streams: its cost per sample (issue 23 item 5).

The window's output runs in a child process (outputs/process_child.py); a search's stream
reads the wire's contact (``SimOutput.wire_contact()``, the contact and the joints
measured with it) after every sample there. Two figures:

* the reading's own cost, timed in-process over 3000 calls, the wire clear of the plate
  and touching it (a contact: the joints read too);
* the lateness of the samples a ProcessOutput delivers (each delivery against the plan's
  time, from the earliest offset), streams with and without sensing alternating, the plate
  out of reach so every sample is sensed.

Run: ``.venv/bin/python bench/touch_window_bench.py``; prints a Markdown table with the
machine and its load (docs/benchmarks.md keeps the last one).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

CALLS = 3000
STREAMS = 8  # alternating plain and sensing, 40 mm at 20 mm/s each


def reading_cost(model, torch, table, scene) -> list[tuple[str, float, float]]:
    from outputs.pybullet.sim_output import SimOutput
    from units import pose_from_operator

    out, rows = SimOutput(model, scene=scene, tool=torch), []
    for z_mm, what in ((60.0, "clear of the plate"), (9.0, "touching it")):
        pose = table @ pose_from_operator([200, 100, z_mm], [180, 0, 180])
        out.open(start_q=model.ik(pose @ np.linalg.inv(torch), model.home).q)
        times = []
        for _ in range(CALLS):
            started = time.perf_counter()
            out.wire_contact()
            times.append(time.perf_counter() - started)
        out.close()
        times = np.array(times) * 1e6
        rows.append((what, float(np.median(times)), float(np.percentile(times, 95))))
    return rows


def lateness(model, torch, table, scene) -> dict[bool, np.ndarray]:
    from outputs.process_output import ProcessOutput
    from trajectory_planner import plan_movel
    from units import pose_from_operator

    out = ProcessOutput("sim", model, scene=scene, tool=torch)
    top = table @ pose_from_operator([200, 100, 60], [180, 0, 180])
    low = top.copy()
    low[2, 3] -= 0.04
    out.open(start_q=model.ik(top @ np.linalg.inv(torch), model.home).q)
    late, target = {False: [], True: []}, low
    try:
        for k in range(STREAMS):
            senses = k % 2 == 1
            q = np.array(out.status().last_q)
            trajectory = plan_movel(model, q, target @ np.linalg.inv(torch), 0.02).trajectory
            (out.stream_sensing if senses else out.stream)(trajectory)
            offset = out.delivery_times - trajectory.times[:len(out.delivery_times)]
            late[senses].extend((offset - offset.min()) * 1000)
            target = top if target is low else low
    finally:
        out.close()
    return {k: np.array(v) for k, v in late.items()}


def main() -> None:
    from touch_scenes import CELL, TABLE, plate_scene

    from robot_model import load_robot

    model, torch = load_robot("er50"), CELL.tools["torch"]
    print("| wire_contact() | median [µs] | p95 [µs] |")
    print("|---|---|---|")
    for what, median, p95 in reading_cost(model, torch, TABLE, plate_scene()):
        print(f"| {what} | {median:.1f} | {p95:.1f} |", flush=True)
    print()
    print("| stream in the child (100 Hz) | samples | lateness p50 [ms] | p95 [ms] | max [ms] |")
    print("|---|---|---|---|---|")
    late = lateness(model, torch, TABLE, plate_scene((0, 0, -40)))  # never touched
    for senses, values in late.items():
        print(f"| {'sensing every sample' if senses else 'without sensing'} | {len(values)} | "
              f"{np.percentile(values, 50):.3f} | {np.percentile(values, 95):.3f} | "
              f"{values.max():.3f} |", flush=True)


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
