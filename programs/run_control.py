"""Pause, resume and stop requests for a running program, from any thread or a signal's relay.

Plain flags, taken by the engine (:mod:`programs.execution`) at its next poll; the
requests come from the window's Tk thread, the CLI's typed commands or its signals
(relayed to a thread: :mod:`cli.signal_relay`, since a halt calls ``output.stop()``,
which must not run inside the output's lock on the thread that holds it). A pause or
a stop acts at once: the process (the arc) goes off (``on_halt``) and the motion is
brought to rest along its path (``halt_motion``: a pause within the joints'
acceleration limits, a stop the quickest they allow, :mod:`motion.stopping`).
"""

from __future__ import annotations

from collections.abc import Callable

from motion.stopping import StopKind


class RunControl:
    def __init__(self):
        self.halt_motion: Callable[[StopKind], None] | None = None  # the engine's port's
        self.on_halt: Callable[[], None] | None = None  # the engine's: the process goes off
        self.pause_pending = False  # asked, not yet taken by the engine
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
        if self.on_halt is not None:
            self.on_halt()  # the torch first: it is out before the deceleration begins
        if self.halt_motion is not None:
            self.halt_motion(kind)

    def take_pause(self) -> None:
        """The engine holds for the pause."""
        self.pause_pending, self.paused = False, True

    def take_resume(self) -> bool:
        """Whether resume was asked while holding (then the hold ends)."""
        if self.paused and self._resume and not self.stop_requested:
            self.paused, self._resume = False, False
            return True
        return False

    def halted(self) -> bool:
        """Whether the engine should leave what it waits on (a pause or a stop asked)."""
        return self.pause_pending or self.stop_requested
