"""The monitor page: first paint, joint change to DOM latency, viewers' effect on a stream.

Everything real: the monitor process (``python -m monitor``), headless
Chromium (Debian's, via selenium), the controller's publisher in this
process, and 20 WebSocket viewers in a process of their own
(tests/monitor_viewers.py):

* first paint: a fresh page load until the first contentful paint, and until
  the first state is in the DOM (``STARTS`` loads, with states flowing);
* latency: this process publishes a new joint value at 30 Hz, each stamped
  with its wall time; a MutationObserver in the page stamps when the DOM
  shows it (same machine, same clock);
* stream: a 250 Hz trajectory streamed in real time (the stream's own pacing,
  the none output in real time) with the monitor fed from its callback,
  p95 lateness against its deadlines with 0 and with 20 viewers,
  alternated ``ROUNDS`` times so the load from other processes hits both.

Run: ``.venv/bin/python bench/monitor_bench.py`` (about a minute and a half).
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from monitor_fixtures import (  # noqa: E402
    Viewers,
    open_browser,
    seam_trajectory,
    start_monitor,
    stream_monitored,
    wait_for,
)

STARTS = 5
LATENCY_SAMPLES = 150
ROUNDS = 5
VIEWERS = 20

WATCH = """
window.__seen = [];
new MutationObserver(() => window.__seen.push([
  document.getElementById('joint-0').textContent, performance.timeOrigin + performance.now()]))
  .observe(document.getElementById('joint-0'), {childList: true, characterData: true,
                                                subtree: true});
"""


def first_paint(driver, url: str) -> tuple[list[float], list[float]]:
    paints, states = [], []
    for _ in range(STARTS):
        driver.get("about:blank")
        driver.get(url)
        wait_for(lambda: driver.execute_script(
            "return document.getElementById('joint-0') !== null"), 5.0, "the first state")
        paint, filled = driver.execute_script("""
            const p = performance.getEntriesByName('first-contentful-paint')[0];
            return [p ? p.startTime : null, performance.now()];""")
        paints.append(paint / 1000.0)
        states.append(filled / 1000.0)  # an upper bound: polled every 50 ms
    return paints, states


def latency(driver, model, publisher_source) -> list[float]:
    """Seconds from publishing a joint value to the DOM showing it."""
    driver.execute_script(WATCH)
    sent = {}
    q = model.home.copy()
    for k in range(LATENCY_SAMPLES):
        q[0] = np.radians(10.0 + k * 0.01)
        state = publisher_source.kinematics(model, q)
        sent[f"{np.degrees(q[0]):.3f}"] = time.time()
        publisher_source.publish({**state, "robot_name": model.name}, force=True)
        time.sleep(1 / 30)
    time.sleep(0.3)
    seen = driver.execute_script("return window.__seen")
    return [stamp / 1000.0 - sent[text] for text, stamp in seen if text in sent]


def main() -> None:
    from monitor.channel import Publisher, channel_path
    from monitor.snapshot import StateSource
    from robot_model import load_robot

    model = load_robot("er50")
    monitor = start_monitor()
    driver = open_browser()
    try:
        publisher = StateSource(Publisher(channel_path(monitor.port)), "bench")
        publisher.publish({**publisher.kinematics(model, model.home),
                           "robot_name": model.name}, force=True)
        paints, states = first_paint(driver, monitor.url)
        delays = latency(driver, model, publisher)
        trajectory = seam_trajectory(model, speed_m_s=0.8)  # as tests/test_monitor_load.py
        alone, loaded = [], []
        rss_start = monitor.rss_kib()
        for _ in range(ROUNDS):
            alone.append(stream_monitored(model, trajectory, monitor.port).lateness_p95_ms())
            with Viewers(monitor.url, VIEWERS, trajectory.duration + 10.0):
                loaded.append(stream_monitored(model, trajectory, monitor.port)
                              .lateness_p95_ms())
        rss_end = monitor.rss_kib()
    finally:
        driver.quit()
        monitor.stop()
    rows = [
        ("machine", f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                    f"load {os.getloadavg()[0]:.1f}, Python {platform.python_version()}"),
        (f"first contentful paint (median of {STARTS})",
         f"{statistics.median(paints) * 1000:.0f} ms (max {max(paints) * 1000:.0f} ms)"),
        ("first state in the DOM (median, polled)",
         f"{statistics.median(states) * 1000:.0f} ms"),
        (f"joint change to DOM ({len(delays)} of {LATENCY_SAMPLES})",
         f"median {statistics.median(delays) * 1000:.1f} ms, "
         f"p95 {np.percentile(delays, 95) * 1000:.1f} ms"),
        ("stream p95 lateness, 0 viewers", " / ".join(f"{v:.3f}" for v in alone) + " ms"),
        (f"stream p95 lateness, {VIEWERS} viewers", " / ".join(f"{v:.3f}" for v in loaded)
         + " ms"),
        ("growth (median of rounds)",
         f"{statistics.median(loaded) - statistics.median(alone):+.3f} ms"),
        ("monitor memory", f"{rss_start} -> {rss_end} KiB"),
    ]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
