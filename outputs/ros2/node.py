"""The ROS 2 node of the ``ros2`` output: a child process run by the ROS 2 venv's Python.

``python -m outputs.ros2.node --mode controller --controller NAME --joints a,b,...``
publishes the trajectories it is given on ``/NAME/joint_trajectory``
(``trajectory_msgs/JointTrajectory``) and forwards every ``/joint_states``
message it receives; ``--mode state --topic T`` publishes the samples it is
given as ``sensor_msgs/JointState`` on ``T``. Frames: :mod:`outputs.ros2.protocol`.
Only this process imports rclpy; it ends at the end of its input or on SIGTERM,
and then, if a trajectory it published is still running (the controlling
process was killed, or ended without a stop), publishes the empty trajectory
first: the controller stops and holds.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import struct
import sys
import threading
import time

from outputs.ros2 import protocol as p

TRAJECTORY_DEPTH = 10
# Reliable, keep last: a subscriber more than this many samples behind (4 s at 250 Hz) loses some.
STATE_DEPTH = 1000
JOINT_STATES_DEPTH = 100
LAST_STOP_ACK_S = 1.0  # at the end: the empty trajectory acknowledged by the controller


class _Terminated(Exception):
    """SIGTERM: end as at the end of the input."""


def _terminate(signum, frame) -> None:
    raise _Terminated


class _Out:
    """Frames to the controller on stdout, from the executor's thread and the main one."""

    def __init__(self):
        self._lock = threading.Lock()
        self._fd = sys.stdout.fileno()

    def send(self, kind: bytes, payload: bytes = b"") -> None:
        with self._lock:
            p.write_all(self._fd, p.frame(kind, payload))


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog="outputs.ros2.node")
    parser.add_argument("--mode", choices=("controller", "state"), required=True)
    parser.add_argument("--controller", default="joint_trajectory_controller")
    parser.add_argument("--topic", default="/joint_states")
    parser.add_argument("--joints", required=True)
    args = parser.parse_args(argv)
    names = args.joints.split(",")
    out = _Out()
    try:
        import rclpy
        from rclpy.duration import Duration
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        signal.signal(signal.SIGTERM, _terminate)
        node = rclpy.create_node("er50_controller")
        reliable = ReliabilityPolicy.RELIABLE
        if args.mode == "controller":
            publisher = node.create_publisher(
                JointTrajectory, f"/{args.controller}/joint_trajectory",
                QoSProfile(depth=TRAJECTORY_DEPTH, reliability=reliable))
            _forward_joint_states(node, names, out, JointState,
                                  QoSProfile(depth=JOINT_STATES_DEPTH, reliability=reliable))
        else:
            publisher = node.create_publisher(
                JointState, args.topic, QoSProfile(depth=STATE_DEPTH, reliability=reliable))
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        threading.Thread(target=executor.spin, daemon=True, name="ros2-spin").start()
    except Exception as exc:  # any start-up failure reaches the parent as one line
        out.send(p.ERROR, f"{exc.__class__.__name__}: {exc}".encode())
        return 1
    from importlib.metadata import version

    out.send(p.READY, version("ros-rclpy").encode())
    n = len(names)
    published = dropped = 0
    running_until = 0.0  # time.monotonic(): the end of the last trajectory published
    reader = p.FrameReader()
    fd = sys.stdin.fileno()
    try:
        while True:
            data = os.read(fd, 1 << 20)
            if not data:
                break  # the controller closed the output
            frames = reader.feed(data)
            halts = [i for i, (kind, _) in enumerate(frames) if kind == p.HALT]
            if halts:  # the state samples queued before the last halt are never published
                last = halts[-1]
                frames = [f for f in frames[:last] if f[0] != p.SAMPLE] + frames[last + 1:]
            for kind, payload in frames:
                if kind == p.SAMPLE:
                    values = p.unpack_doubles(payload)
                    if time.monotonic() > values[0]:
                        dropped += 1  # late: published now it would be a jump downstream
                        continue
                    message = JointState()
                    message.header.stamp = node.get_clock().now().to_msg()
                    message.name = names
                    message.position = list(values[1:1 + n])
                    velocity = values[1 + n:]
                    message.velocity = [] if math.isnan(velocity[0]) else list(velocity)
                    publisher.publish(message)
                    published += 1
                elif kind == p.TRAJECTORY:
                    message = _trajectory(payload, names, JointTrajectory, JointTrajectoryPoint)
                    publisher.publish(message)
                    published += 1
                    last = message.points[-1].time_from_start if message.points else None
                    running_until = 0.0 if last is None else \
                        time.monotonic() + last.sec + last.nanosec * 1e-9
                    out.send(p.PUBLISHED, p.doubles(time.monotonic()))
                elif kind == p.EMPTY:
                    message = JointTrajectory()
                    message.joint_names = names
                    publisher.publish(message)
                    published += 1
                    running_until = 0.0
                    out.send(p.PUBLISHED, p.doubles(time.monotonic()))
                elif kind == p.QUERY:
                    sources = node.count_publishers("/joint_states") \
                        if args.mode == "controller" else 0
                    out.send(p.COUNTS, struct.pack("<4q", publisher.get_subscription_count(),
                                                   published, dropped, sources))
    except (_Terminated, OSError):
        pass  # killed, or the controlling process gone (its pipes broken)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # the stop below is not cut short
        if args.mode == "controller" and time.monotonic() < running_until:
            message = JointTrajectory()
            message.joint_names = names
            publisher.publish(message)
            publisher.wait_for_all_acked(Duration(seconds=LAST_STOP_ACK_S))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _forward_joint_states(node, names, out, JointState, qos) -> None:
    """Every /joint_states message naming all our joints, in our order, to the controller."""
    n = len(names)
    nan = [math.nan] * n

    def received(message) -> None:
        now = time.monotonic()
        try:
            order = [message.name.index(name) for name in names]
        except ValueError:
            return  # another robot's joints
        position = list(message.position)
        velocity = list(message.velocity)
        if len(position) != len(message.name):
            return
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        q = [position[i] for i in order]
        qd = [velocity[i] for i in order] if len(velocity) == len(message.name) else nan
        out.send(p.JOINTS, p.doubles(stamp, now, *q, *qd))

    node.create_subscription(JointState, "/joint_states", received, qos)


def _trajectory(payload: bytes, names, JointTrajectory, JointTrajectoryPoint):
    (m,) = struct.unpack_from("<I", payload)
    values = p.unpack_doubles(payload, 4)
    n = len(names)
    times = values[:m]
    positions = values[m:m + m * n]
    velocities = values[m + m * n:m + 2 * m * n]
    message = JointTrajectory()
    message.joint_names = names  # header.stamp zero: the controller starts it on arrival
    points = []
    for k in range(m):
        point = JointTrajectoryPoint()
        point.positions = list(positions[k * n:(k + 1) * n])
        point.velocities = list(velocities[k * n:(k + 1) * n])
        seconds = math.floor(times[k])
        point.time_from_start.sec = int(seconds)
        point.time_from_start.nanosec = min(int(round((times[k] - seconds) * 1e9)), 999_999_999)
        points.append(point)
    message.points = points
    return message


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
