"""The recording's rare messages (Log, DiagnosticStatus and Array, String, a touch's
PointStamped) as dictionaries.

Encoded by :mod:`recording.cdr`; the joint states, trajectories and TF are
encoded there straight from arrays (radians, seconds, wall-clock nanoseconds).
"""

from __future__ import annotations

# rcl_interfaces/msg/Log levels and diagnostic_msgs/msg/DiagnosticStatus levels.
LOG_LEVELS = {"debug": 10, "info": 20, "warning": 30, "error": 40, "fatal": 50}
DIAGNOSTIC_LEVELS = {"debug": 0, "info": 0, "warning": 1, "error": 2, "fatal": 2}
LOGGER_NAME = "er50_controller"


def stamp(ns: int) -> dict:
    """builtin_interfaces/Time from nanoseconds since the epoch."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def log(ns: int, level: str, text: str, function: str = "") -> dict:
    """rcl_interfaces/msg/Log as /rosout carries it."""
    return {"stamp": stamp(ns), "level": LOG_LEVELS.get(level, 20), "name": LOGGER_NAME,
            "msg": text, "file": "", "function": function, "line": 0}


def diagnostic_status(level: str, name: str, text: str, fields: dict, hardware_id: str) -> dict:
    """diagnostic_msgs/msg/DiagnosticStatus: an event's kind, sentence and fields as strings."""
    return {"level": DIAGNOSTIC_LEVELS.get(level, 0), "name": name, "message": text,
            "hardware_id": hardware_id,
            "values": [{"key": str(k), "value": _text(v)} for k, v in fields.items()]}


def diagnostic_array(ns: int, status: dict) -> dict:
    """diagnostic_msgs/msg/DiagnosticArray of one status, stamped ``ns`` (Foxglove's
    Diagnostics panel reads these on /diagnostics)."""
    return {"header": {"stamp": stamp(ns), "frame_id": ""}, "status": [status]}


def point_stamped(ns: int, frame_id: str, xyz_m) -> dict:
    """geometry_msgs/msg/PointStamped: a point [m] in ``frame_id``, stamped ``ns``."""
    x, y, z = (float(v) for v in xyz_m)
    return {"header": {"stamp": stamp(ns), "frame_id": frame_id},
            "point": {"x": x, "y": y, "z": z}}


def string(text: str) -> dict:
    return {"data": text}


def _text(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)
