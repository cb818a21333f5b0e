"""The local channel from a controller to its monitor: JSON datagrams on a UNIX socket.

One socket path per monitor port, in a directory only this user can enter.
The monitor binds it; a controller sends to it without ever blocking: a
datagram the monitor has no room for (it is slow, or not running) is
dropped, and the next one carries the state again. Datagrams keep messages
whole, so a reader never sees half a state.
"""

from __future__ import annotations

import json
import os
import socket
import stat
import tempfile
import time
from pathlib import Path

from errors import OutputError

MAX_DATAGRAM_BYTES = 64 * 1024  # a state with its path and trace stays well below this


def channel_dir() -> Path:
    """``$XDG_RUNTIME_DIR/er50-monitor-UID``, else the same in the temp dir: a directory of
    this user's with mode 0700 (another user could otherwise read or plant the channel);
    anything else there is an OutputError naming it, never used."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    base = Path(runtime) if runtime else Path(tempfile.gettempdir())
    directory = base / f"er50-monitor-{os.getuid()}"
    must = "must be a directory of this user's with mode 0700 (remove it, or set XDG_RUNTIME_DIR)"
    try:
        directory.mkdir(mode=0o700, exist_ok=True)
        found = directory.lstat()
    except OSError as exc:
        raise OutputError(f"the monitor's channel directory {directory}: "
                          f"{exc.strerror or exc}; it {must}") from None
    if not stat.S_ISDIR(found.st_mode) or found.st_uid != os.getuid() \
            or found.st_mode & 0o077:
        raise OutputError(f"the monitor's channel directory {directory} {must}")
    return directory


def channel_path(port: int) -> Path:
    """The socket the monitor serving HTTP on ``port`` reads its state from."""
    return channel_dir() / f"{port}.sock"


def monitor_listening(path: Path) -> bool:
    """True if a monitor has the channel bound (a datagram to it would be received)."""
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    try:
        probe.connect(str(path))
        return True
    except OSError:  # no file, or a file nobody reads (a monitor that died)
        return False
    finally:
        probe.close()


class Publisher:
    """Sends state dicts to the channel, at most ``rate_hz`` a second, never blocking.

    ``publish(state)`` returns True if the datagram left; False if it was
    throttled or dropped. ``force=True`` skips the throttle (the last state
    of a motion must not be lost to it).
    """

    def __init__(self, path: Path, rate_hz: float = 30.0, clock=time.monotonic):
        self.path = str(path)
        self.period_s = 1.0 / rate_hz
        self._clock = clock
        self._next_s = -float("inf")  # when the next state is due
        self.sent = 0
        self.dropped = 0
        self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self._socket.setblocking(False)

    def due(self) -> bool:
        return self._clock() >= self._next_s

    def publish(self, state: dict, force: bool = False) -> bool:
        if not force and not self.due():
            return False
        now = self._clock()
        # On a fixed schedule (calls at a sample rate would otherwise stretch the period),
        # restarted after a pause.
        self._next_s = self._next_s + self.period_s if now - self._next_s < self.period_s \
            else now + self.period_s
        data = json.dumps(state, separators=(",", ":"), allow_nan=False).encode()
        if len(data) > MAX_DATAGRAM_BYTES:
            raise ValueError(f"a monitor state of {len(data)} bytes; at most "
                             f"{MAX_DATAGRAM_BYTES} are sent")
        try:
            self._socket.sendto(data, self.path)
        except OSError:  # full (a slow monitor), or no monitor: this state is dropped
            self.dropped += 1
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        self._socket.close()
