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
``near_singular``, ``unreachable``, ``joint_limits``, ``not_found``),
``bad_request`` (the message says what was allowed) or ``busy``; the id is echoed
so a client can match answers, and may be what ``serve --stdio`` takes (null, a
string or a finite number: :mod:`json_requests`; an invalid one is answered with
a null id). JSON names its fields where a PoseStamped with the id in
``header.frame_id`` would misuse a field and still leave the status out.
The solver (``RobotModel.ik``: the in-limit solution nearest the seed) runs in
this process; rclpy in a child of the ROS 2 venv (:mod:`outputs.ros2.ik_node`).

Every request gets one answer (never dropped): they are solved in arrival order,
at most :data:`MAX_QUEUED` waiting, and one arriving beyond them is answered
``busy`` at once (so its answer goes out ahead of the queued ones'). With
``max_requests`` N, exactly N are solved: once the solved and the waiting make N,
later requests are answered ``busy`` (the server is stopping), as are those still
waiting when a signal stops it. The node forwards each request as DDS hands it
over, and the loop here reads them between two solves, so the node's subscription
history (:data:`outputs.ros2.ik_node.DEPTH`) empties as fast as rclpy takes from it.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import time
from collections import deque

import numpy as np

from errors import ControllerError, OutputError
from json_requests import NotJson, decode, encode, id_problem
from outputs.node_process import end_node
from outputs.ros2 import protocol as p
from outputs.ros2.environment import PROJECT_DIR, node_environment, ros2_missing, ros2_python
from outputs.ros2.ik_node import MAX_REQUEST_BYTES

DEFAULT_NAME = "er50_ik"
START_TIMEOUT_S = 20.0
MAX_QUEUED = 256  # requests waiting to be solved; one more is answered busy
EXAMPLE = '{"id": 1, "position_m": [x, y, z], "orientation_xyzw": [x, y, z, w]}'


class BadRequest(ControllerError):
    """An IK request that is not the documented JSON object."""


def parse_request(data: bytes) -> tuple[object, dict]:
    """(id, the request object) of a JSON object of at most MAX_REQUEST_BYTES with a valid
    id; BadRequest says what is allowed."""
    if len(data) > MAX_REQUEST_BYTES:  # the node forwards a longer one's first bytes only
        raise BadRequest(f"the request has more than {MAX_REQUEST_BYTES} bytes; at most "
                         f"{MAX_REQUEST_BYTES}")
    try:
        request = decode(data)
    except NotJson as exc:
        raise BadRequest(f"not JSON ({exc}); a request is one JSON object, e.g. "
                         f"{EXAMPLE}") from None
    if not isinstance(request, dict):
        raise BadRequest(f"a request is a JSON object, e.g. {EXAMPLE}")
    request_id = request.get("id")
    problem = id_problem(request_id)
    if problem is not None:
        raise BadRequest(problem)
    return request_id, request


def parse_target(request: dict, n: int) -> tuple[np.ndarray, np.ndarray | None]:
    """(world -> TCP target (4, 4), seed [rad] or None); BadRequest says what is allowed."""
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
    return target, seed


def _numbers(value, count: int, name: str, bound: float) -> np.ndarray:
    if not isinstance(value, list) or len(value) != count or \
            not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise BadRequest(f"{name} must be a list of {count} numbers")
    array = np.array(value, dtype=float)
    if not np.isfinite(array).all() or np.abs(array).max() > bound:
        raise BadRequest(f"{name} must be finite numbers of magnitude at most {bound:g}")
    return array


def answer(model, data: bytes) -> dict:
    """The response to one request's bytes (never raises for a bad request)."""
    started = time.perf_counter()
    request_id = None
    try:
        request_id, request = parse_request(data)
        target, seed = parse_target(request, model.n)
        if seed is not None:
            lower, upper = model.limits[:, 0], model.limits[:, 1]
            if ((seed < lower) | (seed > upper)).any():
                raise BadRequest("seed_rad must be inside the joint limits "
                                 f"{np.round(model.limits, 4).tolist()} rad")
        result = model.ik(target, q_current=seed)
    except BadRequest as exc:
        return _response(model, request_id, "bad_request", str(exc))
    solve_us = (time.perf_counter() - started) * 1e6
    return _response(model, request_id, result.status.value, result.message,
                     None if result.q is None else [float(v) for v in result.q],
                     round(solve_us, 1))


def busy(model, data: bytes, queued: int | None) -> dict:
    """The immediate answer to a request beyond the queue, or (``queued`` None) to one still
    waiting when the server stops; its id echoed when valid."""
    try:
        request_id, _ = parse_request(data)
    except BadRequest:
        request_id = None
    message = "the IK server is stopping: not solved" if queued is None else \
        (f"{queued} requests are waiting to be solved (at most {MAX_QUEUED}); send it again "
         "once answers come")
    return _response(model, request_id, "busy", message)


def _response(model, request_id, status: str, message: str, joints=None,
              solve_us=None) -> dict:
    return {"id": request_id, "status": status, "message": message,
            "joint_names": list(model.joint_names), "joints_rad": joints, "solve_us": solve_us}


class IkServer:
    """The node (a child process) and the solver loop; ``serve()`` until stopped."""

    def __init__(self, model, name: str = DEFAULT_NAME):
        self.model = model
        self.name = name
        self.answered = 0  # every answer sent, busy ones included
        self.busy = 0
        self.solved = 0  # answered by the solver (not busy)
        self._limit: int | None = None  # requests to solve, then stop (None: until stopped)
        self._node: subprocess.Popen | None = None
        self._stopping = False
        self._waiting: deque[bytes] = deque()  # request texts, in arrival order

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
        """Answer requests until SIGINT/SIGTERM, the node's end or ``max_requests`` solved
        (the requests beyond them answered busy, the server stopping); returns the number of
        answers, busy ones included."""
        previous = {sig: signal.signal(sig, self._stop) for sig in (signal.SIGINT,
                                                                     signal.SIGTERM)}
        self._limit = max_requests
        try:
            frames, self._queued = self._queued, []
            while not self._stopping and (max_requests is None or self.solved < max_requests):
                for kind, payload in frames:
                    if kind == p.IK_REQUEST:
                        self._arrived(payload[8:])  # after its arrival time (a double)
                if self._waiting:
                    self._send(answer(self.model, self._waiting.popleft()))
                    self.solved += 1
                # what came while solving, read before the next solve
                frames = self._frames(0.0 if self._waiting else 0.25)
                if frames is None:
                    raise OutputError("the ROS 2 IK node exited")
            while self._waiting:  # stopped: those still waiting are told, not dropped
                self._send(busy(self.model, self._waiting.popleft(), None))
                self.busy += 1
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

    def _arrived(self, data: bytes) -> None:
        if self._limit is not None and self.solved + len(self._waiting) >= self._limit:
            self._send(busy(self.model, data, None))  # the last ones to solve are queued
        elif len(self._waiting) < MAX_QUEUED:
            self._waiting.append(data)
            return
        else:
            self._send(busy(self.model, data, len(self._waiting)))
        self.busy += 1

    def _send(self, response: dict) -> None:
        p.write_all(self._node.stdin.fileno(), p.frame(p.IK_ANSWER, encode(response).encode()))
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

