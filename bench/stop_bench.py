"""Controlled stops: distance and time from full speed, their cost, how soon they begin.

* From cruise at full speed, a MoveJ across the ER50's ranges and a 250 mm/s MoveL: the
  stop's time and TCP distance (StopKind.STOP: the deceleration limits, which the shipped
  file leaves at the acceleration limits), the worst joint's second difference against its
  limit, and the same ratio for the step the stream made before (the held sample right
  after a full-speed one).
* The cost: computing each stopping sample (it is computed just before it is due) against
  the sample period, and a whole stop computed at once (what an output that hands it to a
  controller does).
* How soon: ``stop()`` on the real clock, the none output streaming the MoveJ in this
  process: from the call to the first stopping sample delivered, against one period.
* T1's cap on the same MoveJ and a 1 m/s MoveL: the duration as planned and in T1, the
  fastest TCP speed between the samples delivered, and how far the TCP gets in the
  first 2 s (the cap keeps the plan's ramp, then cruises at 250 mm/s).

Run: ``.venv/bin/python bench/stop_bench.py``; prints a Markdown table with the machine
and its load (docs/benchmarks.md keeps the last one).
"""

from __future__ import annotations

import os
import platform
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from motion.speed_cap import OperatingMode, cap_speed, tcp_speed_m_s  # noqa: E402
from motion.stopping import stopping_samples, stopping_segment  # noqa: E402
from outputs import make_output  # noqa: E402
from robot_model import load_robot  # noqa: E402
from trajectory_planner import plan_movej, plan_movel  # noqa: E402

ROUNDS = 20


def second_difference_ratio(q, dt, limit) -> float:
    q = np.vstack([q, q[-1:], q[-1:]])
    return float((np.abs(np.diff(q, 2, axis=0)) / dt ** 2 / limit).max())


def motions(model):
    lower, upper = model.spec.limits.T
    start = lower + 0.15 * (upper - lower)
    movej = plan_movej(model, start, upper - 0.15 * (upper - lower)).trajectory
    goal = model.fk(model.home)
    goal[:3, 3] += [0.3, 0.4, -0.2]
    movel = plan_movel(model, model.home, goal, 0.25).trajectory
    return {"MoveJ at full speed": movej, "MoveL at 250 mm/s": movel}


def stop_row(model, name, trajectory):
    k = len(trajectory) // 2  # cruise
    dt = 1.0 / trajectory.rate_hz
    segment = stopping_segment(trajectory, k, model.max_decel)
    ratio = second_difference_ratio(np.vstack([trajectory.q[: k + 1], segment.q]), dt,
                                    model.max_decel)
    step = second_difference_ratio(trajectory.q[: k + 1], dt, model.max_accel)
    once = []
    for _ in range(ROUNDS):
        began = time.perf_counter()
        stopping_segment(trajectory, k, model.max_decel)
        once.append(time.perf_counter() - began)
    per_sample = []
    for _ in range(ROUNDS):
        samples = stopping_samples(trajectory, k, model.max_decel)
        while True:
            began = time.perf_counter()
            if next(samples, None) is None:
                break
            per_sample.append(time.perf_counter() - began)
    return (name, f"{segment.duration_s:.2f} s", f"{segment.tcp_distance_m * 1000:.1f} mm",
            f"{ratio:.3f}", f"{step:.1f}",
            f"{np.median(per_sample) * 1e6:.0f} us ({np.median(per_sample) / dt:.1%})",
            f"{np.percentile(per_sample, 99) * 1e6:.0f} us",
            f"{np.median(once) * 1000:.1f} ms")


def start_delays(model, trajectory, rounds=10):
    """From stop() to the first stopping sample delivered [s], on the real clock."""
    return np.array([_start_delay(model, trajectory, r) for r in range(rounds)])


def _start_delay(model, trajectory, r: int) -> float:
    """One round: the stop asked 3 ms + r * 0.7 ms after sample len/3 + r (a different phase
    of the period each round)."""
    output = make_output("none", model)
    output.open(start_q=trajectory.q[0])
    asked, first = [], []
    at = len(trajectory) // 3 + r

    def ask():
        asked.append(time.monotonic())
        output.stop()

    def on_sample(k, t, q):
        if k == at and not asked:
            threading.Timer(0.003 + 0.0007 * r, ask).start()
        if asked and not first and t != trajectory.times[k]:  # a stopping sample
            first.append(time.monotonic())

    output.stream(trajectory, on_sample=on_sample)
    output.close()
    return first[0] - asked[0]


def t1_row(model, name, trajectory):
    capped = cap_speed(model, trajectory, OperatingMode.T1).trajectory
    tcp = model.fk(capped.q)[:, :3, 3]
    two_s = min(int(round(2.0 * capped.rate_hz)), len(tcp) - 1)
    travelled = float(np.linalg.norm(np.diff(tcp[: two_s + 1], axis=0), axis=1).sum())
    return (name, f"{trajectory.duration:.2f} s", f"{capped.duration:.2f} s",
            f"{tcp_speed_m_s(trajectory) * 1000:.0f} mm/s",
            f"{tcp_speed_m_s(capped) * 1000:.1f} mm/s", f"{travelled * 1000:.0f} mm")


def main() -> None:
    model = load_robot("er50")
    rows = [stop_row(model, name, trajectory) for name, trajectory in motions(model).items()]
    header = ("motion", "stop time", "TCP distance", "max d2q / limit", "step's ratio",
              "per sample (share of 10 ms)", "per sample p99", "whole stop at once")
    load = os.getloadavg()
    print(f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {load[0]:.1f} / {load[1]:.1f} (1 / 5 min); {ROUNDS} rounds; "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    print()
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")
    goal = model.fk(model.home)
    goal[:3, 3] += [0.3, 0.5, -0.2]
    fast = {"MoveJ at full speed": motions(model)["MoveJ at full speed"],
            "MoveL at 1000 mm/s": plan_movel(model, model.home, goal, 1.0).trajectory}
    print()
    header = ("T1", "as planned", "in T1", "fastest TCP planned", "fastest TCP in T1",
              "TCP travel in the first 2 s")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for name, trajectory in fast.items():
        print("| " + " | ".join(t1_row(model, name, trajectory)) + " |")
    delays = start_delays(model, motions(model)["MoveJ at full speed"])
    print()
    print(f"stop() to the first decelerating sample, none output, real clock, "
          f"{len(delays)} rounds: median {np.median(delays) * 1000:.1f} ms, max "
          f"{delays.max() * 1000:.1f} ms (one period: 10 ms)")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
