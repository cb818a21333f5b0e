"""The ROS 2 side of a program's I/O: a child process run by the ROS 2 venv's Python.

``python -m outputs.ros2.io_node`` publishes what it is given (frame ``O``) on the same
topics as the ROS 1 I/O (:mod:`programs.ros_io`): each digital output ``std_msgs/Bool`` on
``/io/NAME``, the arc ``std_msgs/Int32`` on ``/io/arc``; and it forwards every
``std_msgs/Bool`` it hears on an input's ``/io/NAME`` (frame ``L`` asks for one) as frame
``V``. When its input ends with the arc on (the run killed, or ended without ``arc off``),
it publishes ``/io/arc`` 0 before it leaves. Publishers are reliable and transient local,
depth 10 (a late subscriber hears the last values, as ROS 1's latched ones); a new
publisher first waits (bounded) until the graph can list every subscriber (see
DISCOVERED_AFTER_S) and they have matched it, so that every change reaches them, in
order. An input is heard from a transient-local publisher (its last value, latched) and
from any other (volatile or best effort), through two subscriptions. Only this process
imports rclpy.
"""

from __future__ import annotations

import struct
import sys
import threading
import time

from outputs.ros2 import protocol as p

DEPTH = 10
MATCH_TIMEOUT_S = 2.0  # a new publisher waits this long at most for the graph's subscribers
# A new node learns of a running one when that one next announces itself (Fast DDS's
# default: every 3 s, measured 0-2.8 s; the project's own nodes every 0.5 s, see
# config/ros2/fastdds_loopback.xml): the first value is published once a default period
# and a margin have passed since the start [s] (the output's node discovers its controller
# meanwhile), so that the graph lists every subscriber there is, and the publisher then
# waits for them to match.
DISCOVERED_AFTER_S = 3.2
ARC_TOPIC = "/io/arc"


def main(argv) -> int:
    send = p.FrameWriter(sys.stdout.fileno()).send

    try:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool, Int32

        rclpy.init(args=[])
        node = rclpy.create_node("er50_program_io")
        latched = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        anyone = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        threading.Thread(target=executor.spin, daemon=True, name="ros2-spin").start()
    except Exception as exc:
        send(p.ERROR, f"{exc.__class__.__name__}: {exc}".encode())
        return 1
    publishers, subscriptions = {}, {}
    types = {p.IO_BOOL: Bool, p.IO_INT: Int32}
    started = time.monotonic()

    def publisher(topic: str, kind: bytes):
        if topic not in publishers:
            time.sleep(max(started + DISCOVERED_AFTER_S - time.monotonic(), 0.0))
            made = node.create_publisher(types[kind], topic, latched)
            deadline = time.monotonic() + MATCH_TIMEOUT_S
            while made.get_subscription_count() < node.count_subscribers(topic) \
                    and time.monotonic() < deadline:
                time.sleep(0.01)
            publishers[topic] = made
        return publishers[topic]

    def listen(topic: str) -> None:
        if topic in subscriptions:
            return

        def heard(message, topic=topic) -> None:
            send(p.IO_VALUE, struct.pack("<q", int(message.data)) + topic.encode())

        subscriptions[topic] = [node.create_subscription(Bool, topic, heard, qos)
                                for qos in (latched, anyone)]

    send(p.READY, b"")
    arc = {"on": False}  # the arc last published is on: put out at the end, whatever ends it
    try:
        for kind, payload in p.frames_in(sys.stdin.fileno()):
            try:
                if kind == p.IO_SET:
                    sequence, value = struct.unpack_from("<qq", payload, 1)
                    kind_byte, topic = payload[:1], payload[17:].decode()
                    message = types[kind_byte]()
                    message.data = bool(value) if kind_byte == p.IO_BOOL else int(value)
                    publisher(topic, kind_byte).publish(message)
                    if topic == ARC_TOPIC:
                        arc["on"] = value != 0
                    send(p.IO_DONE, struct.pack("<q", sequence))
                elif kind == p.IO_DECLARE:
                    (sequence,) = struct.unpack_from("<q", payload, 1)
                    publisher(payload[17:].decode(), payload[:1])
                    send(p.IO_DONE, struct.pack("<q", sequence))
                elif kind == p.IO_LISTEN:
                    listen(payload.decode())
            except Exception as exc:  # one frame's fault, said; the node goes on
                send(p.ERROR, f"{exc.__class__.__name__}: {exc}".encode())
    except OSError:
        pass  # the controlling process gone
    finally:
        if arc["on"]:  # the run ended without 'arc off' (killed, crashed): never left burning
            publishers[ARC_TOPIC].publish(Int32(data=0))
        for made in publishers.values():  # the last values delivered before leaving
            made.wait_for_all_acked(rclpy.duration.Duration(seconds=1.0))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
