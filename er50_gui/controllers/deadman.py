"""The deadman heartbeat: a hold-to-run control counts as held only while the window beats.

No tkinter here. A press and a release are Tk events: a release queued behind a
busy event loop (a slow render, a dialog, 3 s at start-up have been seen) is a
release seen late, and the robot keeps moving for that long. A pendant's enabling
device answers this with a signal that must keep coming; so does this. While a
control is held (the enabling key or button, a held jog, Guide) the window beats
from its own event loop every :data:`BEAT_S` (:meth:`Deadman.beat`, an ``after``
tick: a stalled loop stops beating), and the side that moves watches the last beat:

* the runner's streaming worker, for automatic motions in T1 and T2 and held jogs
  (:meth:`Deadman.stalled_s` at every sample): the output is stopped as the release
  would stop it;
* the output's child, for hand guiding: the beat goes to it as a shared monotonic
  timestamp (``ProcessOutput.beat``, the way ``hold_hand`` goes), and a beat older than
  the timeout lets the hand go.

A beat older than :data:`TIMEOUT_S` is a release. The control stays released: when
the loop comes back, its next beat (or the worker's word, whichever the loop takes
first) releases every held control the way its own release does and says why; the
operator presses again. Until the window's first beat nothing is watched: a
script or a test driving the controllers without a window has no heartbeat.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from er50_gui.controllers.operator_log import Level, OperatorLog

BEAT_S = 0.05  # the window's beat period [s]
# A beat older than this is a release [s]: five missed beats, so a window slowed by a
# render or a loaded machine (beats 100 ms apart are seen on 2 shared CPUs) is not taken
# for a stalled one, and twelve times under the 3 s stall seen at start-up. With T1's
# 250 mm/s, the arm runs on at most 62 mm before its controlled stop begins.
TIMEOUT_S = 0.25


@dataclass
class _Hold:
    release: Callable[[], None]  # what the control's own release does
    on_beat: Callable[[float], None] | None  # the beat passed on (the output's child)


class Deadman:
    """The heartbeat of every hold-to-run control (see the module docstring)."""

    def __init__(self, log: OperatorLog, clock: Callable[[], float] = time.monotonic,
                 timeout_s: float = TIMEOUT_S):
        self.log = log
        self._clock = clock
        self.timeout_s = timeout_s
        self._holds: dict[str, _Hold] = {}
        self.last_beat_s: float | None = None  # None: no window beats, nothing is watched

    @property
    def armed(self) -> bool:
        """A window beats: the held controls are watched."""
        return self.last_beat_s is not None

    def held(self, name: str | None = None) -> bool:
        return bool(self._holds) if name is None else name in self._holds

    def hold(self, name: str, release: Callable[[], None],
             on_beat: Callable[[float], None] | None = None) -> None:
        """The control ``name`` went down (in the event loop: it answers, so this is a beat);
        ``release()`` is what its release does, ``on_beat(now_s)`` hears every beat."""
        self._holds[name] = _Hold(release, on_beat)
        if self.armed:
            self._beat_now(self._clock())

    def let_go(self, name: str) -> None:
        """The control ``name`` came up (or its motion ended): no longer watched."""
        self._holds.pop(name, None)

    def beat(self) -> None:
        """The window's tick: the loop answers. After a gap longer than the timeout every
        held control is released (it stays so until pressed again)."""
        now = self._clock()
        if self._holds and self.armed and now - self.last_beat_s > self.timeout_s:
            self.expire(now)
        self._beat_now(now)

    def stalled_s(self, now_s: float | None = None) -> float | None:
        """How long the window has not beaten, when that is longer than the timeout while a
        control is held; None otherwise. Thread-safe (read by the streaming worker)."""
        last = self.last_beat_s
        if last is None or not self._holds:
            return None
        age = (self._clock() if now_s is None else now_s) - last
        return age if age > self.timeout_s else None

    def expire(self, now_s: float | None = None) -> None:
        """Release every held control as its own release does, saying why (in the loop)."""
        if not self._holds or not self.armed:
            return
        gap_ms = 1000.0 * ((self._clock() if now_s is None else now_s) - self.last_beat_s)
        holds, self._holds = self._holds, {}
        self.log.say(Level.WARNING, f"The window stopped answering for {gap_ms:.0f} ms: "
                     f"released ({', '.join(holds)}); press again to go on.")
        for hold in holds.values():
            hold.release()

    def _beat_now(self, now: float) -> None:
        self.last_beat_s = now
        for hold in list(self._holds.values()):
            if hold.on_beat is not None:
                hold.on_beat(now)
