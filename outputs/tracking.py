"""Seam tracking in the streaming loop: every sample corrected from the sensor's readings.

A :class:`SeamCorrection` is armed on an output (``SimOutput.track``): a
:class:`outputs.correction.StreamCorrection`, applied by the base class to each
sample of a stream before the safety gate (the gate checks the corrected sample:
the joints' limits, speeds and steps), sample ``k`` corrected right after sample
``k - 1`` was delivered, so the sensor's cost never makes it late
(bench/seam_bench.py). Only the streams announced by :meth:`SeamCorrection.expect`
(a program's MoveL/MoveC) are corrected; one tracker goes on over the announced motions
that continue one another (:meth:`SeamCorrection.continuing`). Per sample ``k``:

1. the sensor reads the seam with the robot where it is now (the TCP: FK of the
   joints measured after the previous sample, times the motion's tool), the reading
   queued for the latency;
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

import copy
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from motion.seam_tracking import (
    DEFAULT_LIMITS,
    SeamTracker,
    TrackingLimits,
    TrackStatus,
    TrackStep,
)
from outputs.correction import StreamCorrection, joints_at
from outputs.seam_sensor import DelayLine, SensorConfig


@dataclass(frozen=True)
class TrackedPause:
    """Seam tracking as a tracked stream left it at rest for a pause: what a resume goes
    on from (:meth:`SeamCorrection.resume`, :func:`programs.resume.paused_in_motion`)."""

    tracker: SeamTracker  # a copy as it was at rest: its readings, the correction held
    offsets: np.ndarray  # (N, 3) each plan sample's correction as corrected [m, world]
    s: np.ndarray  # (N,) each plan sample's arc length along the tracked path [m]
    status: TrackStatus  # the tracker's at the last plan sample it corrected
    message: str  # its sentence then

    @property
    def trusted(self) -> bool:
        """Whether the torch was on the seam seen: not bridging a gap, not lost."""
        return self.status not in (TrackStatus.BRIDGING, TrackStatus.LOST)


class SeamCorrection(StreamCorrection):
    """The correction of the announced streams while armed; one tracker from the first of
    them over those that continue it."""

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
        # id(trajectory) -> (its weave's centre or None, the model's tool -> TCP) of the
        # motion to be streamed next (expect); any other stream goes through uncorrected
        self._expected: dict[int, tuple[np.ndarray | None, np.ndarray]] = {}
        self._continuing: tuple[int, np.ndarray] | None = None  # (id, joint shift)
        self._tracker: SeamTracker | None = None  # from track on, across following motions
        self._s_end = 0.0  # the arc length at the end of the last tracked stream [m]
        self._offsets = np.zeros((0, 3))  # the stream's plan samples' corrections (paused)
        self._last_step: TrackStep | None = None  # of the last plan sample corrected

    def expect(self, trajectory, centre, tool=None) -> None:
        """``trajectory`` (a MoveL's or MoveC's, to be streamed next) is tracked: its TCP is
        ``fk(q) @ tool`` (4, 4) (the model's tool frame -> the program's TCP; None: the
        model's own), and it weaves about ``centre`` (N, 3) [m], the programmed TCP path
        (None: not woven): the readings are referred to it, so the weave rides on the
        corrected path instead of being read as the seam moving. Streams not expected
        (a regain, a MoveJ) go through uncorrected."""
        self._expected = {id(trajectory): (None if centre is None else
                                           np.asarray(centre, float),
                                           np.eye(4) if tool is None else
                                           np.asarray(tool, float))}

    def continuing(self, trajectory):
        """``trajectory`` as it is to be streamed: when it starts where the last tracked one
        was planned to end while the robot is held off that by the correction, the same
        trajectory moved by the held joint correction (it starts where the robot is, for
        the gate; its samples are corrected from the plan's, the tracker going on);
        otherwise ``trajectory`` itself (a fresh start: the tracker begins again there)."""
        if id(trajectory) not in self._expected or self._last_q is None \
                or not self._dq.any():
            return trajectory
        q = np.asarray(trajectory.q, dtype=float)
        if np.abs(q[0] + self._dq - self._last_q).max() > 1e-9:
            return trajectory
        moved = dataclasses.replace(trajectory, q=q + self._dq)
        self._expected[id(moved)] = self._expected.pop(id(trajectory))
        self._continuing = (id(moved), self._dq.copy())
        return moved

    def paused(self) -> TrackedPause | None:
        """The tracking as the last stream left it at rest (a pause's stop), for the
        resume to go on from; None when that stream was not tracked."""
        if not self._active or self._tracker is None or self._last_step is None:
            return None
        return TrackedPause(copy.deepcopy(self._tracker), self._offsets.copy(),
                            self._s.copy(), self._last_step.status, self._last_step.message)

    def resume(self, state: TrackedPause, correction, s_m: float, nominal_pose,
               q) -> np.ndarray:
        """Go on from a pause (``state``) once the robot regained a point of the paused
        stream's corrected path (:class:`programs.resume.TrackedRegain`): its correction
        (3,) [m], its arc length ``s_m`` [m] and its pose on the programmed path
        ``nominal_pose`` (4, 4), the robot at rest there at joints q [rad]. The tracker
        goes on as the pause left it, its readings kept, its correction that of the
        point, at rest (the acceleration bound holds from there). The joints [rad]
        returned put the TCP on the programmed path there: the rest, planned from them,
        is the stream that continues (:meth:`continuing`)."""
        tracker = copy.deepcopy(state.tracker)
        tracker.correction = np.array(correction, dtype=float)
        tracker.velocity = np.zeros(3)
        self._tracker, self._delay = tracker, DelayLine(self.config.latency)
        self._s_end = float(s_m)
        q = np.asarray(q, dtype=float)
        planned = joints_at(self.model, np.asarray(nominal_pose, dtype=float), q)
        self._dq, self._last_q = q - planned, q.copy()
        return planned

    # ------------------------------------------------------------ the law's hooks
    def _applies(self, trajectory) -> bool:
        self.log, self.readings = [], []
        expected = self._expected.pop(id(trajectory), None)
        if expected is None:  # not a tracked motion: the next one starts afresh
            self._tracker, self._continuing = None, None
            return False
        self._centre_given, self._tool = expected
        return True

    def _carried(self, trajectory) -> np.ndarray | None:
        continuing, self._continuing = self._continuing, None
        if continuing is None or continuing[0] != id(trajectory) or self._tracker is None:
            return None
        return continuing[1]

    def _start(self, trajectory) -> None:
        positions = self._centre_given
        if positions is None or len(positions) != len(self._poses):
            # not woven (or not said): the TCP's own path
            positions = (self._poses @ self._tool)[:, :3, 3]
        self._centre = positions
        steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        start = self._s_end if self.continues else 0.0
        self._s = start + np.concatenate([[0.0], np.cumsum(steps)])
        self._s_end = float(self._s[-1])
        self._travel = _tangents(positions)
        self._offsets = np.full((len(positions), 3), np.nan)
        self._last_step = None
        if not self.continues:
            self._tracker = SeamTracker(self.config.lookahead, self._period, self.limits)
            self._delay = DelayLine(self.config.latency)
        # else on from the motion before: the held correction, the readings in flight

    def offset(self, k: int, time_s: float) -> np.ndarray:
        self._read(time_s, k)
        step = self._tracker.step(float(self._s[k]), self._travel[k])
        self.log.append((time_s, step))
        self._offsets[k], self._last_step = step.correction, step
        if step.status is TrackStatus.LOST:
            self._lose(step)
        return step.correction

    def held(self, time_s: float) -> np.ndarray:
        step = self._tracker.hold()
        self.log.append((time_s, step))
        return step.correction

    def _state(self):
        return self._tracker.correction, self._tracker.velocity, self._last_step

    def _restore(self, state) -> None:
        self._tracker.correction, self._tracker.velocity, self._last_step = state

    def _on_lost(self, step) -> None:
        (self.on_lost or (lambda _step: self._stop()))(step)

    # ------------------------------------------------------------------ internals
    def _read(self, time_s: float, k: int) -> None:
        """A reading with the robot where it is, then those now due to the tracker."""
        q_now = self.robot_q()
        if q_now is not None and k > 0:
            pose = self.model.fk(q_now) @ self._tool  # the TCP: the sensor is the tool's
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

