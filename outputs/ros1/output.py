"""The ``ros`` output: joint samples published as ``sensor_msgs/JointState`` (ROS 1).

rospy allows one node per process, registered once, and does not survive a
restart of the master; so the node runs in a child process that this module
starts (``python -m outputs.ros1.node``) and feeds over a pipe. The controller's
process never imports rospy, the GUI and the tests can open, lose and reopen
the output as often as they need, and a wedged node is killed by its PID.

* Topic ``/joint_states`` by default; joint names from the robot's URDF (which
  must name the same joints as the model), the trajectory's positions and
  velocities (none for a single ``send``), header stamped at publication.
* The node listens on loopback only (``ROS_IP=127.0.0.1``) unless the user sets
  ``ROS_IP`` or ``ROS_HOSTNAME``: its XML-RPC and topic ports are then where ROS
  puts them, reachable from other machines.
* The master is checked before the node starts (no master: an OutputError
  within :data:`MASTER_TIMEOUT_S`) and its port watched every
  :data:`WATCH_PERIOD_S` while open; when it is gone the node is killed at once
  (nothing more is published), a running stream ends with FAILED well within
  2 s, and the next command starts a new node once the master is back.
* ``package://`` URDF paths resolve through rospkg (``ROS_PACKAGE_PATH``), as
  for every output (:mod:`outputs.pybullet.urdf_source`); an explicit URDF is checked
  against the model's FK in PyBullet (DIRECT) on open.
* The start position: nothing tells this output where the robot is, so it
  refuses every trajectory until the caller declares it with
  ``open(start_q=...)`` (the CLI passes the joints it planned from); the first
  trajectory must start there. Collisions are checked as for the sim (the
  default floor for an arm, or ``scene=``).
* A stop is never delayed by queued samples: the pipe to the node is shrunk to
  :data:`PIPE_BYTES` where Linux allows it, every sample frame carries a
  monotonic deadline (:data:`LATE_PERIODS` periods after it was sent, at
  least :data:`MIN_LATE_S`) past
  which the node drops it instead of publishing it late (:meth:`RosOutput.dropped`
  counts them), and ``stop()`` writes a halt frame: the node reads everything
  queued, drops the samples before the halt and publishes nothing more of
  that stream.
"""

from __future__ import annotations

import fcntl
import math
import os
import select
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
import xml.etree.ElementTree as ET
import xmlrpc.client
from pathlib import Path

from errors import InputError, OutputError
from outputs.base import Output
from outputs.node_process import end_node
from outputs.pybullet.checks import PYBULLET_CHECKS
from outputs.ros1.protocol import (
    COUNT,
    DROPPED,
    F_SETPIPE_SZ,
    HALT,
    LATE_PERIODS,
    MIN_LATE_S,
    PIPE_BYTES,
    SAMPLE,
    frame_layout,
    padded,
)
from outputs.safety_gate import SPEED_MARGIN
from outputs.scene import Scene, default_scene

PROJECT_DIR = Path(__file__).resolve().parents[2]
DEFAULT_TOPIC = "/joint_states"
DEFAULT_MASTER_URI = "http://localhost:11311"
MASTER_TIMEOUT_S = 0.5  # one XML-RPC call to the master
WATCH_PERIOD_S = 0.25  # master and node checks while open: loss noticed in < 1 s
NODE_START_TIMEOUT_S = 15.0  # python + rospy import + registration, on a loaded machine
NODE_STOP_TIMEOUT_S = 1.0
NODE_ANSWER_TIMEOUT_S = 2.0
SUBSCRIBER_WAIT_S = 2.0  # connecting to the subscribers the master already knows
NOTE_TIMEOUT_S = 0.1  # the drop count asked for after each stream

DEFAULT_PERIOD_S = 0.01
LOOPBACK_IP = "127.0.0.1"


class _NodeExited(Exception):
    pass


def master_uri(explicit: str | None = None) -> str:
    """The master to use: given, else ``ROS_MASTER_URI``, else ROS's default."""
    return explicit or os.environ.get("ROS_MASTER_URI") or DEFAULT_MASTER_URI


def master_problem(uri: str, timeout_s: float = MASTER_TIMEOUT_S) -> str | None:
    """None when a ROS master answers at ``uri`` within the timeout, else why not."""

    class _Transport(xmlrpc.client.Transport):
        def make_connection(self, host):
            connection = super().make_connection(host)
            connection.timeout = timeout_s
            return connection

    try:
        code, _, _ = xmlrpc.client.ServerProxy(uri, transport=_Transport()).getPid("/er50_check")
    except (OSError, xmlrpc.client.Error) as exc:
        return f"no ROS master answers at {uri} ({exc.__class__.__name__}: {exc})"
    if code != 1:
        return f"the ROS master at {uri} refused a query (code {code})"
    return None


def master_reachable(uri: str, timeout_s: float = MASTER_TIMEOUT_S) -> bool:
    """Whether the master's port accepts a connection: the cheap check made while streaming.

    A TCP connect costs the streaming process no Python work (an XML-RPC call
    would, and shows as jitter); it sees a master that died or a network that
    went down. :func:`master_problem` makes the full check when the output opens.
    """
    address = urllib.parse.urlsplit(uri)
    try:
        with socket.create_connection((address.hostname, address.port or 80), timeout_s):
            return True
    except OSError:
        return False


def topic_subscribers(uri: str, topic: str) -> list[str]:
    """The nodes the master lists as subscribers of ``topic`` (empty if it cannot say)."""
    try:
        code, _, state = xmlrpc.client.ServerProxy(uri).getSystemState("/er50_check")
    except (OSError, xmlrpc.client.Error):
        return []
    if code != 1:
        return []
    return next((nodes for name, nodes in state[1] if name == topic), [])


def urdf_joint_names(path: Path) -> tuple[str, ...]:
    """Names of the URDF's moving joints, in file order."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(f"URDF file {path} cannot be read: {exc}") from None
    return tuple(j.get("name") for j in root.iter("joint") if j.get("type") != "fixed")


class RosOutput(Output):
    name = "ros"
    uses_urdf = True

    def __init__(self, model, topic: str = DEFAULT_TOPIC, urdf: str | Path | None = None,
                 master_uri: str | None = None, scene: Scene | str | Path | None = None,
                 speed_margin: float = SPEED_MARGIN):
        if not topic or " " in topic:
            raise InputError(f"ROS topic {topic!r} is not a valid name, e.g. /joint_states")
        super().__init__(model, speed_margin, scene=default_scene(model) if scene is None
                         else scene, urdf=urdf, checks=PYBULLET_CHECKS)
        self.topic = topic if topic.startswith("/") else "/" + topic  # the node runs in /
        names = urdf_joint_names(self.urdf_path)
        if sorted(names) != sorted(model.joint_names):
            raise InputError(f"URDF file {self.urdf_path} names the joints {', '.join(names)}; "
                             f"{model.name} has {', '.join(model.joint_names)}")
        self.joint_names = tuple(model.joint_names)  # the URDF's names, in the model's order
        self._explicit_uri = master_uri
        self._node: subprocess.Popen | None = None
        self._lost_reason: str | None = None
        self._watch_stop = threading.Event()
        self._watcher: threading.Thread | None = None
        self._pipe_lock = threading.Lock()
        self._layout = frame_layout(len(self.joint_names))

    def dropped(self) -> int:
        """How many late samples the node dropped instead of publishing (since it started)."""
        self._ensure_open()
        return self._dropped_count()

    def _dropped_count(self, timeout_s: float = NODE_ANSWER_TIMEOUT_S) -> int:
        return self._query(DROPPED, "dropped", timeout_s)

    @property
    def master_uri(self) -> str:
        return master_uri(self._explicit_uri)

    @property
    def node_pid(self) -> int | None:
        return None if self._node is None else self._node.pid

    def wait_for_subscribers(self, count: int = 1, timeout_s: float = 10.0) -> bool:
        """Wait until at least ``count`` subscribers are connected; False on timeout."""
        self._ensure_open()
        return self._wait_connected(count, timeout_s)

    # ------------------------------------------------------------ hooks
    def _open(self) -> None:
        uri = self.master_uri
        problem = master_problem(uri)
        if problem is not None:
            raise OutputError(f"{problem}; start it (roscore) or set ROS_MASTER_URI")
        env = dict(os.environ, ROS_MASTER_URI=uri)
        if not env.get("ROS_IP") and not env.get("ROS_HOSTNAME"):
            env["ROS_IP"] = LOOPBACK_IP  # rospy binds to 0.0.0.0 unless told otherwise
        env["PYTHONPATH"] = os.pathsep.join(
            [str(PROJECT_DIR), *filter(None, [os.environ.get("PYTHONPATH")])])
        self._lost_reason = None
        self._node = subprocess.Popen(
            [sys.executable, "-m", "outputs.ros1.node", "--topic", self.topic,
             "--joints", ",".join(self.joint_names)],
            cwd=PROJECT_DIR, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL, bufsize=0)
        os.set_blocking(self._node.stdin.fileno(), False)
        try:  # a small pipe: little can be queued behind a stop
            fcntl.fcntl(self._node.stdin.fileno(), F_SETPIPE_SZ, PIPE_BYTES)
        except OSError:
            pass  # not Linux, or not allowed: the halt frame and the deadlines still apply
        self._dropped_reported = 0  # the node's drop count at the end of the last stream
        try:
            line = self._read_line(NODE_START_TIMEOUT_S, watch_uri=uri)
        except OutputError:
            self._kill_node()
            raise
        if line != "ready":
            self._kill_node()
            raise OutputError(f"the ROS node did not start: {line.removeprefix('error ')}")
        # Subscribers already registered (robot_state_publisher, a driver) get the
        # trajectory from its first sample: wait until the node has connected to them.
        expected = len(topic_subscribers(uri, self.topic))
        if expected:
            self._wait_connected(expected, SUBSCRIBER_WAIT_S)
        self._watch_stop.clear()
        self._watcher = threading.Thread(target=self._watch, args=(uri,), daemon=True,
                                         name="ros-master-watch")
        self._watcher.start()

    def _close(self) -> None:
        self._watch_stop.set()
        if self._watcher is not None and self._watcher is not threading.current_thread():
            self._watcher.join(timeout=2 * MASTER_TIMEOUT_S + WATCH_PERIOD_S)
        self._watcher = None
        if self._node is not None:  # the node unregisters and exits on end of input
            end_node(self._node, NODE_STOP_TIMEOUT_S, graceful=True)

    def _start_position(self, start_q):
        return start_q  # nothing here can know where the robot is: the caller must say

    def _deliver_sample(self, time_s, q, qd, first) -> None:
        if self._lost_reason is not None:
            raise OutputError(self._lost_reason)
        last = self.gate.last_time
        period = DEFAULT_PERIOD_S if last is None else min(time_s - last, 1.0)
        deadline = time.monotonic() + max(LATE_PERIODS * period, MIN_LATE_S)
        velocities = [math.nan] * len(q) if qd is None else qd
        frame = SAMPLE + self._layout.pack(time_s, deadline, *q, *velocities)
        with self._pipe_lock:
            self._write(frame)

    def _halt(self) -> None:
        node = self._node
        if node is None or node.poll() is not None:
            return
        try:  # one small write, atomic (< PIPE_BUF), safe beside the streaming thread's
            os.write(node.stdin.fileno(), self._padded(HALT))
        except (OSError, ValueError):
            pass  # full or closed: the deadlines drop what is queued

    def _lost(self) -> str | None:
        return self._lost_reason

    def _stream_note(self) -> str | None:
        if self._lost_reason is not None:
            return None
        try:
            dropped = self._dropped_count(NOTE_TIMEOUT_S)  # a blocked node must not delay a stop
        except OutputError:
            return None
        new, self._dropped_reported = dropped - self._dropped_reported, dropped
        if not new:
            return None
        return (f"The ROS node dropped {new} samples that were more than "
                f"{LATE_PERIODS:g} periods late (it was blocked) instead of publishing them late.")

    # -------------------------------------------------------- internals
    def _padded(self, kind: bytes) -> bytes:
        return padded(kind, len(self.joint_names))

    def _connections(self) -> int:
        return self._query(COUNT, "count", NODE_ANSWER_TIMEOUT_S)

    def _query(self, kind: bytes, answer: str, timeout_s: float) -> int:
        """Ask the node for a number; skips the late answer of an earlier query that timed out."""
        deadline = time.monotonic() + timeout_s
        with self._pipe_lock:
            self._write(self._padded(kind))
            while True:
                line = self._read_line(max(deadline - time.monotonic(), 1e-3))
                word, _, value = line.partition(" ")
                if word == answer:
                    return int(value)
                if word not in ("count", "dropped"):
                    raise OutputError(f"the ROS node answered {line!r} to a {answer} query")

    def _wait_connected(self, count: int, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while True:
            if self._connections() >= count:
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.02)

    def _watch(self, uri: str) -> None:
        while not self._watch_stop.wait(WATCH_PERIOD_S):
            node = self._node
            if node is None:
                return
            if node.poll() is not None:
                reason = f"the ROS node exited (code {node.returncode})"
            elif not master_reachable(uri):
                reason = f"the ROS master at {uri} stopped answering"
            else:
                reason = None
            if reason is not None:
                self._lost_reason = reason
                # Publish nothing more, whatever the stream is doing. Only the process
                # is killed here: its pipes belong to the streaming thread (a closed
                # descriptor could be reused under it), which now gets a broken pipe.
                if node.poll() is None:
                    node.kill()
                return

    def _write(self, frame: bytes) -> None:
        node = self._node
        if node is None or node.poll() is not None:
            raise OutputError(self._lost_reason or "the ROS node is not running")
        try:
            os.write(node.stdin.fileno(), frame)  # a frame < PIPE_BUF: written whole or not
        except BlockingIOError:
            raise OutputError("the ROS node is not keeping up (its input is full: a "
                              "subscriber may be stuck)") from None
        except (OSError, ValueError):
            raise OutputError(self._lost_reason or "the ROS node stopped accepting samples") \
                from None

    def _read_line(self, timeout_s: float, watch_uri: str | None = None) -> str:
        """One line from the node; with ``watch_uri``, give up as soon as the master is gone."""
        node = self._node
        deadline = time.monotonic() + timeout_s
        data = b""
        while not data.endswith(b"\n"):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise OutputError(f"the ROS node did not answer within {timeout_s:g} s")
            ready, _, _ = select.select([node.stdout], [], [], min(remaining, WATCH_PERIOD_S))
            if ready:
                chunk = os.read(node.stdout.fileno(), 1)
                if not chunk:
                    raise OutputError(self._lost_reason or "the ROS node exited")
                data += chunk
            elif watch_uri is not None and not master_reachable(watch_uri):
                raise OutputError(f"the ROS master at {watch_uri} went away while the node "
                                  "was starting")
        return data.decode().strip()

    def _kill_node(self) -> None:
        """Kill the node by its PID (if alive), reap it and close its pipes."""
        if self._node is not None:
            end_node(self._node, NODE_STOP_TIMEOUT_S)
