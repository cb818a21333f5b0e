"""Touch sensing on ``sim``: accuracy against the part's displacement (issue 23 item 2).

A 200 x 200 x 10 mm plate on the table (tests/touch_scenes.py), displaced and turned in the
simulation from where the program was taught; the program searches it (three searches, four
with a turn), shifts the table by them and welds the plate's edge joint. Per row:

* the searches' error: each search's offset (its ``search`` event: found - nominal along its
  direction) against the true one, from the scene's box by a ray-slab intersection (the
  wire's 0.6 mm radius taken into account on a turned face);
* the weld's error, by the model's FK of the joints the sim was sent on the weld's line,
  against the scene's true joint line: the largest distance across it, and the end's
  distance from the joint's true end;
* the run's wall time (the sim runs in real time).

Run: ``.venv/bin/python bench/touch_bench.py``; prints a Markdown table with the machine
and its load (docs/benchmarks.md keeps the last one).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from touch_scenes import CELL, joint_line, plate_scene, program, weld_line  # noqa: E402

from outputs import make_output  # noqa: E402
from outputs.pybullet.torch import WIRE_RADIUS_M  # noqa: E402
from programs.plan import plan_program, with_collision_check  # noqa: E402
from programs.resolve import Move, resolve  # noqa: E402
from programs.resume import rest_of_program  # noqa: E402
from programs.runner import run_program  # noqa: E402
from programs.syntax import parse_program  # noqa: E402
from programs.touch import NominalTouch, SimTouch, search_tool  # noqa: E402
from robot_model import load_robot  # noqa: E402

ROWS = [((0, 0, 0), 0.0, 50), ((1, -1, 0.5), 0.0, 50), ((3, -4, 2), 0.0, 50),
        ((3, -4, 2), 0.0, 20), ((-6, 5, -3), 0.0, 50), ((3, -4, 2), 2.0, 50),
        ((-5, 3, 1), 3.0, 50)]


def ray_box(origin, direction, pose, half):
    """(distance along the ray to the box's surface, the face's normal) [m]."""
    local_o = pose[:3, :3].T @ (origin - pose[:3, 3])
    local_d = pose[:3, :3].T @ direction
    with np.errstate(divide="ignore"):
        t1, t2 = (-half - local_o) / local_d, (half - local_o) / local_d
    near = np.minimum(t1, t2)
    axis = int(np.argmax(near))
    normal = np.zeros(3)
    normal[axis] = -np.sign(local_d[axis])
    return float(near[axis]), pose[:3, :3] @ normal


def true_offset(start, direction, plate) -> float:
    """How much further along the search the wire touches the true part than the nominal
    one [m]: the capsule's side reaches a face turned by a from the search r / cos a early."""
    half = plate.size / 2
    nominal, _ = ray_box(start, direction, plate.pose, half)
    actual, normal = ray_box(start, direction, plate.true_pose, half)
    cosine = abs(float(normal @ direction))
    return (actual - nominal) - WIRE_RADIUS_M * (1 / cosine - 1)


def one_run(model, shift_mm, yaw_deg, speed):
    text = program(with_yaw=yaw_deg != 0.0).replace("speed=50\n", f"speed={speed}\n")
    scene = plate_scene(shift_mm, yaw_deg)
    prog = resolve(parse_program(text, "bench.weld"), "bench.weld", model, CELL)
    plan = plan_program(model, prog, model.home)
    output = make_output("sim", model, scene=scene, tool=search_tool(prog, CELL))
    checked = with_collision_check(model, plan, output.scene, output.urdf_path)
    if not checked.ok:
        raise SystemExit(f"the bench program does not pass the pre-check: {checked.message}")

    def replan(program_now, point, q, fine=False):
        rest = plan_program(model, rest_of_program(program_now, point, fine), q, 100.0, 1.0,
                            point.line)
        return with_collision_check(model, rest, output.scene, output.urdf_path)

    trace = []
    nominal = NominalTouch(model, output.scene, output.urdf_path)
    output.open(start_q=plan.start_q)
    started = time.monotonic()
    try:
        result = run_program(plan, model, output, program=prog, replan=replan,
                             on_sample=lambda line, q: trace.append((line, q.copy())),
                             touch=SimTouch(model, output, nominal))
    finally:
        output.close()
        nominal.close()
    wall = time.monotonic() - started
    if not result.ok:
        raise SystemExit(f"the bench program did not complete: {result.message}")
    searches = {s.search.name: s for s in prog.steps if isinstance(s, Move) and s.search}
    plate = scene.obstacles[0]
    errors = []
    for event in result.events:
        if event.kind == "search":
            move = searches[event.name]
            start = move.target[:3, 3] - move.search.distance_m * move.search.direction
            start = start - 0.1 * move.search.direction  # from well outside the part
            errors.append(abs(event.value / 1000 - true_offset(start, move.search.direction,
                                                               plate)))
    torch = CELL.tools["torch"]
    weld = np.array([(model.fk(q) @ torch)[:3, 3] for line, q in trace
                     if line == weld_line(text)])
    a, b = joint_line(scene)
    along = (b - a) / np.linalg.norm(b - a)
    offset = weld - a
    across = np.linalg.norm(offset - np.outer(offset @ along, along), axis=1).max()
    return (len(errors), max(errors) * 1000, across * 1000,
            float(np.linalg.norm(weld[-1] - b)) * 1000, wall)


def main() -> None:
    model = load_robot("er50")
    print("| displacement [mm] | turn about z [deg] | searches | search speed [mm/s] | "
          "search error, max [mm] | weld across the joint, max [mm] | weld end [mm] | "
          "run [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for shift, yaw, speed in ROWS:
        count, search, across, end, wall = one_run(model, shift, yaw, speed)
        shown = ", ".join(f"{v:g}" for v in shift)
        print(f"| ({shown}) | {yaw:g} | {count} | {speed} | {search:.4f} | {across:.4f} | "
              f"{end:.4f} | {wall:.1f} |", flush=True)


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
