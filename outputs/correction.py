"""A streamed sample corrected online: the one hook of ``Output.stream`` for sensing laws.

A :class:`StreamCorrection` is armed on an output (seam tracking:
``SimOutput.track``, :mod:`outputs.tracking`; constant contact force:
``SimOutput.press``, :mod:`outputs.contact_force`) and applied by the base class
to every sample of a stream before the safety gate (:meth:`outputs.base.Output._run`),
so the gate checks each corrected sample (limits, speeds, steps) as any other.
A law says only how far the TCP moves off the plan (:meth:`StreamCorrection.offset`,
world [m], bounded by the law); this class makes the joints follow it, keeps the
next sample ready ahead of its deadline, holds the offset while a stop decelerates
along the corrected path, and, when the law asks (:meth:`StreamCorrection.release`),
brings the offset back to zero at rest after the stream, so the robot ends on its
plan (the next motion starts where the robot is held).

Sample ``k`` is corrected right after sample ``k - 1`` was delivered (:meth:`prepare`),
while the stream waits for its deadline, so the law's cost never makes it late. The
corrected pose becomes joints by Newton steps on the Jacobian from the previous
sample's joint correction, until the pose is within 1 nm (one step, as an offset
changes by a fraction of a millimetre between samples; at most three, the residual
within :data:`MAX_RESIDUAL_M` or an error).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from errors import OutputError
from motion.cartesian_step import rotation_error

# A corrected sample's TCP farther than this from its target is an error [m].
MAX_RESIDUAL_M = 1e-6
NEWTON_STEPS = 3  # at most; one is enough from the previous sample's joint correction
CONVERGED = 1e-9  # [m, rad]: no further step
# A release after a stream takes at most this long [s] (a law's bounds make it far shorter).
MAX_RELEASE_S = 2.0


class StreamCorrection:
    """The correction of every stream while armed. Subclasses say the offset: ``_start``,
    ``offset``, ``held``, ``_state``/``_restore``, and optionally ``release``."""

    name = "correction"  # in errors: "seam tracking", "contact force"

    def __init__(self, model, robot_q: Callable[[], np.ndarray]):
        self.model = model
        self.robot_q = robot_q  # the joints measured now [rad]
        self.samples = 0
        self.lost = None  # set when the last stream was stopped by the law (see stop_reason)
        self.continues = False  # the running stream goes on from the one before (_carried)
        self._prepared: tuple[int, np.ndarray] | None = None
        self._active = False  # the running stream is corrected (_applies)
        self._shift = np.zeros(model.n)  # the running stream's joints moved off its plan
        self._dq = np.zeros(model.n)  # the last sample's joint correction
        self._last_q: np.ndarray | None = None  # the last corrected sample [rad]

    def expect(self, trajectory, centre) -> None:
        """``trajectory`` (to be streamed next) is about ``centre`` (N, 3) [m] (a weave's
        programmed path); by default nothing to know."""

    # ------------------------------------------------ called by the output's stream
    def begin(self, trajectory, stop: Callable[[], None]) -> None:
        """A stream of ``trajectory`` starts; ``stop()`` stops it (a law's lost case). A
        stream the law does not correct (:meth:`_applies`) goes through as it is; one that
        goes on from the last (:meth:`_carried`) keeps its held joint correction."""
        self._stop = stop
        self._prepared = None
        self.lost, self.samples = None, 0
        self._active = self._applies(trajectory)
        if not self._active:
            self._last_q, self.continues = None, False
            return
        carried = self._carried(trajectory)
        self.continues = carried is not None
        self._shift = np.zeros(self.model.n) if carried is None else carried
        if carried is None:
            self._dq = np.zeros(self.model.n)
        q = np.asarray(trajectory.q, dtype=float) - self._shift  # the plan's joints
        self._poses = self.model.fk(q).reshape(-1, 4, 4)
        self._period = 1.0 / float(trajectory.rate_hz)
        self._start(trajectory)

    def prepare(self, k: int, time_s: float, q) -> None:
        """Correct plan sample ``k`` now, ahead of its deadline (right after sample k - 1 was
        delivered): :meth:`sample` then gives it at once."""
        if self._active:
            self._prepared = (k, self._correct(k, time_s, q))

    def sample(self, k: int, time_s: float, q) -> np.ndarray:
        """Plan sample ``k`` due at ``time_s`` [s] (joints ``q``), corrected."""
        if not self._active:
            return q
        if self._prepared is not None and self._prepared[0] == k:
            prepared, self._prepared = self._prepared[1], None  # sent: kept, not undone
            return prepared
        return self._correct(k, time_s, q)

    def stopping(self, time_s: float, q, index: int) -> np.ndarray:
        """A stopping sample (joints ``q``, near plan sample ``index``), moved by the offset
        held (brought to rest by the law, never a step)."""
        if not self._active:
            return q
        self._unprepare()
        return self._corrected(min(index, len(self._poses) - 1), q, self.held(time_s),
                               exact_pose=False)

    def settle(self, time_s: float, q, index: int) -> np.ndarray | None:
        """After the stream (completed or stopped at rest at ``q``, near plan sample
        ``index``): one more sample at rest while the law releases its offset, or None
        when there is nothing (more) to release. The last one is ``q`` itself."""
        if not self._active:
            return None
        self._unprepare()
        offset = self.release(time_s)
        if offset is None:
            return None
        if not np.any(offset):
            self._dq = np.zeros(self.model.n)
            return np.asarray(q, dtype=float)
        return self._corrected(min(index, len(self._poses) - 1), q, offset, exact_pose=False)

    def stop_reason(self) -> str | None:
        """Why the law stopped the last stream, or None (the operator's stop)."""
        return None if self.lost is None else self.lost.message

    # ------------------------------------------------------------ the law's hooks
    def _applies(self, trajectory) -> bool:
        """Whether the stream of ``trajectory`` is corrected (by default every one)."""
        return True

    def _carried(self, trajectory) -> np.ndarray | None:
        """The held joint correction [rad] the stream of ``trajectory`` goes on from (it was
        moved by it to start where the robot is held), or None: a fresh start (default)."""
        return None

    def _start(self, trajectory) -> None:
        """A stream starts: the law's state from zero."""

    def offset(self, k: int, time_s: float) -> np.ndarray:
        """The TCP's offset from plan sample ``k`` due at ``time_s`` [s] (world, [m])."""
        raise NotImplementedError

    def held(self, time_s: float) -> np.ndarray:
        """The offset while a stop decelerates (world, [m]), brought to rest."""
        raise NotImplementedError

    def release(self, time_s: float) -> np.ndarray | None:
        """The offset of the next sample at rest after the stream, towards zero; None when
        the law leaves its offset where it is (the default) or has released it."""
        return None

    def _state(self):
        """The law's state before a sample is computed (restored when it is not sent)."""
        return None

    def _restore(self, state) -> None:
        pass

    # ------------------------------------------------------------------ internals
    def _correct(self, k: int, time_s: float, q) -> np.ndarray:
        self._prepared = None
        self._before = (self._state(), self._dq)
        self.samples += 1
        return self._corrected(k, q, self.offset(k, time_s))

    def _unprepare(self) -> None:
        if self._prepared is not None:  # prepared, never sent: on from the last one sent
            state, self._dq = self._before
            self._restore(state)
            self._prepared = None

    def _lose(self, why) -> None:
        """The law lost what it follows: the stream is stopped (once), ``why`` kept."""
        if self.lost is None:
            self.lost = why
            self._on_lost(why)

    def _on_lost(self, why) -> None:
        self._stop()

    def _corrected(self, k: int, q, offset, exact_pose: bool = True) -> np.ndarray:
        """Joints near ``q`` that put the TCP at plan sample k's pose moved by ``offset``;
        a stopping sample (``exact_pose`` False) keeps its own pose, moved."""
        q = np.asarray(q, dtype=float) - self._shift  # the plan's (a carried stream: unmoved)
        if not np.any(offset) and not self._dq.any():
            self._last_q = q
            return q
        pose = self._poses[k].copy() if exact_pose else self.model.fk(q)
        pose[:3, 3] += offset
        solution = q + self._dq
        for step in range(NEWTON_STEPS + 1):
            current = self.model.fk(solution)
            error = np.concatenate([pose[:3, 3] - current[:3, 3],
                                    rotation_error(pose[:3, :3], current[:3, :3])])
            if step == NEWTON_STEPS or np.abs(error).max() < CONVERGED:
                break
            jacobian = self.model.jacobian(solution)
            try:
                solution = solution + np.linalg.solve(jacobian, error)
            except np.linalg.LinAlgError:  # singular: the least-squares step
                solution = solution + np.linalg.lstsq(jacobian, error, rcond=None)[0]
        residual = float(np.linalg.norm(error[:3]))
        if residual > MAX_RESIDUAL_M:
            raise OutputError(f"{self.name}: the corrected sample is {residual * 1000:.3f} mm "
                              "off its target (near a singularity?)")
        self._dq = solution - q
        self._last_q = solution
        return solution


def joints_at(model, pose, q) -> np.ndarray:
    """Joints [rad] near q that put the TCP at ``pose`` (4, 4) world -> TCP, a few mm from
    ``fk(q)`` (a correction taken off, a resume's): Newton steps on the Jacobian, as a
    corrected sample's; off by more than :data:`MAX_RESIDUAL_M` is an error."""
    solution = np.asarray(q, dtype=float).copy()
    for _ in range(4 * NEWTON_STEPS):
        current = model.fk(solution)
        error = np.concatenate([pose[:3, 3] - current[:3, 3],
                                rotation_error(pose[:3, :3], current[:3, :3])])
        if np.abs(error).max() < CONVERGED:
            return solution
        step, *_ = np.linalg.lstsq(model.jacobian(solution), error, rcond=None)
        solution = solution + step
    residual = float(np.linalg.norm(error[:3]))
    if residual > MAX_RESIDUAL_M:
        raise OutputError(f"no joints near the robot put the TCP at the pose: "
                          f"{residual * 1000:.3f} mm off it (near a singularity?)")
    return solution
