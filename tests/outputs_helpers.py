"""Trajectories and a virtual clock for the output tests (no planner needed)."""

from __future__ import annotations

import numpy as np

from trajectory_planner import Trajectory


def quintic_move(model, q_start, q_goal, rate_hz: float = 100.0, speed_fraction: float = 0.5):
    """A rest-to-rest joint move with a quintic time law, its peak speed a fraction of the limit."""
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    delta = q_goal - q_start
    # A quintic s(tau) peaks at 15/8 |delta| / T: choose T so the peak stays below the limit.
    duration = max(15 / 8 * np.max(np.abs(delta) / (model.max_speed * speed_fraction)), 0.1)
    count = int(np.ceil(duration * rate_hz)) + 1
    times = np.arange(count) / rate_hz
    tau = np.clip(times / times[-1], 0, 1)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    sd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / times[-1]
    q = q_start + s[:, None] * delta
    qd = sd[:, None] * delta
    return Trajectory(times, q, qd, tuple(model.joint_names), rate_hz, model.fk(q)[:, :3, 3])


def with_joints(trajectory, q) -> Trajectory:
    """The same timing with other joint values (to corrupt a copy)."""
    return Trajectory(trajectory.times, q, trajectory.qd, trajectory.joint_names,
                      trajectory.rate_hz, trajectory.tcp)


class VirtualClock:
    """A monotonic clock that only moves when ``sleep`` is called (and by ``advance``)."""

    def __init__(self, start: float = 1000.0):
        self.now = start
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds

    def advance(self, seconds: float) -> None:
        self.now += seconds


def tool0_pose(model, urdf_path, q) -> np.ndarray:
    """PyBullet's world -> tool0 of a URDF at joints q [rad] (its own DIRECT client)."""
    from outputs.pybullet import bullet
    from outputs.pybullet.bullet import pybullet

    client = bullet.connect()
    try:
        robot = bullet.load_robot_body(client, urdf_path, model.joint_names)
        bullet.set_joints(robot, q)
        state = pybullet.getLinkState(robot.body, robot.tool_index,
                                      computeForwardKinematics=True, physicsClientId=client)
    finally:
        bullet.disconnect(client)
    transform = np.eye(4)
    transform[:3, :3] = np.reshape(pybullet.getMatrixFromQuaternion(state[5]), (3, 3))
    transform[:3, 3] = state[4]
    return transform
