"""Signals relayed to a helper thread: a handler only writes a byte and returns.

A Python signal handler runs on the main thread between two bytecodes, possibly
inside a lock that thread holds (an output's RLock in the middle of a state
change, which a re-entrant acquire would not refuse): it must not act there.
The handler writes the signal's number to a pipe (no lock, never blocks); a
daemon thread reads it and calls the action. The first SIGINT also puts
Python's own handler back, so a second Ctrl-C raises KeyboardInterrupt: the
operator can always interrupt, even an output whose ``open()`` blocks.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable


class SignalRelay:
    """``with SignalRelay({signal.SIGUSR1: pause, ...}):`` the actions run on a helper thread
    (main thread only: elsewhere signals cannot be handled, and nothing is installed)."""

    def __init__(self, actions: dict[int, Callable[[], None]]):
        self.actions = dict(actions)
        self._previous: dict[int, object] = {}
        self._fds: tuple[int, int] | None = None
        self._thread: threading.Thread | None = None

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        self._fds = os.pipe()
        os.set_blocking(self._fds[1], False)
        self._thread = threading.Thread(target=self._relay, args=(self._fds[0],), daemon=True,
                                        name="signal relay")
        self._thread.start()
        for signum in self.actions:
            self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc) -> bool:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous = {}
        if self._fds is not None:
            os.close(self._fds[1])  # the relay reads the end of the pipe and returns
            self._thread.join(5.0)
            os.close(self._fds[0])
            self._fds = None
        return False

    def _handler(self, signum, frame) -> None:
        if signum == signal.SIGINT:  # the next Ctrl-C interrupts, whatever blocks
            signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            os.write(self._fds[1], bytes([signum]))
        except OSError:  # a full pipe holds the same requests already
            pass

    def _relay(self, read_fd: int) -> None:
        while True:
            try:
                data = os.read(read_fd, 64)
            except OSError:
                return
            if not data:
                return
            for signum in data:
                self.actions[signum]()
