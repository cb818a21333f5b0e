"""Hand guiding in T1: the flange's F/T sensor read, the admittance law, the gate, each period.

Every period the output's force/torque reading (the tool's weight
compensated, :mod:`outputs.pybullet.wrench_sensor`) is turned into the world
frame, the admittance law (:mod:`motion.admittance`) gives the next joint
sample, and the sample goes out through ``Output.send``: the safety gate's
checks (ranges, speeds, the scene's collisions) as every motion's samples.
Only an output with a force/torque sensor can be guided (the ``sim``); in the
simulation a ``hand(t)`` pushes on the tool (``SimOutput.set_hand_force``), as
a person's hand would. Guiding ends when the hand has let go and the arm has
come to rest, or ``settle_s`` after the hand's time is up.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass

import numpy as np

from errors import InputError
from motion.admittance import Admittance, AdmittanceParams, Limiter
from motion.speed_cap import OperatingMode
from outputs.safety_gate import SafetyError

PERIOD_S = 0.01  # the loop's period: the gate's nominal sample period (Output.send)
SETTLE_S = 2.0  # after the hand's time, how long the arm may take to come to rest [s]
MAX_SECONDS = 600.0  # the longest a hand may push in one guiding [s]


class GuideStatus(enum.Enum):
    AT_REST = "at rest"  # the hand let go, the arm came to rest
    AT_RANGE = "at a joint range"  # ... having been pushed to the end of a joint's range
    MOVING = "still moving"  # settle_s ran out before it came to rest
    REFUSED = "refused"  # the gate (or a collision) refused a sample: holding there


@dataclass(frozen=True)
class GuideSample:
    time_s: float  # since guiding started [s]
    q: np.ndarray  # the joints sent [rad]
    tcp_m: np.ndarray  # their TCP position [m]
    speed_m_s: float  # the TCP's speed since the previous sample [m/s]
    force_n: np.ndarray  # the sensor's force in the world frame [N]
    pushed: bool  # whether the hand pushed during this period
    limiter: Limiter


@dataclass(frozen=True)
class GuideResult:
    status: GuideStatus
    message: str
    samples: tuple[GuideSample, ...]
    max_speed_m_s: float
    travel_m: float  # from the start to where it rests (or stopped) [m]
    stop_distance_m: float  # the TCP's path from the hand's release to rest [m]
    stop_time_s: float  # from the release to rest [s]

    @property
    def ok(self) -> bool:
        return self.status in (GuideStatus.AT_REST, GuideStatus.AT_RANGE)


def guide(output, model, mode: OperatingMode, hand, seconds: float,
          params: AdmittanceParams | None = None, settle_s: float = SETTLE_S,
          on_sample=None, paced: bool = False, offset_m=(0.0, 0.0, 0.0)) -> GuideResult:
    """Guide the arm by the force a hand applies for ``seconds`` [s]: ``hand(t)`` gives the
    force [N] (3,) in the world frame at t [s] since the start, or None (not touching),
    pushed at ``offset_m`` [m] from the TCP in the TCP's frame.

    The output must be open at a known position and have ``wrench()`` and
    ``set_hand_force`` (the sim). ``paced``: one period of wall time a sample (a
    person's hand); unpaced, the simulation runs as fast as it computes.
    ``on_sample(GuideSample)`` is called after each sample sent.
    """
    if not hasattr(output, "wrench"):
        raise InputError(f"hand guiding needs a force/torque sensor at the flange; the "
                         f"{output.name} output has none (the sim output has)")
    if not (np.isfinite(seconds) and 0 < seconds <= MAX_SECONDS):
        raise InputError(f"hand guiding for {seconds!r} s: allowed 0 < seconds <= "
                         f"{MAX_SECONDS:g}")
    start_q = output.status().last_q
    if start_q is None:
        raise InputError("hand guiding needs the robot's position: open the output at it")
    law = Admittance(model, start_q, mode, PERIOD_S, params)
    tool_rotation = model.spec.tool[:3, :3]
    t0 = output.gate.last_time
    wall0 = time.monotonic()
    samples: list[GuideSample] = []
    tcp = model.fk(law.q)[:3, 3]
    path = 0.0
    released_at, released_path = None, 0.0
    status, limited_by = GuideStatus.MOVING, None
    k = 0
    try:
        while True:
            k += 1
            t = k * PERIOD_S
            force = hand(t) if t <= seconds else None
            output.set_hand_force(force, offset_m)
            if force is None and released_at is None:
                released_at, released_path = t - PERIOD_S, path
            reading = output.wrench()  # after the previous period's physics
            rotation = model.fk(law.q)[:3, :3] @ tool_rotation.T  # world -> flange
            force_world = rotation @ reading.force_n
            step = law.step(force_world)
            output.send(t0 + t, step.q)
            previous, tcp = tcp, model.fk(step.q)[:3, 3]
            path += float(np.linalg.norm(tcp - previous))
            if force is not None:  # held at a range by the push, or not
                limited_by = step.joint if step.limiter is Limiter.JOINT_RANGE else None
            sample = GuideSample(t, step.q, tcp, float(np.linalg.norm(step.tcp_velocity_m_s)),
                                 force_world, force is not None, step.limiter)
            samples.append(sample)
            if on_sample is not None:
                on_sample(sample)
            if released_at is not None and law.at_rest:
                status = GuideStatus.AT_REST if limited_by is None else GuideStatus.AT_RANGE
                break
            if t > seconds + settle_s:
                break
            if paced:
                delay = wall0 + t - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
    except SafetyError as exc:
        status = GuideStatus.REFUSED
        refusal = str(exc)
    finally:
        output.set_hand_force(None)
    travel = float(np.linalg.norm(tcp - model.fk(start_q)[:3, 3]))
    max_speed = max((s.speed_m_s for s in samples), default=0.0)
    stop_time = (samples[-1].time_s - released_at) if released_at is not None and samples \
        else 0.0
    stop_distance = path - released_path if released_at is not None else 0.0
    where = f"TCP moved {travel * 1000:.1f} mm (at most {max_speed * 1000:.0f} mm/s)"
    if status is GuideStatus.REFUSED:
        message = f"Hand guiding stopped: {refusal}; {where}."
    elif status is GuideStatus.MOVING:
        message = (f"Hand guiding: the arm was still moving {settle_s:g} s after the hand "
                   f"let go; {where}.")
    else:
        message = (f"Hand guiding: {where}; at rest {stop_time:.2f} s and "
                   f"{stop_distance * 1000:.1f} mm after the hand let go")
        if status is GuideStatus.AT_RANGE:
            joint = model.joint_names[limited_by]
            message += f", held at the end of {joint}'s range"
        message += "."
    return GuideResult(status, message, tuple(samples), max_speed, travel, stop_distance,
                       stop_time)
