"""Pause, resume and stop requests for a running program, from another thread or a signal.

Plain attributes, polled by the runner; the requests are made from other threads
(the CLI's signal handlers only relay the signal to one: :mod:`cli.signal_relay`,
since a pause or a stop calls ``output.stop()``, which must not run inside the
output's lock on the thread that holds it). A pause or a stop brings the output's
stream to rest along its path (a pause within the joints' acceleration limits, a stop
the quickest they allow: :mod:`motion.stopping`) and tells the runner at once
(``on_halt``), so that the process (the arc) is off while the robot decelerates.
"""

from __future__ import annotations

from collections.abc import Callable

from motion.stopping import StopKind

# How often a paused run looks for resume or stop [s].
PAUSED_POLL_S = 0.02


class RunControl:
    def __init__(self):
        self.output = None  # the output streaming, brought to rest by a pause or a stop
        self.on_halt: Callable[[], None] | None = None  # the runner's: the process goes off
        self.pause_pending = False  # asked, not yet taken by the runner
        self.paused = False
        self.stop_requested = False
        self._resume = False

    def request_pause(self) -> None:
        if self.stop_requested or self.paused:
            return
        self._resume = False
        self.pause_pending = True
        self._halt(StopKind.PAUSE)

    def request_resume(self) -> None:
        """Ends a pause, or the one asked and not yet taken (said before any: nothing)."""
        if self.paused or self.pause_pending:
            self._resume = True

    def request_stop(self) -> None:
        self.stop_requested = True
        self._halt(StopKind.STOP)

    def _halt(self, kind: StopKind) -> None:
        if self.output is not None:
            self.output.stop(kind)
        if self.on_halt is not None:
            self.on_halt()

    def take_pause(self) -> None:
        """The runner has stopped for the pause."""
        self.pause_pending, self.paused = False, True

    def wait_resume(self, sleep) -> bool:
        """Hold until resume (True) or stop (False) is asked."""
        while not self.stop_requested:
            if self._resume:
                self.paused, self._resume = False, False
                return True
            sleep(PAUSED_POLL_S)
        self.paused = False
        return False

    def halted(self) -> bool:
        """Whether the runner should leave what it waits on (a pause or a stop asked)."""
        return self.pause_pending or self.stop_requested
