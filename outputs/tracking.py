"""Seam tracking in the streaming loop: every sample corrected from the sensor's readings.

A :class:`SeamCorrection` is armed on an output (``SimOutput.track``) and
applied by the base class to each sample of a stream, before the safety gate
(:meth:`outputs.base.Output._run`): the gate checks the corrected sample (the
joints' limits, speeds and steps) as it would any other. Sample ``k`` is
corrected right after sample ``k - 1`` was delivered (:meth:`SeamCorrection.prepare`),
while the stream waits for its deadline, so the sensor's cost never makes it
late (bench/seam_bench.py). Only the streams announced by :meth:`SeamCorrection.expect`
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
   the joints follow by Newton steps on the Jacobian from the previous sample's
   joint correction, until the pose is within 1 nm (one step, as a correction
   changes by a few tenths of a millimetre at most between samples; at most
   three, the residual within :data:`MAX_RESIDUAL_M` or an error).

When the tracker says LOST (the seam not seen for longer than the look-ahead)
``on_lost(step)`` is called (a program's RunControl stop: the arc off first,
then the output's stop), by default the output's own ``stop()``: the stream then
comes to rest along its path as any stop does (:mod:`motion.stopping`), its
stopping samples corrected by the tracker's correction braked to rest
(:meth:`SeamCorrection.stopping`). The stream's result then says why.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from errors import OutputError
from motion.seam_tracking import (
    DEFAULT_LIMITS,
    SeamTracker,
    TrackingLimits,
    TrackStatus,
    TrackStep,
)
from outputs.seam_sensor import DelayLine, SensorConfig

# A corrected sample's TCP farther than this from its target is an error [m].
MAX_RESIDUAL_M = 1e-6
NEWTON_STEPS = 3  # at most; one is enough from the previous sample's joint correction
CONVERGED = 1e-9  # [m, rad]: no further step


class SeamCorrection:
    """The correction of every stream while armed; one tracker per stream."""

    def __init__(self, model, config: SensorConfig, measure, robot_q: Callable[[], np.ndarray],
                 limits: TrackingLimits = DEFAULT_LIMITS,
                 on_lost: Callable[[TrackStep], None] | None = None):
        self.model, self.config, self.limits = model, config, limits
        self.measure = measure  # (time_s, tcp_pose, travel) -> SeamReading
        self.robot_q = robot_q  # the joints now [rad]
        self.on_lost = on_lost
        self.log: list[tuple[float, TrackStep]] = []  # (time, step) of the last stream
        self.readings: list = []  # the readings of the last stream
        self.lost: TrackStep | None = None  # set when the last stream stopped for it
        self.samples = 0
        # id(trajectory) -> (its weave's centre or None, the model's tool -> TCP) of the
        # motion to be streamed next (expect); any other stream goes through uncorrected
        self._expected: dict[int, tuple[np.ndarray | None, np.ndarray]] = {}
        self._tracker: SeamTracker | None = None  # from track on, across following motions
        self._active = False  # the stream running is a tracked one
        self._last_q: np.ndarray | None = None  # the last tracked sample delivered [rad]
        self._shift = np.zeros(model.n)  # the running stream's joint offset (continuing)
        self._dq = np.zeros(model.n)  # the last sample's joint correction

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

    # ------------------------------------------------ called by the output's stream
    def begin(self, trajectory, stop: Callable[[], None]) -> None:
        """A stream of ``trajectory`` starts; ``stop()`` stops it (the default on_lost).
        A tracked one (:meth:`expect`) goes on with the tracker of the motion before it
        when it continues it (:meth:`continuing`), else starts one."""
        self._stop = stop
        self._prepared: tuple[int, np.ndarray] | None = None
        self.log, self.readings, self.lost, self.samples = [], [], None, 0
        expected = self._expected.pop(id(trajectory), None)
        continuing, self._continuing = getattr(self, "_continuing", None), None
        self._active = expected is not None
        if not self._active:  # not a tracked motion: the next one starts afresh
            self._tracker, self._last_q = None, None
            return
        centre, self._tool = expected
        shift = continuing[1] if continuing is not None and continuing[0] == id(trajectory) \
            else None
        self._shift = np.zeros(self.model.n) if shift is None else shift
        q = np.asarray(trajectory.q, dtype=float) - self._shift  # the plan's joints
        self._poses = self.model.fk(q).reshape(-1, 4, 4)  # the model's frame (the targets)
        positions = centre
        if positions is None or len(positions) != len(q):
            # not woven (or not said): the TCP's own path
            positions = (self._poses @ self._tool)[:, :3, 3]
        self._centre = positions
        steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        start = 0.0 if shift is None or self._tracker is None else self._s_end
        self._s = start + np.concatenate([[0.0], np.cumsum(steps)])
        self._s_end = float(self._s[-1])
        self._travel = _tangents(positions)
        if shift is None or self._tracker is None:
            self._tracker = SeamTracker(self.config.lookahead, 1.0 / float(trajectory.rate_hz),
                                        self.limits)
            self._delay = DelayLine(self.config.latency)
            self._dq = np.zeros(self.model.n)
        # else on from the motion before: the held correction, the readings in flight

    def prepare(self, k: int, time_s: float, q) -> None:
        """Correct plan sample ``k`` now, ahead of its deadline (right after sample k - 1 was
        delivered): :meth:`sample` then gives it at once."""
        if not self._active:
            return
        self._prepared = (k, self._correct(k, time_s, q))

    def sample(self, k: int, time_s: float, q) -> np.ndarray:
        """Plan sample ``k`` due at ``time_s`` [s] (joints ``q``), corrected."""
        if not self._active:
            return q
        if self._prepared is not None and self._prepared[0] == k:
            return self._prepared[1]
        return self._correct(k, time_s, q)

    def _correct(self, k: int, time_s: float, q) -> np.ndarray:
        self._prepared = None
        self._before = (self._tracker.correction, self._tracker.velocity, self._dq)
        self._read(time_s, k)
        step = self._tracker.step(float(self._s[k]), self._travel[k])
        self.log.append((time_s, step))
        if step.status is TrackStatus.LOST and self.lost is None:
            self.lost = step
            (self.on_lost or (lambda _step: self._stop()))(step)
        return self._corrected(k, q, step.correction)

    def stopping(self, time_s: float, q, index: int) -> np.ndarray:
        """A stopping sample (joints ``q``, near plan sample ``index``), corrected by the
        correction brought to rest."""
        if not self._active:
            return q
        if self._prepared is not None:  # prepared, never sent: on from the last one sent
            self._tracker.correction, self._tracker.velocity, self._dq = self._before
            self._prepared = None
        step = self._tracker.hold()
        self.log.append((time_s, step))
        return self._corrected(min(index, len(self._poses) - 1), q, step.correction,
                               exact_pose=False)

    def stop_reason(self) -> str | None:
        return None if self.lost is None else self.lost.message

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
        self.samples += 1

    def _corrected(self, k: int, q, correction, exact_pose: bool = True) -> np.ndarray:
        """Joints near ``q`` that put the TCP at plan sample k's pose moved by ``correction``;
        a stopping sample (``exact_pose`` False) keeps its own pose, moved."""
        q = np.asarray(q, dtype=float) - self._shift  # the plan's (continuing: unmoved)
        if not correction.any() and not self._dq.any():
            self._last_q = q
            return q
        pose = self._poses[k].copy() if exact_pose else self.model.fk(q)
        pose[:3, 3] += correction
        solution = q + self._dq
        for step in range(NEWTON_STEPS + 1):
            current = self.model.fk(solution)
            error = np.concatenate([pose[:3, 3] - current[:3, 3],
                                    _rotation_error(pose[:3, :3], current[:3, :3])])
            if step == NEWTON_STEPS or np.abs(error).max() < CONVERGED:
                break
            jacobian = self.model.jacobian(solution)
            try:
                solution = solution + np.linalg.solve(jacobian, error)
            except np.linalg.LinAlgError:  # singular: the least-squares step
                solution = solution + np.linalg.lstsq(jacobian, error, rcond=None)[0]
        residual = float(np.linalg.norm(error[:3]))
        if residual > MAX_RESIDUAL_M:
            raise OutputError(f"seam tracking: the corrected sample is {residual * 1000:.3f} mm "
                              "off its target (near a singularity?)")
        self._dq = solution - q
        self._last_q = solution
        return solution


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


def _rotation_error(target, current) -> np.ndarray:
    """The rotation vector taking ``current`` to ``target`` (world), small angles."""
    r = target @ current.T
    return 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
