"""The monitor page in headless Chromium, fed by real ``replay --monitor`` processes.

One monitor process serves the whole module and outlives the controllers,
as ``python main.py monitor`` does on a cell. The page follows a first
replay, must then say "stale", and come back live, without a reload, when a
second replay starts. Every wait is bounded in time.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from monitor_fixtures import ROOT, browser_session, run_cli, start_monitor, wait_for

from units import m_to_mm

pytestmark = pytest.mark.browser

SEAM = str(ROOT / "config" / "paths" / "er50_weld_seam.csv")
REPLAY_TIMEOUT_S = 60.0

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
    assert text(driver, "line").startswith("row ") and " of 5, sample " in text(driver, "line")
    # PyBullet's readings beside the commanded joints, labelled
    assert text(driver, "joints-value") == "commanded"
    assert text(driver, "readings").startswith("measured: PyBullet joint states, ")
    # both rows read in one script, one instant of the page (read element by element, a
    # dozen round trips apart while the page redraws at 30 Hz, J1 had moved 5 deg between)
    commanded, measured = driver.execute_script(
        "const row = p => [0, 1, 2, 3, 4, 5].map("
        "k => parseFloat(document.getElementById(p + k).textContent));"
        "return [row('joint-'), row('measured-')];")
    assert np.max(np.abs(np.subtract(commanded, measured))) < 5.0, (commanded, measured)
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


def test_page_follows_a_replay_goes_stale_and_comes_back_live(monitor, browser, er50,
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
    assert seen["shot"].stat().st_size > 10_000

    # 2. The controller is gone: the page says so within about a second.
    wait_for(lambda: "stale" in text(browser, "link"), 3.0, "the page to say stale")

    # 3. A new controller: live again without a reload, and following it.
    second = replay(monitor.port, speed_mm_s=600.0)
    wait_for(lambda: text(browser, "link") == "live", REPLAY_TIMEOUT_S, "live again")
    assert browser.execute_script("return performance.timeOrigin") == origin  # no reload
    check_rest_pose(browser, er50, finish(second)["execution"])


def test_with_a_token_the_page_works_from_its_first_url(browser, er50):
    """A non-loopback-default bind: the page's files and stream pass with the token's cookie,
    and the browser reports no error (no CSP violation, no failed request)."""
    from monitor.channel import Publisher, channel_path
    from monitor.snapshot import StateSource

    server = start_monitor("--token", "tok-123", bind="127.0.0.2")
    try:
        source = StateSource(Publisher(channel_path(server.port)), "test")
        browser.get_log("browser")  # forget what earlier pages logged
        browser.get(server.url + "?token=tok-123")
        q = er50.home.copy()

        def shown() -> bool:
            q[0] += 0.001
            source.publish({**source.kinematics(er50, q), "robot_name": "token test"},
                           force=True)
            return text(browser, "robot") == "token test"

        wait_for(shown, 10.0, "the page to show a state through the token's cookie")
        assert browser.get_log("browser") == []
        browser.get(server.url)  # the cookie alone: the page and its files still load
        wait_for(shown, 10.0, "the page again, with the cookie only")
    finally:
        server.stop()


def test_the_page_lists_the_touches_found(monitor, browser, er50):
    """A state with two touches (as touch_rows gives them) is listed in the page's table,
    row by row, read-only; a state without them empties it."""
    from monitor.channel import Publisher, channel_path
    from monitor.snapshot import StateSource

    source = StateSource(Publisher(channel_path(monitor.port)), "test")
    browser.get(monitor.url)
    touches = [{"name": "sz", "found_mm": [1500.0, -200.0, 312.0], "offset_mm": -2.0},
               {"name": "sx", "found_mm": [1399.4, -280.0, 305.0], "offset_mm": 3.123}]

    def rows(sent) -> list:
        source.publish({**source.kinematics(er50, er50.home), "touches": sent}, force=True)
        return browser.execute_script(  # read in one go: the page may redraw meanwhile
            "return [...document.querySelectorAll('#touches tbody tr')]"
            ".map((row) => [...row.cells].map((cell) => cell.textContent));")

    wait_for(lambda: rows(touches) == [["sz", "1500.000", "-200.000", "312.000", "-2.000"],
                                       ["sx", "1399.400", "-280.000", "305.000", "3.123"]],
             10.0, "the page to list the touches")
    wait_for(lambda: rows([]) == [], 10.0, "the page to empty the table")
