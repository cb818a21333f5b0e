"""The ``sim`` output: the robot's URDF in PyBullet, under position control.

DIRECT mode by default (no window; ``gui=True`` opens PyBullet's viewer).
Each sample steps the physics at :data:`TIME_STEP_S` up to the sample's time,
the joints' position targets moving linearly from the previous sample with
the velocity the two imply as feed-forward; the joints are then read back and
the tracking error (max |measured - commanded| over the joints) is kept for
the status and the stream's result. PyBullet's motors lag by about one
physics step, so the error is about joint speed x 5 ms (0.5 deg at 100 deg/s).
Gravity is on; the motors' forces are the URDF's effort limits. The first
sample after open places the robot there (a reset: a simulated robot has no
history). Before a trajectory runs it is
checked for collisions (:mod:`outputs.collision`) and refused with the first
colliding sample and the link pair.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinematics.urdf_export import default_urdf_path
from outputs import bullet
from outputs.base import Output
from outputs.bullet import pybullet
from outputs.collision import CollisionChecker, create_obstacle
from outputs.safety_gate import SPEED_MARGIN
from outputs.scene import Scene, default_scene, load_scene

TIME_STEP_S = 1.0 / 240.0  # PyBullet's default step, the rate it is tuned for
GRAVITY_M_S2 = 9.81
# Position-control gains of PyBullet's motor constraint (dimensionless, per step).
POSITION_GAIN = 0.3
VELOCITY_GAIN = 1.0


class SimOutput(Output):
    name = "sim"

    def __init__(self, model, gui: bool = False, scene: Scene | str | Path | None = None,
                 urdf: str | Path | None = None, check_collisions: bool = True,
                 speed_margin: float = SPEED_MARGIN):
        super().__init__(model, speed_margin)
        self.gui = gui
        if scene is None:
            scene = default_scene(model)
        elif not isinstance(scene, Scene):
            scene = load_scene(scene)
        self.scene = scene
        self.urdf_path = Path(urdf) if urdf is not None else default_urdf_path(model.spec)
        self.check_collisions = check_collisions
        self._robot: bullet.RobotBody | None = None
        self._efforts: list[float] = []
        self._sim_time = 0.0
        self._last_target: np.ndarray | None = None
        self._last_time = 0.0

    @property
    def sim_time(self) -> float:
        """Simulated time since the first sample [s]."""
        return self._sim_time

    # ------------------------------------------------------------ hooks
    def _open(self) -> None:
        client = bullet.connect(self.gui)
        try:
            pybullet.setGravity(0, 0, -GRAVITY_M_S2, physicsClientId=client)
            pybullet.setTimeStep(TIME_STEP_S, physicsClientId=client)
            robot = bullet.load_robot_body(client, self.urdf_path, self.model.joint_names)
            if self.scene.floor_z is not None:
                shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=client)
                pybullet.createMultiBody(0, shape, basePosition=[0, 0, self.scene.floor_z],
                                         physicsClientId=client)
            for obstacle in self.scene.obstacles:
                create_obstacle(client, obstacle, visual=True)
        except BaseException:
            bullet.disconnect(client)
            raise
        self._robot = robot
        self._efforts = [pybullet.getJointInfo(robot.body, i, physicsClientId=client)[10]
                         for i in robot.joint_indices]
        self._sim_time = 0.0
        self._last_target = None
        start = self.gate.last_q if self.gate.last_q is not None else self.model.home
        bullet.set_joints(robot, start)
        self._command(start, np.zeros(self.model.n))

    def _close(self) -> None:
        if self._robot is not None:
            bullet.disconnect(self._robot.client)
        self._robot = None

    def _deliver(self, time_s, q, first) -> None:
        if first or self._last_target is None:
            bullet.set_joints(self._robot, q)
            self._sim_time = time_s
            self._command(q, np.zeros(self.model.n))
        else:
            # The target moves linearly from the previous sample to this one, one
            # physics step at a time, at the velocity the two samples imply.
            start, dt = self._last_time, time_s - self._last_time
            velocity = (q - self._last_target) / dt
            client = self._robot.client
            while self._sim_time + TIME_STEP_S / 2 < time_s:
                fraction = min((self._sim_time + TIME_STEP_S - start) / dt, 1.0)
                self._command(self._last_target + fraction * (q - self._last_target), velocity)
                pybullet.stepSimulation(physicsClientId=client)
                self._sim_time += TIME_STEP_S
            self._command(q, velocity)
        self._last_target = q
        self._last_time = time_s
        self._tracking_error = float(np.abs(self._measured() - q).max())

    def _measured(self) -> np.ndarray | None:
        if self._robot is None:
            return None
        states = pybullet.getJointStates(self._robot.body, self._robot.joint_indices,
                                         physicsClientId=self._robot.client)
        return np.array([s[0] for s in states])

    def _refusal(self, trajectory) -> str | None:
        if not self.check_collisions:
            return None
        with CollisionChecker(self.model, self.urdf_path, self.scene) as checker:
            collision = checker.first_collision(trajectory.times, trajectory.q)
        return None if collision is None else collision.message

    # -------------------------------------------------------- internals
    def _command(self, q, velocity) -> None:
        robot = self._robot
        count = len(robot.joint_indices)
        pybullet.setJointMotorControlArray(
            robot.body, list(robot.joint_indices), pybullet.POSITION_CONTROL,
            targetPositions=list(map(float, q)), targetVelocities=list(map(float, velocity)),
            forces=self._efforts, positionGains=[POSITION_GAIN] * count,
            velocityGains=[VELOCITY_GAIN] * count, physicsClientId=robot.client)
