"""The output interface: what moves when a trajectory is executed.

An :class:`Output` takes a whole :class:`~trajectory_planner.Trajectory`
paced in real time (:meth:`Output.stream`) or, as a low-level API for holding
and tests, one sample at a time (:meth:`Output.send`). Every sample passes the
:class:`~outputs.safety_gate.SafetyGate` before the implementation sees it;
a whole trajectory is checked before its first sample, so a bad one never
starts. Implementations only say how to open, deliver a checked sample, read
joints back and close (the ``_open``/``_deliver``/``_close`` hooks).

**The start position is never unknown.** ``open(start_q=...)`` declares
where the robot is [rad]; without it an output that drives nothing (none)
assumes ``model.home``, the simulation places its robot at ``model.home`` and
starts from the joints it measures there, and the ROS output, which cannot
know, refuses every trajectory until the caller declares the start. Every
trajectory must then begin at rest exactly where the robot is held (its
first sample within 1e-6 rad of it, else REJECTED saying both positions):
a trajectory is sent as soon as it starts, so it cannot begin with a step.

**Collisions.** With a scene (sim and ros: the robot's default scene, the
floor at z = 0 for an arm, none for a leg; none: only when one is given) a
trajectory, and every ``send()`` step, is checked in PyBullet against the
robot itself, the floor and the obstacles before anything moves; a jog asks
for ``stream(..., check_ahead=True)``, which checks its first part before and
the rest ahead of the stream (:mod:`outputs.collision_ahead`).

States: CLOSED -> open() -> READY -> stream() -> STREAMING -> READY when done,
STOPPED after stop() or a rejected sample (holding the last good position,
ready for the next command), FAULT when the output itself failed (the next
command reopens it). Only open() leaves CLOSED. ``stop()`` may be called from
any thread; :meth:`Output.prepare` taken when the operator asks for a move
makes a stop pressed before the stream starts count for that stream.
``close()`` stops a running stream and waits for it (bounded) first.

**Pace.** ``pace="fast"`` (an output that drives nothing real: none, sim) streams on the
output's :class:`~outputs.streaming.VirtualClock` instead of in real time: the same samples
at the same stream times, as fast as they are computed (offline checking).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from errors import InputError, OutputError
from motion.stopping import (
    StopKind,
    StopReport,
    deceleration,
    rest_index,
    stopping_samples,
    tcp_distance,
)
from outputs.collision_ahead import CollisionAhead, StoppedWhileChecking, first_checked
from outputs.correction import MAX_RELEASE_S
from outputs.safety_gate import SPEED_MARGIN, GateReason, SafetyError, SafetyGate
from outputs.streaming import Pace, Pacing, VirtualClock, precise_sleep, run_paced

# send() delivers at once: its step limit allows at most this time step [s],
# whatever time the caller gives (one period at the planners' default 100 Hz).
SEND_PERIOD_S = 0.01
# close() waits this long for a running stream to end after stopping it [s].
CLOSE_WAIT_S = 2.0

__all__ = ["Output", "OutputChecks", "OutputError", "OutputState", "OutputStatus",
           "StreamResult", "StreamStatus"]


class StreamStatus(enum.Enum):
    COMPLETED = "completed"  # every sample delivered
    STOPPED = "stopped"  # the operator stopped it; holding the last sample sent
    REJECTED = "rejected"  # the safety gate (or a collision check) refused a sample
    FAILED = "failed"  # the output failed (e.g. the ROS master went away)


@dataclass(frozen=True)
class StreamResult:
    status: StreamStatus
    message: str
    samples_sent: int
    last_q: np.ndarray | None  # the last sample delivered [rad], the position now held
    max_tracking_error_rad: float | None  # max |measured - commanded| [rad], when measured
    late_samples: int = 0  # samples more than one period late (the schedule was shifted)
    max_lateness_s: float = 0.0  # the worst lateness of a sample [s]
    shifted_s: float = 0.0  # how much later than planned the stream ended (stalls) [s]
    stop: StopReport | None = None  # how a stopped stream came to rest along its path

    @property
    def ok(self) -> bool:
        return self.status is StreamStatus.COMPLETED

    @property
    def rest_index(self) -> int | None:
        """The plan's last sample at or before where the robot rests (None: none sent)."""
        if self.stop is not None:
            return self.stop.rest_index
        return self.samples_sent - 1 if self.samples_sent else None



def observed_stream(observer, trajectory, run) -> StreamResult:
    """``run()`` (a stream of ``trajectory``) with the observer, when there is one, told of
    the plan first and of how the stream ended: its result, or the error it raised."""
    if observer is None:
        return run()
    observer.on_plan(trajectory)
    try:
        result = run()
    except BaseException as exc:  # the recording says how the stream ended, then it goes on
        observer.on_event("error", f"The stream ended with an error: {exc}", "stream",
                          {"status": "error", "error": exc.__class__.__name__})
        raise
    fields = {"status": result.status.value, "samples_sent": result.samples_sent}
    if result.stop is not None:  # how it came to rest: SI, as every recorded value
        fields.update(stop_kind=result.stop.kind.value, stop_duration_s=result.stop.duration_s,
                      stop_distance_m=result.stop.tcp_distance_m)
    observer.on_event("info" if result.ok else "error", result.message, "stream", fields)
    return result

class OutputState(enum.Enum):
    CLOSED = "closed"
    READY = "ready"
    STREAMING = "streaming"
    STOPPED = "stopped"
    FAULT = "fault"


@dataclass(frozen=True)
class OutputStatus:
    state: OutputState
    message: str
    rate_hz: float | None  # rate of the current or last stream [Hz]
    tracking_error_rad: float | None  # latest max |measured - commanded| [rad]
    last_q: np.ndarray | None  # last sample delivered [rad]


class OutputChecks(Protocol):
    """What an output is given to find its URDF and check collisions (the PyBullet ones:
    :class:`outputs.pybullet.checks.PyBulletChecks`); the base imports none of them."""

    def urdf_source(self, model, urdf: str | Path | None, tool=None):
        """The URDF to load (an ``outputs.pybullet.urdf_source.UrdfSource``); ``tool``: a
        cell tool's flange -> TCP (4, 4) [m] whose torch the robot carries, or None."""

    def urdf_mismatch(self, model, path: Path) -> str | None:
        """Why an explicit URDF does not describe the model, or None."""

    def collision_checker(self, model, urdf_path: Path, scene):
        """A checker with ``first_collision(times, q)`` and ``close()``."""


class Output:
    """Base class of every output (each a :class:`~outputs.interface.MotionOutput`);
    subclasses implement the ``_`` hooks only.

    ``scene``: a :class:`~outputs.scene.Scene`, a scene file or name, or None
    for no collision check (sim and ros pass their robot's default scene).
    ``urdf``: the robot's URDF for the collision check and the outputs that
    load it (see :mod:`outputs.pybullet.urdf_source`); default: the model's own.
    ``checks``: the URDF source and collision checker (:class:`OutputChecks`),
    needed with a scene, a URDF or an output that loads one.
    """

    name = "output"
    uses_urdf = False  # True when the output itself loads the URDF (sim, ros)

    def __init__(self, model, speed_margin: float = SPEED_MARGIN, *, scene=None,
                 urdf: str | Path | None = None, checks: OutputChecks | None = None,
                 tool=None, pace: Pace | str = Pace.REAL):
        self.model = model
        try:
            self.pace = Pace(pace)
        except ValueError:
            raise InputError(f"the {self.name} output's pace {pace!r}: allowed "
                             f"{', '.join(p.value for p in Pace)}") from None
        # fast: every stream on this one clock, so the stream times of one run never repeat
        self.pace_clock = VirtualClock() if self.pace is Pace.FAST else None
        self.gate = SafetyGate(model, speed_margin)
        self.scene = _load_scene(model, scene)
        self._checks = checks
        self._urdf = None
        if self.uses_urdf or self.scene is not None or urdf is not None:
            if checks is None:
                raise InputError(f"the {self.name} output needs a URDF source and a collision "
                                 "checker (checks=) for a scene or a URDF")
            self._urdf = checks.urdf_source(model, urdf, tool)
        self._urdf_verified = False
        self._fresh = True  # no sample delivered since the output (re)opened
        self._checker = None  # CollisionChecker, created on first use while open
        self._searching = False  # the next trajectories are a search's (correct_scene, below)
        self._lock = threading.RLock()
        self._stop_count = 0  # stop() increments it; a stream runs while it is unchanged
        self._stop_kind: StopKind | None = None  # this stream's stop (a STOP outranks a PAUSE)
        self._idle = threading.Event()
        self._idle.set()
        self._state = OutputState.CLOSED
        self._message = f"{self.name} output is closed"
        self._rate_hz: float | None = None
        self._tracking_error: float | None = None
        self._observer = None  # a recorder (see observe)
        self._correction = None  # corrects every streamed sample (outputs.correction)

    @property
    def urdf_path(self) -> Path | None:
        return None if self._urdf is None else self._urdf.path

    # ------------------------------------------------------------ hooks
    def _open(self) -> None:
        """Connect or start whatever the output drives; raise OutputError if impossible."""

    def _start_position(self, start_q) -> np.ndarray | None:
        """Where the robot is after ``_open`` [rad]: ``start_q`` if declared, else what the
        output knows (the base assumes ``model.home``: it drives nothing real), None if unknown."""
        return self.model.home if start_q is None else start_q

    def _close(self) -> None:
        """Release it; must not raise."""

    def _deliver(self, time_s: float, q: np.ndarray, first: bool) -> None:
        """Deliver one checked sample (``first``: the first since open, which always starts
        at the known start position). Raise OutputError on failure."""
        raise NotImplementedError

    def _deliver_sample(self, time_s: float, q: np.ndarray, qd: np.ndarray | None,
                        first: bool) -> None:
        """``_deliver`` with the trajectory's joint velocities [rad/s] (None for a single
        ``send``, which has none): outputs that carry velocities override this one."""
        self._deliver(time_s, q, first)

    def _refusal(self, trajectory) -> str | None:
        """Why a gate-checked trajectory must not run beyond the gate and collisions, or None."""
        return None

    def _measured(self) -> np.ndarray | None:
        """Joints read back [rad], when the output can measure them."""
        return None

    def _lost(self) -> str | None:
        """Why the output was lost asynchronously (checked while streaming), or None."""
        return None

    def _stream_note(self) -> str | None:
        """A sentence on the stream that just ended (e.g. samples dropped downstream), or None.
        Called after every stream that started; must not raise."""
        return None

    def _own_stop(self) -> str | None:
        """Why the output itself stopped the stream that ran (the sim's collision detection,
        which asks for a stop as the operator would), as a sentence, or None; the stream then
        ends REJECTED with it. Taken by the call: asked at the start and at the end of each
        stream."""
        return None

    def _halt(self) -> None:
        """Called (from any thread) when the operator stops a running stream of an output that
        does not stop along the path (see ``_stops_along_path``): drop what is queued
        downstream. Must not raise or wait."""

    def _stops_along_path(self) -> bool:
        """Whether a stop is the stream's own deceleration along the path (every output fed
        sample by sample); an output that hands the whole trajectory to a controller stops
        it in ``_halt`` instead."""
        return True

    # ------------------------------------------------------- public API
    def open(self, start_q=None) -> None:
        """Open the output (idempotent); raises OutputError when it cannot be reached.

        ``start_q`` [rad] declares where the robot is now (see the module
        docstring); when the output is already open it must be the held position.
        """
        with self._lock:
            if start_q is not None:
                try:
                    start_q = self.gate.check_start(start_q)
                except SafetyError as exc:
                    raise OutputError(f"the {self.name} output cannot start there: {exc}") \
                        from None
            if self._state in (OutputState.READY, OutputState.STOPPED, OutputState.STREAMING):
                self._require_held(start_q)
                return
            reopening = self._state is OutputState.FAULT
            if reopening:
                self._release()
                self._require_held(start_q)
            try:
                self._open_checked()
                if not reopening or self.gate.last_q is None:
                    start = self._start_position(start_q)
                    if start is None:
                        self.gate.reset()
                    else:
                        self.gate.start_at(start)
            except OutputError as exc:
                self._release()
                self._state, self._message = OutputState.FAULT, str(exc)
                raise
            except SafetyError as exc:
                self._release()
                self._state, self._message = OutputState.FAULT, str(exc)
                raise OutputError(f"the {self.name} output cannot start there: {exc}") from None
            except Exception as exc:  # a hook's own failure while placing the robot
                self._release()
                message = (f"the {self.name} output could not open "
                           f"({exc.__class__.__name__}: {exc})")
                self._state, self._message = OutputState.FAULT, message
                raise OutputError(message) from exc
            message = f"{self.name} output is ready"
            if self._urdf is not None and self._urdf.note:
                message += f" ({self._urdf.note})"
            if self.gate.last_q is None:
                message += "; the robot's position is unknown: declare it (open(start_q=...))"
            self._state, self._message = OutputState.READY, message
            self._fresh = True

    def prepare_checks(self) -> None:
        """Load the collision checker now (tens of ms) rather than at the first motion, so a
        jog starts at once; an output in its own process does it after answering open."""
        with self._lock:
            if self.scene is not None and self._state is not OutputState.CLOSED:
                self._first_collision(np.zeros(0), np.zeros((0, self.model.n)))

    def close(self) -> None:
        """Stop a running stream, wait for it to end (at most CLOSE_WAIT_S), then close."""
        self.stop()
        self._idle.wait(CLOSE_WAIT_S)
        with self._lock:
            if self._state is not OutputState.CLOSED:
                self._release()
            self._state, self._message = OutputState.CLOSED, f"{self.name} output is closed"

    def status(self) -> OutputStatus:
        """A snapshot; never waits (a GUI may poll it while a stream starts)."""
        last = self.gate.last_q
        return OutputStatus(self._state, self._message, self._rate_hz, self._tracking_error,
                            None if last is None else last.copy())

    def measured_q(self) -> np.ndarray | None:
        """Joints read back [rad] (sim), else the last sample delivered."""
        with self._lock:
            measured = self._measured() if self._state is not OutputState.CLOSED else None
            if measured is not None:
                return measured
            return None if self.gate.last_q is None else self.gate.last_q.copy()

    def prepare(self) -> int:
        """A run token, taken when the operator asks for a move: ``stream(..., token=it)``
        then counts a stop pressed between asking and streaming (it is never lost)."""
        return self._stop_count

    def stop(self, kind: StopKind = StopKind.STOP) -> None:
        """The operator's stop (or a pause, ``kind``): a running stream decelerates along its
        path to rest within the joints' limits (:mod:`motion.stopping`), one being checked
        ends before its first sample.

        Thread-safe and never waits: when the lock is busy, a stream is starting
        or running and sees the request itself. A stop during a pause's deceleration
        makes it the stop's.
        """
        if kind is StopKind.STOP or self._stop_kind is None:
            self._stop_kind = kind
        self._stop_count += 1  # one writer at a time in practice; any change stops a run
        if self._state is OutputState.STREAMING and not self._stops_along_path():
            self._halt()  # only a running stream's queued samples are dropped
        if self._lock.acquire(blocking=False):
            try:
                if self._state is OutputState.READY:
                    self._set(OutputState.STOPPED, "stopped by the operator; holding position")
            finally:
                self._lock.release()

    def send(self, time_s: float, q) -> None:
        """Low-level: deliver one sample at once [s, rad]; SafetyError if refused.

        For holding a position and for tests; motions go through :meth:`stream`.
        Refused (OutputError) while a stream runs. Because the sample goes out
        immediately, its step may be at most what SEND_PERIOD_S at the speed
        limits allows, however far ``time_s`` is from the previous sample; with
        a scene, the step is collision-checked.
        """
        with self._lock:
            if self._state is OutputState.STREAMING:
                raise OutputError(f"the {self.name} output is streaming a trajectory; "
                                  "stop it before sending single samples")
            self._ensure_open()
            time_s = float(time_s)
            try:
                checked = self.gate.check(time_s, q, None, max_dt=SEND_PERIOD_S)
            except SafetyError as exc:
                self._set(OutputState.STOPPED, f"{exc}; holding the last good position")
                raise
            if self.scene is not None:
                collision = self._collision(np.array([self.gate.last_time, time_s]),
                                            np.array([self.gate.last_q, checked]))
                if collision is not None:
                    self._set(OutputState.STOPPED, f"{collision}; holding the last good position")
                    raise SafetyError(GateReason.COLLISION, f"Refused: {collision}")
            self._send_checked(time_s, checked, None, None)

    def observe(self, observer) -> None:
        """Tell ``observer`` (a :class:`recording.recorder.Recorder`, or None to stop) of every
        trajectory streamed (``on_plan``), every sample delivered (``on_command``), every
        joint reading (``on_reported``) and every stream's result or error (``on_event``), one
        observer at a time. The observer's methods (duck-typed; see docs/recording.md)
        are called from any thread and must never block nor raise:
        ``on_plan(trajectory)``; ``on_command(index, q, qd, stamp_ns=None)`` (index into the
        trajectory, None for ``send``); ``on_reported(q, qd=None, effort=None, stamp_ns=None,
        header_ns=None)`` (model joint order, SI; ``stamp_ns`` when it arrived, wall-clock ns,
        None = now: the log time; ``header_ns`` the stamp its source gave it, None = the
        same); ``on_wrench(force_n, torque_nm, stamp_ns=None)`` (optional: an output with
        a force/torque sensor, after each sample); ``on_seam(reading, stamp_ns=None)``
        (optional: an output with a seam sensor, each reading as it is taken, a
        :class:`outputs.seam_sensor.SeamReading`); ``on_event(level, text,
        kind="message", fields=None, stamp_ns=None)`` with
        level debug/info/warning/error and kind stream (fields status, samples_sent; or
        the error when ``_stream`` raised), program, run or message."""
        self._observer = observer

    def _reported(self, q, qd=None, effort=None, stamp_ns=None, header_ns=None) -> None:
        """For outputs that read joints back [rad, rad/s, N m], in the model's joint order,
        from any thread: the observer hears of it. ``stamp_ns``: when it arrived (wall clock,
        ns; the recording's log time), None = now; ``header_ns``: the stamp its source put
        on it (a ROS message's header), None = ``stamp_ns``."""
        observer = self._observer
        if observer is not None:
            observer.on_reported(q, qd, effort, stamp_ns, header_ns)

    def _reported_wrench(self, force_n, torque_nm, stamp_ns=None) -> None:
        """For outputs with a force/torque sensor [N, N m, its frame], read after a sample:
        an observer that records wrenches (``on_wrench``) hears of it."""
        observer = self._observer
        on_wrench = getattr(observer, "on_wrench", None)
        if on_wrench is not None:
            on_wrench(force_n, torque_nm, stamp_ns)

    def stream(self, trajectory, on_sample=None, clock=time.monotonic,
               sleep=precise_sleep, token: int | None = None,
               check_ahead: bool = False) -> StreamResult:
        """:meth:`_stream`, with the observer told of the plan and of the result; at pace
        fast on the output's virtual clock whatever ``clock`` and ``sleep`` are given (the
        pace is the output's, chosen by the operator)."""
        if self.pace_clock is not None:
            clock, sleep = self.pace_clock, self.pace_clock.sleep
        return observed_stream(self._observer, trajectory, lambda: self._stream(
            trajectory, on_sample, clock, sleep, token, check_ahead))

    def _stream(self, trajectory, on_sample, clock, sleep, token, check_ahead) -> StreamResult:
        """Deliver a trajectory in real time at its rate; blocks until done, stopped or failed.

        ``on_sample(index, t, q)`` is called after each sample delivered.
        ``clock`` [s] and ``sleep`` can be replaced (a virtual clock in tests;
        ``time.sleep`` to save the CPU that :func:`precise_sleep` spins).
        ``token`` from :meth:`prepare`: a stop since then ends this stream
        before its first sample. ``check_ahead``: collision-check only the first
        part before the first sample and the rest while it streams, never sending
        an unchecked sample (a jog: it starts at once, and a collision ahead stops it
        before the colliding sample); by default the whole trajectory is checked
        first, so a colliding one never starts. Failures are returned as the
        result's status, never raised.
        """
        with self._lock:
            if self._state is OutputState.STREAMING:
                raise OutputError(f"the {self.name} output is already streaming a trajectory; "
                                  "stop it first")
            token = self._stop_count if token is None else token
            try:
                self._ensure_open()
            except OutputError as exc:
                return self._result(StreamStatus.FAILED, str(exc), 0, None)
            times = self._continuing_times(trajectory)
            searching = self._searching  # this trajectory's, for the checks ahead too

            def check(times, q):
                return self._first_collision(times, q, searching)
            try:
                self.gate.check_trajectory(trajectory.joint_names, times, trajectory.q)
            except SafetyError as exc:
                return self._hold_result(StreamStatus.REJECTED,
                                         f"Refused: {exc}. Nothing was sent.", 0, None)
            ahead = None
            try:
                refusal = None
                if self.scene is not None:  # all now, or the first part and the rest ahead
                    first = first_checked(times, trajectory.rate_hz) if check_ahead \
                        else len(times)
                    refusal = self._collision(times[:first], trajectory.q[:first], check)
                    if refusal is None and first < len(times):
                        ahead = CollisionAhead(check, times, trajectory.q, first)
                refusal = refusal or self._refusal(trajectory)
            except OutputError as exc:
                return self._fault_result(f"{exc}; nothing was sent", 0, None)
            if refusal is not None or self._stop_count != token:
                if ahead is not None:
                    ahead.cancel()
                if refusal is not None:
                    return self._hold_result(StreamStatus.REJECTED,
                                             f"Refused: {refusal}. Nothing was sent.", 0, None)
                # stopped since the operator asked, or while checking
                return self._hold_result(StreamStatus.STOPPED, "Stopped by the operator before "
                                         "the first sample; nothing was sent.", 0, None)
            self._rate_hz = float(trajectory.rate_hz)
            self._stop_kind = None
            self._set(OutputState.STREAMING, f"streaming {len(trajectory)} samples")
            self._idle.clear()
        try:
            if self._correction is not None:
                self._correction.begin(trajectory, self.stop)
            return self._run(trajectory, times, on_sample, clock, sleep, token, ahead)
        finally:
            if ahead is not None:
                ahead.cancel()
            self._idle.set()

    # -------------------------------------------------------- internals
    def _continuing_times(self, trajectory) -> np.ndarray:
        """The trajectory's times on the output's time base, one period after the last sample.

        Each trajectory starts at t = 0 and at the held position (checked by
        the gate); its first sample is due one period after the last one held.
        """
        times = np.asarray(trajectory.times, dtype=float)
        if self.gate.last_time is None or len(times) == 0:
            return times
        return times - times[0] + self.gate.last_time + 1.0 / float(trajectory.rate_hz)

    def _run(self, trajectory, times, on_sample, clock, sleep, token, ahead) -> StreamResult:
        trajectory_times = np.asarray(trajectory.times, dtype=float)
        q_all = np.asarray(trajectory.q, dtype=float)
        qd_all = np.asarray(trajectory.qd, dtype=float)
        sent = 0
        worst: float | None = None
        held_for_check = False  # stopped while a sample waited for the collision check
        self._own_stop()  # none from before this stream

        def emit(k: int) -> None:
            nonlocal sent, worst, held_for_check
            if ahead is not None:  # never a sample the collision check has not passed
                try:
                    collision = ahead.wait(k, should_stop)
                except StoppedWhileChecking:
                    held_for_check = True  # not sent; the pacing sees the stop next
                    return
                except OutputError:
                    raise
                except Exception as exc:
                    raise OutputError(f"the collision check failed ({exc.__class__.__name__}: "
                                      f"{exc})") from exc
                if collision is not None:
                    raise SafetyError(GateReason.COLLISION, collision.message)
            with self._lock:
                q_k = q_all[k] if self._correction is None else \
                    self._correction.sample(k, float(times[k]), q_all[k])
                self._send_checked(float(times[k]), q_k, k, qd_all[k])
                sent += 1
                if self._correction is not None and k + 1 < len(times):
                    # the next one now, while the stream waits: it is not late for it
                    self._correction.prepare(k + 1, float(times[k + 1]), q_all[k + 1])
                if self._tracking_error is not None:
                    worst = max(worst or 0.0, self._tracking_error)
            if on_sample is not None:  # the sample as delivered (a tracked one corrected)
                on_sample(k, float(trajectory_times[k]), q_k)

        def should_stop() -> bool:
            return self._stop_count != token or self._lost() is not None

        stop = None
        try:
            pacing = run_paced(times, emit, should_stop, clock, sleep,
                               period=1.0 / float(trajectory.rate_hz))
            rest = None  # (plan index, joints) where the stream came to rest, uncorrected
            released = 0  # samples at rest while a correction released its offset
            if pacing.outcome is Pacing.STOPPED and self._lost() is None and sent > 0 \
                    and self._stops_along_path():
                stop, rest_q = self._decelerate(trajectory, times, sent - 1, pacing.origin,
                                                on_sample, clock, sleep, ahead)
                rest = (stop.rest_index, rest_q)
            elif pacing.outcome is Pacing.COMPLETED and not held_for_check:
                rest = (len(times) - 1, q_all[-1])
            if rest is not None and self._correction is not None and self._lost() is None:
                released = self._settle(trajectory, *rest, pacing.origin, on_sample, clock,
                                        sleep)
        except SafetyError as exc:
            return self._hold_result(StreamStatus.REJECTED,
                                     f"Stopped at sample {sent}: {exc}. Holding the last good "
                                     "position.", sent, worst)
        except OutputError as exc:
            return self._result(StreamStatus.FAILED, f"{exc}; the stream stopped after {sent} "
                                f"of {len(times)} samples.", sent, worst)
        except BaseException:
            self._hold_result(StreamStatus.STOPPED, "stopped by an error", sent, worst)
            raise
        if held_for_check:  # even the last sample: what was not sent was not completed
            pacing = dataclasses.replace(pacing, outcome=Pacing.STOPPED, emitted=sent)
        lost = self._lost()
        if lost is not None:
            with self._lock:
                self._set(OutputState.FAULT, lost)
            return self._result(StreamStatus.FAILED, f"{lost}; the stream stopped after {sent} "
                                f"of {len(times)} samples.", sent, worst, pacing)
        lateness = ""
        note = self._stream_note()
        if note:
            lateness += f" {note}"
        if pacing.late:
            lateness += (f" {pacing.late} samples were more than one period late (worst "
                        f"{pacing.max_lateness_s * 1000:.1f} ms); the rest of the trajectory "
                        f"was shifted by {pacing.shifted_s * 1000:.1f} ms instead of catching "
                        "up.")
        own = self._own_stop()
        if own is not None:  # a collision detected: stopped as the operator's stop does
            how = "" if stop is None else f", then {stop.sentence()}"
            return self._hold_result(
                StreamStatus.REJECTED,
                f"Stopped after {sent} of {len(times)} samples: {own}{how}; holding the "
                "position reached." + lateness,
                sent + (stop.samples if stop else 0) + released, worst, pacing, stop)
        if pacing.outcome is Pacing.STOPPED:
            how = "" if stop is None else f", then {stop.sentence()}"
            reason = None if self._correction is None else self._correction.stop_reason()
            who = "by the operator" if reason is None else f"({reason})"
            return self._hold_result(
                StreamStatus.STOPPED,
                f"Stopped {who} after {sent} of {len(times)} samples{how}; holding "
                "the position reached." + lateness,
                sent + (stop.samples if stop else 0) + released, worst, pacing, stop)
        message = (f"Sent {sent} samples ({trajectory.duration:.2f} s at "
                   f"{trajectory.rate_hz:g} Hz) to the {self.name} output.")
        if worst is not None:
            message += f" Max tracking error {np.degrees(worst):.3f} deg."
        message += lateness
        with self._lock:
            self._set(OutputState.READY, message)
        return self._result(StreamStatus.COMPLETED, message, sent + released, worst, pacing)

    def _decelerate(self, trajectory, times, last: int, origin, on_sample, clock, sleep,
                    ahead) -> StopReport:
        """Bring the stream to rest along its path after its sample ``last``, on the same
        schedule, each sample checked and delivered as the plan's were; a stop asked during
        a pause's deceleration goes on from there with the stop's limits."""
        kind = self._stop_kind or StopKind.STOP
        run = _StoppingRun(self, trajectory, times, last, on_sample, ahead)
        while True:
            samples = stopping_samples(trajectory, last, deceleration(self.model, kind),
                                       after=run.after)
            pacing = run_paced(run.due_times(samples), run.emit,
                               functools.partial(self._stopping_ends, kind), clock, sleep,
                               period=run.period, origin=origin)
            origin = pacing.origin or origin
            if pacing.outcome is Pacing.COMPLETED or self._lost() is not None:
                break
            kind = StopKind.STOP  # a stop during the pause's deceleration: from here, quicker
        return run.report(kind), run.rest_q

    def _settle(self, trajectory, index: int, q_rest, origin, on_sample, clock,
                sleep) -> int:
        """At rest after a corrected stream (completed, or stopped along its path): the
        samples, one a period, while the correction releases its offset
        (:meth:`outputs.correction.StreamCorrection.settle`); how many were sent."""
        correction, period = self._correction, 1.0 / float(trajectory.rate_hz)
        plan_time = float(np.asarray(trajectory.times)[index])
        due: list[tuple[float, np.ndarray]] = []

        def times():
            time_s = float(self.gate.last_time)
            for _ in range(int(MAX_RELEASE_S / period)):
                time_s += period
                q = correction.settle(time_s, q_rest, index)
                if q is None:
                    return
                due.append((time_s, q))
                yield time_s

        def emit(_j: int) -> None:
            time_s, q = due[-1]
            with self._lock:
                self._send_checked(time_s, q, None, np.zeros(self.model.n))
            if on_sample is not None:
                on_sample(index, plan_time + len(due) * period, q)

        run_paced(times(), emit, lambda: self._lost() is not None, clock, sleep,
                  period=period, origin=origin)
        return len(due)

    def _stopping_ends(self, kind: StopKind) -> bool:
        """Whether a deceleration of ``kind`` must end now: the output lost, or a stop asked
        during a pause's (it goes on with the stop's limits)."""
        return self._lost() is not None or (kind is StopKind.PAUSE
                                            and self._stop_kind is StopKind.STOP)

    def _send_checked(self, time_s: float, q, index: int | None, qd) -> None:
        if self._state is OutputState.CLOSED:
            raise OutputError(f"the {self.name} output was closed")
        try:
            checked = self.gate.check(time_s, q, index)
        except SafetyError as exc:
            self._set(OutputState.STOPPED, f"{exc}; holding the last good position")
            raise
        try:
            self._deliver_sample(time_s, checked, qd, first=self._fresh)
        except SafetyError as exc:  # the output's own check refused it (the sim's watch)
            self._set(OutputState.STOPPED, f"{exc}; holding the last good position")
            raise
        except OutputError as exc:
            self._set(OutputState.FAULT, str(exc))
            raise
        except Exception as exc:  # a hook's own failure: the output is faulty, not the caller
            message = (f"the {self.name} output failed delivering a sample "
                       f"({exc.__class__.__name__}: {exc})")
            self._set(OutputState.FAULT, message)
            raise OutputError(message) from exc
        self.gate.accept(time_s, checked)
        self._fresh = False
        observer = self._observer
        if observer is not None:
            observer.on_command(index, checked, qd)
        if self._state is OutputState.STOPPED:
            self._set(OutputState.READY, f"{self.name} output is ready")

    def _open_checked(self) -> None:
        """``_open`` (and, for an explicit URDF, its FK check) with any failure an OutputError."""
        try:
            if self._urdf is not None and self._urdf.explicit and not self._urdf_verified:
                mismatch = self._checks.urdf_mismatch(self.model, self._urdf.path)
                if mismatch is not None:
                    raise OutputError(mismatch)
                self._urdf_verified = True
            self._open()
        except (OutputError, SafetyError):
            raise
        except Exception as exc:
            raise OutputError(f"the {self.name} output could not open "
                              f"({exc.__class__.__name__}: {exc})") from exc

    def _collision(self, times, q, check=None) -> str | None:
        """The first collision along samples (with the scene and itself), as a sentence."""
        collision = (check or self._first_collision)(times, q)
        return None if collision is None else collision.message

    def _first_collision(self, times, q, searching: bool = False):
        """The first collision along samples (outputs.pybullet.collision.Collision), or None;
        ``searching``: a search's samples (the wire's tip may go deep into a weldable part)."""
        try:
            if self._checker is None:
                self._checker = self._checks.collision_checker(self.model, self.urdf_path,
                                                                self.scene)
            if searching:
                return self._checker.first_collision(times, q, searching=True)
            return self._checker.first_collision(times, q)
        except OutputError:
            raise
        except Exception as exc:
            raise OutputError(f"the collision check failed ({exc.__class__.__name__}: "
                              f"{exc})") from exc

    def search(self, active: bool) -> None:
        """The next trajectories streamed are a search's (True) or not (False): along a
        search the wire's tip may go into a weldable part as deep as the search goes (the
        touch stops it); elsewhere only outputs.pybullet.collision.WIRE_PENETRATION_M."""
        with self._lock:
            self._searching = bool(active)

    def correct_scene(self, scene) -> None:
        """Check the next trajectories against ``scene``: the collision model with the parts
        where touch sensing found them (:mod:`programs.touch`); a simulated world stays as
        it was built. Nothing when collisions are not checked."""
        with self._lock:
            if self.scene is None:
                return
            self.scene = scene
            if self._checker is not None:
                self._checker.close()
                self._checker = None

    def _release(self) -> None:
        """Close the hooks' resources and the collision checker (never raises)."""
        self._close()
        if self._checker is not None:
            self._checker.close()
            self._checker = None

    def _require_held(self, start_q) -> None:
        held = self.gate.last_q
        if start_q is not None and held is not None and \
                np.abs(np.asarray(start_q) - held).max() > 1e-6:
            raise OutputError(f"the {self.name} output holds the robot at "
                              f"{np.degrees(held).round(3).tolist()} deg, not at the declared "
                              f"start {np.degrees(start_q).round(3).tolist()} deg")

    def _ensure_open(self) -> None:
        if self._state in (OutputState.CLOSED, OutputState.FAULT):
            self.open()

    def _set(self, state: OutputState, message: str) -> None:
        """A state change; a closed output stays closed (only open() leaves CLOSED)."""
        if self._state is OutputState.CLOSED:
            return
        self._state = state
        self._message = message

    def _hold_result(self, status, message, sent, worst, pacing=None, stop=None) -> StreamResult:
        with self._lock:
            self._set(OutputState.STOPPED, message)
        return self._result(status, message, sent, worst, pacing, stop)

    def _fault_result(self, message, sent, worst) -> StreamResult:
        with self._lock:
            self._set(OutputState.FAULT, message)
        return self._result(StreamStatus.FAILED, message, sent, worst)

    def _result(self, status, message, sent, worst, pacing=None, stop=None) -> StreamResult:
        last = None if self.gate.last_q is None else self.gate.last_q.copy()
        if pacing is None:
            return StreamResult(status, message, sent, last, worst, stop=stop)
        return StreamResult(status, message, sent, last, worst, pacing.late,
                            pacing.max_lateness_s, pacing.shifted_s, stop)


class _StoppingRun:
    """The stopping samples of one stream as they are delivered (see Output._decelerate)."""

    def __init__(self, output: Output, trajectory, times, last: int, on_sample, ahead):
        self.output, self.trajectory, self.times, self.last = output, trajectory, times, last
        self.on_sample, self.ahead = on_sample, ahead
        self.plan_times = np.asarray(trajectory.times, dtype=float)
        self.period = 1.0 / float(trajectory.rate_hz)
        self.count = 0  # stopping samples delivered
        self.rest_q = np.asarray(trajectory.q[last], dtype=float)  # the last one, uncorrected
        self.path_times = [float(self.plan_times[last])]  # of the last samples delivered
        self._current = None

    @property
    def after(self) -> tuple[float, float] | None:
        """The path times of the last two samples delivered, once they are stopping ones."""
        return (self.path_times[-2], self.path_times[-1]) if self.count else None

    def due_times(self, samples):
        """Each sample's time on the output's time base, computed just before its wait."""
        for sample in samples:
            self._current = sample
            yield float(self.times[self.last]) + (self.count + 1) * self.period

    def emit(self, _j: int) -> None:
        sample, output = self._current, self.output
        index = rest_index(self.trajectory, sample.path_time_s)
        if self.ahead is not None:  # the path ahead is checked before the robot is on it
            collision = self.ahead.wait(min(index + 1, len(self.times) - 1), lambda: False)
            if collision is not None:
                raise SafetyError(GateReason.COLLISION, collision.message)
        time_s = float(self.times[self.last]) + (self.count + 1) * self.period
        with output._lock:
            q = sample.q if output._correction is None else \
                output._correction.stopping(time_s, sample.q, index)
            output._send_checked(time_s, q, None, sample.qd)
        self.count += 1
        self.rest_q = sample.q
        self.path_times.append(sample.path_time_s)
        if self.on_sample is not None:
            self.on_sample(index, float(self.plan_times[self.last]) + self.count * self.period,
                           q)

    def report(self, kind: StopKind) -> StopReport:
        rest = self.path_times[-1]
        start = float(self.plan_times[self.last])
        return StopReport(kind, self.count * self.period,
                          tcp_distance(self.trajectory, start, rest), self.count,
                          rest_index(self.trajectory, rest), rest)


def _load_scene(model, scene):
    """None, a Scene, or a scene file/name loaded with the model's default floor rule."""
    if scene is None:
        return None
    from outputs.scene import Scene, load_scene

    if isinstance(scene, Scene):
        return scene
    return load_scene(scene, model)
