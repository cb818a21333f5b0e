"""The robot's IK on the ROS 2 graph: ``python main.py ros2-ik-server --robot R``.

A request/response pair of topics, not a service: a service type of our own
needs the rosidl generators, which the index's wheels do not ship, and no
existing service type carries a pose in and joints with a status out. So both
are ``std_msgs/String`` holding one JSON object, in ROS's units (REP 103:
metres, radians, quaternions x y z w), on ``/NAME/ik_request`` and
``/NAME/ik_response`` (NAME ``er50_ik`` by default)::

    request:  {"id": 7, "position_m": [x, y, z], "orientation_xyzw": [x, y, z, w],
               "seed_rad": [q1, ...]}            # seed optional: the nearest to it (else home)
    response: {"id": 7, "status": "ok", "message": "...", "joint_names": [...],
               "joints_rad": [...] | null, "solve_us": 41.2}

``status`` is the model's :class:`~robot_model.IKStatus` value (``ok``,
``near_singular``, ``unreachable``, ``joint_limits``, ``not_found``) or
``bad_request`` (the message says what was allowed); the id is echoed so a
client can match answers. JSON names its fields where a PoseStamped with the
id in ``header.frame_id`` would misuse a field and still leave the status out.
The solver (``RobotModel.ik``: the in-limit solution nearest the seed) runs in
this process; rclpy in a child of the ROS 2 venv (:mod:`outputs.ros2.ik_node`).
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import time

import numpy as np

from errors import ControllerError, OutputError
from outputs.node_process import end_node
from outputs.ros2 import protocol as p
from outputs.ros2.environment import PROJECT_DIR, node_environment, ros2_missing, ros2_python

DEFAULT_NAME = "er50_ik"
START_TIMEOUT_S = 20.0
MAX_ID_CHARS = 64


class BadRequest(ControllerError):
    """An IK request that is not the documented JSON object."""


def parse_request(text: str, n: int) -> tuple[object, np.ndarray, np.ndarray | None]:
    """(id, world -> TCP target (4, 4), seed [rad] or None); BadRequest says what is allowed."""
    try:
        request = json.loads(text)
    except ValueError:
        raise BadRequest("the request is not JSON; send {\"id\": ..., \"position_m\": "
                         "[x, y, z], \"orientation_xyzw\": [x, y, z, w]}") from None
    if not isinstance(request, dict):
        raise BadRequest("the request must be a JSON object")
    if "oversize" in request and len(request) == 1:
        raise BadRequest(f"the request has {request['oversize']} bytes; at most 4096")
    request_id = request.get("id")
    if not (request_id is None or isinstance(request_id, int | str)) or \
            len(str(request_id)) > MAX_ID_CHARS:
        raise BadRequest(f"id must be a number or a string of at most {MAX_ID_CHARS} characters")
    position = _numbers(request.get("position_m"), 3, "position_m", 100.0)
    quaternion = _numbers(request.get("orientation_xyzw", [0, 0, 0, 1]), 4, "orientation_xyzw",
                          10.0)
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > 1e-3:
        raise BadRequest(f"orientation_xyzw must be a unit quaternion (its norm is {norm:.6g})")
    seed = request.get("seed_rad")
    seed = None if seed is None else _numbers(seed, n, "seed_rad", 100.0)
    x, y, z, w = quaternion / norm
    target = np.eye(4)
    target[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    target[:3, 3] = position
    return request_id, target, seed


def _numbers(value, count: int, name: str, bound: float) -> np.ndarray:
    if not isinstance(value, list) or len(value) != count or \
            not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise BadRequest(f"{name} must be a list of {count} numbers")
    array = np.array(value, dtype=float)
    if not np.isfinite(array).all() or np.abs(array).max() > bound:
        raise BadRequest(f"{name} must be finite numbers of magnitude at most {bound:g}")
    return array


def answer(model, text: str) -> dict:
    """The response to one request text (never raises for a bad request)."""
    request_id = _echoed_id(text)
    started = time.perf_counter()
    try:
        request_id, target, seed = parse_request(text, model.n)
        if seed is not None:
            lower, upper = model.limits[:, 0], model.limits[:, 1]
            if ((seed < lower) | (seed > upper)).any():
                raise BadRequest("seed_rad must be inside the joint limits "
                                 f"{np.round(model.limits, 4).tolist()} rad")
        result = model.ik(target, q_current=seed)
    except BadRequest as exc:
        return {"id": request_id, "status": "bad_request", "message": str(exc),
                "joint_names": list(model.joint_names), "joints_rad": None, "solve_us": None}
    solve_us = (time.perf_counter() - started) * 1e6
    return {"id": request_id, "status": result.status.value, "message": result.message,
            "joint_names": list(model.joint_names),
            "joints_rad": None if result.q is None else [float(v) for v in result.q],
            "solve_us": round(solve_us, 1)}


def _echoed_id(text: str):
    """The request's id when it has a valid one (echoed even in a bad request's answer)."""
    try:
        request = json.loads(text)
    except ValueError:
        return None
    request_id = request.get("id") if isinstance(request, dict) else None
    if isinstance(request_id, int | str) and not isinstance(request_id, bool) and \
            len(str(request_id)) <= MAX_ID_CHARS:
        return request_id
    return None


class IkServer:
    """The node (a child process) and the solver loop; ``serve()`` until stopped."""

    def __init__(self, model, name: str = DEFAULT_NAME):
        self.model = model
        self.name = name
        self.answered = 0
        self._node: subprocess.Popen | None = None
        self._stopping = False

    @property
    def request_topic(self) -> str:
        return f"/{self.name}/ik_request"

    @property
    def response_topic(self) -> str:
        return f"/{self.name}/ik_response"

    def start(self) -> None:
        missing = ros2_missing()
        if missing is not None:
            raise OutputError(missing)
        self._node = subprocess.Popen(
            [str(ros2_python()), "-m", "outputs.ros2.ik_node", "--name", self.name],
            cwd=PROJECT_DIR, env=node_environment(), stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, bufsize=0)
        self._reader = p.FrameReader()
        self._queued: list[tuple[bytes, bytes]] = []
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            frames = self._frames(max(deadline - time.monotonic(), 0.0))
            if frames is None:
                self.close()
                raise OutputError("the ROS 2 IK node exited while starting")
            for index, (kind, payload) in enumerate(frames):
                if kind == p.ERROR:
                    self.close()
                    raise OutputError(f"the ROS 2 IK node did not start: {payload.decode()}")
                if kind == p.READY:
                    self._queued = frames[index + 1:]
                    return
            if time.monotonic() >= deadline:
                self.close()
                raise OutputError(f"the ROS 2 IK node did not start within {START_TIMEOUT_S:g} s")

    def serve(self, max_requests: int | None = None) -> int:
        """Answer requests until SIGINT/SIGTERM, the node's end or ``max_requests``."""
        previous = {sig: signal.signal(sig, self._stop) for sig in (signal.SIGINT,
                                                                     signal.SIGTERM)}
        try:
            frames, self._queued = self._queued, []
            while not self._stopping and (max_requests is None or self.answered < max_requests):
                for kind, payload in frames:
                    if kind == p.IK_REQUEST:
                        self._reply(payload[8:].decode(errors="replace"))
                frames = self._frames(0.25)
                if frames is None:
                    raise OutputError("the ROS 2 IK node exited")
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        return self.answered

    def close(self) -> None:
        node, self._node = self._node, None
        if node is not None:
            end_node(node, 1.0, graceful=True)

    def _stop(self, signum, frame) -> None:
        self._stopping = True

    def _reply(self, text: str) -> None:
        response = json.dumps(answer(self.model, text), allow_nan=False)
        p.write_all(self._node.stdin.fileno(), p.frame(p.IK_ANSWER, response.encode()))
        self.answered += 1

    def _frames(self, timeout_s: float) -> list[tuple[bytes, bytes]] | None:
        """Frames from the node within the timeout ([] if none), None once it has ended."""
        fd = self._node.stdout.fileno()
        try:
            ready, _, _ = select.select([fd], [], [], timeout_s)
        except InterruptedError:
            return []
        if not ready:
            return []
        data = os.read(fd, 1 << 16)
        if not data:
            return None
        return self._reader.feed(data)


def request_text(request_id, target_world_to_tcp, seed=None) -> str:
    """A request for a target (4, 4) [m]; for clients and tests."""
    rotation = np.asarray(target_world_to_tcp, dtype=float)[:3, :3]
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(rotation).as_quat()
    body = {"id": request_id, "position_m": [float(v) for v in target_world_to_tcp[:3, 3]],
            "orientation_xyzw": [float(v) for v in xyzw]}
    if seed is not None:
        body["seed_rad"] = [float(v) for v in seed]
    return json.dumps(body)

