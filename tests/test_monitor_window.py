"""The operator's window with ``--monitor PORT``: it starts its monitor, the page follows it.

The window runs as its own process on Xvfb (as in test_gui_window.py) with
``--state-file``; what the page shows in headless Chromium is compared with
that file, at rest and after a path replayed with F9 (paused with F10,
which the page must call paused). Closing the window stops the monitor it
started.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from monitor_fixtures import ROOT, browser_session, wait_for
from ros_fixtures import free_port

pytestmark = [pytest.mark.display, pytest.mark.browser]

START_TIMEOUT_S = 60.0


@pytest.fixture(scope="module")
def browser():
    yield from browser_session()


def read_state(path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def shown(driver, ids) -> list[float]:
    return [float(driver.find_element("id", i).text) for i in ids]


def page(driver, element_id: str) -> str:
    return driver.execute_script(f"return document.getElementById('{element_id}').textContent")


def port_free(port: int) -> bool:
    with socket.socket() as sock:
        return sock.connect_ex(("127.0.0.1", port)) != 0


def test_the_window_publishes_to_the_page(xvfb_display, browser, tmp_path):
    port = free_port()
    seam = tmp_path / "seam.csv"
    seam.write_text("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n"
                    "1400,-200,600,180,0,180\n1400,0,600,180,0,180\n1400,200,600,180,0,180\n")
    state_file = tmp_path / "state.json"
    log_file = tmp_path / "app.log"
    with log_file.open("w") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "er50_gui", "--output", "none", "--state-file",
             str(state_file), "--poses", str(tmp_path / "poses.json"), "--path", str(seam),
             "--monitor", str(port)],
            cwd=ROOT, env=xvfb_display.env(), stdout=log, stderr=subprocess.STDOUT)
    try:
        try:
            state = wait_for(lambda: (s := read_state(state_file)) and s["path"]["waypoints"] == 3
                             and s["activity"] == "idle" and s, START_TIMEOUT_S, "the window")
        except AssertionError as exc:  # say why: the window's own words
            raise AssertionError(f"{exc}; its log: {log_file.read_text()[-2000:]}") from None
        browser.get(f"http://127.0.0.1:{port}/")
        wait_for(lambda: page(browser, "link") == "live", 10.0, "the page to be live")
        wait_for(lambda: page(browser, "robot") == state["robot_name"], 5.0, "the robot name")
        state = read_state(state_file)
        assert np.allclose(shown(browser, [f"joint-{i}" for i in range(6)]),
                           state["joints_deg"], atol=0.01)
        assert np.allclose(shown(browser, ["tcp-x", "tcp-y", "tcp-z"]), state["tcp_mm"],
                           atol=0.01)
        assert "ready" in page(browser, "messages")

        window = xvfb_display.run("xdotool", "search", "--sync", "--name",
                                  "ER50 Controller").split()[0]
        xvfb_display.run("xdotool", "mousemove", "--window", window, "700", "500")
        xvfb_display.run("xdotool", "key", "F9")
        wait_for(lambda: page(browser, "activity") == "moving", 30.0, "the replay on the page")
        assert "replay path" in page(browser, "program")
        wait_for(lambda: page(browser, "line").startswith("row "), 10.0, "the path row")
        xvfb_display.run("xdotool", "key", "F10")
        wait_for(lambda: page(browser, "activity") == "paused", 30.0, "the pause on the page")
        time.sleep(0.3)  # the window's state file is written 4 times a second
        state = read_state(state_file)
        assert state["path"]["state"] == "paused"
        assert np.allclose(shown(browser, [f"joint-{i}" for i in range(6)]),
                           state["joints_deg"], atol=0.01)
        assert np.allclose(shown(browser, ["tcp-x", "tcp-y", "tcp-z"]), state["tcp_mm"],
                           atol=0.01)
        assert browser.execute_script("return document.getElementById('scene')"
                                      ".getContext('2d').getImageData(0, 0, 640, 480).data"
                                      ".some(v => v > 0)")
    finally:
        process.terminate()
        process.wait(timeout=15.0)
    assert process.returncode == 0, log_file.read_text()[-2000:]
    assert "Traceback" not in log_file.read_text()
    wait_for(lambda: port_free(port), 5.0, "the window's monitor to stop")
