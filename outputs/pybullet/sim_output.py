"""The ``sim`` output: the robot's URDF in PyBullet, under position control.

DIRECT mode by default (no window; ``gui=True`` opens PyBullet's viewer).
Each sample steps the physics at :data:`TIME_STEP_S` up to the sample's time,
the joints' position targets moving linearly from the previous sample with
the velocity the two imply as feed-forward; the joints are then read back and
the tracking error (max |measured - commanded| over the joints) is kept for
the status and the stream's result. PyBullet's motors lag by about one
physics step, so the error is about joint speed x 4 ms (0.4 deg at 100 deg/s).
Gravity is on; the motors' forces are the URDF's effort limits, which hold the
arm against a hand's push (:func:`kinematics.urdf_export.joint_efforts`). On open the
robot is placed (a reset: a simulated robot has no history) at the declared
start (``open(start_q=...)``), else at the position held before a fault, else
at ``model.home``, and the gate starts from the joints measured there: every
trajectory must start at that position. Before a trajectory (or a ``send``
step) runs it is checked for collisions (:mod:`outputs.pybullet.collision`, the
base class) against the scene and refused with the first colliding sample and
the link pair; ``tool=`` (a cell tool's flange -> TCP) puts its torch and wire tip on
the robot (:mod:`outputs.pybullet.torch`) and :meth:`SimOutput.wire_contact` says
when the wire touches a ``weldable`` part (touch sensing). The world is built true
(``actual`` poses, seams: :mod:`.seam_bodies`), so after every sample of a stream the
robot's contacts with it are read (:mod:`.contact_watch`, collision detection): any
but the wire's touch stops the stream as the operator's stop does (``on_collision``:
a program's stop, the arc off first), and it ends REJECTED naming the link, the body
and the depth. A ``send`` sample is watched too, before its physics steps: a
collision refuses it (SafetyError, COLLISION), the caller's controlled stop follows
(hand guiding). While a contact force is armed (:meth:`SimOutput.press`) the tool's
pressing link may be in a ``compliance`` part up to the law's ``max_offset_m``
(:class:`~.contact_watch.Pressing`). ``check_collisions=False`` turns both checks off
(benchmarks).
A 6-axis force/torque sensor at the flange (:mod:`outputs.pybullet.wrench_sensor`)
is read after every sample (:meth:`SimOutput.wrench`), and a simulated hand
(:meth:`SimOutput.set_hand_force`) pushes on the tool at every physics step
until released: what hand guiding and the tests push with.
PyBullet failures (a physics client gone) are OutputErrors: the stream FAILS
and the next command reopens the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from errors import InputError, OutputError
from kinematics.urdf_export import GRAVITY_M_S2
from motion.contact_force import ContactParams
from motion.seam_tracking import DEFAULT_LIMITS, TrackingLimits
from outputs.base import Output, OutputState
from outputs.contact_force import ContactCorrection
from outputs.pybullet import bullet
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.checks import PYBULLET_CHECKS
from outputs.pybullet.contact_watch import ContactWatch, Pressing, WorldContact, build_world
from outputs.pybullet.laser_line import LaserLine
from outputs.pybullet.wrench_sensor import FlangeWrenchSensor, WrenchReading
from outputs.safety_gate import SPEED_MARGIN, GateReason, SafetyError
from outputs.scene import Scene, default_scene
from outputs.seam_sensor import SensorConfig
from outputs.tracking import SeamCorrection

TIME_STEP_S = 1.0 / 240.0  # PyBullet's default step, the rate it is tuned for
# The sim robot must be where it was placed, to this [rad], before the gate starts there.
PLACEMENT_TOLERANCE_RAD = 1e-6
# Position-control gains of PyBullet's motor constraint (dimensionless, per step): the
# motor asks for the velocity that closes POSITION_GAIN of the position error in one step,
# within the URDF's efforts. 1.0 (was 0.3) cut the weld seam's worst tracking error from
# 0.50 to 0.42 deg and a full-speed MoveJ's from 1.78 to 1.42 deg (docs/outputs.md).
POSITION_GAIN = 1.0
VELOCITY_GAIN = 1.0


# How much deeper than a refused send's contact the samples after it may go [m]: the
# controlled stop that follows (250 mm/s braked within the joints' max_decel) and guiding
# back out pass, pushing on into the part is refused again.
SEND_STOP_DEPTH_M = 0.010


@dataclass(frozen=True)
class WireContact:
    """The wire tip touching a weldable part."""

    body: str  # the obstacle's name
    distance_m: float  # signed: negative when they overlap [m]
    normal: np.ndarray  # (3,) world: the contact's normal, from the part towards the wire
    q: np.ndarray | None = None  # the joints measured when it was read [rad]: one reading
    # (3,) world [m]: the wire's deepest point in the part, where on the wire it touches
    # (above its tip on a face leaning toward it; programs.touch.touch_point)
    point_m: np.ndarray | None = None


class SimOutput(Output):
    name = "sim"
    uses_urdf = True

    def __init__(self, model, gui: bool = False, scene: Scene | str | Path | None = None,
                 urdf: str | Path | None = None, check_collisions: bool = True,
                 speed_margin: float = SPEED_MARGIN, tool=None):
        super().__init__(model, speed_margin, scene=default_scene(model) if scene is None
                         else scene, urdf=urdf, checks=PYBULLET_CHECKS, tool=tool)
        self.gui = gui
        self.world = self.scene  # the floor and obstacles built in the simulation
        self.check_collisions = check_collisions
        if not check_collisions:
            self.scene = None  # the base class checks collisions only with a scene
        self._robot: bullet.RobotBody | None = None
        self._efforts: list[float] = []
        self._bodies: dict[str, int] = {}  # obstacle name -> its body in the simulation
        self._sim_time = 0.0
        self._last_target: np.ndarray | None = None
        self._last_time = 0.0
        self._sensor: FlangeWrenchSensor | None = None
        self._wrench: WrenchReading | None = None
        self._hand: tuple[np.ndarray, np.ndarray] | None = None  # force [N], offset [m]
        self._watch: ContactWatch | None = None
        self._hit: WorldContact | None = None  # detected in the running stream
        self._sent_hit: WorldContact | None = None  # refused a send (see _detect_sent)
        # Called with the WorldContact when a stream's robot hits its world (a program's
        # stop: the arc off, then this output's stop); None: this output's stop().
        self.on_collision = None

    @property
    def sim_time(self) -> float:
        """The simulation's clock [s], on the output's time base (the gate's sample times):
        0 when the robot is placed on open, then each sample's time as it is reached."""
        return self._sim_time

    def wrench(self) -> WrenchReading:
        """The flange sensor's reading after the last sample (the tool's weight compensated);
        read now when no sample has been delivered since the robot was placed."""
        reading = self._wrench
        if reading is not None:
            return reading
        with self._lock:
            self._ensure_open()
            with bullet.errors_as_output_error("the PyBullet simulation"):
                self._wrench = self._sensor.read(self._sim_time)
            return self._wrench

    def set_hand_force(self, force_n=None, offset_m=(0.0, 0.0, 0.0)) -> None:
        """A simulated hand: push the tool with ``force_n`` (3,) [N] in the world frame, at
        ``offset_m`` (3,) [m] from the TCP in the TCP's frame, at every physics step from
        now on; ``None`` releases it. PyBullet forgets an external force after each step,
        so it is applied again before each."""
        if force_n is None:
            self._hand = None
            return
        force = np.asarray(force_n, dtype=float).reshape(3)
        offset = np.asarray(offset_m, dtype=float).reshape(3)
        if not (np.isfinite(force).all() and np.isfinite(offset).all()):
            raise OutputError("the hand's force and offset must be finite numbers")
        self._hand = (force, offset)

    # ------------------------------------------------------------ hooks
    def _open(self) -> None:
        client = bullet.connect(self.gui)
        try:
            with bullet.errors_as_output_error("the PyBullet simulation"):
                pybullet.setGravity(0, 0, -GRAVITY_M_S2, physicsClientId=client)
                pybullet.setTimeStep(TIME_STEP_S, physicsClientId=client)
                robot = bullet.load_robot_body(client, self.urdf_path, self.model.joint_names)
                world, bodies = build_world(client, self.world, robot, visual=True)
                efforts = [pybullet.getJointInfo(robot.body, i, physicsClientId=client)[10]
                           for i in robot.joint_indices]
                sensor = FlangeWrenchSensor(robot, GRAVITY_M_S2)
            watch = self._contact_watch(robot, world) if self.check_collisions else None
        except BaseException:
            bullet.disconnect(client)
            raise
        self._robot = robot
        self._efforts = efforts
        self._bodies = bodies
        self._sensor = sensor
        self._watch = watch
        self._wrench = None
        if self.gate.last_q is not None:  # reopened after a fault: where it was held
            self._place(self.gate.last_q, self.gate.last_time)

    def _start_position(self, start_q) -> np.ndarray:
        """Place the robot at the declared start (else home); the gate starts from its joints."""
        target = self.model.home if start_q is None else np.asarray(start_q, dtype=float)
        self._place(target, 0.0)
        measured = self._measured()
        if np.abs(measured - target).max() > PLACEMENT_TOLERANCE_RAD:
            raise OutputError(f"the simulated robot could not be placed at "
                              f"{np.degrees(target).round(3).tolist()} deg")
        return measured

    def _close(self) -> None:
        if self._robot is not None:
            bullet.disconnect(self._robot.client)
        if self._watch is not None:
            bullet.disconnect(self._watch.probe.client)
        self._robot = self._watch = None
        self._sensor = self._wrench = None

    def _deliver(self, time_s, q, first) -> None:
        if self._robot is None:
            raise OutputError("the PyBullet simulation is not open")
        with bullet.errors_as_output_error("the PyBullet simulation"):
            if self._watch is not None and self._state is not OutputState.STREAMING:
                # send(): after the gate and the nominal check, before the physics steps
                self._detect_sent(time_s, q)
            # The target moves linearly from the previous sample to this one, one
            # physics step at a time, at the velocity the two samples imply.
            start, dt = self._last_time, time_s - self._last_time
            velocity = (q - self._last_target) / dt
            client = self._robot.client
            while self._sim_time + TIME_STEP_S / 2 < time_s:
                fraction = min((self._sim_time + TIME_STEP_S - start) / dt, 1.0)
                self._command(self._last_target + fraction * (q - self._last_target), velocity)
                self._push()
                pybullet.stepSimulation(physicsClientId=client)
                self._sim_time += TIME_STEP_S
            self._command(q, velocity)
            self._last_target = q
            self._last_time = time_s
            measured = self._measured()
            self._wrench = self._sensor.read(time_s)
            self._tracking_error = float(np.abs(measured - q).max())
            self._reported(measured)
            self._reported_wrench(self._wrench.force_n, self._wrench.torque_nm)
            if self._watch is not None and self._state is OutputState.STREAMING \
                    and self._hit is None:
                self._detect(time_s, q)

    def _contact_watch(self, robot, world) -> ContactWatch:
        """The collision detection's watch: the robot's world here, and the same robot and
        world in a DIRECT client of their own where the commanded pose is tried."""
        client = bullet.connect(gui=False)
        try:
            probe = bullet.load_robot_body(client, self.urdf_path, self.model.joint_names)
            probe_world, _ = build_world(client, self.world, None, visual=False)
        except BaseException:
            bullet.disconnect(client)
            raise
        return ContactWatch(robot, world, probe, probe_world)

    def _pressing(self) -> Pressing | None:
        """What the armed contact force allows the watch: the tool's pressing link (the
        wire's tip on a torch, else tool0) in a compliant part, up to the law's max_offset_m."""
        pressing = self.pressing
        if pressing is None:
            return None
        robot = self._robot
        link = robot.tool_index if robot.wire_index is None else robot.wire_index
        return Pressing(link, pressing.params.max_offset_m)

    def _detect(self, time_s: float, q) -> None:
        """Collision detection: the robot hitting its world stops the stream (once)."""
        collision = self._watch.collision(time_s, q, self._pressing())
        if collision is None:
            return
        self._hit = collision
        (self.on_collision or (lambda _collision: self.stop()))(collision)

    def _detect_sent(self, time_s: float, q) -> None:
        """Collision detection of a single sample (``send``: hand guiding, jogging): a
        collision refuses it (SafetyError; the caller's controlled stop follows). Once
        refused, the samples that follow while in a contact (the controlled stop's, which
        decelerate along the last motion; guiding back out) are let through as long as no
        deeper than the refusal's depth plus :data:`SEND_STOP_DEPTH_M`; deeper is refused
        again. The first sample clear again re-arms the watch."""
        collision = self._watch.collision(time_s, q, self._pressing())
        if collision is None:
            self._sent_hit = None
            return
        hit = self._sent_hit
        if hit is not None and collision.depth_m <= hit.depth_m + SEND_STOP_DEPTH_M:
            return
        if hit is None:
            self._sent_hit = collision
        raise SafetyError(GateReason.COLLISION, f"Refused: {collision.message}")

    def _own_stop(self) -> str | None:
        collision, self._hit = self._hit, None
        return None if collision is None else collision.message

    def wire_contact(self) -> WireContact | None:
        """The wire tip's deepest contact with a weldable body of the world now, or None
        (none, no torch: ``tool=`` not given, or the simulation closed), with the joints
        measured in the same instant (the touch point is their TCP)."""
        robot = self._robot
        if robot is None or robot.wire_index is None:
            return None
        deepest = None
        with bullet.errors_as_output_error("the PyBullet simulation"):
            for obstacle in self.world.obstacles:
                if not obstacle.weldable:
                    continue
                for point in pybullet.getClosestPoints(
                        robot.body, self._bodies[obstacle.name], 0.0,
                        linkIndexA=robot.wire_index, physicsClientId=robot.client):
                    if deepest is None or point[8] < deepest.distance_m:
                        deepest = WireContact(obstacle.name, float(point[8]),
                                              np.array(point[7], dtype=float),
                                              point_m=np.array(point[5], dtype=float))
        if deepest is None:
            return None
        return WireContact(deepest.body, deepest.distance_m, deepest.normal, self._measured(),
                           deepest.point_m)

    @property
    def tracking(self) -> SeamCorrection | None:
        """The seam tracking armed by :meth:`track`, or None."""
        correction = self._correction
        return correction if isinstance(correction, SeamCorrection) else None

    def track(self, config: SensorConfig | None, limits: TrackingLimits = DEFAULT_LIMITS,
              on_lost=None) -> SeamCorrection | None:
        """Correct every following stream from a laser-line sensor of ``config`` casting its
        rays in this simulation (:mod:`outputs.tracking`); None turns tracking off.
        ``on_lost(step)``: called when the seam is lost (default: this output's stop)."""
        with self._lock:
            if self._state is OutputState.STREAMING:
                raise OutputError("tracking cannot be switched while a stream runs")
            if config is None:
                if self.tracking is not None:
                    self._correction = None
                return None
            self._ensure_open()
            if self.pressing is not None:
                raise InputError("seam tracking and contact force at once: turn the contact "
                                 "off first (contact off)")
            sensor = LaserLine(self._robot.client, config, self._robot.body)
            self._correction = SeamCorrection(self.model, config, self._observed(sensor),
                                              self._measured, limits, on_lost)
            return self._correction

    def _observed(self, sensor: LaserLine):
        """``sensor.measure``, each reading told to an observer that records them
        (``on_seam(reading, stamp_ns)``, stamp None: the observer's now, when it was taken)."""
        def measure(time_s, tcp_pose, travel):
            reading = sensor.measure(time_s, tcp_pose, travel)
            on_seam = getattr(self._observer, "on_seam", None)
            if on_seam is not None:
                on_seam(reading, None)
            return reading
        return measure

    @property
    def pressing(self) -> ContactCorrection | None:
        """The contact force armed by :meth:`press`, or None."""
        correction = self._correction
        return correction if isinstance(correction, ContactCorrection) else None

    def press(self, force_n: float | None, direction=None, params: ContactParams | None = None,
              on_lost=None) -> ContactCorrection | None:
        """Hold ``force_n`` [N] along ``direction`` (world, into the surface) on every
        following stream, from the flange sensor (:mod:`outputs.contact_force`); None
        turns it off. ``on_lost(lost)``: called when the contact is lost beyond the
        offset's bound (default: this output's stop). Not with seam tracking armed."""
        with self._lock:
            if self._state is OutputState.STREAMING:
                raise OutputError("contact force cannot be switched while a stream runs")
            if force_n is None:
                if self.pressing is not None:
                    self._correction = None
                return None
            self._ensure_open()
            if self.tracking is not None:
                raise InputError("contact force and seam tracking at once: turn tracking off "
                                 "first (track off)")
            self._correction = ContactCorrection(
                self.model, force_n, direction, lambda: self.wrench().force_n, self._measured,
                params, on_lost)
            return self._correction

    def _measured(self) -> np.ndarray | None:
        if self._robot is None:
            return None
        with bullet.errors_as_output_error("the PyBullet simulation"):
            states = pybullet.getJointStates(self._robot.body, self._robot.joint_indices,
                                             physicsClientId=self._robot.client)
        return np.array([s[0] for s in states])

    # -------------------------------------------------------- internals
    def _place(self, q, time_s: float) -> None:
        """Reset the joints to q [rad] at rest, holding there, the clock at ``time_s`` [s]."""
        bullet.set_joints(self._robot, q)
        with bullet.errors_as_output_error("the PyBullet simulation"):
            self._command(q, np.zeros(self.model.n))
        self._last_target = np.array(q, dtype=float)
        self._last_time = self._sim_time = float(time_s)
        self._wrench = None  # the placement moved the tool: read again

    def _push(self) -> None:
        """The simulated hand's force for the next physics step, if a hand pushes."""
        hand = self._hand
        if hand is None:
            return
        force, offset = hand
        robot = self._robot
        state = pybullet.getLinkState(robot.body, robot.tool_index,
                                      computeForwardKinematics=True, physicsClientId=robot.client)
        rotation = np.array(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        point = np.array(state[4]) + rotation @ offset
        pybullet.applyExternalForce(robot.body, robot.tool_index, force.tolist(), point.tolist(),
                                    pybullet.WORLD_FRAME, physicsClientId=robot.client)

    def _command(self, q, velocity) -> None:
        robot = self._robot
        count = len(robot.joint_indices)
        pybullet.setJointMotorControlArray(
            robot.body, list(robot.joint_indices), pybullet.POSITION_CONTROL,
            targetPositions=list(map(float, q)), targetVelocities=list(map(float, velocity)),
            forces=self._efforts, positionGains=[POSITION_GAIN] * count,
            velocityGains=[VELOCITY_GAIN] * count, physicsClientId=robot.client)
