"""Real ROS 1 processes for the tests: a master, a recorder, robot_state_publisher.

Every process runs on loopback with its own port and a temporary ROS_HOME,
is started here and stopped by its PID. When ROS is missing the tests skip,
except in CI (``CI=true``), where they fail: there ROS must be installed.

Run as a script, this module is the recorder: a subscriber in a process of
its own that writes every message it receives as one JSON line::

    python tests/ros_fixtures.py joint_states TOPIC OUT.jsonl
    python tests/ros_fixtures.py tf OUT.jsonl
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent
PROJECT_DIR = TESTS_DIR.parent
START_TIMEOUT_S = 15.0
ROBOT_STATE_PUBLISHER_PATHS = ("/usr/lib/robot_state_publisher/robot_state_publisher",
                               "/opt/ros/noetic/lib/robot_state_publisher/robot_state_publisher")


def ros_missing() -> str | None:
    """Why ROS 1 cannot run here, or None."""
    if shutil.which("rosmaster") is None:
        return "rosmaster is not installed (Debian: python3-rosmaster; run 'make setup')"
    try:
        import rospy  # noqa: F401
        import sensor_msgs.msg  # noqa: F401
    except ImportError as exc:
        return f"rospy cannot be imported ({exc}); run 'make setup'"
    return None


def display_missing() -> str | None:
    """Why the launch file cannot run here (roslaunch, robot_state_publisher, tf2_msgs)."""
    if shutil.which("roslaunch") is None:
        return "roslaunch is not installed (Debian: python3-roslaunch)"
    if not any(Path(p).is_file() for p in ROBOT_STATE_PUBLISHER_PATHS):
        return "robot_state_publisher is not installed (Debian: ros-robot-state-publisher)"
    try:
        import tf2_msgs.msg  # noqa: F401
    except ImportError:
        return "tf2_msgs cannot be imported (Debian: python3-tf2-msgs)"
    return None


def require(problem: str | None) -> None:
    """Skip (fail in CI) when something the test needs is missing."""
    if problem is None:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true and {problem}")
    pytest.skip(problem)


def listener_ready(heard: Path, timeout_s: float = 15.0) -> None:
    """Wait for a listener script (its first line in ``heard``: "ready") to have subscribed,
    at most ``timeout_s``: what it hears after that is the run's."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and "ready" not in (
            heard.read_text() if heard.exists() else ""):
        time.sleep(0.05)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _stop(process: subprocess.Popen, timeout_s: float = 3.0) -> None:
    if process.poll() is None:
        os.kill(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()


class RosMaster:
    """A rosmaster on a free loopback port; ``env`` is what its clients need."""

    def __init__(self, home: Path):
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        home.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ, ROS_MASTER_URI=self.uri, ROS_IP="127.0.0.1",
                        ROS_HOME=str(home))
        self.env.pop("ROS_HOSTNAME", None)
        self.process: subprocess.Popen | None = None

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    def start(self) -> RosMaster:
        self.process = subprocess.Popen(["rosmaster", "--core", "-p", str(self.port)],
                                        env=self.env, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.answers():
                return self
            if self.process.poll() is not None:
                break
            time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"rosmaster did not answer on port {self.port}")

    def answers(self) -> bool:
        try:
            return xmlrpc.client.ServerProxy(self.uri).getPid("/test")[0] == 1
        except OSError:
            return False

    def set_param(self, name: str, value) -> None:
        xmlrpc.client.ServerProxy(self.uri).setParam("/test", name, value)

    def stop(self) -> None:
        if self.process is not None:
            _stop(self.process)


class Recorder:
    """A subscriber process recording every message as a JSON line."""

    def __init__(self, master: RosMaster, out: Path, *args: str):
        self.out = out
        self.process = subprocess.Popen(
            [sys.executable, str(Path(__file__)), *args, str(out)], env=master.env,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        line = self.process.stdout.readline().strip()
        if line != "ready":
            self.stop()
            raise RuntimeError(f"the recorder did not start: {line!r}")

    def messages(self) -> list[dict]:
        if not self.out.exists():
            return []
        lines = self.out.read_text().splitlines()
        return [json.loads(line) for line in lines if line.endswith("}")]

    def wait_for(self, count: int, timeout_s: float = 10.0) -> list[dict]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            messages = self.messages()
            if len(messages) >= count:
                return messages
            time.sleep(0.05)
        return self.messages()

    def stop(self) -> None:
        _stop(self.process)
        self.process.stdout.close()


class DisplayLaunch:
    """``roslaunch launch/display.launch rviz:=false``: robot_state_publisher with our URDF."""

    def __init__(self, master: RosMaster, robot: str):
        self.process = subprocess.Popen(
            ["roslaunch", str(PROJECT_DIR / "launch" / "display.launch"), f"robot:={robot}",
             "rviz:=false"], env=master.env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True)

    def stop(self) -> None:
        _stop(self.process, timeout_s=10.0)  # roslaunch stops its nodes on SIGTERM


# ------------------------------------------------------------ fixtures
def _start_master(tmp_path_factory) -> RosMaster:
    require(ros_missing())
    return RosMaster(tmp_path_factory.mktemp("ros_home")).start()


@pytest.fixture(scope="session")
def ros_master(tmp_path_factory):
    """One master for the session's ROS tests (on its own loopback port)."""
    master = _start_master(tmp_path_factory)
    yield master
    master.stop()


@pytest.fixture
def own_ros_master(tmp_path_factory):
    """A master of this test's own, which the test may kill and restart."""
    master = _start_master(tmp_path_factory)
    yield master
    master.stop()


# ------------------------------------------------------------- recorder
def _record(argv) -> int:
    import rospy

    kind, out = argv[0], Path(argv[-1])
    rospy.init_node("test_recorder", anonymous=True, disable_signals=True)
    handle = out.open("w", buffering=1)

    def joint_state(message):
        handle.write(json.dumps({
            "seq": message.header.seq, "stamp": message.header.stamp.to_sec(),
            "received": time.time(), "received_mono": time.monotonic(),
            "names": list(message.name), "position": list(message.position),
            "velocity": list(message.velocity)}) + "\n")

    def transforms(static):
        def callback(message):
            for t in message.transforms:
                v, r = t.transform.translation, t.transform.rotation
                handle.write(json.dumps({
                    "static": static, "parent": t.header.frame_id, "child": t.child_frame_id,
                    "xyz": [v.x, v.y, v.z], "xyzw": [r.x, r.y, r.z, r.w]}) + "\n")
        return callback

    if kind == "joint_states":
        from sensor_msgs.msg import JointState

        rospy.Subscriber(argv[1], JointState, joint_state, queue_size=100000, tcp_nodelay=True)
    else:
        from tf2_msgs.msg import TFMessage

        rospy.Subscriber("/tf", TFMessage, transforms(False), queue_size=10000)
        rospy.Subscriber("/tf_static", TFMessage, transforms(True), queue_size=100)
    print("ready", flush=True)
    signal.sigwait({signal.SIGTERM, signal.SIGINT})
    handle.close()
    rospy.signal_shutdown("recorder stopped")
    return 0


if __name__ == "__main__":
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT})
    sys.exit(_record(sys.argv[1:]))
