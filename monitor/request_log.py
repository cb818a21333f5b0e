"""The monitor's log (its stderr): one line a refused or malformed request, never a traceback.

A request's query may hold the token (``?token=``) and aiohttp's parse errors
quote the raw request, so no line carries either: a refusal names the method,
the path without its query and why; a malformed request only what was wrong
with it (the parser's fixed description, never its quote of the bytes). The
lines are bounded: a burst of :data:`BURST_LINES`, then :data:`LINES_PER_S` a
second; the rest are counted and said with the next line, so a flood of bad
requests cannot fill a disk.
"""

from __future__ import annotations

import logging
import re
import sys
import time

from aiohttp.http_exceptions import (
    BadHttpMethod,
    BadStatusLine,
    HttpProcessingError,
    InvalidHeader,
    InvalidURLError,
    LineTooLong,
)

BURST_LINES = 100
LINES_PER_S = 10
MAX_FIELD_CHARS = 120  # a path or a Host quoted in a line
# llhttp's own descriptions ("Invalid header value char"): words only, never request bytes
_REASON = re.compile(r"[A-Za-z][A-Za-z ,'-]{0,60}\Z")
_DESCRIPTIONS = (  # most specific first
    (BadHttpMethod, "bad method"),
    (BadStatusLine, "bad request line"),
    (InvalidURLError, "bad URL"),
    (LineTooLong, "a request line or header too long"),
    (InvalidHeader, "invalid header"),
)


def printable(text: str, limit: int = MAX_FIELD_CHARS) -> str:
    """``text`` for a log line: control and non-ASCII characters as ``?``, at most ``limit``."""
    shown = "".join(c if " " <= c <= "~" else "?" for c in text[:limit])
    return shown + ("..." if len(text) > limit else "")


def describe(exc: BaseException) -> str:
    """What was wrong with a request aiohttp could not parse, without quoting it."""
    if isinstance(exc, BadHttpMethod) and exc.message.startswith("Received HTTPS traffic"):
        return "TLS on this plain-HTTP port"
    for kind, text in _DESCRIPTIONS:
        if isinstance(exc, kind):
            return text
    if isinstance(exc, HttpProcessingError):
        reason = str(exc.message).split(":", 1)[0].strip()
        return reason.lower() if _REASON.match(reason) else "malformed request"
    return exc.__class__.__name__


class _OneLine(logging.Formatter):
    """A record as one line, its exception and stack never printed."""

    def __init__(self):
        super().__init__("%(asctime)s monitor: %(message)s", datefmt="%Y-%m-%dT%H:%M:%S")

    def format(self, record) -> str:
        record.exc_info, record.exc_text, record.stack_info = None, None, None
        return printable(super().format(record), 1000)

    def formatException(self, _exc_info) -> str:
        return ""


class _Bounded(logging.Filter):
    """A token bucket: :data:`BURST_LINES` at once, refilled at :data:`LINES_PER_S`; the
    next line after a refusal counts the lines left out."""

    def __init__(self, clock=time.monotonic):
        super().__init__()
        self._clock = clock
        self._tokens, self._at, self._left_out = float(BURST_LINES), clock(), 0

    def filter(self, record) -> bool:
        now = self._clock()
        self._tokens = min(BURST_LINES, self._tokens + (now - self._at) * LINES_PER_S)
        self._at = now
        if self._tokens < 1.0:
            self._left_out += 1
            return False
        self._tokens -= 1.0
        if self._left_out:
            record.msg = f"{record.getMessage()} ({self._left_out} more not logged)"
            record.args, self._left_out = None, 0
        return True


class _ServerRecords(logging.Filter):
    """aiohttp's request handler's records ("Error handling request from %s" with the
    parse error or a handler's exception) as one line each."""

    def filter(self, record) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        remote = record.args[0] if isinstance(record.args, tuple) and record.args else "?"
        if isinstance(exc, HttpProcessingError):
            record.msg, record.args = "%s malformed request from %s: %s", (exc.code or 400,
                                                                             remote, describe(exc))
            record.levelno, record.levelname = logging.WARNING, "WARNING"
        elif exc is not None:
            record.msg, record.args = "500 a request from %s failed: %s", (remote,
                                                                          describe(exc))
        return True


def request_loggers(stream=None) -> tuple[logging.Logger, logging.Logger]:
    """(the refusals' logger, aiohttp's request handler's): one bounded handler on
    ``stream`` (stderr), not passed on to the root logger."""
    handler = logging.StreamHandler(sys.stderr if stream is None else stream)
    handler.setFormatter(_OneLine())
    handler.addFilter(_Bounded())
    refusals = logging.getLogger("monitor.requests")
    server = logging.getLogger("monitor.requests.aiohttp")
    for logger in (refusals, server):
        logger.handlers.clear()
        logger.setLevel(logging.INFO)
        logger.propagate = False
    refusals.addHandler(handler)
    server.addHandler(handler)
    # aiohttp logs a bad method first on a connection at DEBUG (noise on the internet; here
    # the monitor's own port); its other DEBUG records need its debug flag, which is off.
    server.setLevel(logging.DEBUG)
    server.addFilter(_ServerRecords())
    return refusals, server


def loop_exception_handler(logger: logging.Logger):
    """For ``loop.set_exception_handler``: asyncio's unhandled errors as one line."""

    def handle(_loop, context) -> None:
        exc = context.get("exception")
        logger.error("%s%s", context.get("message", "error in the event loop"),
                     "" if exc is None else f": {describe(exc)}")

    return handle
