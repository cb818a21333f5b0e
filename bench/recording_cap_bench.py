"""Recording size cap: the finished file against its cap, for caps and chunk sizes.

A 4.75 s joint move of the ER50 fed 40 times over (11,000 samples with a
reading each, far more than the caps hold) to a Recorder, as an output feeds
it; the table gives each finished file's size against its cap.

    python bench/recording_cap_bench.py
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from recording.recorder import Recorder  # noqa: E402
from robot_model import load_robot  # noqa: E402
from trajectory_planner import plan_movej  # noqa: E402

CASES = ((4 * 2**20, 2048), (2**20, 1024), (256 * 1024, 4096), (64 * 2**20, 256 * 1024))
T0_NS = 1_765_000_000_000_000_000


def main() -> None:
    model = load_robot("er50")
    goal = model.home + 0.15 * (model.limits[:, 1] - model.home)
    plan = plan_movej(model, model.home, goal, speed_override=0.2).trajectory
    print("| cap [bytes] | chunk [bytes] | file [bytes] | file / cap | status | samples |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for limit, chunk in CASES:
            path = os.path.join(folder, f"cap{limit}-{chunk}.mcap")
            recorder = Recorder(path, model.spec, limit_bytes=limit, chunk_bytes=chunk)
            recorder.on_plan(plan)
            n = 0
            for _ in range(40):
                for k in range(len(plan)):
                    stamp = T0_NS + n * 10_000_000
                    recorder.on_command(k, plan.q[k], plan.qd[k], stamp_ns=stamp)
                    recorder.on_reported(plan.q[k], stamp_ns=stamp + 1)
                    n += 1
                time.sleep(0.01)
            result = recorder.close("completed", "done")
            size = os.path.getsize(path)
            print(f"| {limit:,} | {chunk:,} | {size:,} | {size / limit:.3f} | "
                  f"{result.status.value} | {result.counts['/joint_commands']:,} of {n:,} |")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
