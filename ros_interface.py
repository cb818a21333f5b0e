"""The public face of the ROS outputs (the user's name for it, kept at the top level).

* ``ros``: ROS 1, ``sensor_msgs/JointState`` from a rospy node in a child
  process (:mod:`outputs.ros1.output`, its node :mod:`outputs.ros1.node`).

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

__all__ = [
    "DEFAULT_MASTER_URI", "DEFAULT_TOPIC", "RosOutput", "master_problem", "master_reachable",
    "master_uri", "resolve_ros_path", "topic_subscribers", "urdf_joint_names",
]
