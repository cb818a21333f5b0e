"""The monitor against requests no page of its own sends: other ``Host`` names (DNS
rebinding), malformed requests, floods; and its log, one line each, never a query.

Raw sockets send the bytes exactly as written (no client fixes a header for
us); the monitor is a real ``python -m monitor`` process and its log its
stderr.
"""

from __future__ import annotations

import io
import logging
import os
import selectors
import socket
import subprocess
import time

import pytest
from monitor_fixtures import PYTHON, ROOT, start_monitor

from monitor.channel import Publisher, channel_path
from monitor.hosts import allowed_host, host_name, served_names
from monitor.request_log import (
    BURST_LINES,
    LINES_PER_S,
    loop_exception_handler,
    request_loggers,
)

TOKEN = "tok-Secret-42"
ROUTES = ("/", "/state.json", "/static/monitor.js", "/nowhere")
WS_HEADERS = ("Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
              "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n")


class LoggedMonitor:
    """A monitor whose log (stderr) is read as it is written."""

    def __init__(self, *args: str, bind: str = "127.0.0.1"):
        self.server = start_monitor(*args, bind=bind)
        self.port, self.bind = self.server.port, bind
        self._stderr = self.server.process.stderr
        os.set_blocking(self._stderr.fileno(), False)
        self._buffer = ""

    def log_lines(self, settle_s: float = 0.3) -> list[str]:
        """The lines written since the last call (waiting ``settle_s`` for more)."""
        deadline = time.monotonic() + settle_s
        with selectors.DefaultSelector() as selector:
            selector.register(self._stderr, selectors.EVENT_READ)
            while (left := deadline - time.monotonic()) > 0:
                if selector.select(left):
                    chunk = os.read(self._stderr.fileno(), 1 << 16).decode()
                    if not chunk:
                        break
                    self._buffer += chunk
        *lines, self._buffer = self._buffer.split("\n")
        return lines

    def stop(self) -> None:
        self.server.stop()


def exchange(monitor, data: bytes, timeout_s: float = 5.0) -> tuple[int, bytes]:
    """``data`` sent as it is on a new connection; (status, body) of the answer (a WebSocket
    accepted, 101, has no body: its headers are all there is to read)."""
    with socket.create_connection((monitor.bind, monitor.port), timeout=timeout_s) as sock:
        sock.sendall(data)
        answer = b""
        try:
            while chunk := sock.recv(1 << 16):
                answer += chunk
                if answer.startswith(b"HTTP/1.1 101 ") and b"\r\n\r\n" in answer:
                    break
        except TimeoutError:
            pass
    head, _, body = answer.partition(b"\r\n\r\n")
    return int(head.split(b" ", 2)[1]), body


def get(monitor, path: str, host: str | None, extra: str = "", version: str = "1.1"):
    host_line = "" if host is None else f"Host: {host}\r\n"
    return exchange(monitor, f"GET {path} HTTP/{version}\r\n{host_line}{extra}"
                             "Connection: close\r\n\r\n".encode())


@pytest.fixture(scope="module")
def served():
    monitor = LoggedMonitor("--allow-host", "cell-3.example", "--allow-host", "10.1.2.3")
    # A state the monitor holds: what a rebinding page would be after
    Publisher(channel_path(monitor.port)).publish({"session": "s", "robot_name": "ER50 cell 3"})
    time.sleep(0.2)
    try:
        yield monitor
    finally:
        monitor.stop()


@pytest.fixture(scope="module")
def tokened():
    monitor = LoggedMonitor("--token", TOKEN, bind="127.0.0.2")
    try:
        yield monitor
    finally:
        monitor.stop()


# ------------------------------------------------------------------ Host
@pytest.mark.parametrize("header, name", [
    ("127.0.0.1", "127.0.0.1"), ("127.0.0.1:8080", "127.0.0.1"), ("LocalHost:80", "localhost"),
    ("localhost.", "localhost"), ("[::1]:8080", "::1"), ("[0:0::1]", "::1"),
    ("cell-3.example", "cell-3.example"), ("::1", None), ("a:b:c", None), ("127.0.0.1:", None),
    ("127.0.0.1:%38", None), ("[::1]x", None), ("[127.0.0.1]", None), ("", None),
    ("evil example", None), ("evil.example:80:80", None), (None, None),
])
def test_the_host_header_is_read_as_a_name_without_its_port(header, name):
    assert host_name(header) == name


def test_the_names_served_are_the_bound_address_localhost_on_loopback_and_those_given():
    assert served_names("127.0.0.1") == {"127.0.0.1", "localhost"}
    assert served_names("::1") == {"::1", "localhost"}
    assert served_names("192.0.2.7", ["cell-3.example"]) == {"192.0.2.7", "cell-3.example"}
    assert served_names("0.0.0.0", ["10.1.2.3"]) == {"10.1.2.3"}
    assert allowed_host("Cell-3.Example.") == "cell-3.example"
    assert allowed_host("[FE80::1]") == "fe80::1"


@pytest.mark.parametrize("args, words", [
    (["--allow-host", "cell-3.example:8080"], "without a port"),
    (["--allow-host", "*.example"], "without a port"),
    (["--bind", "0.0.0.0", "--token", "t"], "--allow-host"),
])
def test_bad_host_options_are_one_line_and_exit_2(args, words):
    done = subprocess.run([PYTHON, "-m", "monitor", "--port", "18997", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=20)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in done.stderr


@pytest.mark.parametrize("host", [
    "attacker.example", "attacker.example:{port}", "rebind.attacker.example:{port}",
    "127.0.0.1.attacker.example", "localhost.attacker.example", "127.0.0.2:{port}",
    "[::1]:{port}", "10.1.2.3.nip.io", "cell-3.example.attacker.example", "",
])
def test_requests_for_other_hosts_are_refused_on_every_route(served, host):
    host = host.format(port=served.port)
    for path in (*ROUTES, "/state.json?token=x"):
        status, body = get(served, path, host)
        assert status == 421, (host, path, status)
        assert body.count(b"\n") <= 1 and b"ER50 cell 3" not in body, body
    # The stream's handshake too, and with the Origin a rebinding page would send (its own)
    status, body = get(served, "/stream", host, WS_HEADERS + f"Origin: http://{host}\r\n")
    assert status == 421 and b"ER50 cell 3" not in body
    lines = served.log_lines()
    assert len(lines) == len(ROUTES) + 2, lines
    assert all(" 421 GET /" in line and "not served" in line for line in lines), lines


def test_a_request_without_a_host_is_refused(served):
    assert get(served, "/state.json", None, version="1.0")[0] == 421
    assert get(served, "/state.json", None, version="1.1")[0] in (400, 421)
    assert len(served.log_lines()) == 2


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.1:{port}", "localhost:{port}",
                                  "LOCALHOST", "cell-3.example", "cell-3.example:8080",
                                  "10.1.2.3:{port}"])
def test_the_bound_address_localhost_and_the_allowed_names_are_served(served, host):
    host = host.format(port=served.port)
    status, body = get(served, "/state.json", host)
    assert status == 200 and b"ER50 cell 3" in body, (host, status)
    assert get(served, "/stream", host, WS_HEADERS)[0] == 101
    assert served.log_lines(0.1) == []


def test_with_a_token_a_foreign_host_is_refused_before_the_token(tokened):
    assert get(tokened, f"/state.json?token={TOKEN}", "attacker.example")[0] == 421
    assert get(tokened, f"/state.json?token={TOKEN}", f"127.0.0.2:{tokened.port}")[0] == 200
    assert get(tokened, "/state.json?token=guess-77", "127.0.0.2")[0] == 401
    lines = tokened.log_lines()
    assert len(lines) == 2 and " 421 " in lines[0] and " 401 " in lines[1], lines
    for line in lines:
        assert TOKEN not in line and "guess-77" not in line and "?" not in line, line


# ------------------------------------------------------------------ malformed requests
HOST = b"Host: 127.0.0.2\r\n"
MALFORMED = {
    "bad request line": b"GET /?token=%T HTTP/1.1 junk\r\n" + HOST + b"\r\n",
    "bad method": b"G@T /?token=%T HTTP/1.1\r\n" + HOST + b"\r\n",
    "bad version": b"GET /?token=%T HTTP/9.Q\r\n" + HOST + b"\r\n",
    "invalid header name": b"GET /state.json?token=%T HTTP/1.1\r\n" + HOST + b"Bad Name: x\r\n\r\n",
    "control character in a header": b"GET /?token=%T HTTP/1.1\r\n" + HOST + b"X: a\x01b\r\n\r\n",
    "huge header": b"GET /?token=%T HTTP/1.1\r\n" + HOST + b"X-Big: " + b"a" * 20000 + b"\r\n\r\n",
    "huge request line": b"GET /?token=%T" + b"a" * 20000 + b" HTTP/1.1\r\n" + HOST + b"\r\n",
    "too many headers": b"GET /?token=%T HTTP/1.1\r\n" + HOST
    + b"".join(b"X-%d: 1\r\n" % k for k in range(200)) + b"\r\n",
    "bad percent-encoding in the path": b"GET /static/%zz?token=%T HTTP/1.1\r\n" + HOST
    + b"Connection: close\r\n\r\n",
    "bad percent-encoding in the query": b"GET /state.json?token=%T%G1 HTTP/1.1\r\n" + HOST
    + b"Connection: close\r\n\r\n",
    "TLS on the plain port": b"\x16\x03\x01\x00\xa5\x01\x00\x00\xa1\x03\x03" + b"%T" * 4,
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_request_is_one_line_without_the_query(tokened, case):
    status, _ = exchange(tokened, MALFORMED[case].replace(b"%T", TOKEN.encode()), 3.0)
    assert status == 400, case
    lines = tokened.log_lines()
    assert len(lines) == 1, lines
    assert " 400 " in lines[0] and "monitor: " in lines[0]
    assert TOKEN not in lines[0] and "token=" not in lines[0] and "?" not in lines[0], lines[0]
    assert "Traceback" not in lines[0]


def test_a_flood_of_bad_requests_is_bounded_in_the_log():
    monitor = LoggedMonitor()
    try:
        started = time.monotonic()
        for _ in range(BURST_LINES + 100):
            exchange(monitor, b"GET / HTTP/1.1 junk\r\n\r\n", 3.0)
        seconds = time.monotonic() - started
        time.sleep(0.5)  # a line after the flood says how many more were left out
        exchange(monitor, b"G@T / HTTP/1.1\r\n\r\n", 3.0)
        lines = monitor.log_lines()
    finally:
        monitor.stop()
    assert len(lines) <= BURST_LINES + LINES_PER_S * (seconds + 1) + 1, (len(lines), seconds)
    left_out = sum(int(line.rsplit("(", 1)[1].split()[0]) for line in lines
                   if line.endswith("more not logged)"))
    assert left_out > 0 and len(lines) + left_out == BURST_LINES + 101


def test_the_loggers_write_one_line_and_never_a_traceback():
    stream = io.StringIO()
    refusals, server = request_loggers(stream)
    try:
        raise ValueError(f"a bug holding {TOKEN}")
    except ValueError as exc:
        server.exception("Error handling request from %s", "127.0.0.1", exc_info=exc)
        loop_exception_handler(refusals)(None, {"message": "Task exception", "exception": exc})
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2, lines
    assert lines[0].endswith("monitor: 500 a request from 127.0.0.1 failed: ValueError")
    assert lines[1].endswith("monitor: Task exception: ValueError")
    assert TOKEN not in stream.getvalue() and "Traceback" not in stream.getvalue()
    for logger in (refusals, server):
        logger.handlers.clear()
        logger.setLevel(logging.NOTSET)
