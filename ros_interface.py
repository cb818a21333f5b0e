"""The public face of the ROS outputs (the user's name for it, kept at the top level).

* ``ros``: ROS 1, ``sensor_msgs/JointState`` from a rospy node in a child
  process (:mod:`outputs.ros1.output`, its node :mod:`outputs.ros1.node`).
* ``ros2``: ROS 2, a ros2_control joint trajectory controller or JointState
  samples, from an rclpy node run by the ROS 2 venv (:mod:`outputs.ros2.output`,
  its node :mod:`outputs.ros2.node`); the IK server :mod:`outputs.ros2.ik_server`.

The controller's process imports neither rospy nor rclpy: each node runs in a
process of its own, fed over a pipe.
"""

from __future__ import annotations

from outputs.pybullet.urdf_source import resolve_urdf_path as resolve_ros_path
from outputs.ros1.output import (
    DEFAULT_MASTER_URI,
    DEFAULT_TOPIC,
    RosOutput,
    master_problem,
    master_reachable,
    master_uri,
    topic_subscribers,
    urdf_joint_names,
)
from outputs.ros2.environment import ros2_missing
from outputs.ros2.ik_server import IkServer
from outputs.ros2.output import DEFAULT_CONTROLLER, Ros2Mode, Ros2Output

__all__ = [
    "DEFAULT_CONTROLLER", "DEFAULT_MASTER_URI", "DEFAULT_TOPIC", "IkServer", "Ros2Mode",
    "Ros2Output", "RosOutput", "master_problem", "master_reachable", "master_uri",
    "resolve_ros_path", "ros2_missing", "topic_subscribers", "urdf_joint_names",
]
