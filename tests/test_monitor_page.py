"""The monitor page in headless Chromium, fed by real ``replay --monitor`` processes.

One monitor process serves the whole module and outlives the controllers,
as ``python main.py monitor`` does on a cell. The first replay is watched by
the page alone (the baseline); the page must then say "stale" and come back
live, without a reload, when a second replay starts, watched by 20 more
WebSocket viewers. Every wait is bounded in time.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time

import numpy as np
import pytest
from monitor_fixtures import PYTHON, ROOT, browser_session, run_cli, start_monitor, wait_for

from units import m_to_mm

pytestmark = pytest.mark.browser

SEAM = str(ROOT / "config" / "paths" / "er50_weld_seam.csv")
REPLAY_TIMEOUT_S = 60.0
VIEWERS = 20
MAX_MONITOR_GROWTH_KIB = 20 * 1024

# JS run in the page: a MutationObserver counts changes of the shown joints.
COUNT_CHANGES = """
window.__changes = 0;
const observer = new MutationObserver(() => { window.__changes += 1; });
observer.observe(document.getElementById('joint-1'), {childList: true, characterData: true,
                                                      subtree: true});
window.__observer = observer;
"""
# The scene canvas: a hash of its pixels and their luminance variance.
CANVAS = """
const canvas = document.getElementById('scene');
const data = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
let hash = 0, sum = 0, sum2 = 0, n = data.length / 4;
for (let i = 0; i < data.length; i += 4) {
  const alpha = data[i + 3] / 255;
  const lum = alpha * (0.3 * data[i] + 0.59 * data[i + 1] + 0.11 * data[i + 2]) + (1 - alpha) * 250;
  sum += lum; sum2 += lum * lum;
  hash = (hash * 31 + data[i] + 7 * data[i + 1] + 13 * data[i + 2] + data[i + 3]) | 0;
}
return [hash, sum2 / n - (sum / n) ** 2];
"""


@pytest.fixture(scope="module")
def browser():
    yield from browser_session()


@pytest.fixture(scope="module")
def monitor():
    server = start_monitor()
    try:
        yield server
    finally:
        server.stop()


def replay(port: int, speed_mm_s: float = 300.0):
    return run_cli("replay", SEAM, "--speed", str(speed_mm_s), "--rate", "250", "--output",
                   "sim", "--json", "--monitor", str(port))


def finish(process) -> dict:
    out, err = process.communicate(timeout=REPLAY_TIMEOUT_S)
    assert process.returncode == 0, err
    return json.loads(out)


def text(driver, element_id: str) -> str:
    return driver.find_element("id", element_id).text


def shown_values(driver, prefix: str, keys) -> list[float]:
    return [float(text(driver, f"{prefix}{key}")) for key in keys]


def page_activity(driver) -> str:
    return driver.execute_script("return document.getElementById('activity').textContent")


class Viewers:
    """``count`` real WebSocket clients in a process of their own (tests/monitor_viewers.py)."""

    def __init__(self, url: str, count: int, limit_s: float):
        self.args = [PYTHON, str(ROOT / "tests" / "monitor_viewers.py"), url, str(count),
                     str(limit_s)]
        self.limit_s = limit_s
        self.received: list[int] = []

    def __enter__(self):
        self.process = subprocess.Popen(self.args, stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True)
        self.process.stdout.readline()  # "connecting"
        return self

    def __exit__(self, *_):
        out, _ = self.process.communicate("", timeout=10.0)  # stdin closed: they stop
        self.received = json.loads(out)


def watch_motion(driver, artifacts_dir) -> dict:
    """While the replay moves: update rate seen by the page, the canvas, a screenshot."""
    wait_for(lambda: page_activity(driver) == "moving", REPLAY_TIMEOUT_S, "the replay to move")
    driver.execute_script(COUNT_CHANGES)
    first = driver.execute_script(CANVAS)
    started = time.monotonic()
    time.sleep(1.0)
    changes = driver.execute_script("window.__observer.disconnect(); return window.__changes")
    rate = changes / (time.monotonic() - started)
    second = driver.execute_script(CANVAS)
    shot = artifacts_dir / "monitor_page.png"
    driver.save_screenshot(str(shot))
    return {"rate": rate, "canvas": (first, second), "shot": shot}


def check_rest_pose(driver, model, execution: dict) -> None:
    """After the replay: the DOM's joints and TCP equal the controller's last sample."""
    last_deg = np.array(execution["last_q_deg"])
    wait_for(lambda: page_activity(driver) == "idle", 10.0, "the page to show the replay done")
    shown = shown_values(driver, "joint-", range(model.n))
    assert np.max(np.abs(np.array(shown) - last_deg)) <= 0.01, (shown, last_deg)
    tcp_mm = m_to_mm(model.fk(np.radians(last_deg))[:3, 3])
    shown_tcp = shown_values(driver, "tcp-", "xyz")
    assert np.max(np.abs(np.array(shown_tcp) - tcp_mm)) <= 0.01, (shown_tcp, tcp_mm)


def monitor_state(monitor) -> dict:
    import urllib.request

    with urllib.request.urlopen(monitor.url + "state.json", timeout=5) as response:
        return json.loads(response.read())


def test_page_follows_a_replay_goes_stale_and_comes_back_under_load(monitor, browser, er50,
                                                                     artifacts_dir):
    browser.get(monitor.url)
    wait_for(lambda: "stale" in text(browser, "link"), 5.0, "the page to say stale (no data)")
    origin = browser.execute_script("return performance.timeOrigin")

    # 1. The baseline replay, watched by the page alone.
    first = replay(monitor.port)
    seen = watch_motion(browser, artifacts_dir)
    execution = finish(first)["execution"]
    assert seen["rate"] >= 10.0, f"{seen['rate']:.1f} updates/s seen by the page"
    (hash_a, variance_a), (hash_b, variance_b) = seen["canvas"]
    assert variance_a > 50.0 and variance_b > 50.0, "the 3D view is blank"
    assert hash_a != hash_b, "the 3D view did not redraw as the robot moved"
    check_rest_pose(browser, er50, execution)
    baseline_ms = monitor_state(monitor)["stream"]["lateness_p95_ms"]
    assert seen["shot"].stat().st_size > 10_000

    # 2. The controller is gone: the page says so within about a second.
    wait_for(lambda: "stale" in text(browser, "link"), 3.0, "the page to say stale")

    # 3. A new controller and 20 more viewers: live again without a reload.
    rss_before = monitor.rss_kib()
    with Viewers(monitor.url, VIEWERS, REPLAY_TIMEOUT_S) as viewers:
        second = replay(monitor.port)
        wait_for(lambda: text(browser, "link") == "live", REPLAY_TIMEOUT_S, "live again")
        assert browser.execute_script("return performance.timeOrigin") == origin  # no reload
        moving_s = time.monotonic()
        wait_for(lambda: page_activity(browser) == "moving", REPLAY_TIMEOUT_S, "moving")
        result = finish(second)
        moving_s = time.monotonic() - moving_s
    check_rest_pose(browser, er50, result["execution"])
    loaded_ms = monitor_state(monitor)["stream"]["lateness_p95_ms"]
    rss_after = monitor.rss_kib()
    assert loaded_ms - baseline_ms <= 0.5, (baseline_ms, loaded_ms)
    assert rss_after - rss_before <= MAX_MONITOR_GROWTH_KIB, (rss_before, rss_after)
    assert min(viewers.received) >= 10 * min(moving_s, result["duration_s"]), viewers.received
    print(f"stream p95 lateness {baseline_ms:.3f} ms alone, {loaded_ms:.3f} ms with "
          f"{VIEWERS} viewers; monitor {rss_before} -> {rss_after} KiB; "
          f"page {seen['rate']:.0f} updates/s")
    shutil.copy(seen["shot"], artifacts_dir / "monitor_page_first_replay.png")
