"""The ROS 2 message definitions a recording declares, kept as data (no ROS 2 needed).

``schemas/PKG__msg__TYPE.msg`` holds the definition of ``PKG/msg/TYPE`` as
rosbag2 writes it into an MCAP schema record (``ros2msg`` encoding): the
type's own ``.msg`` text, then each dependency after a line of 80 ``=`` and
``MSG: pkg/Type``, depth first in sorted order (rosbag2_storage_mcap's
message_definition_cache). The texts are the ROS 2 Jazzy definitions, comments
included, from ros2/common_interfaces, ros2/rcl_interfaces and ros2/geometry2
(jazzy branches; WrenchStamped, Wrench, Vector3Stamped, PointCloud2 and PointField as
the ROS 2 venv's geometry_msgs and sensor_msgs install them); Humble's differ only
in comments and in ``Log``'s level constants being ``byte`` instead of ``uint8``
(the same bytes on the wire).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

SCHEMA_DIR = Path(__file__).resolve().parent / "schemas"

JOINT_STATE = "sensor_msgs/msg/JointState"
JOINT_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
STRING = "std_msgs/msg/String"
LOG = "rcl_interfaces/msg/Log"
DIAGNOSTIC_STATUS = "diagnostic_msgs/msg/DiagnosticStatus"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"  # (ros2/common_interfaces, jazzy)
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"  # (the ROS 2 venv's sensor_msgs)
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"  # (the ROS 2 venv's geometry_msgs)

TYPES = (JOINT_STATE, JOINT_TRAJECTORY, TF_MESSAGE, STRING, LOG, DIAGNOSTIC_STATUS,
         DIAGNOSTIC_ARRAY, POINT_STAMPED, WRENCH_STAMPED, POINT_CLOUD2, VECTOR3_STAMPED)


@cache
def schema_text(type_name: str) -> str:
    """The concatenated definition of ``type_name`` (e.g. ``sensor_msgs/msg/JointState``)."""
    if type_name not in TYPES:
        raise KeyError(f"no schema for {type_name!r}; kept: {', '.join(TYPES)}")
    return (SCHEMA_DIR / (type_name.replace("/", "__") + ".msg")).read_text(encoding="utf-8")
