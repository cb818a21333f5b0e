"""The joints an output reads back, beside the commanded ones on the monitor's page.

An output tells its observer (``output.observe``, one at a time: the
recording's) of every reading: ``/joint_states`` in ROS 2 controller mode,
PyBullet's joint states for ``sim``. :class:`Observers` passes everything on
to the recorder, if any, and the readings to :class:`Readings` too, which
keeps only the latest (called from the output's reader thread: it never
blocks nor raises). A state then carries ``joints_source: "commanded"`` and,
once a reading came, ``readings``: where from, the joints [deg], the TCP
[mm], the largest difference to the commanded joints [deg] and the reading's
age [ms].
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

from units import m_to_mm, rad_to_deg

# What each output reads back, as the page names it.
SOURCES = {"ros2": "/joint_states", "sim": "PyBullet joint states"}


class Readings:
    def __init__(self, output: str, n: int, clock=time.monotonic):
        self.source = SOURCES.get(output, f"the {output} output")
        self.count = 0
        self._n = n
        self._clock = clock
        self._latest: tuple[np.ndarray, float] | None = None  # (q [rad], when [clock s])

    def on_reported(self, q, qd=None, effort=None, stamp_ns=None, header_ns=None) -> None:
        try:
            values = np.array(q, dtype=float)
        except (TypeError, ValueError):
            return
        if values.shape == (self._n,) and np.isfinite(values).all():
            self._latest = (values, self._clock())  # one assignment: read whole by publish
            self.count += 1

    def latest(self) -> np.ndarray | None:
        latest = self._latest
        return None if latest is None else latest[0]

    def state(self, model, commanded_q) -> dict:
        """``{"joints_source": "commanded", "readings": ...}`` (``readings`` None before the
        first reading)."""
        latest = self._latest
        if latest is None:
            return {"joints_source": "commanded", "readings": None}
        q, when = latest
        difference = np.abs(q - np.asarray(commanded_q, dtype=float))
        return {"joints_source": "commanded", "readings": {
            "source": self.source,
            "joints_deg": np.round(rad_to_deg(q), 6).tolist(),
            "tcp_mm": np.round(m_to_mm(model.fk(q)[:3, 3]), 4).tolist(),
            "difference_deg": round(float(rad_to_deg(difference.max())), 6),
            "age_ms": round(max(self._clock() - when, 0.0) * 1000.0, 1),
            "count": self.count}}


MAX_SEAM_POINTS = 400  # sent per state (evenly picked, the last kept)
SEAM_KEPT = 20000


class SeamOffsets:
    """The seam sensor's readings of a run (``on_seam``, from the output's stream thread:
    one append, never a wait nor a raise), for the page's offset plot: per reading its
    time from the first one [s] (its ``stamp_ns``, wall clock: the recording's log time),
    the root's lateral and height offset from the sensor's
    nominal line point [mm] (:class:`outputs.seam_sensor.SeamReading`, None when LOST)."""

    def __init__(self):
        self._kept: deque[tuple[float, float | None, float | None]] = deque(maxlen=SEAM_KEPT)
        self._first_s: float | None = None

    def on_seam(self, reading, stamp_ns=None) -> None:
        try:
            time_s = (time.time_ns() if stamp_ns is None else int(stamp_ns)) / 1e9
            if self._first_s is None:
                self._first_s = time_s
            found = bool(reading.found)
            self._kept.append((time_s - self._first_s,
                               float(m_to_mm(reading.lateral_m)) if found else None,
                               float(m_to_mm(reading.height_m)) if found else None))
        except (AttributeError, TypeError, ValueError):
            return

    def state(self) -> dict:
        """``{"seam_offsets": None}`` before the first reading, else ``t_s``, ``lateral_mm``,
        ``height_mm`` (None: LOST) of at most :data:`MAX_SEAM_POINTS` readings, evenly picked
        from all of the run's (the last kept), and ``count`` of them all."""
        kept = list(self._kept)
        if not kept:
            return {"seam_offsets": None}
        if len(kept) > MAX_SEAM_POINTS:
            kept = [kept[i] for i in np.linspace(0, len(kept) - 1, MAX_SEAM_POINTS)
                    .round().astype(int)]
        def mm(v):
            return None if v is None else round(v, 3)
        return {"seam_offsets": {"t_s": [round(t, 4) for t, _, _ in kept],
                                 "lateral_mm": [mm(v) for _, v, _ in kept],
                                 "height_mm": [mm(v) for _, _, v in kept],
                                 "count": len(self._kept)}}


class Observers:
    """An output's one observer: the recorder's methods (when there is one), the readings
    to :class:`Readings` as well, the seam sensor's to :class:`SeamOffsets` (if given)."""

    def __init__(self, recorder, readings: Readings, seam: SeamOffsets | None = None):
        self.recorder, self.readings, self.seam = recorder, readings, seam

    def on_seam(self, reading, stamp_ns=None) -> None:
        stamp_ns = time.time_ns() if stamp_ns is None else stamp_ns  # one time for both
        if self.seam is not None:
            self.seam.on_seam(reading, stamp_ns)
        on_seam = getattr(self.recorder, "on_seam", None)
        if on_seam is not None:
            on_seam(reading, stamp_ns)

    def on_plan(self, trajectory) -> None:
        if self.recorder is not None:
            self.recorder.on_plan(trajectory)

    def on_command(self, index, q, qd=None, stamp_ns=None) -> None:
        if self.recorder is not None:
            self.recorder.on_command(index, q, qd, stamp_ns)

    def on_reported(self, q, qd=None, effort=None, stamp_ns=None, header_ns=None) -> None:
        self.readings.on_reported(q)
        if self.recorder is not None:
            self.recorder.on_reported(q, qd, effort, stamp_ns, header_ns)

    def on_event(self, level, text, kind="message", fields=None, stamp_ns=None) -> None:
        if self.recorder is not None:
            self.recorder.on_event(level, text, kind, fields, stamp_ns)
