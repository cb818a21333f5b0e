"""Constant contact force in the streaming loop: every sample moved along the pressing direction.

A :class:`ContactCorrection` is armed on an output with a flange force/torque
sensor (``SimOutput.press``): a :class:`outputs.correction.StreamCorrection`,
so every streamed sample is corrected, checked by the gate, a pause or a stop
decelerates along the corrected path with the offset held, and at rest (after
the stream, or after its stop) the offset goes back to zero within the law's
bounds: the contact released, the robot on its plan. Per sample ``k`` (computed
right after sample ``k - 1`` was delivered) the sensor's force, read after that
sample, goes to :class:`motion.contact_force.ContactForceLaw`, whose offset along
the direction moves the planned pose. At the offset's bound with no contact
(the surface ended, or was never within reach) the stream is stopped
(``on_lost``, by default the output's stop), its result saying why.

:func:`press_along` streams one planned path so and says how the force was held.
The contact must be beyond the sensor (the tool's links): a contact on the arm
itself is not seen by it.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from errors import InputError
from motion.cartesian_step import flange_to_world
from motion.contact_force import ContactForceLaw, ContactParams, ContactState
from outputs.correction import StreamCorrection
from outputs.streaming import precise_sleep
from units import m_to_mm

TOLERANCE = 0.10  # "held": within 10 % of the set force


@dataclass(frozen=True)
class ContactLost:
    """Why a stream in contact was stopped."""

    time_s: float
    offset_m: float
    message: str


@dataclass(frozen=True)
class ContactView:
    """A contact force's latest sample, as the window's Sensor tab shows it (the output's
    child sends one per progress batch at most: :mod:`outputs.process_child`)."""

    force_n: float  # the set force [N]
    normal_force_n: float  # the surface's push now, from ``wrench`` [N]
    offset_m: float  # the correction along the pressing direction (the next sample's) [m]
    state: ContactState  # the law's at its latest step (RELEASING/RELEASED after a stream)
    wrench: object  # outputs.pybullet.wrench_sensor.WrenchReading: the flange sensor's
    lost: ContactLost | None = None  # the contact lost beyond max_mm, once


class ContactCorrection(StreamCorrection):
    """Holds ``force_n`` [N] along ``direction`` (world, into the surface) on every stream
    while armed; the law starts from zero on each."""

    name = "contact force"

    def __init__(self, model, force_n: float, direction, read_force: Callable[[], np.ndarray],
                 robot_q: Callable[[], np.ndarray], params: ContactParams | None = None,
                 on_lost: Callable[[ContactLost], None] | None = None):
        if model.position_only:
            raise InputError(f"contact force control needs an arm; {model.name} is a leg")
        super().__init__(model, robot_q)
        # checked now, a law made per stream
        self._law = ContactForceLaw(force_n, direction, 0.01, params)
        self.force_n, self.direction = self._law.force_n, self._law.direction
        self.params = self._law.params
        self.read_force = read_force  # the flange sensor's force, flange frame [N]
        self.on_lost = on_lost
        # the last stream's samples: (time [s], normal force measured before it [N],
        # offset [m], status)
        self.log: list[tuple[float, float, float, ContactState]] = []
        self.state = ContactState.APPROACHING  # the law's now (see view)

    def normal_force(self) -> float:
        """The surface's push against the direction now [N] (the sensor, turned to world by
        the joints measured)."""
        rotation = flange_to_world(self.model, self.robot_q())
        return self._law.normal_force(rotation @ np.asarray(self.read_force(), dtype=float))

    def view(self, wrench, lost: ContactLost | None = None) -> ContactView:
        """The contact now, with the flange sensor's latest ``wrench`` (a WrenchReading, the
        flange's frame) turned to world by the joints measured."""
        rotation = flange_to_world(self.model, self.robot_q())
        normal = self._law.normal_force(rotation @ np.asarray(wrench.force_n, dtype=float))
        return ContactView(self.force_n, normal, self._law.offset_m, self.state, wrench, lost)

    # ------------------------------------------------------------ the law's hooks
    def _start(self, trajectory) -> None:
        self._law = ContactForceLaw(self.force_n, self.direction, self._period, self.params)
        self.log, self.state = [], ContactState.APPROACHING

    def offset(self, k: int, time_s: float) -> np.ndarray:
        if k == 0:  # the held position: the stream starts where the robot is
            self.log.append((time_s, 0.0, 0.0, ContactState.APPROACHING))
            return np.zeros(3)
        force = self.normal_force()
        status = self.state = self._law.step(force)
        self.log.append((time_s, force, self._law.offset_m, status))
        if status is ContactState.LOST:
            self._lose(ContactLost(time_s, self._law.offset_m, (
                f"contact force: no contact {m_to_mm(self.params.max_offset_m):g} mm along "
                f"the pressing direction (max_mm), {max(force, 0.0):.1f} N of "
                f"{self.force_n:g} N: the surface ended or is out of reach")))
        return self._law.offset_m * self.direction

    def held(self, time_s: float) -> np.ndarray:
        self._law.hold()
        return self._law.offset_m * self.direction

    def release(self, time_s: float) -> np.ndarray | None:
        if not self._law.release():
            self.state = ContactState.RELEASED
            return None
        self.state = ContactState.RELEASING
        return self._law.offset_m * self.direction

    def _state(self):
        return self._law.offset_m, self._law.speed_m_s, len(self.log)

    def _restore(self, state) -> None:
        self._law.offset_m, self._law.speed_m_s, count = state
        del self.log[count:]

    def _on_lost(self, lost: ContactLost) -> None:
        (self.on_lost or (lambda _lost: self._stop()))(lost)


class ContactStatus(enum.Enum):
    HELD = "held"  # within the tolerance from the settle time to the end
    NOT_HELD = "not held"  # contact made, but the force left the tolerance after settling
    NO_CONTACT = "no contact"  # the force never reached the tolerance (or contact lost)
    REFUSED = "refused"  # the gate refused a sample, or the output failed: holding there




@dataclass(frozen=True)
class ContactResult:
    status: ContactStatus
    message: str
    times_s: np.ndarray  # (K,) since the path's start, of the samples sent [s]
    normal_force_n: np.ndarray  # (K,) measured after each sample [N]
    offset_m: np.ndarray  # (K,) the correction along the pressing direction [m]
    settle_time_s: float | None  # from which the force stayed within the tolerance [s]

    @property
    def ok(self) -> bool:
        return self.status is ContactStatus.HELD


def press_along(output, model, trajectory, force_n: float, direction,
                params: ContactParams | None = None, on_sample=None,
                clock=time.monotonic, sleep=precise_sleep) -> ContactResult:
    """Stream ``trajectory`` (starting where the output holds the robot) pressing with
    ``force_n`` [N] along ``direction`` (world frame, into the surface), the contact
    released at the end; ``on_sample(index, t, q)`` after each sample sent (as
    ``Output.stream``'s, ``clock`` and ``sleep`` too)."""
    if not hasattr(output, "press"):
        raise InputError(f"contact force control needs a force/torque sensor at the flange; "
                         f"the {output.name} output has none (the sim output has)")
    correction = output.press(force_n, direction, params)
    try:
        streamed = output.stream(trajectory, on_sample=on_sample, clock=clock, sleep=sleep)
    finally:
        output.press(None)
    # each sample's force is read before the next one: the sample before's, in time
    log = correction.log
    times = np.array([t for t, *_ in log[:-1]]) - (log[0][0] if log else 0.0)
    forces = np.array([f for _, f, *_ in log[1:]])
    offsets = np.array([s for _, _, s, _ in log[:-1]])
    return _judged(streamed, correction, force_n, times, forces, offsets)


def _judged(streamed, correction, force_n, times, forces, offsets) -> ContactResult:
    inside = np.abs(forces - force_n) <= TOLERANCE * force_n
    settle = None
    if inside.size and inside[-1] and correction.lost is None:
        outside = np.flatnonzero(~inside)
        first = 0 if outside.size == 0 else int(outside[-1]) + 1
        settle = float(times[first])
    if streamed.status.value in ("rejected", "failed"):
        status, message = ContactStatus.REFUSED, f"Contact force stopped: {streamed.message}"
    elif not inside.any():
        status = ContactStatus.NO_CONTACT
        message = (f"Contact force: {force_n:g} N never reached along the path (the "
                   f"correction reached {offsets.max(initial=0) * 1000:.1f} mm).")
    elif settle is None:
        status = ContactStatus.NOT_HELD
        message = (f"Contact force: {force_n:g} N reached, then lost before the path's end"
                   + ("." if correction.lost is None else f" ({correction.lost.message})."))
    else:
        status = ContactStatus.HELD
        after = forces[times >= settle]
        message = (f"Contact force {force_n:g} N held within {TOLERANCE:.0%} from "
                   f"{settle:.2f} s to the path's end ({after.min():.1f}..{after.max():.1f} N).")
    return ContactResult(status, message, times, forces, offsets, settle)
