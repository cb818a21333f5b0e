"""The collision check of a long trajectory, run ahead of its stream instead of before it.

Checking every sample before the first one goes out costs about 0.15 ms a
sample here (a 10 s move: 0.15 s before anything moves, a 60 s path: 1 s), a
delay an operator feels at every jog. So the stream checks the first
:data:`FIRST_CHECK_S` of a trajectory before its first sample, as before, and
the rest in this thread, chunk by chunk, while the first part plays; the
check runs some 50 times faster than real time here, so it stays ahead. No sample
is ever sent before it is checked: :meth:`CollisionAhead.wait` holds the
stream until the checker has passed that sample, and a collision found ahead
stops the stream before the colliding sample (REJECTED, holding the last
good position), as the gate stops at a bad sample.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable

import numpy as np

FIRST_CHECK_S = 0.1  # checked before the first sample [s of the trajectory]
CHUNK_SAMPLES = 50  # checked at a time ahead of the stream
WAIT_SLICE_S = 0.005  # how often a stream held by the check looks at its stop request


class StoppedWhileChecking(Exception):
    """The operator stopped the stream while it waited for the check to pass a sample."""


def first_checked(times, rate_hz: float) -> int:
    """How many samples are checked before the first one is sent."""
    return min(len(times), max(2, int(round(FIRST_CHECK_S * rate_hz)) + 1))


class CollisionAhead:
    """Checks samples ``start..`` of ``q`` in a thread; ``check(times, q)`` returns the first
    Collision (its index within what it was given) or None, and may raise."""

    def __init__(self, check: Callable, times, q, start: int):
        self._check = check
        self._times = np.asarray(times, dtype=float)
        self._q = np.asarray(q, dtype=float)
        self._checked = start  # samples [0, _checked) are collision-free
        self._found = None  # the Collision found ahead, indexed in the whole trajectory
        self._error: BaseException | None = None
        self._cancelled = False
        self._progress = threading.Condition()
        self._thread = threading.Thread(target=self._work, name="collision-ahead", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        count = len(self._q)
        while self._checked < count and not self._cancelled:
            a, b = self._checked, min(self._checked + CHUNK_SAMPLES, count)
            try:
                # From the last sample checked, so the motion between chunks is probed too.
                found = self._check(self._times[a - 1:b], self._q[a - 1:b])
            except BaseException as exc:  # noqa: BLE001 - handed to the stream, which fails
                with self._progress:
                    self._error = exc
                    self._progress.notify_all()
                return
            with self._progress:
                if found is not None:
                    self._found = dataclasses.replace(
                        found, sample_index=found.sample_index + a - 1)
                    self._checked = self._found.sample_index  # the samples before it are free
                    self._progress.notify_all()
                    return
                self._checked = b
                self._progress.notify_all()

    def wait(self, k: int, should_stop: Callable[[], bool]):
        """Return when sample k is checked; the Collision at or before it, else None.

        Raises the checker's own error, or StoppedWhileChecking.
        """
        with self._progress:
            while True:
                if self._error is not None:
                    raise self._error
                if self._found is not None and self._found.sample_index <= k:
                    return self._found
                if k < self._checked:
                    return None
                if should_stop():
                    raise StoppedWhileChecking
                self._progress.wait(WAIT_SLICE_S)

    def cancel(self) -> None:
        """Stop checking and wait for the thread (at most one chunk): the checker's PyBullet
        client is the output's, and the next check must find it to itself."""
        self._cancelled = True
        self._thread.join()
