"""Real processes for the monitor's tests: the monitor server, headless Chromium.

The monitor runs as ``python -m monitor`` on a free loopback port and is
stopped by its PID. Chromium and chromedriver come from Debian (``make
test`` installs them); without them the browser tests skip, except in CI
(``CI=true``), where they fail.
"""

from __future__ import annotations

import json
import os
import selectors
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from display_fixtures import stop_process
from ros_fixtures import free_port

ROOT = Path(__file__).resolve().parent.parent
PYTHON = sys.executable
START_TIMEOUT_S = 10.0


@dataclass
class Monitor:
    process: subprocess.Popen
    port: int
    bind: str
    url: str

    def stop(self) -> None:
        stop_process(self.process.pid)

    def rss_kib(self) -> int:
        for line in Path(f"/proc/{self.process.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        raise RuntimeError("no VmRSS")


def start_monitor(*args: str, port: int | None = None, bind: str = "127.0.0.1") -> Monitor:
    """``python -m monitor`` on a free port; waits for its start line (JSON on stdout)."""
    port = free_port() if port is None else port
    process = subprocess.Popen([PYTHON, "-m", "monitor", "--port", str(port), "--bind", bind,
                                *args], cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    with selectors.DefaultSelector() as selector:
        selector.register(process.stdout, selectors.EVENT_READ)
        if not selector.select(START_TIMEOUT_S):
            stop_process(process.pid)
            raise RuntimeError("the monitor did not start")
    line = process.stdout.readline()
    if not line:
        raise RuntimeError(f"the monitor exited: {process.stderr.read()}")
    return Monitor(process, port, bind, json.loads(line)["monitor"])


def run_cli(*args: str) -> subprocess.Popen:
    """``python main.py ARGS`` started (not waited for); stdout and stderr piped."""
    return subprocess.Popen([PYTHON, "main.py", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


class Viewers:
    """``count`` real WebSocket viewers in a process of their own (tests/monitor_viewers.py).

    A context manager: connected on entry, stopped on exit (stdin closed),
    then ``received`` holds each viewer's count of states.
    """

    def __init__(self, url: str, count: int, limit_s: float):
        self.args = [PYTHON, str(ROOT / "tests" / "monitor_viewers.py"), url, str(count),
                     str(limit_s)]
        self.received: list[int] = []

    def __enter__(self):
        self.process = subprocess.Popen(self.args, stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True)
        self.process.stdout.readline()  # "connecting"
        time.sleep(0.5)  # the handshakes
        return self

    def __exit__(self, *_):
        out, _ = self.process.communicate("", timeout=10.0)
        self.received = json.loads(out)


def seam_trajectory(model, speed_m_s: float = 0.3, rate_hz: float = 250.0):
    """The example weld seam (config/paths) planned from home."""
    from programs.weld_path import check_path, load_path_csv

    waypoints = load_path_csv(ROOT / "config" / "paths" / "er50_weld_seam.csv", model,
                              reference_pose=model.fk(model.home))
    return check_path(model, waypoints, model.home, speed_m_s, rate_hz).plan.trajectory


def stream_monitored(model, trajectory, port: int):
    """Stream in real time (the none output's pacing) with the monitor on ``port`` fed from
    the stream's callback, as ``replay --monitor`` does; returns the MotionSource."""
    from monitor.channel import Publisher, channel_path
    from monitor.cli_source import MotionSource
    from outputs import make_output

    source = MotionSource(Publisher(channel_path(port)), model, trajectory, "test", "none")
    output = make_output("none", model)
    output.open(start_q=trajectory.q[0])
    try:
        source.started()
        output.stream(trajectory, on_sample=source.on_sample)
    finally:
        output.close()
        source.source.publisher.close()
    return source


def browser_missing() -> str | None:
    missing = [name for name in ("chromium", "chromedriver") if shutil.which(name) is None]
    return None if not missing else (f"missing {', '.join(missing)} (Debian: chromium, "
                                     "chromium-driver); run 'make setup'")


def require_browser() -> None:
    reason = browser_missing()
    if reason is None:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the browser tests: {reason}")
    pytest.skip(reason)


def open_browser(width: int = 1280, height: int = 900):
    """Headless Chromium driven by selenium (Debian's chromedriver); quit by the caller."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                     "--disable-gpu", f"--window-size={width},{height}",
                     "--disable-background-timer-throttling"):
        options.add_argument(argument)
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)


def wait_for(predicate, timeout_s: float, what: str, step_s: float = 0.05):
    """Poll ``predicate`` until it returns a true value, at most ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step_s)
    raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")


def browser_session():
    """For a fixture: ``yield from browser_session()``; the browser quits at the end."""
    require_browser()
    driver = open_browser()
    try:
        yield driver
    finally:
        driver.quit()


@pytest.fixture(scope="module")
def monitor():
    """A monitor for the module's tests, stopped by PID after them."""
    server = start_monitor()
    try:
        yield server
    finally:
        server.stop()
