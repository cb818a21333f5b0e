"""The state a monitor shows, in one shape for every controller (operator units).

A controller builds it with a :class:`StateSource`: the robot's joints
against their ranges and their speeds, the TCP, the links as a polyline
for the 3D view, the activity with the moment it began, the program and
its progress, the last messages. The planned path and the TCP trace are
bounded in points and sent when they change and once a second (a monitor
that starts late, or a dropped datagram, gets them again), the messages
when they change and once a second; every other message carries only the
live part; ``touches`` (the searches' touches of the run so far, :func:`touch_rows`)
goes with every message. The page's contract is this shape.
"""

from __future__ import annotations

import os
import time
from collections import deque

import numpy as np

from monitor.channel import Publisher
from units import m_to_mm, matrix_to_rpy, rad_to_deg

MAX_PATH_POINTS = 400
MAX_TRACE_POINTS = 400
MAX_MESSAGES = 10
GEOMETRY_EVERY_S = 1.0


def bounded_points_mm(points_m, limit: int) -> list | None:
    """At most ``limit`` points [mm, 0.1 mm], evenly picked, the last one kept.

    ``points_m``: an (N, 3) array or a sequence of points (a trace of 20,000 is
    picked from before it is converted: this runs in the stream's thread).
    """
    if points_m is None or len(points_m) == 0:
        return None
    if len(points_m) > limit:
        picked = np.linspace(0, len(points_m) - 1, limit).round().astype(int)
        if isinstance(points_m, np.ndarray):
            points_m = points_m[picked]
        else:
            items = list(points_m)
            points_m = [items[i] for i in picked]
    points = np.asarray(points_m, dtype=float)[:, :3]
    return np.round(m_to_mm(points), 1).tolist()


def touch_rows(events) -> list[dict]:
    """The touches a run's searches found, from its events (programs.execution.RecordedEvent):
    each search's name, the TCP where the wire touched (world [mm, 0.001 mm]) and its offset
    from the nominal part along the search [mm], in the order found."""
    return [{"name": e.name, "found_mm": np.round(m_to_mm(np.asarray(e.found_m)), 3).tolist(),
             "offset_mm": round(float(e.value), 3)}
            for e in events if e.kind == "search" and e.found_m is not None]


def path_row(waypoints_m, tcp_m) -> int | None:
    """The path row (1 = the first waypoint) whose segment to the next one is nearest the TCP.

    A seam that does not pass the same place twice is followed unambiguously; at a
    waypoint the row that starts there is named.
    """
    if waypoints_m is None or len(waypoints_m) == 0:
        return None
    points = np.asarray(waypoints_m, dtype=float)[:, :3]
    tcp = np.asarray(tcp_m, dtype=float)[:3]
    if len(points) == 1:
        return 1
    start, step = points[:-1], np.diff(points, axis=0)
    lengths2 = np.maximum(np.einsum("ij,ij->i", step, step), 1e-18)
    share = np.clip(np.einsum("ij,ij->i", tcp - start, step) / lengths2, 0.0, 1.0)
    distances = np.linalg.norm(start + share[:, None] * step - tcp, axis=1)
    nearest = int(np.argmin(distances))
    if share[nearest] >= 1.0 - 1e-9 and nearest + 1 < len(start):
        nearest += 1  # at the segment's end: the next row starts here
    return nearest + 1


class StateSource:
    """Builds and publishes a controller's state; ``source`` names the controller."""

    def __init__(self, publisher: Publisher, source: str, clock=time.monotonic, wall=time.time):
        self.publisher = publisher
        self.source = source
        self.session = f"{source}-{os.getpid()}-{int(wall() * 1000)}"
        self._clock, self._wall = clock, wall
        self._previous: tuple[float, np.ndarray] | None = None
        self._activity: tuple[str, float] | None = None
        self._geometry_key = None
        self._geometry_s = -float("inf")
        self.messages: deque[dict] = deque(maxlen=MAX_MESSAGES)
        self._messages_sent: list[dict] | None = None

    def say(self, level: str, text: str, wall_s: float | None = None) -> None:
        self.messages.append({"time": round(self._wall() if wall_s is None else wall_s, 3),
                              "level": level, "text": text})

    def kinematics(self, model, q) -> dict:
        """Joints [deg] with their ranges and speeds [deg/s], the TCP [mm, deg], the links [mm]."""
        q = np.asarray(q, dtype=float)
        now = self._clock()
        speeds = np.zeros_like(q)
        if self._previous is not None and now > self._previous[0] and \
                len(self._previous[1]) == len(q):
            speeds = (q - self._previous[1]) / (now - self._previous[0])
        self._previous = (now, q.copy())
        tcp = model.fk(q)
        frames = np.asarray(model.robot.fkine_all(q).A)[:, :3, 3]
        links = np.concatenate([frames, tcp[None, :3, 3]])
        return {
            "joint_names": list(model.joint_names),
            "joints_deg": np.round(rad_to_deg(q), 6).tolist(),
            "speeds_deg_s": np.round(rad_to_deg(speeds), 3).tolist(),
            "limits_deg": np.round(rad_to_deg(model.limits), 4).tolist(),
            "tcp_mm": np.round(m_to_mm(tcp[:3, 3]), 4).tolist(),
            "tcp_rpy_deg": None if model.position_only
            else np.round(rad_to_deg(matrix_to_rpy(tcp[:3, :3])), 5).tolist(),
            "links_mm": np.round(m_to_mm(links), 2).tolist(),
        }

    def activity(self, value: str) -> dict:
        """The activity and the wall time it began (kept while the value stays)."""
        if self._activity is None or self._activity[0] != value:
            self._activity = (value, round(self._wall(), 3))
        return {"activity": value, "activity_since": self._activity[1]}

    def publish(self, state: dict, *, geometry_key=None, path_m=None, trace_m=None,
                force: bool = False) -> bool:
        """Publish ``state`` plus the common fields; the path and trace when due.

        ``geometry_key`` changes when the path or the trace changed; they are
        then sent at once, else once every :data:`GEOMETRY_EVERY_S`.
        """
        if not force and not self.publisher.due():
            return False
        now = self._clock()
        message = {"source": self.source, "session": self.session,
                   "time": round(self._wall(), 3), **state}
        messages = list(self.messages)
        due = geometry_key != self._geometry_key or now - self._geometry_s >= GEOMETRY_EVERY_S
        if due or messages != self._messages_sent:
            message["messages"] = self._messages_sent = messages
        if due:
            message["path_mm"] = bounded_points_mm(path_m, MAX_PATH_POINTS)
            message["trace_mm"] = bounded_points_mm(trace_m, MAX_TRACE_POINTS)
            self._geometry_key, self._geometry_s = geometry_key, now
        return self.publisher.publish(message, force=force)
