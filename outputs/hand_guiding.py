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

Obstacles are braked for, not hit. With a scene (the output checks collisions),
each period looks ahead along the law's velocity by the distance the arm needs to
stop from it (the TCP decelerating within half of every joint's acceleration
limit, :meth:`Admittance.tcp_deceleration`, after one period's delay, plus
:data:`CLEARANCE_M` and two look-ahead steps): the poses on that line, the
orientation held, are collision-checked with the output's own checker (the one
``send`` uses), and the law's speed is capped at what comes to rest
:data:`CLEARANCE_M` before the first contact (:func:`motion.stopping.braking_speed`).
A push into the floor or a box so comes to rest 5 to 10 mm before it
(``GuideStatus.AT_OBSTACLE``), as a push out of a joint range rests at the range.
The whole velocity is braked, its direction kept: a push along a surface that leans
into it stops too.

Every other ending while moving is the project's controlled stop
(:func:`motion.stopping.stopping_samples`, each joint within its ``max_decel``), never a
step to rest: a sample the gate still refuses (status ``refused``), the measured
joints more than :data:`FOLLOW_TOLERANCE_RAD` from the sample sent (a drive that
cannot hold against the push: ``fault``), a hand pushing harder than
:data:`MAX_HAND_FORCE_N` (``refused``). The stop continues the last two samples'
joint velocity and decelerates along it, every stopping sample through ``send``; only
if one of those is refused too does the arm hold where it is (said in the message).
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass

import numpy as np

from errors import InputError
from motion.admittance import REST_SPEED_M_S, Admittance, AdmittanceParams, Limiter
from motion.cartesian_step import flange_to_world, joints_for_twist, rotation_error
from motion.speed_cap import OperatingMode
from motion.stopping import (
    StopKind,
    StopReport,
    braking_distance,
    braking_speed,
    deceleration,
    stopping_samples,
)
from motion.trajectory import Trajectory
from outputs.safety_gate import SafetyError

PERIOD_S = 0.01  # the loop's period: the gate's nominal sample period (Output.send)
SETTLE_S = 2.0  # after the hand's time, how long the arm may take to come to rest [s]
MAX_SECONDS = 600.0  # the longest a hand may push in one guiding [s]
# The hardest push guiding accepts [N]. A person leading a tool pushes with some 50 to
# 150 N (ISO/TS 15066 puts a hand's and an arm's transient contact limits at 140 to 190 N);
# 500 N is a shove with the body's weight behind it. The law needs no more (105 N already
# reaches the 250 mm/s cap), and the simulated drives are sized for a 150 N push
# (kinematics/urdf_export.joint_efforts): anything harder is not a hand guiding.
MAX_HAND_FORCE_N = 500.0
# Where the hand may push, from the TCP [m]: on the tool, a metre at most.
MAX_OFFSET_M = 1.0
# The measured joints may lag the sample sent by this much [rad] before guiding faults (a
# drive that cannot hold): guiding at 250 mm/s lags by some 0.05 deg in the simulation
# (the drives' gains: docs/outputs.md), a 150 N push at rest moves no joint 0.01 deg.
FOLLOW_TOLERANCE_RAD = math.radians(0.5)
# How far before a contact the look-ahead brings the arm to rest [m] (at least).
CLEARANCE_M = 0.005
# The look-ahead's poses along the TCP's line are this far apart [m] (the collision check
# probes between them at its own 5 mm of any point of the robot).
LOOK_STEP_M = 0.005


class GuideStatus(enum.Enum):
    AT_REST = "at rest"  # the hand let go, the arm came to rest
    AT_RANGE = "at a joint range"  # ... having been pushed to the end of a joint's range
    AT_OBSTACLE = "before an obstacle"  # ... having been braked before a contact
    MOVING = "still moving"  # settle_s ran out before it came to rest
    REFUSED = "refused"  # a sample refused (or the hand too hard): a controlled stop
    FAULT = "fault"  # the joints did not follow the samples: a controlled stop


@dataclass(frozen=True)
class GuideSample:
    time_s: float  # since guiding started [s]
    q: np.ndarray  # the joints sent [rad]
    tcp_m: np.ndarray  # their TCP position [m]
    speed_m_s: float  # the TCP's speed since the previous sample [m/s]
    force_n: np.ndarray  # the sensor's force in the world frame [N]
    pushed: bool  # whether the hand pushed during this period
    limiter: Limiter
    stopping: bool = False  # a sample of the controlled stop that ended guiding


@dataclass(frozen=True)
class GuideResult:
    status: GuideStatus
    message: str
    samples: tuple[GuideSample, ...]
    max_speed_m_s: float
    travel_m: float  # from the start to where it rests (or stopped) [m]
    stop_distance_m: float  # the TCP's path from the hand's release to rest [m]
    stop_time_s: float  # from the release to rest [s]
    controlled_stop: StopReport | None = None  # how a refusal or a fault was brought to rest

    @property
    def ok(self) -> bool:
        return self.status in (GuideStatus.AT_REST, GuideStatus.AT_RANGE,
                               GuideStatus.AT_OBSTACLE)


def guide(output, model, mode: OperatingMode, hand, seconds: float,
          params: AdmittanceParams | None = None, settle_s: float = SETTLE_S,
          on_sample=None, paced: bool = False, offset_m=(0.0, 0.0, 0.0)) -> GuideResult:
    """Guide the arm by the force a hand applies for ``seconds`` [s]: ``hand(t)`` gives the
    force [N] (3,) in the world frame at t [s] since the start, or None (not touching),
    pushed at ``offset_m`` [m] from the TCP in the TCP's frame (at most MAX_OFFSET_M away;
    a force above MAX_HAND_FORCE_N ends guiding with a controlled stop).

    The output must be open at a known position and have ``wrench()`` and
    ``set_hand_force`` (the sim). ``paced``: one period of wall time a sample (a
    person's hand); unpaced, the simulation runs as fast as it computes.
    ``on_sample(GuideSample)`` is called after each sample sent (the controlled stop's
    too, ``stopping`` set).
    """
    if not hasattr(output, "wrench"):
        raise InputError(f"hand guiding needs a force/torque sensor at the flange; the "
                         f"{output.name} output has none (the sim output has)")
    if not (np.isfinite(seconds) and 0 < seconds <= MAX_SECONDS):
        raise InputError(f"hand guiding for {seconds!r} s: allowed 0 < seconds <= "
                         f"{MAX_SECONDS:g}")
    offset_m = np.asarray(offset_m, dtype=float).reshape(3)
    reach = float(np.linalg.norm(offset_m))
    if not (math.isfinite(reach) and reach <= MAX_OFFSET_M):
        raise InputError(f"the hand pushes {reach * 1000:g} mm from the TCP: allowed up to "
                         f"{MAX_OFFSET_M * 1000:g} mm (on the tool)")
    start_q = output.status().last_q
    if start_q is None:
        raise InputError("hand guiding needs the robot's position: open the output at it")
    law = Admittance(model, start_q, mode, PERIOD_S, params)
    look = _LookAhead(output, model) if getattr(output, "scene", None) is not None else None
    t0 = output.gate.last_time
    wall0 = time.monotonic()
    samples: list[GuideSample] = []
    delivered = [np.array(start_q, dtype=float)] * 2  # the last two samples sent
    tcp = model.fk(law.q)[:3, 3]
    path = 0.0
    released_at, released_path = None, 0.0
    status, limited_by, blocked = GuideStatus.MOVING, None, False
    ending = None  # why guiding stops with a controlled stop
    force_world, pushed, limiter = np.zeros(3), False, Limiter.NONE
    t = 0.0
    k = 0
    try:
        while True:
            k += 1
            t = k * PERIOD_S
            force = hand(t) if t <= seconds else None
            pushed = force is not None
            if pushed:
                force = np.asarray(force, dtype=float).reshape(3)
                hardness = float(np.linalg.norm(force))
                if not hardness <= MAX_HAND_FORCE_N:
                    status = GuideStatus.REFUSED
                    ending = (f"the hand pushes with {hardness:.4g} N, more than the "
                              f"{MAX_HAND_FORCE_N:g} N guiding accepts")
                    break
            output.set_hand_force(force, offset_m)
            if force is None and released_at is None:
                released_at, released_path = t - PERIOD_S, path
            reading = output.wrench()  # after the previous period's physics
            force_world = flange_to_world(model, law.q) @ reading.force_n
            limit = None if look is None else look.speed_limit(law, force_world)
            wanted = float(np.linalg.norm(law.velocity_for(force_world)))
            step = law.step(force_world, limit)
            try:
                output.send(t0 + t, step.q)
            except SafetyError as exc:
                status, ending = GuideStatus.REFUSED, str(exc)
                break
            delivered = [delivered[1], step.q]
            lag = float(np.abs(output.measured_q() - step.q).max())
            previous, tcp = tcp, model.fk(step.q)[:3, 3]
            path += float(np.linalg.norm(tcp - previous))
            limiter = step.limiter
            if pushed:  # held at a range or before an obstacle by the push, or not
                limited_by = step.joint if step.limiter is Limiter.JOINT_RANGE else None
                blocked = limit is not None and limit < wanted
            sample = GuideSample(t, step.q, tcp, float(np.linalg.norm(step.tcp_velocity_m_s)),
                                 force_world, pushed, step.limiter)
            samples.append(sample)
            if on_sample is not None:
                on_sample(sample)
            if lag > FOLLOW_TOLERANCE_RAD:
                status = GuideStatus.FAULT
                ending = (f"the joints lag the samples by {math.degrees(lag):.2f} deg, more "
                          f"than the {math.degrees(FOLLOW_TOLERANCE_RAD):g} deg allowed (a "
                          f"drive cannot hold against the push)")
                break
            if released_at is not None and law.at_rest:
                status = GuideStatus.AT_REST
                if limited_by is not None:
                    status = GuideStatus.AT_RANGE
                elif blocked:
                    status = GuideStatus.AT_OBSTACLE
                break
            if t > seconds + settle_s:
                break
            if paced:
                delay = wall0 + t - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
        stop, held = None, None
        if ending is not None:
            sent_at = t0 + (samples[-1].time_s if samples else 0.0)
            stop, held = _controlled_stop(output, model, delivered, sent_at, t0, samples,
                                          force_world, pushed, limiter, on_sample)
            if samples:
                tcp = samples[-1].tcp_m
    finally:
        output.set_hand_force(None)
    travel = float(np.linalg.norm(tcp - model.fk(start_q)[:3, 3]))
    max_speed = max((s.speed_m_s for s in samples), default=0.0)
    stop_time = (samples[-1].time_s - released_at) if released_at is not None and samples \
        else 0.0
    stop_distance = path - released_path if released_at is not None else 0.0
    where = f"TCP moved {travel * 1000:.1f} mm (at most {max_speed * 1000:.0f} mm/s)"
    if ending is not None:
        message = f"Hand guiding stopped: {ending}; {stop.sentence()}"
        if held is not None:
            message += f", then held where it was: its stop was refused too ({held})"
        message += f"; {where}."
    elif status is GuideStatus.MOVING:
        message = (f"Hand guiding: the arm was still moving {settle_s:g} s after the hand "
                   f"let go; {where}.")
    else:
        message = (f"Hand guiding: {where}; at rest {stop_time:.2f} s and "
                   f"{stop_distance * 1000:.1f} mm after the hand let go")
        if status is GuideStatus.AT_RANGE:
            joint = model.joint_names[limited_by]
            message += f", held at the end of {joint}'s range"
        elif status is GuideStatus.AT_OBSTACLE:
            message += f", braked to rest before {look.hit.link_a} would touch {look.hit.link_b}"
        message += "."
    return GuideResult(status, message, tuple(samples), max_speed, travel, stop_distance,
                       stop_time, stop)


class _LookAhead:
    """The speed the arm may have along the law's velocity to rest before a contact."""

    def __init__(self, output, model):
        self.output = output
        self.model = model
        self.hit = None  # the last contact found ahead (outputs.pybullet.collision.Collision)

    def speed_limit(self, law: Admittance, force_world) -> float | None:
        """The TCP speed [m/s] that rests CLEARANCE_M before the first contact along the
        law's velocity for this force, None when none lies within its stopping distance."""
        velocity = law.velocity_for(force_world)
        speed = float(np.linalg.norm(velocity))
        if speed < REST_SPEED_M_S:
            return None
        direction = velocity / speed
        decel = law.tcp_deceleration(direction)
        ahead = braking_distance(speed, decel, 2 * PERIOD_S) + CLEARANCE_M + 2 * LOOK_STEP_M
        poses = self._line(law.q, direction, math.ceil(ahead / LOOK_STEP_M))
        hit = self.output._first_collision(np.arange(len(poses)) * PERIOD_S, poses)
        if hit is None:
            return None
        self.hit = hit
        free = (hit.sample_index - 1) * LOOK_STEP_M - CLEARANCE_M  # the last free pose's
        return braking_speed(free, decel, PERIOD_S)

    def _line(self, q, direction, count: int) -> np.ndarray:
        """Joints [rad] (count + 1, n) at q and every LOOK_STEP_M along the TCP's line in
        ``direction``, the orientation held (each from the last by one Cartesian step)."""
        model = self.model
        start = model.fk(q)
        poses = [np.asarray(q, dtype=float)]
        for i in range(1, count + 1):
            q = poses[-1]
            pose = model.fk(q)
            error = np.concatenate([start[:3, 3] + i * LOOK_STEP_M * direction - pose[:3, 3],
                                    rotation_error(start[:3, :3], pose[:3, :3])])
            poses.append(q + joints_for_twist(model.jacobian(q), error).qd)
        return np.array(poses)


def _controlled_stop(output, model, delivered, sent_at: float, t0: float, samples: list,
                     force_world, pushed: bool, limiter: Limiter,
                     on_sample) -> tuple[StopReport, str | None]:
    """Bring the arm to rest from the last two samples ``delivered`` (the last sent at
    ``sent_at`` [s]) with the project's controlled stop: their joint velocity continued
    and decelerated along it within every joint's ``max_decel`` (motion.stopping), each
    stopping sample sent through the gate and appended to ``samples``. Returns the stop's
    report and, when a stopping sample was refused too (the arm then holds), why."""
    before, last = (np.asarray(q, dtype=float) for q in delivered)
    qd = (last - before) / PERIOD_S
    decel = deceleration(model, StopKind.STOP)
    periods = math.ceil(float(np.max(np.abs(qd) / decel)) / PERIOD_S) + 3
    q = last + qd * PERIOD_S * np.arange(-1, periods + 1)[:, None]
    times = np.arange(len(q)) * PERIOD_S
    trajectory = Trajectory(times, q, np.tile(qd, (len(q), 1)), tuple(model.joint_names),
                            1.0 / PERIOD_S, model.fk(q)[:, :3, 3])
    sent, held, distance = 0, None, 0.0
    tcp = model.fk(last)[:3, 3]
    for stop_sample in stopping_samples(trajectory, 1, decel):
        time_s = sent_at + (sent + 1) * PERIOD_S
        try:
            output.send(time_s, stop_sample.q)
        except SafetyError as exc:
            held = str(exc)
            break
        sent += 1
        previous, tcp = tcp, model.fk(stop_sample.q)[:3, 3]
        step = float(np.linalg.norm(tcp - previous))
        distance += step
        sample = GuideSample(time_s - t0, stop_sample.q, tcp, step / PERIOD_S, force_world,
                             pushed, limiter, stopping=True)
        samples.append(sample)
        if on_sample is not None:
            on_sample(sample)
    report = StopReport(StopKind.STOP, sent * PERIOD_S, distance, sent, 1,
                        float(sent * PERIOD_S))
    return report, held
