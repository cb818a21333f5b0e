"""The deadman heartbeat: a hold-to-run control counts as held only while the window beats.

No tkinter here. A press and a release are Tk events: a release queued behind a
busy event loop (a slow render, a dialog, 3 s at start-up have been seen) is a
release seen late, and the robot keeps moving for that long. A pendant's enabling
device answers this with a signal that must keep coming; so does this. While a
control is held (the enabling key or button, a held jog, Guide) the window beats
from its own event loop every :data:`BEAT_S` (:meth:`Deadman.beat`, an ``after``
tick: a stalled loop stops beating), and the side that moves watches the last beat:

* the runner's streaming worker, for automatic motions in T1 and T2 and held jogs
  (:meth:`Deadman.stalled_s` at every sample, counted from the stream's start: a loop
  starved while the worker planned moved nothing): the output is stopped as the
  release would stop it;
* the output's child, for hand guiding: the beat goes to it as a shared monotonic
  timestamp (``ProcessOutput.beat``, the way ``hold_hand`` goes), and a beat older than
  the timeout lets the hand go.

A beat older than :data:`TIMEOUT_S` is a release. The control stays released: when
the loop comes back, the runner's next poll (:meth:`Deadman.take_stall` tells it how
long the loop was gone) releases every held control the way its own release does
and says why (:meth:`Deadman.expire`), when the mover let go meanwhile; the operator
presses again. A stall while nothing held moved releases nothing: a queued release
is then merely late. Until the window's first beat nothing is watched: a script or a
test driving the controllers without a window has no heartbeat.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from er50_gui.controllers.operator_log import Level, OperatorLog

BEAT_S = 0.05  # the window's beat period [s]
# A beat older than this is a release [s]: six missed beats, so a window slowed by a
# render is not taken for a stalled one (while guiding under Xvfb at a load of 7 on 2
# CPUs, a few beats in a thousand came 0.2-0.30 s apart: there a release is taken, and
# the operator presses again), and ten times under the 3 s stall seen. With
# T1's 250 mm/s the arm runs on at most 75 mm before its controlled stop begins (not
# 750 mm for a 3 s stall).
TIMEOUT_S = 0.3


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
        self._missed_s: float | None = None  # the longest gap a beat saw, until taken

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
        """The window's tick: the loop answers. A gap longer than the timeout while a
        control was held is kept for :meth:`take_stall`."""
        now = self._clock()
        if self._holds and self.armed and now - self.last_beat_s > self.timeout_s:
            self._missed_s = max(self._missed_s or 0.0, now - self.last_beat_s)
        self._beat_now(now)

    def stalled_s(self, since_s: float | None = None) -> float | None:
        """How long the window has not beaten (counted from ``since_s`` when that is later
        [s]), when that is longer than the timeout while a control is held; None
        otherwise. Thread-safe (read by the streaming worker)."""
        last = self.last_beat_s
        if last is None or not self._holds:
            return None
        age = self._clock() - (last if since_s is None else max(last, since_s))
        return age if age > self.timeout_s else None

    def take_stall(self) -> float | None:
        """The longest the loop was gone past the timeout while a control was held, since
        last taken (up to now, when it is still gone) [s]; None: it answered in time."""
        now_gone = self.stalled_s()
        missed, self._missed_s = self._missed_s, None
        if missed is None and now_gone is None:
            return None
        return max(missed or 0.0, now_gone or 0.0)

    def now(self) -> float:
        """The deadman's clock [s] (the runner's; a stream's start is read on it)."""
        return self._clock()

    def expire(self, gap_s: float) -> None:
        """Release every held control as its own release does, saying why: the window was
        gone for ``gap_s`` [s] (in the loop)."""
        if not self._holds:
            return
        gap_ms = 1000.0 * gap_s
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
