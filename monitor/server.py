"""The monitor's web server (aiohttp): the page, its files, the state stream; read-only.

Routes: ``/`` the page, ``/static/...`` its files (one directory, no
traversal: aiohttp's static resource resolves every name inside it),
``/stream`` the WebSocket of states, ``/state.json`` the latest state.
Only GET and HEAD are served (anything else is 405). Bound to 127.0.0.1
unless told otherwise; any other address needs a token, and with a token
every request must carry it (``?token=``, an ``X-Monitor-Token`` header,
or the cookie the page gets with its first request), else 401. A request
whose ``Host`` is not one of the monitor's names (:mod:`.hosts`) is 421,
whatever its route. Every response carries a Content-Security-Policy that
allows this origin only. Refusals and malformed requests are one line each
in the log, without the query (:mod:`.request_log`).
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import os
import re
import signal
import socket
import sys
from pathlib import Path

from aiohttp import WSMsgType, web

from errors import InputError
from monitor.channel import MAX_DATAGRAM_BYTES, channel_path, monitor_listening
from monitor.hosts import allowed_host, host_name, served_names
from monitor.hub import Hub
from monitor.launch import DEFAULT_PORT, port_number
from monitor.request_log import loop_exception_handler, printable, request_loggers

STATIC_DIR = Path(__file__).resolve().parent / "static"
DEFAULT_BIND = "127.0.0.1"
TOKEN_COOKIE = "er50_monitor_token"
TOKEN_HEADER = "X-Monitor-Token"
TOKEN_ENV = "ER50_MONITOR_TOKEN"
CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
       "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
READ_METHODS = ("GET", "HEAD")
NICENESS = 10  # added to the monitor process's niceness
_BAD_ESCAPE = re.compile(r"%(?![0-9A-Fa-f]{2})")


def check_bind(bind: str, token: str | None) -> None:
    if bind != DEFAULT_BIND and not token:
        raise InputError(f"--bind {bind}: serving on an address other than {DEFAULT_BIND} "
                         "needs --token TOKEN (every request must then carry it)")


def make_app(hub: Hub, token: str | None, names=frozenset({DEFAULT_BIND, "localhost"}),
             log=None) -> web.Application:
    """``names``: the ``Host`` names served (:func:`monitor.hosts.served_names`); ``log``
    the logger of the refusals (one line each)."""
    allowed = ", ".join(sorted(names))

    def refuse(request, error, why: str, text: str):
        if log is not None:
            path = request.raw_path.split("?", 1)[0]  # never the query: it may hold the token
            log.warning("%s %s %s from %s: %s", error.status_code, printable(request.method, 20),
                        printable(path), request.remote, why)
        kwargs = {"text": text} if error is not web.HTTPMethodNotAllowed else \
            {"method": request.method, "allowed_methods": READ_METHODS}
        raise error(headers=_headers(), **kwargs)

    @web.middleware
    async def guard(request, handler):
        host = request.headers.get("Host")
        if host_name(host) not in names:
            # A page of another site reaching this port under its own name (DNS rebinding)
            refuse(request, web.HTTPMisdirectedRequest, "no Host header" if host is None
                   else f"Host {printable(host)!r} is not served",
                   f"421: this monitor answers to {allowed} only (--allow-host NAME adds one)")
        if _BAD_ESCAPE.search(request.raw_path):
            refuse(request, web.HTTPBadRequest, "bad percent-encoding",
                   "400: a % in the address must be followed by two hex digits")
        if request.method not in READ_METHODS:
            refuse(request, web.HTTPMethodNotAllowed, "only GET and HEAD are served", "")
        origin = request.headers.get("Origin")
        if origin is not None and origin not in (f"http://{request.host}",
                                                 f"https://{request.host}"):
            # Another site's page in the operator's browser (WebSockets are not same-origin
            # by default): the cell's state is not for it.
            refuse(request, web.HTTPForbidden, f"Origin {printable(origin)!r} refused",
                   "403: this monitor serves its own page only")
        if token is not None and not _authorised(request, token):
            refuse(request, web.HTTPUnauthorized, "no token, or a wrong one",
                   "401: this monitor needs its token (?token=... or the X-Monitor-Token "
                   "header)")
        try:
            response = await handler(request)
        except web.HTTPException as exc:
            exc.headers.update(_headers())
            raise
        if not response.prepared:  # a WebSocket has sent its headers already
            response.headers.update(_headers())
        if token is not None and request.query.get("token") is not None:
            response.set_cookie(_cookie_name(request), token, httponly=True, samesite="Strict")
        return response

    async def page(_request):
        return web.FileResponse(STATIC_DIR / "index.html")

    async def state(_request):
        return web.Response(text=hub.full_state() or "{}", content_type="application/json")

    async def stream(request):
        if hub.full():
            raise web.HTTPServiceUnavailable(text="too many viewers")
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=1024)
        ws.headers.update(_headers())
        await ws.prepare(request)  # a request that is not a handshake ends here (400)
        viewer = hub.join()
        if viewer is None:  # others joined meanwhile
            await ws.close(message=b"too many viewers")
            return ws
        sender = asyncio.ensure_future(_send_loop(ws, viewer))
        try:
            async for message in ws:  # the page sends nothing; a message is ignored
                if message.type == WSMsgType.ERROR:
                    break
        finally:
            hub.leave(viewer)
            sender.cancel()
        return ws

    app = web.Application(middlewares=[guard])
    app.router.add_get("/", page)
    app.router.add_get("/state.json", state)
    app.router.add_get("/stream", stream)
    app.router.add_static("/static", STATIC_DIR, follow_symlinks=False, append_version=False)
    return app


async def _send_loop(ws, viewer) -> None:
    with contextlib.suppress(ConnectionError, asyncio.CancelledError):
        while not ws.closed:
            await ws.send_str(await viewer.next())


def _authorised(request, token: str) -> bool:
    given = (request.query.get("token") or request.headers.get(TOKEN_HEADER)
             or request.cookies.get(_cookie_name(request)) or "")
    return hmac.compare_digest(given.encode(), token.encode())


def _headers() -> dict:
    return {"Content-Security-Policy": CSP, "X-Content-Type-Options": "nosniff",
            "Referrer-Policy": "no-referrer", "Cache-Control": "no-store"}


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, hub: Hub):
        self.hub = hub

    def datagram_received(self, data, _address) -> None:
        self.hub.take(data)


def _bind_channel(path: Path) -> socket.socket:
    if monitor_listening(path):
        raise InputError(f"another monitor already reads the controller's state from {path}")
    path.unlink(missing_ok=True)  # left by a monitor that died
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 * MAX_DATAGRAM_BYTES)
    sock.bind(str(path))
    return sock


async def _serve(port: int, bind: str, token: str | None, names, started) -> None:
    hub = Hub()
    refusals, server_log = request_loggers()
    asyncio.get_running_loop().set_exception_handler(loop_exception_handler(refusals))
    # No access log (a query may hold the token): refusals and parse errors, one line each.
    runner = web.AppRunner(make_app(hub, token, names, refusals), access_log=None,
                           logger=server_log, handle_signals=False)
    await runner.setup()
    try:
        try:
            await web.TCPSite(runner, bind, port, reuse_address=False).start()
        except OSError as exc:
            reason = os.strerror(exc.errno) if exc.errno else str(exc)
            raise InputError(f"cannot serve on {bind}:{port}: {reason}") from None
        path = channel_path(port)
        sock = _bind_channel(path)
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(lambda: _Datagrams(hub), sock=sock)
        done = asyncio.Event()
        for signum in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(signum, done.set)
        started(f"http://{bind}:{port}/", path)
        try:
            await done.wait()
        finally:
            transport.close()
            path.unlink(missing_ok=True)
    finally:
        await runner.cleanup()


def serve(port: int = DEFAULT_PORT, bind: str = DEFAULT_BIND, token: str | None = None,
          allow_hosts=()) -> int:
    """Serve until SIGINT or SIGTERM; InputError (one line, exit 2) if it cannot start.
    ``allow_hosts``: names answered besides the bound address (``--allow-host``)."""
    check_bind(bind, token)
    names = served_names(bind, allow_hosts)

    def started(url, path):
        print(json.dumps({"monitor": url, "channel": str(path)}), flush=True)

    # The page is for people watching; the controller streaming on the same cores comes first.
    os.nice(NICENESS)
    asyncio.run(_serve(port, bind, token, names, started))
    return 0


def main(argv=None) -> int:
    """``python -m monitor``: the monitor alone, without the controller's imports."""
    from cli.common import EXIT_BAD_INPUT, ArgumentParser

    parser = ArgumentParser(prog="python -m monitor", description=__doc__.splitlines()[0])
    add_arguments(parser)
    try:
        args = parser.parse_args(argv)
        return serve(args.port, args.bind, args.token, args.allow_host)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def add_arguments(parser) -> None:
    parser.add_argument("--port", type=port_number, default=DEFAULT_PORT,
                        help=f"HTTP port (default {DEFAULT_PORT}); the controller publishes to "
                             "the channel of this port (--monitor PORT)")
    parser.add_argument("--bind", default=DEFAULT_BIND,
                        help=f"address to serve on (default {DEFAULT_BIND}; any other needs "
                             "--token)")
    parser.add_argument("--token", default=os.environ.get(TOKEN_ENV) or None,
                        help="every request must carry it: ?token=TOKEN once in the browser, "
                             f"or the {TOKEN_HEADER} header (default: ${TOKEN_ENV}, which "
                             "keeps it out of the process list)")
    parser.add_argument("--allow-host", type=allowed_host, action="append", default=[],
                        metavar="NAME",
                        help="also answer requests for this host name or address (the Host "
                             "header; repeatable): by default only the bound address, and "
                             "localhost on loopback")


def _cookie_name(request) -> str:
    """The token's cookie, one per port: browsers share cookies across a host's ports."""
    port = request.url.port or (443 if request.secure else 80)
    return f"{TOKEN_COOKIE}_{port}"
