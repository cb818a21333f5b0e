"""Real ROS 2 processes for the tests: a stand-in trajectory controller and recorders.

They run in the ROS 2 venv (``.venv-ros2``, made by ``make setup``) on a
ROS 2 domain of this test session's own: :func:`session_domain` takes the
first free id from :data:`DOMAIN_IDS` with a lock file held for the whole
session, so parallel runs never see each other, and discovery is
localhost-only. Every process is started here and stopped by its PID. When
the ROS 2 venv is missing the tests skip, except in CI (``CI=true``), where
they fail.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import pytest
from ros_fixtures import require

from outputs.ros2.environment import node_environment, ros2_missing, ros2_python

TESTS_DIR = Path(__file__).resolve().parent
PEERS = TESTS_DIR / "ros2_peers.py"
DOMAIN_IDS = range(110, 200)  # ROS 2 allows 0-232 with Fast DDS's default ports
START_TIMEOUT_S = 30.0


def session_domain() -> tuple[int, object]:
    """A domain id no other test session holds, and the open lock file that holds it."""
    for domain in DOMAIN_IDS:
        handle = open(Path(tempfile.gettempdir()) / f"er50-ros2-domain-{domain}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f"every ROS 2 domain id in {DOMAIN_IDS} is held by another session")


class Peer:
    """A process of tests/ros2_peers.py writing JSON lines to ``out``."""

    def __init__(self, out: Path, *args: str):
        self.out = out
        self.process = subprocess.Popen([str(ros2_python()), str(PEERS), *args, str(out)],
                                        env=node_environment(), stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL, text=True)
        line = self.process.stdout.readline().strip()
        if line != "ready":
            self.stop()
            raise RuntimeError(f"the ROS 2 peer {args[0]} did not start: {line!r}")

    @property
    def pid(self) -> int:
        return self.process.pid

    def messages(self) -> list[dict]:
        if not self.out.exists():
            return []
        return [json.loads(line) for line in self.out.read_text().splitlines()
                if line.endswith("}")]

    def wait_for(self, count: int, timeout_s: float = 10.0, where=None) -> list[dict]:
        """The messages (those ``where(message)`` holds for, if given) once there are
        ``count`` of them, or all there are after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while True:
            messages = [m for m in self.messages() if where is None or where(m)]
            if len(messages) >= count or time.monotonic() >= deadline:
                return messages
            time.sleep(0.05)

    def kill(self) -> None:
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGKILL)
        self.process.wait()
        self._close_pipes()

    def _close_pipes(self) -> None:
        for stream in (self.process.stdin, self.process.stdout):
            stream.close()

    def stop(self) -> None:
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                os.kill(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self._close_pipes()


def start_controller(tmp_path: Path, model, start, name="joint_trajectory_controller",
                     drops: bool = False) -> Peer:
    """``drops``: a controller that silently drops every trajectory (and never moves)."""
    return Peer(tmp_path / f"controller-{time.monotonic_ns()}.jsonl",
                "dropping_controller" if drops else "controller", name,
                ",".join(model.joint_names), ",".join(repr(float(v)) for v in start))


def start_strict_controller(tmp_path: Path, model, start, delay_s: float = 0.0,
                            name="joint_trajectory_controller", qos: str = "reliable",
                            lost: tuple[int, ...] = ()) -> Peer:
    """A stand-in as strict as the released joint_trajectory_controller (tests/ros2_peers.py),
    starting each trajectory ``delay_s`` after its arrival, publishing /joint_states with
    ``qos`` (reliable, or best_effort as sensor-data QoS is); the messages numbered in
    ``lost`` (from 1) never arrive."""
    return Peer(tmp_path / f"strict-{time.monotonic_ns()}.jsonl", "strict_controller", name,
                ",".join(model.joint_names), ",".join(repr(float(v)) for v in start),
                repr(float(delay_s)), qos, ",".join(str(k) for k in lost))


def start_recorder(tmp_path: Path, kind: str, topic: str) -> Peer:
    return Peer(tmp_path / f"{kind}-{time.monotonic_ns()}.jsonl", "record", kind, topic)


@pytest.fixture
def controller(er50, ros2_domain, tmp_path):
    """The stand-in joint_trajectory_controller on the session's domain, the robot at home."""
    peer = start_controller(tmp_path, er50, er50.home)
    yield peer
    peer.stop()


@pytest.fixture
def strict_controller(er50, ros2_domain, tmp_path):
    """The strict stand-in (the released controller's rules), the robot at home."""
    peer = start_strict_controller(tmp_path, er50, er50.home)
    yield peer
    peer.stop()


@pytest.fixture(scope="session")
def ros2_domain():
    """This session's ROS 2 domain id, set in ROS_DOMAIN_ID for every process started."""
    require(ros2_missing())
    domain, handle = session_domain()
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    yield domain
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    handle.close()


def start_ik_client(tmp_path: Path, name: str, requests: list[str]) -> Peer:
    """An IK client sending ``requests`` (JSON texts) one at a time, once matched."""
    path = tmp_path / f"ik-requests-{time.monotonic_ns()}.jsonl"
    path.write_text("".join(text + "\n" for text in requests))
    return Peer(tmp_path / f"ik-{time.monotonic_ns()}.jsonl", "ik", name, str(path))
