"""Seam tracking on the sim output: its error against noise, latency and speed, and its cost.

* The error (tests/seam_runs.py's scene: the ER50 over a V-groove bent +-5 mm off a
  300 mm programmed line): the executed TCP's distance from the seam's root line, by
  the model's FK of the joints read back from PyBullet, max and RMS over the seam, one
  factor at a time around issue 23's goal point (10 mm/s, 0.1 mm noise, 30 ms latency),
  on a virtual clock (the physics steps the same; the bench does not wait 30 s a run).
* The cost, on the real clock, measured first (in a process that has run nothing else
  yet): 100 mm at 10 mm/s streamed with and without tracking; each sample's lateness
  when its delivery starts (after the correction: the sensor's ray casts, the tracker
  and the joints' Newton steps), against its deadline on the stream's schedule, and
  the correction's own time per sample.

Run: ``.venv/bin/python bench/seam_bench.py``; prints Markdown tables with the machine and
its load (docs/benchmarks.md keeps the last one).
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from seam_runs import tracked_run  # noqa: E402

from motion.seam_tracking import DEFAULT_LIMITS  # noqa: E402
from outputs.pybullet.sim_output import SimOutput  # noqa: E402
from outputs.streaming import precise_sleep  # noqa: E402
from robot_model import load_robot  # noqa: E402

GOAL = {"speed_mm_s": 10.0, "noise_mm": 0.1, "latency_ms": 30.0}
FACTORS = {"noise_mm": (0.0, 0.1, 0.3, 0.5), "latency_ms": (0.0, 30.0, 100.0, 300.0),
           "speed_mm_s": (5.0, 10.0, 20.0, 50.0)}
if os.environ.get("SEAM_BENCH_QUICK"):  # one case a factor: a check that the bench runs
    FACTORS = {"speed_mm_s": (50.0,)}
UNITS = {"noise_mm": "mm noise", "latency_ms": "ms latency", "speed_mm_s": "mm/s"}


def error_rows(model):
    done = {}
    for factor, values in FACTORS.items():
        for value in values:
            case = {**GOAL, factor: value}
            key = tuple(sorted(case.items()))
            if key not in done:
                started = time.process_time()
                run = tracked_run(model, **case)
                errors = run.errors_m() * 1000
                done[key] = (run.result.status.value, errors.max(),
                             float(np.sqrt((errors ** 2).mean())), time.process_time() - started)
            status, worst, rms, cpu = done[key]
            yield (f"{value:g} {UNITS[factor]}", f"{case['speed_mm_s']:g}",
                   f"{case['noise_mm']:g}", f"{case['latency_ms']:g}", status,
                   f"{worst:.3f}", f"{rms:.3f}", f"{cpu:.1f}")


class TimedSim(SimOutput):
    """The sim output noting when each delivery starts and what each correction costs."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.starts, self.times, self.spent = [], [], []

    def track(self, config, limits=DEFAULT_LIMITS, on_lost=None):
        correction = super().track(config, limits, on_lost)
        if correction is not None:  # each sample is corrected ahead, by prepare
            prepare = correction.prepare

            def timed(k, time_s, q):
                began = time.perf_counter()
                try:
                    prepare(k, time_s, q)
                finally:
                    self.spent.append(time.perf_counter() - began)

            correction.prepare = timed
        return correction

    def _deliver(self, time_s, q, first):
        self.starts.append(time.monotonic())
        self.times.append(time_s)
        super()._deliver(time_s, q, first)


def cost(model, tracking: bool):
    """Each delivery's lateness on the stream's schedule [s], the correction's times [s]."""
    outputs = []

    def made(*args, **kwargs):
        outputs.append(TimedSim(*args, **kwargs))
        return outputs[-1]

    tracked_run(model, length_mm=100.0, clock=time.monotonic, sleep=precise_sleep,
                track=tracking, output_class=made, **GOAL)
    output = outputs[0]
    starts, times = np.array(output.starts), np.array(output.times)
    lateness = (starts - starts[0]) - (times - times[0])
    return lateness - min(lateness.min(), 0.0), np.array(output.spent)


def main() -> None:
    model = load_robot("er50", toolbox=False)
    load = os.getloadavg()
    print(f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {load[0]:.1f} / {load[1]:.1f} (1 / 5 min); {time.strftime('%Y-%m-%d %H:%M')}")
    print()
    header = ("100 mm at 10 mm/s, real clock", "samples", "lateness p50 [ms]",
              "p95 [ms]", "max [ms]", "correction per sample p50 [ms]", "p95 [ms]")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for tracking in (False, True):
        lateness, spent = cost(model, tracking)
        per = ("-", "-") if not len(spent) else \
            (f"{np.percentile(spent, 50) * 1000:.2f}", f"{np.percentile(spent, 95) * 1000:.2f}")
        print("| " + " | ".join((
            "tracking on" if tracking else "tracking off", str(len(lateness)),
            f"{np.percentile(lateness, 50) * 1000:.2f}",
            f"{np.percentile(lateness, 95) * 1000:.2f}", f"{lateness.max() * 1000:.2f}",
            *per)) + " |")
    print()
    header = ("varied", "speed [mm/s]", "noise [mm]", "latency [ms]", "stream",
              "max error [mm]", "RMS error [mm]", "CPU [s]")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in error_rows(model):
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
