"""Where the ROS 2 Python is, and the environment its nodes start with.

rclpy comes from wheels installed in a venv of its own (``make setup``
creates ``.venv-ros2``; ``ER50_ROS2_PYTHON`` names another interpreter). Its
start-up hook re-executes every Python process of that venv, so only the
nodes run there. The nodes get the caller's environment with:

* ``ROS_DOMAIN_ID`` as set (ROS 2's default, 0, when unset);
* localhost-only discovery unless the user chose otherwise: this rclpy (9.x,
  ROS 2 Kilted) reads ``ROS_AUTOMATIC_DISCOVERY_RANGE``; the older
  ``ROS_LOCALHOST_ONLY`` is translated to it (1: LOCALHOST, 0: SUBNET) when
  only that one is set, and LOCALHOST is the default when neither is;
* for localhost-only discovery under Fast DDS, the DDS sockets bound to 127.0.0.1:
  rmw_fastrtps's LOCALHOST adds a UDP transport bound to every interface, so the
  nodes get the same settings from :data:`LOOPBACK_PROFILE` (a Fast DDS profile:
  unicast discovery on 127.0.0.1, shared memory, UDPv4 on 127.0.0.1 only) with the
  range SYSTEM_DEFAULT (rmw then adds nothing). Not when the user says otherwise:
  a discovery range other than LOCALHOST, a profile file of their own
  (``FASTDDS_DEFAULT_PROFILES_FILE``, or the older ``FASTRTPS_...``),
  ``ROS_STATIC_PEERS`` (peers elsewhere) or another ``RMW_IMPLEMENTATION``.
"""

from __future__ import annotations

import os
from pathlib import Path

PROJECT_DIR = Path(__file__).resolve().parents[2]
DEFAULT_VENV = PROJECT_DIR / ".venv-ros2"
LOOPBACK_PROFILE = PROJECT_DIR / "config" / "ros2" / "fastdds_loopback.xml"
_FAST_DDS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")
_PROFILE_VARIABLES = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
PYTHON_VARIABLE = "ER50_ROS2_PYTHON"
# The wheels' hook marks a process it has already re-executed; a node started from
# inside another ROS 2 process must run the hook again (its own library path).
_BOOTSTRAP_MARK = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"


def ros2_python() -> Path:
    explicit = os.environ.get(PYTHON_VARIABLE)
    return Path(explicit) if explicit else DEFAULT_VENV / "bin" / "python"


def ros2_missing() -> str | None:
    """Why ROS 2 nodes cannot start here, or None."""
    python = ros2_python()
    if not python.is_file():
        return (f"the ROS 2 Python {python} does not exist; run 'make setup' (it creates "
                f"{DEFAULT_VENV.name} with rclpy) or set {PYTHON_VARIABLE}")
    return None


def node_environment(base: dict | None = None) -> dict:
    """The environment of a ROS 2 node (see the module docstring)."""
    env = dict(os.environ if base is None else base)
    env.pop(_BOOTSTRAP_MARK, None)
    env.pop("PYTHONHOME", None)
    if not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        localhost = env.get("ROS_LOCALHOST_ONLY")
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET" if localhost == "0" else "LOCALHOST"
    if env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" \
            and env.get("RMW_IMPLEMENTATION", "") in _FAST_DDS \
            and not env.get("ROS_STATIC_PEERS") \
            and not any(env.get(name) for name in _PROFILE_VARIABLES):
        env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(LOOPBACK_PROFILE)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    env["PYTHONPATH"] = os.pathsep.join([str(PROJECT_DIR),
                                         *filter(None, [env.get("PYTHONPATH")])])
    env["PYTHONUNBUFFERED"] = "1"
    return env
