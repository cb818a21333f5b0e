"""The ROS 2 I/O of a program run: the same topics as the ROS 1 I/O (:mod:`programs.ros_io`).

Each digital output is ``std_msgs/Bool`` on ``/io/NAME``, the arc ``std_msgs/Int32`` on
``/io/arc`` (the schedule, 0 = off); a ``waitdi`` waits for ``std_msgs/Bool`` on
``/io/NAME``. rclpy runs only in a child process of the ROS 2 venv's Python
(:mod:`outputs.ros2.io_node`, QoS there), fed over a pipe as the output's node is; a value
set returns once it is published, so the topics carry them in program order.
"""

from __future__ import annotations

import struct
import subprocess
import threading

from errors import ControllerError
from outputs.node_process import end_node
from outputs.ros2 import io_node
from outputs.ros2 import protocol as p
from outputs.ros2.environment import PROJECT_DIR, node_environment, ros2_missing, ros2_python

START_TIMEOUT_S = 20.0  # the venv's re-executing hook and rclpy's import, on a loaded machine
# A value's publication: the first one waits for the graph, a new topic's publisher for its
# subscribers (the node's own bounds), then 2 s of margin.
PUBLISH_TIMEOUT_S = io_node.DISCOVERED_AFTER_S + io_node.MATCH_TIMEOUT_S + 2.0
STOP_TIMEOUT_S = 2.0


class Ros2IO:
    inputs_change = True  # another node may set an input while the program waits

    def __init__(self, inputs=None):
        missing = ros2_missing()
        if missing is not None:
            raise ControllerError(f"the ros2 I/O: {missing}")
        self._inputs = dict(inputs or {})
        self._listening: set[str] = set()
        self._cond = threading.Condition()
        self._sequence = 0  # the last value sent
        self._done = 0  # the last value the node has confirmed
        self._error: str | None = None
        self._ready = False
        self._node = subprocess.Popen([str(ros2_python()), "-m", "outputs.ros2.io_node"],
                                      cwd=PROJECT_DIR, env=node_environment(),
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=subprocess.DEVNULL, bufsize=0)
        self._write_lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True, name="ros2-io-reader").start()
        with self._cond:
            if not self._cond.wait_for(lambda: self._ready or self._error, START_TIMEOUT_S):
                self._error = f"its node did not start within {START_TIMEOUT_S:g} s"
        if not self._ready:
            self.close()
            raise ControllerError(f"the ros2 I/O: {self._error}")

    def set_output(self, name: str, value: int) -> None:
        self._publish(p.IO_BOOL, f"/io/{name}", int(bool(value)))

    def declare_output(self, name: str) -> None:
        """The publisher of ``/io/NAME`` made and matched now (returns once it is), so that
        a value set on the path goes out at once."""
        self._publish(p.IO_BOOL, f"/io/{name}", 0, p.IO_DECLARE)

    def set_arc(self, schedule: int) -> None:
        self._publish(p.IO_INT, "/io/arc", int(schedule))

    def read_input(self, name: str) -> int | None:
        topic = f"/io/{name}"
        if topic not in self._listening:
            self._listening.add(topic)
            self._write(p.frame(p.IO_LISTEN, topic.encode()))
        with self._cond:
            return self._inputs.get(name)

    def close(self) -> None:
        end_node(self._node, STOP_TIMEOUT_S, graceful=True)

    def _publish(self, kind: bytes, topic: str, value: int, frame_kind=p.IO_SET) -> None:
        """Publish and return once the node says it published this very value (each one
        numbered: a late answer is never taken for the next value's)."""
        with self._cond:
            self._sequence += 1
            sequence = self._sequence
        self._write(p.frame(frame_kind, kind + struct.pack("<qq", sequence, value)
                            + topic.encode()))
        with self._cond:
            if not self._cond.wait_for(lambda: self._done >= sequence or self._error,
                                       PUBLISH_TIMEOUT_S):
                raise ControllerError(f"the ros2 I/O did not publish {topic} within "
                                      f"{PUBLISH_TIMEOUT_S:g} s")
            if self._done < sequence:
                raise ControllerError(f"the ros2 I/O did not publish {topic}: {self._error}")

    def _write(self, data: bytes) -> None:
        try:
            with self._write_lock:
                p.write_all(self._node.stdin.fileno(), data)
        except (OSError, ValueError):
            raise ControllerError(f"the ros2 I/O: {self._error or 'its node ended'}") from None

    def _read(self) -> None:
        try:
            for kind, payload in p.frames_from(self._node):
                with self._cond:
                    if kind == p.READY:
                        self._ready = True
                    elif kind == p.ERROR:
                        self._error = payload.decode(errors="replace")
                    elif kind == p.IO_DONE:
                        self._done = max(self._done, struct.unpack("<q", payload)[0])
                    elif kind == p.IO_VALUE:
                        (value,) = struct.unpack_from("<q", payload)
                        self._inputs[payload[8:].decode().removeprefix("/io/")] = value
                    self._cond.notify_all()
        except (OSError, ValueError):
            pass
        with self._cond:
            self._error = self._error or "its node ended"
            self._cond.notify_all()
