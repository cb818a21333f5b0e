"""The monitor's HTTP contract, on a real server process: read-only, no traversal, token, CSP.

No browser and no toolbox here (``python -m monitor`` imports neither), so
these run in a few seconds.
"""

from __future__ import annotations

import asyncio
import http.client
import socket
import subprocess

import aiohttp
import pytest
from monitor_fixtures import PYTHON, ROOT, start_monitor

from monitor.hub import MAX_VIEWERS

TOKEN = "s3cret-token"


def request(monitor, path: str, method: str = "GET", headers=None):
    """One request with ``path`` sent exactly as given (no client-side normalisation)."""
    connection = http.client.HTTPConnection(monitor.bind, monitor.port, timeout=5)
    try:
        connection.request(method, path, headers=headers or {})
        response = connection.getresponse()
        return response.status, dict(response.getheaders()), response.read()
    finally:
        connection.close()


def ws_status(monitor, query: str = "", headers=None) -> int:
    async def connect():
        async with aiohttp.ClientSession() as session:
            try:
                async with session.ws_connect(f"http://{monitor.bind}:{monitor.port}/stream"
                                              f"{query}", headers=headers or {}):
                    return 101
            except aiohttp.WSServerHandshakeError as exc:
                return exc.status
    return asyncio.run(connect())


@pytest.fixture(scope="module")
def token_monitor():
    """Bound to 127.0.0.2: loopback-range, but not 127.0.0.1, so it needs the token."""
    server = start_monitor("--token", TOKEN, bind="127.0.0.2")
    try:
        yield server
    finally:
        server.stop()


def test_the_page_and_its_files_carry_a_restrictive_csp(monitor):
    for path in ("/", "/static/monitor.js", "/static/monitor.css", "/state.json", "/nowhere"):
        status, headers, _ = request(monitor, path)
        assert status == (404 if path == "/nowhere" else 200), path
        csp = headers["Content-Security-Policy"]
        assert "default-src 'none'" in csp and "script-src 'self'" in csp, path
        assert "unsafe" not in csp
        assert headers["X-Content-Type-Options"] == "nosniff"
    assert request(monitor, "/", "HEAD")[0] == 200


@pytest.mark.parametrize("method", ["POST", "PUT", "DELETE", "PATCH", "OPTIONS"])
def test_only_reading_methods_are_served(monitor, method):
    for path in ("/", "/state.json", "/static/monitor.js", "/nowhere"):
        status, headers, _ = request(monitor, path, method)
        assert status == 405, (method, path)
        assert headers["Allow"] == "GET,HEAD"


@pytest.mark.parametrize("path", [
    "/static/../server.py", "/static/../../main.py", "/../main.py",
    "/static/%2e%2e/server.py", "/static/%2E%2E%2Fserver.py", "/static/..%2fserver.py",
    "/static/%2e%2e%2f%2e%2e%2fmain.py", "/static/..%5cserver.py", "/static//etc/passwd",
    "/static/%2fetc%2fpasswd", "/static/vendor/../../server.py", "/static/%252e%252e/server.py",
])
def test_no_file_outside_the_static_directory(monitor, path):
    status, _, body = request(monitor, path)
    assert status in (400, 404), (path, status)
    assert b"def serve" not in body and b"root:" not in body and b"COMMAND_MODULES" not in body


def test_other_binds_refuse_to_start_without_a_token():
    done = subprocess.run([PYTHON, "-m", "monitor", "--bind", "127.0.0.2", "--port", "18999"],
                          cwd=ROOT, capture_output=True, text=True, timeout=20)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--token" in lines[0] and "Traceback" not in done.stderr


def test_a_port_in_use_is_one_line_and_exit_2(monitor):
    for command in ([PYTHON, "-m", "monitor"], [PYTHON, "main.py", "monitor"]):
        done = subprocess.run([*command, "--port", str(monitor.port)], cwd=ROOT,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 2, command
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "in use" in lines[0], done.stderr
        assert "Traceback" not in done.stderr


def test_a_bind_that_fails_is_one_line_and_exit_2():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        done = subprocess.run([PYTHON, "-m", "monitor", "--bind", "192.0.2.1", "--token", "t",
                               "--port", "18998"], cwd=ROOT, capture_output=True, text=True,
                              timeout=20)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "cannot serve" in done.stderr


def test_with_a_token_every_request_needs_it(token_monitor):
    for path in ("/", "/static/monitor.js", "/state.json", "/nowhere"):
        assert request(token_monitor, path)[0] == 401, path
        assert request(token_monitor, f"{path}?token=wrong")[0] == 401, path
        assert request(token_monitor, path, headers={"X-Monitor-Token": TOKEN[:-1]})[0] == 401
        expected = 404 if path == "/nowhere" else 200
        assert request(token_monitor, f"{path}?token={TOKEN}")[0] == expected, path
        assert request(token_monitor, path, headers={"X-Monitor-Token": TOKEN})[0] == expected
    assert ws_status(token_monitor) == 401
    assert ws_status(token_monitor, f"?token={TOKEN}") == 101
    assert ws_status(token_monitor, headers={"X-Monitor-Token": TOKEN}) == 101


def test_the_page_gets_a_cookie_for_its_files_and_stream(token_monitor):
    status, headers, _ = request(token_monitor, f"/?token={TOKEN}")
    assert status == 200
    cookie = headers["Set-Cookie"]
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    pair = cookie.split(";")[0]
    assert request(token_monitor, "/static/monitor.js", headers={"Cookie": pair})[0] == 200
    assert ws_status(token_monitor, headers={"Cookie": pair}) == 101
    assert request(token_monitor, "/static/monitor.js",
                   headers={"Cookie": "er50_monitor_token=nope"})[0] == 401


def test_plain_requests_to_the_stream_leave_no_viewer_behind(monitor):
    for _ in range(MAX_VIEWERS + 6):  # not WebSocket handshakes: refused, never counted
        assert request(monitor, "/stream")[0] == 400
    assert ws_status(monitor) == 101


def test_other_sites_pages_cannot_read_the_state(monitor):
    """A page from another origin open in the operator's browser may connect to 127.0.0.1
    (WebSockets are not same-origin by default): it is refused; the monitor's own page is not."""
    here = f"http://{monitor.bind}:{monitor.port}"
    assert ws_status(monitor, headers={"Origin": "http://attacker.example"}) == 403
    assert request(monitor, "/state.json", headers={"Origin": "http://attacker.example"})[0] \
        == 403
    assert ws_status(monitor, headers={"Origin": here}) == 101
    assert request(monitor, "/state.json", headers={"Origin": here})[0] == 200
    assert request(monitor, "/state.json")[0] == 200  # no Origin: not from a page (curl)
