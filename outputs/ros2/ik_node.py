"""The ROS 2 side of the IK server: a child process run by the ROS 2 venv's Python.

``python -m outputs.ros2.ik_node --name NAME`` subscribes ``/NAME/ik_request``
(``std_msgs/String``, JSON), hands every request to the server's process
(frame ``I``: its arrival time and text; of a text longer than
:data:`MAX_REQUEST_BYTES`, only its first bytes, which the server refuses) and
publishes the answers it is given (frame ``K``) on ``/NAME/ik_response``. The
solver, its queue and the ``busy`` answers are the server's
(:mod:`outputs.ros2.ik_server`); only this process imports rclpy.

Both topics are reliable with a history of :data:`DEPTH`. DDS fills the request
history faster than rclpy's executor takes from it (2,000 back-to-back requests
from a reliable depth-1000 client lost 901 at depth 1000, none at 4096), and a
request overwritten there is lost without a trace; the server answers every one
it is handed, by a solution or ``busy``.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

from outputs.ros2 import protocol as p

MAX_REQUEST_BYTES = 4096  # a request is a few hundred bytes; larger ones are refused whole
DEPTH = 4096


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog="outputs.ros2.ik_node")
    parser.add_argument("--name", required=True)
    args = parser.parse_args(argv)
    send = p.FrameWriter(sys.stdout.fileno()).send

    try:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        rclpy.init(args=[])
        node = rclpy.create_node(f"{args.name}_server")
        qos = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        publisher = node.create_publisher(String, f"/{args.name}/ik_response", qos)

        def received(message) -> None:
            now = time.monotonic()
            # one byte more than allowed says "too long" (a 64 MiB request stays here)
            data = message.data[:MAX_REQUEST_BYTES + 1].encode(errors="surrogatepass")
            data = data[:MAX_REQUEST_BYTES + 1]
            send(p.IK_REQUEST, p.doubles(now) + data)

        node.create_subscription(String, f"/{args.name}/ik_request", received, qos)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        threading.Thread(target=executor.spin, daemon=True, name="ros2-spin").start()
    except Exception as exc:
        send(p.ERROR, f"{exc.__class__.__name__}: {exc}".encode())
        return 1
    send(p.READY, b"")
    try:
        for kind, payload in p.frames_in(sys.stdin.fileno()):
            if kind == p.IK_ANSWER:
                publisher.publish(String(data=payload.decode()))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
