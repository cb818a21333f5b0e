"""Real-time pacing of timed samples against a monotonic clock.

Each sample k is due at ``start + (times[k] - times[0])`` on the clock, an
absolute deadline: a late wake-up or a slow sample (late by less than one
period) never shifts the samples after it, so there is no drift over a long
trajectory. A sample later than one period (a stall: the machine or the
output hung) is sent at once and the rest of the schedule is re-anchored on
it, shifted by the lateness: the samples after a stall keep their spacing
instead of going out back to back to catch up (a burst is a speed jump
downstream). The shift and the count are reported. Waiting is done in
slices of at most ``MAX_SLICE_S`` and the stop request is checked between
slices and before every sample, so a stop takes effect within one sample
period (or one slice, whichever is shorter).

``time.sleep`` wakes up late by up to a few milliseconds on a loaded machine
(the scheduler's latency), so the default :func:`precise_sleep` sleeps to
:data:`SPIN_S` before the end and polls the monotonic clock for the rest,
yielding the GIL on every poll so that the process's other threads are not
held up: interval jitter p99 drops from about 1.5 ms to about 0.35 ms at
250 Hz on this project's 2-core machine, for at most SPIN_S of CPU per sample.

A simulation (or the none output) can also be run "as fast as possible" (:class:`Pace`
``FAST``, offline checking as RobotStudio offers it): the same samples at the same stream
times, paced on a :class:`VirtualClock` that a wait advances at once instead of sleeping.
Nothing the simulation computes depends on wall time (its physics steps to each sample's
time, its sensors' latency counts in stream time), so a fast run gives the real one's
samples.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass

MAX_SLICE_S = 0.02
SPIN_S = 0.001


def precise_sleep(seconds: float) -> None:
    """Sleep ``seconds`` [s], the last SPIN_S by polling time.monotonic for a punctual wake-up."""
    end = time.monotonic() + seconds
    if seconds > SPIN_S:
        time.sleep(seconds - SPIN_S)
    while time.monotonic() < end:
        time.sleep(0)  # releases the GIL: other threads run, the wake-up stays punctual


class Pace(enum.Enum):
    """How an output that drives nothing real (none, sim) paces its streams."""

    REAL = "real"  # each sample at its time on the monotonic clock (an operator watches)
    FAST = "fast"  # as fast as computed, on a VirtualClock (offline checking)


class VirtualClock:
    """A monotonic clock [s] that only :meth:`sleep` advances (at once): :func:`run_paced`
    on it emits every sample in order with no wall time spent waiting."""

    def __init__(self, now: float = 0.0):
        self.now = float(now)

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += max(float(seconds), 0.0)
        time.sleep(0)  # releases the GIL: a stop asked from another thread gets in


class Pacing(enum.Enum):
    COMPLETED = "completed"  # every sample was emitted
    STOPPED = "stopped"  # should_stop() turned true before the last sample


@dataclass(frozen=True)
class PacingResult:
    outcome: Pacing
    emitted: int  # samples emitted
    late: int  # samples emitted more than one period after their deadline
    max_lateness_s: float
    shifted_s: float = 0.0  # how far the schedule was shifted after stalls [s]
    origin: tuple[float, float] | None = None  # (clock, time) the schedule was anchored on


def run_paced(times, emit: Callable[[int], None], should_stop: Callable[[], bool],
              clock: Callable[[], float], sleep: Callable[[float], None], *,
              period: float | None = None,
              origin: tuple[float, float] | None = None) -> PacingResult:
    """Call ``emit(k)`` for each k at its deadline, until done or ``should_stop()``.

    An exception from ``emit`` ends the pacing and propagates to the caller.

    A sample later than one period re-anchors the schedule (see the module docstring).
    ``times`` [s] must be increasing: a sequence, or an iterator advanced just before
    its sample's wait (a sample computed lazily is ready at its deadline). ``period``
    [s]: the nominal sample period (default: from a sequence's ends). ``origin``: the
    ``origin`` of an earlier pacing's result, to go on with its schedule (default: the
    first sample is due now). ``clock`` is monotonic [s]; ``sleep`` takes seconds (both
    injected so tests can drive a virtual clock).
    """
    if period is None:
        count = len(times)
        period = (times[-1] - times[0]) / (count - 1) if count > 1 else 0.0
    start, t0 = (None, 0.0) if origin is None else origin
    late = 0
    max_lateness = 0.0
    shifted = 0.0
    emitted = 0
    for time_k in times:
        if start is None:
            start, t0 = clock(), float(time_k)
        deadline = start + (float(time_k) - t0)
        while True:
            if should_stop():
                return PacingResult(Pacing.STOPPED, emitted, late, max_lateness, shifted,
                                    (start, t0))
            remaining = deadline - clock()
            if remaining <= 0:
                break
            sleep(min(remaining, MAX_SLICE_S))
        lateness = -remaining
        max_lateness = max(max_lateness, lateness)
        if period > 0 and lateness > period:
            late += 1
            start += lateness  # re-anchor: the next samples keep their spacing after this one
            shifted += lateness
        emit(emitted)
        emitted += 1
    return PacingResult(Pacing.COMPLETED, emitted, late, max_lateness, shifted,
                        None if start is None else (start, t0))
