"""``--monitor [PORT]`` for a controller: the publisher, and a monitor process if none runs.

A monitor already serving ``PORT`` (``python main.py monitor --port PORT``,
which outlives controllers) is used as it is; otherwise one is started as
a child process (``python -m monitor``, without the toolbox's imports) and
stopped, by its PID, when the controller exits.
"""

from __future__ import annotations

import argparse
import atexit
import logging
import subprocess
import sys
import time
from pathlib import Path

from monitor.channel import Publisher, channel_path, monitor_listening

log = logging.getLogger(__name__)

DEFAULT_PORT = 8080
START_TIMEOUT_S = 5.0
PROJECT_ROOT = Path(__file__).resolve().parent.parent


def port_number(text: str) -> int:
    """An argparse type: a TCP port, 1..65535."""
    from cli.option_numbers import whole_number  # ASCII digits only, no numpy

    port = whole_number(text)
    if not 0 < port < 65536:
        raise argparse.ArgumentTypeError(f"{port}: allowed 1 <= port <= 65535")
    return port


def add_monitor_argument(parser) -> None:
    parser.add_argument("--monitor", type=port_number, nargs="?", const=DEFAULT_PORT, default=None,
                        metavar="PORT",
                        help=f"publish the live state to the web monitor on PORT (default "
                             f"{DEFAULT_PORT}), starting one on 127.0.0.1 if none serves it")


def open_publisher(port: int) -> Publisher:
    """The publisher for the monitor on ``port``; starts that monitor if none reads it."""
    path = channel_path(port)
    if not monitor_listening(path):
        _start_monitor(port, path)
    return Publisher(path)


def _start_monitor(port: int, path: Path) -> None:
    child = subprocess.Popen([sys.executable, "-m", "monitor", "--port", str(port)],
                             cwd=PROJECT_ROOT, stdout=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
    atexit.register(_stop, child)
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline and child.poll() is None:
        if monitor_listening(path):
            print(f"monitor: http://127.0.0.1:{port}/", file=sys.stderr)
            return
        time.sleep(0.05)
    # It said why on stderr (a port in use); the controller runs on without a page.
    print(f"warning: no monitor on port {port}; the controller runs without it",
          file=sys.stderr)


def _stop(child: subprocess.Popen) -> None:
    if child.poll() is None:
        child.terminate()
        try:
            child.wait(2.0)
        except subprocess.TimeoutExpired:
            child.kill()
