"""A virtual X screen for the real-window tests: Xvfb on a display number it picks itself.

``Xvfb -displayfd`` chooses a free display number and writes it to a pipe,
so parallel runs never collide; the server is stopped by its PID. When Xvfb,
xdotool or ImageMagick's ``import`` is missing the tests skip, except in CI
(``CI=true``), where they fail: there ``make test`` has installed them.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

SCREEN = "1280x800x24"
START_TIMEOUT_S = 10.0
TOOLS = {"Xvfb": "xvfb", "xdotool": "xdotool", "import": "imagemagick"}
ARTIFACTS_DIR = Path(__file__).resolve().parent.parent / "artifacts"


@dataclass(frozen=True)
class Display:
    name: str  # ":N", for DISPLAY
    pid: int

    def env(self) -> dict:
        return {**os.environ, "DISPLAY": self.name}

    def run(self, *command: str, timeout_s: float = 20.0) -> str:
        """An X tool (xdotool, import) on this display; its stdout."""
        done = subprocess.run(command, env=self.env(), capture_output=True, text=True,
                              timeout=timeout_s)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} failed: {done.stderr.strip()}")
        return done.stdout

    def screenshot(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.run("import", "-window", "root", str(path))
        return path


def display_tools_missing() -> str | None:
    missing = [f"{tool} (Debian: {package})" for tool, package in TOOLS.items()
               if shutil.which(tool) is None]
    return None if not missing else "missing " + ", ".join(missing) + "; run 'make setup'"


def require_display_tools() -> None:
    reason = display_tools_missing()
    if reason is None:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the real-window tests: {reason}")
    pytest.skip(reason)


def start_xvfb() -> Display:
    """An Xvfb server on a free display; raises RuntimeError if it does not come up."""
    read_end, write_end = os.pipe()
    process = subprocess.Popen(["Xvfb", "-displayfd", str(write_end), "-screen", "0", SCREEN,
                                "-nolisten", "tcp"], pass_fds=(write_end,),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_end)
    deadline = time.monotonic() + START_TIMEOUT_S
    number = b""
    try:
        os.set_blocking(read_end, False)
        while time.monotonic() < deadline and not number.endswith(b"\n"):
            try:
                chunk = os.read(read_end, 16)
            except BlockingIOError:
                chunk = None
            if chunk == b"":
                break  # Xvfb closed the pipe without a number: it failed
            if chunk:
                number += chunk
            elif process.poll() is not None:
                break
            else:
                time.sleep(0.02)
    finally:
        os.close(read_end)
    if not number.strip().isdigit():
        stop_process(process.pid)
        raise RuntimeError("Xvfb did not report a display number")
    return Display(f":{int(number)}", process.pid)


def stop_process(pid: int, timeout_s: float = 5.0) -> None:
    """SIGTERM, then SIGKILL after ``timeout_s``; only this PID."""
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            finished, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            return
        if finished:
            return
        time.sleep(0.05)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)


@pytest.fixture(scope="session")
def xvfb_display():
    """A running virtual screen (session-wide), stopped by PID at the end."""
    require_display_tools()
    display = start_xvfb()
    try:
        yield display
    finally:
        stop_process(display.pid)


@pytest.fixture
def artifacts_dir() -> Path:
    """Where tests leave screenshots (git-ignored)."""
    ARTIFACTS_DIR.mkdir(exist_ok=True)
    return ARTIFACTS_DIR
