"""Constant contact force along a planned path: the flange sensor, the law, the gate, each sample.

Each sample of the trajectory (a MoveL along a surface) is displaced along the
pressing direction by :class:`motion.contact_force.ContactForceLaw` from the
force the flange's F/T sensor read after the previous sample, and sent with
``Output.send`` (the safety gate's checks). Needs an output with the sensor
(the sim). The contact must be beyond the sensor (the tool's links): a contact
on the arm itself is not seen by it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from errors import InputError
from motion.contact_force import ContactForceLaw, ContactParams
from outputs.safety_gate import SafetyError

TOLERANCE = 0.10  # "held": within 10 % of the set force


class ContactStatus(enum.Enum):
    HELD = "held"  # within the tolerance from the settle time to the end
    NOT_HELD = "not held"  # contact made, but the force left the tolerance after settling
    NO_CONTACT = "no contact"  # the path ended without the force reaching the tolerance
    REFUSED = "refused"  # the gate refused a sample: holding there


@dataclass(frozen=True)
class ContactResult:
    status: ContactStatus
    message: str
    times_s: np.ndarray  # (K,) since the path's start [s]
    normal_force_n: np.ndarray  # (K,) measured after each sample [N]
    offset_m: np.ndarray  # (K,) the correction along the pressing direction [m]
    settle_time_s: float | None  # from which the force stayed within the tolerance [s]

    @property
    def ok(self) -> bool:
        return self.status is ContactStatus.HELD


def press_along(output, model, trajectory, force_n: float, direction,
                params: ContactParams | None = None, on_sample=None) -> ContactResult:
    """Follow ``trajectory`` (starting where the output holds the robot) pressing with
    ``force_n`` [N] along ``direction`` (world frame, into the surface);
    ``on_sample(index, t, q)`` after each sample sent."""
    if not hasattr(output, "wrench"):
        raise InputError(f"contact force control needs a force/torque sensor at the flange; "
                         f"the {output.name} output has none (the sim output has)")
    period = float(trajectory.times[1] - trajectory.times[0])
    law = ContactForceLaw(model, force_n, direction, period, params)
    tool_rotation = model.spec.tool[:3, :3]
    t0 = output.gate.last_time
    times, forces, offsets = [], [], []
    q = np.asarray(trajectory.q[0], dtype=float)
    refusal = None
    try:
        for k in range(1, len(trajectory.times)):
            reading = output.wrench()
            rotation = model.fk(q)[:3, :3] @ tool_rotation.T  # world <- flange
            normal = law.normal_force(rotation @ reading.force_n)
            q = law.step(trajectory.q[k], normal)
            output.send(t0 + float(trajectory.times[k]), q)
            times.append(float(trajectory.times[k]))
            forces.append(law.normal_force(rotation @ output.wrench().force_n))
            offsets.append(law.offset_m)
            if on_sample is not None:
                on_sample(k, times[-1], q)
    except SafetyError as exc:
        refusal = str(exc)
    times_a, forces_a, offsets_a = map(np.array, (times, forces, offsets))
    inside = np.abs(forces_a - force_n) <= TOLERANCE * force_n
    settle = None
    if inside.size and inside[-1]:
        outside = np.flatnonzero(~inside)
        first = 0 if outside.size == 0 else int(outside[-1]) + 1
        settle = float(times_a[first])
    if refusal is not None:
        status, message = ContactStatus.REFUSED, f"Contact force stopped: {refusal}."
    elif settle is None and not inside.any():
        status = ContactStatus.NO_CONTACT
        message = (f"Contact force: {force_n:g} N never reached along the path (the "
                   f"correction reached {offsets_a.max(initial=0) * 1000:.1f} mm).")
    elif settle is None:
        status = ContactStatus.NOT_HELD
        message = f"Contact force: {force_n:g} N reached, then lost before the path's end."
    else:
        status = ContactStatus.HELD
        after = forces_a[times_a >= settle]
        message = (f"Contact force {force_n:g} N held within {TOLERANCE:.0%} from "
                   f"{settle:.2f} s to the path's end ({after.min():.1f}..{after.max():.1f} N).")
    return ContactResult(status, message, times_a, forces_a, offsets_a, settle)
