"""Seam tracking in the streaming loop: every sample corrected from the sensor's readings.

A :class:`SeamCorrection` is armed on an output (``SimOutput.track``): a
:class:`outputs.correction.StreamCorrection`, applied by the base class to each
sample of a stream before the safety gate, sample ``k`` corrected right after
sample ``k - 1`` was delivered, so the sensor's cost never makes it late
(bench/seam_bench.py). Per sample ``k``:

1. the sensor reads the seam with the robot where it is now (FK of the joints
   measured after the previous sample), the reading queued for the latency;
2. the readings now due go to the tracker (:mod:`motion.seam_tracking`), each
   as the seam's deviation from the programmed path at the arc length the sensor
   was looking at: ``root - (c - (tcp - tcp_planned))``, ``c`` the sensor's line
   point, ``tcp`` the TCP measured and ``tcp_planned`` the plan's at that sample;
3. the tracker's correction (world, [m]) moves the planned TCP position and
   the joints follow (:mod:`outputs.correction`).

When the tracker says LOST (the seam not seen for longer than the look-ahead)
``on_lost(step)`` is called (a program's RunControl stop: the arc off first,
then the output's stop), by default the output's own ``stop()``: the stream then
comes to rest along its path as any stop does (:mod:`motion.stopping`), its
stopping samples corrected by the tracker's correction braked to rest
(:meth:`SeamCorrection.stopping`). The stream's result then says why.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from motion.seam_tracking import (
    DEFAULT_LIMITS,
    SeamTracker,
    TrackingLimits,
    TrackStatus,
    TrackStep,
)
from outputs.correction import StreamCorrection
from outputs.seam_sensor import DelayLine, SensorConfig


class SeamCorrection(StreamCorrection):
    """The correction of every stream while armed; one tracker per stream."""

    name = "seam tracking"

    def __init__(self, model, config: SensorConfig, measure, robot_q: Callable[[], np.ndarray],
                 limits: TrackingLimits = DEFAULT_LIMITS,
                 on_lost: Callable[[TrackStep], None] | None = None):
        super().__init__(model, robot_q)
        self.config, self.limits = config, limits
        self.measure = measure  # (time_s, tcp_pose, travel) -> SeamReading
        self.on_lost = on_lost
        self.log: list[tuple[float, TrackStep]] = []  # (time, step) of the last stream
        self.readings: list = []  # the readings of the last stream
        self.lost: TrackStep | None = None  # set when the last stream stopped for it
        self._centres: dict[int, np.ndarray] = {}  # id(trajectory) -> its weave's centre

    def expect(self, trajectory, centre) -> None:
        """``trajectory`` (to be streamed next) weaves about ``centre`` (N, 3) [m], the
        programmed path: the readings are referred to it, so the weave rides on the
        corrected path instead of being read as the seam moving."""
        self._centres = {} if centre is None else {id(trajectory): np.asarray(centre, float)}

    # ------------------------------------------------------------ the law's hooks
    def _start(self, trajectory) -> None:
        q = np.asarray(trajectory.q, dtype=float)
        positions = self._centres.pop(id(trajectory), None)
        if positions is None or len(positions) != len(q):
            positions = self._poses[:, :3, 3]  # not woven (or not said): the TCP's own path
        self._centre = positions
        steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        self._s = np.concatenate([[0.0], np.cumsum(steps)])
        self._travel = _tangents(positions)
        self._tracker = SeamTracker(self.config.lookahead, self._period, self.limits)
        self._delay = DelayLine(self.config.latency)
        self.log, self.readings = [], []

    def offset(self, k: int, time_s: float) -> np.ndarray:
        self._read(time_s, k)
        step = self._tracker.step(float(self._s[k]), self._travel[k])
        self.log.append((time_s, step))
        if step.status is TrackStatus.LOST:
            self._lose(step)
        return step.correction

    def held(self, time_s: float) -> np.ndarray:
        step = self._tracker.hold()
        self.log.append((time_s, step))
        return step.correction

    def _state(self):
        return self._tracker.correction, self._tracker.velocity

    def _restore(self, state) -> None:
        self._tracker.correction, self._tracker.velocity = state

    def _on_lost(self, step) -> None:
        (self.on_lost or (lambda _step: self._stop()))(step)

    # ------------------------------------------------------------------ internals
    def _read(self, time_s: float, k: int) -> None:
        """A reading with the robot where it is, then those now due to the tracker."""
        q_now = self.robot_q()
        if q_now is not None and k > 0:
            pose = self.model.fk(q_now)
            reading = self.measure(time_s, pose, self._travel[k - 1])
            self.readings.append(reading)
            planned = self._centre[k - 1]  # where the sensor's line would be, unwoven
            deviation = None if not reading.found else \
                reading.root - (reading.line_point - (pose[:3, 3] - planned))
            self._delay.push(time_s, (float(self._s[k - 1]) + self.config.lookahead,
                                      deviation))
        for key, deviation in self._delay.ready(time_s):
            self._tracker.observe(key, deviation)


def _tangents(positions: np.ndarray) -> np.ndarray:
    """Unit travel directions per sample: central differences, at rest the nearest one's."""
    ahead = np.vstack([positions[1:], positions[-1:]]) - np.vstack([positions[:1],
                                                                    positions[:-1]])
    norms = np.linalg.norm(ahead, axis=1)
    moving = np.flatnonzero(norms > 1e-9)
    if len(moving) == 0:
        return np.tile([1.0, 0.0, 0.0], (len(positions), 1))
    nearest = moving[np.clip(np.searchsorted(moving, np.arange(len(positions))), 0,
                             len(moving) - 1)]
    return ahead[nearest] / norms[nearest][:, None]

