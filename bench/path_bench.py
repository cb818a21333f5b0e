"""Planning a 1 m weld seam sampled every 1 mm: this planner against the toolbox, in one run.

The seam runs along y at x = 1.4 m, z = 0.6 m on the ER50, torch down. The
planner's MoveL at 100 mm/s and 100 Hz puts one sample per millimetre on the
cruise (about 1025 samples with the ramps); the toolbox interpolates the same
number of poses with ``ctraj`` and solves each with ``ets().ik_LM``, seeded
with the previous solution (its fastest, continuous use) and unseeded.
Straightness: each sample's FK distance from the seam line; orientation: the
angle between FK and the seam's orientation. Times are medians; the row "batch
IK alone" is ``model.ik_all_detailed`` on the same number of poses, the floor
under the planner's time.

    .venv/bin/python bench/path_bench.py
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot_model import load_robot  # noqa: E402
from trajectory_planner import plan_movel, plan_path  # noqa: E402
from units import pose_from_operator  # noqa: E402

SPEED_M_S = 0.1
RATE_HZ = 100.0
REPEATS = 7


def median_time(function, repeats=REPEATS):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def errors_against_line(model, q, start, end):
    """Largest distance from the line [m] and orientation error [rad] of FK(q)."""
    reached = model.fk(q)
    direction = (end[:3, 3] - start[:3, 3]) / np.linalg.norm(end[:3, 3] - start[:3, 3])
    offset = reached[:, :3, 3] - start[:3, 3]
    distance = np.linalg.norm(offset - np.outer(offset @ direction, direction), axis=1)
    along = offset @ direction
    beyond = np.maximum(0.0, np.maximum(-along, along - np.linalg.norm(end[:3, 3] - start[:3, 3])))
    _, angle = model.pose_errors(q, start)
    return float(np.max(np.hypot(distance, beyond))), float(np.max(angle))


def main() -> int:
    import roboticstoolbox as rtb
    from spatialmath import SE3

    model = load_robot("er50")
    start = pose_from_operator([1400.0, -500.0, 600.0], [180.0, 0.0, 180.0])
    end = pose_from_operator([1400.0, 500.0, 600.0], [180.0, 0.0, 180.0])
    q_start = model.ik(start).q

    plan_movel(model, q_start, end, SPEED_M_S, RATE_HZ)  # compile and warm up
    t_movel, result = median_time(lambda: plan_movel(model, q_start, end, SPEED_M_S, RATE_HZ))
    assert result.ok, result.message
    samples = len(result.trajectory)
    t_path, path = median_time(lambda: plan_path(model, model.home, [start, end], SPEED_M_S,
                                                 RATE_HZ))
    assert path.ok, path.message

    def toolbox(seeded: bool):
        poses = rtb.ctraj(SE3(start, check=False), SE3(end, check=False), samples)
        q = q_start.copy()
        out = np.empty((samples, model.n))
        failed = 0
        for k in range(samples):
            solution = model.ets.ik_LM(poses[k].A, q0=q if seeded else None)
            failed += not solution.success
            out[k] = solution.q
            if seeded and solution.success:
                q = solution.q
        return out, failed

    line = np.repeat(start[None], samples, axis=0)
    line[:, :3, 3] = np.linspace(start[:3, 3], end[:3, 3], samples)
    label = int(model.ik_all_detailed(start, q_ref=q_start).labels[0])
    # The IK pass MoveL makes: in-limit solutions of the start's configuration only.
    t_ik, _ = median_time(lambda: model.ik_all_detailed(line, respect_limits=True,
                                                        q_ref=q_start, branch=label))
    t_seeded, (q_seeded, failed_seeded) = median_time(lambda: toolbox(True), 3)
    t_unseeded, (q_unseeded, failed_unseeded) = median_time(lambda: toolbox(False), 3)

    rows = [
        ("plan_movel (this planner)", t_movel, result.trajectory.q, 0),
        ("plan_path: branch choice + MoveJ + MoveL", t_path, None, 0),
        ("  of which its batch IK (one branch)", t_ik, None, 0),
        ("toolbox ctraj + ik_LM, seeded", t_seeded, q_seeded, failed_seeded),
        ("toolbox ctraj + ik_LM, unseeded", t_unseeded, q_unseeded, failed_unseeded),
    ]
    print(f"1 m seam, {samples} samples (1 mm apart at {SPEED_M_S * 1000:g} mm/s, "
          f"{RATE_HZ:g} Hz), ER50, median of {REPEATS} (toolbox: 3)")
    print(f"{'method':<42} {'time ms':>9} {'seeded / this':>14} {'unseeded / this':>16} "
          f"{'max line err mm':>16} {'max orient err deg':>19} {'IK failures':>12}")
    for name, seconds, q, failed in rows:
        if q is not None:
            line_err, angle_err = errors_against_line(model, q, start, end)
            errors = f"{line_err * 1000:16.1e} {math.degrees(angle_err):19.1e}"
        else:
            errors = f"{'':>16} {'':>19}"
        print(f"{name:<42} {seconds * 1000:9.2f} {t_seeded / seconds:13.1f}x "
              f"{t_unseeded / seconds:15.1f}x {errors} {failed:12d}")
    return 0


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
