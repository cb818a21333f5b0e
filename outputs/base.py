"""The output interface: what moves when a trajectory is executed.

An :class:`Output` takes timed joint samples [s, rad] one at a time
(:meth:`Output.send`) or a whole :class:`~trajectory_planner.Trajectory`
paced in real time (:meth:`Output.stream`). Every sample passes the
:class:`~outputs.safety_gate.SafetyGate` before the implementation sees it;
a whole trajectory is checked before its first sample, so a bad one never
starts. Implementations only say how to open, deliver a checked sample, read
joints back and close (the ``_open``/``_deliver``/``_close`` hooks).

States: CLOSED -> open() -> READY -> stream() -> STREAMING -> READY when done,
STOPPED after stop() or a rejected sample (holding the last good position,
ready for the next command), FAULT when the output itself failed (the next
command reopens it). ``stop()`` may be called from any thread.
"""

from __future__ import annotations

import enum
import threading
import time
from dataclasses import dataclass

import numpy as np

from errors import ControllerError
from outputs.safety_gate import SPEED_MARGIN, SafetyError, SafetyGate
from outputs.streaming import Pacing, precise_sleep, run_paced


class OutputError(ControllerError):
    """An output cannot deliver: not reachable, lost mid-stream, already busy."""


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

    @property
    def ok(self) -> bool:
        return self.status is StreamStatus.COMPLETED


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


class Output:
    """Base class of every output; subclasses implement the ``_`` hooks only."""

    name = "output"

    def __init__(self, model, speed_margin: float = SPEED_MARGIN):
        self.model = model
        self.gate = SafetyGate(model, speed_margin)
        self._lock = threading.RLock()
        self._stop_requested = threading.Event()
        self._state = OutputState.CLOSED
        self._message = f"{self.name} output is closed"
        self._rate_hz: float | None = None
        self._tracking_error: float | None = None

    # ------------------------------------------------------------ hooks
    def _open(self) -> None:
        """Connect or start whatever the output drives; raise OutputError if impossible."""

    def _close(self) -> None:
        """Release it; must not raise."""

    def _deliver(self, time_s: float, q: np.ndarray, first: bool) -> None:
        """Deliver one checked sample; ``first`` after open. Raise OutputError on failure."""
        raise NotImplementedError

    def _refusal(self, trajectory) -> str | None:
        """Why a gate-checked trajectory must not run (e.g. a collision), or None."""
        return None

    def _measured(self) -> np.ndarray | None:
        """Joints read back [rad], when the output can measure them."""
        return None

    def _lost(self) -> str | None:
        """Why the output was lost asynchronously (checked while streaming), or None."""
        return None

    # ------------------------------------------------------- public API
    def open(self) -> None:
        """Open the output (idempotent); raises OutputError when it cannot be reached."""
        with self._lock:
            if self._state in (OutputState.READY, OutputState.STOPPED, OutputState.STREAMING):
                return
            reopening = self._state is OutputState.FAULT
            if reopening:
                self._close()
            try:
                self._open()
            except OutputError as exc:
                self._set(OutputState.FAULT, str(exc))
                raise
            if not reopening:
                self.gate.reset()  # a fresh output: its first sample sets the start position
            self._set(OutputState.READY, f"{self.name} output is ready")

    def close(self) -> None:
        self.stop()
        with self._lock:
            if self._state is not OutputState.CLOSED:
                self._close()
            self._set(OutputState.CLOSED, f"{self.name} output is closed")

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

    def stop(self) -> None:
        """The operator's stop: a stream (or one being checked) ends before its next sample.

        Thread-safe and never waits: when the lock is busy, a stream is starting
        or running and sees the request itself.
        """
        self._stop_requested.set()
        if self._lock.acquire(blocking=False):
            try:
                if self._state is OutputState.READY:
                    self._set(OutputState.STOPPED, "stopped by the operator; holding position")
            finally:
                self._lock.release()

    def send(self, time_s: float, q) -> None:
        """Deliver one sample [s, rad]; raises SafetyError if the gate refuses it."""
        self._ensure_open()
        with self._lock:
            self._send_checked(float(time_s), q, None)

    def stream(self, trajectory, on_sample=None, clock=time.monotonic,
               sleep=precise_sleep) -> StreamResult:
        """Deliver a trajectory in real time at its rate; blocks until done, stopped or failed.

        ``on_sample(index, t, q)`` is called after each sample delivered.
        ``clock`` [s] and ``sleep`` can be replaced (a virtual clock in tests;
        ``time.sleep`` to save the CPU that :func:`precise_sleep` spins).
        Failures are returned as the result's status, never raised.
        """
        with self._lock:
            if self._state is OutputState.STREAMING:
                raise OutputError(f"the {self.name} output is already streaming a trajectory; "
                                  "stop it first")
            self._stop_requested.clear()  # from here on, stop() applies to this trajectory
            try:
                self._ensure_open()
            except OutputError as exc:
                return self._result(StreamStatus.FAILED, str(exc), 0, None)
            times = self._continuing_times(trajectory)
            try:
                self.gate.check_trajectory(trajectory.joint_names, times, trajectory.q)
            except SafetyError as exc:
                return self._hold_result(StreamStatus.REJECTED,
                                         f"Refused: {exc}. Nothing was sent.", 0, None)
            refusal = self._refusal(trajectory)
            if refusal is not None:
                return self._hold_result(StreamStatus.REJECTED,
                                         f"Refused: {refusal}. Nothing was sent.", 0, None)
            if self._stop_requested.is_set():  # stopped while it was being checked
                return self._hold_result(StreamStatus.STOPPED, "Stopped by the operator before "
                                         "the first sample; nothing was sent.", 0, None)
            self._rate_hz = float(trajectory.rate_hz)
            self._set(OutputState.STREAMING, f"streaming {len(trajectory)} samples")
        return self._run(trajectory, times, on_sample, clock, sleep)

    # -------------------------------------------------------- internals
    def _continuing_times(self, trajectory) -> np.ndarray:
        """The trajectory's times on the output's time base, one period after the last sample.

        Each trajectory starts at t = 0; the gate compares its first sample
        with the position held from the previous command, one period earlier.
        """
        times = np.asarray(trajectory.times, dtype=float)
        if self.gate.last_time is None or len(times) == 0:
            return times
        return times - times[0] + self.gate.last_time + 1.0 / float(trajectory.rate_hz)

    def _run(self, trajectory, times, on_sample, clock, sleep) -> StreamResult:
        trajectory_times = np.asarray(trajectory.times, dtype=float)
        q_all = np.asarray(trajectory.q, dtype=float)
        sent = 0
        worst: float | None = None

        def emit(k: int) -> None:
            nonlocal sent, worst
            with self._lock:
                self._send_checked(float(times[k]), q_all[k], k)
                sent += 1
                if self._tracking_error is not None:
                    worst = max(worst or 0.0, self._tracking_error)
            if on_sample is not None:
                on_sample(k, float(trajectory_times[k]), q_all[k])

        def should_stop() -> bool:
            return self._stop_requested.is_set() or self._lost() is not None

        try:
            pacing = run_paced(times, emit, should_stop, clock, sleep)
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
        lost = self._lost()
        if lost is not None:
            with self._lock:
                self._set(OutputState.FAULT, lost)
            return self._result(StreamStatus.FAILED, f"{lost}; the stream stopped after {sent} "
                                f"of {len(times)} samples.", sent, worst)
        if pacing.outcome is Pacing.STOPPED:
            return self._hold_result(
                StreamStatus.STOPPED,
                f"Stopped by the operator after {sent} of {len(times)} samples; holding the "
                "last position sent.", sent, worst)
        message = (f"Sent {sent} samples ({trajectory.duration:.2f} s at "
                   f"{trajectory.rate_hz:g} Hz) to the {self.name} output.")
        if worst is not None:
            message += f" Max tracking error {np.degrees(worst):.3f} deg."
        if pacing.late:
            message += (f" {pacing.late} samples were more than one period late "
                        f"(worst {pacing.max_lateness_s * 1000:.1f} ms).")
        with self._lock:
            self._set(OutputState.READY, message)
        return self._result(StreamStatus.COMPLETED, message, sent, worst)

    def _send_checked(self, time_s: float, q, index: int | None) -> None:
        try:
            checked = self.gate.check(time_s, q, index)
        except SafetyError as exc:
            self._set(OutputState.STOPPED, f"{exc}; holding the last good position")
            raise
        try:
            self._deliver(time_s, checked, first=self.gate.last_q is None)
        except OutputError as exc:
            self._set(OutputState.FAULT, str(exc))
            raise
        self.gate.accept(time_s, checked)
        if self._state is OutputState.STOPPED:
            self._set(OutputState.READY, f"{self.name} output is ready")

    def _ensure_open(self) -> None:
        if self._state in (OutputState.CLOSED, OutputState.FAULT):
            self.open()

    def _set(self, state: OutputState, message: str) -> None:
        self._state = state
        self._message = message

    def _hold_result(self, status, message, sent, worst) -> StreamResult:
        with self._lock:
            self._set(OutputState.STOPPED, message)
        return self._result(status, message, sent, worst)

    def _result(self, status, message, sent, worst) -> StreamResult:
        last = None if self.gate.last_q is None else self.gate.last_q.copy()
        return StreamResult(status, message, sent, last, worst)
