"""The ROS 1 I/O of a program run: digital outputs and the arc published, inputs subscribed.

Each digital output is ``std_msgs/Bool`` on ``/io/NAME``, the arc
``std_msgs/Int32`` on ``/io/arc`` (the schedule, 0 = off); a ``waitdi``
waits for ``std_msgs/Bool`` on ``/io/NAME``. Publishers latch, so a late
subscriber still hears the last value. The node lives in this process
(the trajectory's node is the ROS output's child process).
"""

from __future__ import annotations

import re
import threading
import time

from errors import ControllerError, InputError
from programs.language.structure import where
from programs.resolve import EventKind
from quoting import quoted, shortened

# How long a new publisher waits for the subscribers the master lists [s].
CONNECT_TIMEOUT_S = 2.0
# An I/O name as one token of a topic name, valid in ROS 1 and ROS 2 alike (a program's
# names may also hold '.' and '-', which neither allows).
_TOPIC_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_topic_names(program) -> None:
    """Refuse, before anything moves, a program whose I/O names are no ROS topic names."""
    named = [(step.line, step.name) for step in program.steps
             if getattr(step, "kind", None) in (EventKind.SET, EventKind.WAITDI)]
    named += [(t.line, t.name) for step in program.steps for t in getattr(step, "triggers", ())]
    named += [(step.line, step.search.signal) for step in program.steps
              if getattr(step, "search", None) is not None and step.search.signal is not None]
    for line, name in sorted(named):
        if _TOPIC_TOKEN.fullmatch(name) is None:  # named at its line, with its stack
            raise InputError(f"{program.source}:{where(program, line)}: I/O name "
                             f"{quoted(name)} makes no "
                             f"ROS topic name (/io/{shortened(name)}); allowed on the ROS "
                             "outputs: ASCII letters, digits and _, not starting with a digit")


class RosIO:
    def __init__(self, inputs=None):
        try:
            import rospy
            from std_msgs.msg import Bool, Int32
        except ImportError as exc:
            raise ControllerError(f"the ros I/O needs rospy and std_msgs ({exc})") from None
        self._rospy, self._bool, self._int = rospy, Bool, Int32
        if not rospy.core.is_initialized():
            rospy.init_node("er50_program_io", anonymous=True, disable_signals=True)
        self._publishers = {}
        self._subscribers = {}
        self._inputs = dict(inputs or {})
        self._lock = threading.Lock()
        self._publisher("/io/arc", Int32)

    inputs_change = True

    def _publisher(self, topic, kind):
        if topic not in self._publishers:
            publisher = self._rospy.Publisher(topic, kind, queue_size=10, latch=True)
            self._publishers[topic] = publisher
            # A new publisher is not yet connected to the subscribers the master knows:
            # wait for them (bounded), so that every change reaches them, not only the last.
            expected = self._subscriber_count(topic)
            deadline = time.monotonic() + CONNECT_TIMEOUT_S
            while publisher.get_num_connections() < expected and time.monotonic() < deadline:
                time.sleep(0.01)
        return self._publishers[topic]

    def _subscriber_count(self, topic) -> int:
        import rosgraph

        try:
            _, subscribers, _ = rosgraph.Master(self._rospy.get_name()).getSystemState()
        except Exception:  # the master went away: publishing will say so
            return 0
        return next((len(nodes) for name, nodes in subscribers if name == topic), 0)

    def set_output(self, name: str, value: int) -> None:
        self._publisher(f"/io/{name}", self._bool).publish(self._bool(bool(value)))

    def declare_output(self, name: str) -> None:
        """The publisher of ``/io/NAME`` made and connected now, so that a value set on the
        path goes out at once."""
        self._publisher(f"/io/{name}", self._bool)

    def set_arc(self, schedule: int) -> None:
        self._publisher("/io/arc", self._int).publish(self._int(int(schedule)))

    def read_input(self, name: str) -> int | None:
        topic = f"/io/{name}"
        if topic not in self._subscribers:
            def heard(message, name=name):
                with self._lock:
                    self._inputs[name] = int(message.data)

            self._subscribers[topic] = self._rospy.Subscriber(topic, self._bool, heard)
        with self._lock:
            return self._inputs.get(name)

    def close(self) -> None:
        for subscriber in self._subscribers.values():
            subscriber.unregister()
        for publisher in self._publishers.values():
            publisher.unregister()
