"""A 6-axis force/torque sensor at the flange, from PyBullet's joint force/torque sensor.

PyBullet reports, for a joint whose sensor is on, the reaction between its
parent and child links: the wrench the child (here: ``flange`` and everything
mounted on it, ``tool0`` and a tool's links) exerts on the parent, in the
child's inertial frame. At rest that is the external wrench on the tool plus
the tool's own weight, with the opposite sign. The sensor reports what a hand
or a workpiece applies to the tool, as an industrial F/T sensor with its tool
load compensated does:

    F_ext = -F_reaction - R^T sum_k m_k g
    tau_ext = -tau_reaction - R^T sum_k (c_k - o) x m_k g

(R the flange's orientation in the world, o its origin, c_k the centre of mass
of each link beyond the sensor, g gravity), expressed in the flange frame,
the torque about the flange's origin. The compensation is static: while the
arm accelerates, the tool's inertia (m a) reads as a force, as it does on a
real sensor; the generated URDF's flange and tool0 weigh 1 g each, so that is
below 0.01 N at the arm's accelerations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from errors import OutputError
from outputs.pybullet.bullet import RobotBody, pybullet

SENSOR_JOINT = "flange_joint"  # link_n -> flange, fixed (kinematics/urdf_export.py)


@dataclass(frozen=True)
class WrenchReading:
    """What the flange's F/T sensor reads, the tool's weight compensated."""

    time_s: float  # the simulation's time of the reading [s]
    force_n: np.ndarray  # (3,) applied to the tool, in the flange frame [N]
    torque_nm: np.ndarray  # (3,) about the flange's origin, in the flange frame [N m]

    @property
    def force_magnitude_n(self) -> float:
        return float(np.linalg.norm(self.force_n))


class FlangeWrenchSensor:
    """The force/torque sensor of a loaded robot's flange joint; :meth:`read` each sample."""

    def __init__(self, robot: RobotBody, gravity_m_s2: float):
        self._robot = robot
        client = robot.client
        joints = [i for i in range(pybullet.getNumJoints(robot.body, physicsClientId=client))
                  if pybullet.getJointInfo(robot.body, i, physicsClientId=client)[1].decode()
                  == SENSOR_JOINT]
        if not joints:
            raise OutputError(f"the URDF has no joint {SENSOR_JOINT} for the force/torque "
                              "sensor; regenerate it with 'python main.py urdf'")
        self._joint = joints[0]  # a URDF joint's index is its child link's
        pybullet.enableJointForceTorqueSensor(robot.body, self._joint, True,
                                              physicsClientId=client)
        # Every link beyond the sensor (flange, tool0, a tool's bodies): its mass [kg].
        beyond = [self._joint]
        for link in sorted(robot.parents):
            if robot.parents[link] in beyond and link not in beyond:
                beyond.append(link)
        self._loads = [(link, pybullet.getDynamicsInfo(robot.body, link,
                                                       physicsClientId=client)[0])
                       for link in beyond]
        self._g = -float(gravity_m_s2)  # the sim's gravity: along world z [m/s^2]

    @property
    def tool_mass_kg(self) -> float:
        """The load the compensation takes off: everything beyond the sensor [kg]."""
        return float(sum(mass for _, mass in self._loads))

    def read(self, time_s: float) -> WrenchReading:
        """The compensated wrench now (after the last physics step), stamped ``time_s`` [s].

        Plain float arithmetic: numpy's per-call overhead on 3-vectors (np.cross) was
        most of a read's cost (bench/force_bench.py)."""
        robot, client = self._robot, self._robot.client
        reaction = pybullet.getJointState(robot.body, self._joint, physicsClientId=client)[2]
        states = pybullet.getLinkStates(robot.body, [link for link, _ in self._loads],
                                        computeForwardKinematics=True, physicsClientId=client)
        # The reaction is about the flange's centre of mass (its inertial frame), oriented as
        # the flange: the generator writes no rotated inertial frames.
        centre = states[0][0]
        r = pybullet.getMatrixFromQuaternion(states[0][5])  # row-major world <- flange
        g = self._g
        weight_z = 0.0
        moment = [0.0, 0.0, 0.0]  # sum (c_k - centre) x m_k g, g along z: (y g, -x g, 0) m
        for (_, mass), state in zip(self._loads, states, strict=True):
            weight_z += mass * g
            moment[0] += (state[0][1] - centre[1]) * mass * g
            moment[1] -= (state[0][0] - centre[0]) * mass * g
        # R^T v for v = (0, 0, weight_z) and for the moment.
        weight = (r[6] * weight_z, r[7] * weight_z, r[8] * weight_z)
        moment_f = tuple(r[i] * moment[0] + r[3 + i] * moment[1] for i in range(3))
        force = np.array([-reaction[i] - weight[i] for i in range(3)])
        torque = np.array([-reaction[3 + i] - moment_f[i] for i in range(3)])
        # Moved to the flange's origin: tau_o = tau_c + (c - o) x F, c - o in the flange frame.
        origin = states[0][4]
        d = [centre[i] - origin[i] for i in range(3)]
        lever = [r[i] * d[0] + r[3 + i] * d[1] + r[6 + i] * d[2] for i in range(3)]
        torque += (lever[1] * force[2] - lever[2] * force[1],
                   lever[2] * force[0] - lever[0] * force[2],
                   lever[0] * force[1] - lever[1] * force[0])
        return WrenchReading(float(time_s), force, torque)
