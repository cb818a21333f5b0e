"""The ROS 2 node of the ``ros2`` output: a child process run by the ROS 2 venv's Python.

``python -m outputs.ros2.node --mode controller --controller NAME --joints a,b,...``
publishes the trajectories it is given on ``/NAME/joint_trajectory``
(``trajectory_msgs/JointTrajectory``) and forwards every ``/joint_states``
message it receives; ``--mode state --topic T`` publishes the samples it is
given as ``sensor_msgs/JointState`` on ``T``. Frames: :mod:`outputs.ros2.protocol`.
Only this process imports rclpy. It keeps the trajectory it last published, so
that a stop is computed here (:mod:`motion.stopping`, numpy only): the stopping
segment, a deceleration along the same path to rest within the joints' limits
(``--pause-decel``, ``--stop-decel``) ending at zero velocity, replaces the running
trajectory on arrival, as a joint_trajectory_controller takes a new one (an empty
trajectory it would reject). It ends at the end of its input or on SIGTERM, and
then, if a trajectory it published is still running (the controlling process was
killed, or ended without a stop), stops it first.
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
LAST_STOP_ACK_S = 1.0  # at the end: the stop acknowledged by the controller
HOLD_AFTER_S = 0.01  # a one-point hold: its time from start [s]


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
    parser.add_argument("--pause-decel", help="rad/s^2 a joint, comma-separated")
    parser.add_argument("--stop-decel", help="rad/s^2 a joint, comma-separated")
    args = parser.parse_args(argv)
    names = args.joints.split(",")
    decel = {kind: None if text is None else [float(v) for v in text.split(",")]
             for kind, text in (("pause", args.pause_decel), ("stop", args.stop_decel))}
    reported = {"q": None, "stamp": 0.0}  # the latest /joint_states (our order), its stamp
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
            # Best effort: matches a reliable publisher (joint_state_broadcaster) and a
            # best-effort one (sensor-data QoS, as simulators and drivers often publish).
            _forward_joint_states(node, names, out, JointState,
                                  QoSProfile(depth=JOINT_STATES_DEPTH,
                                             reliability=ReliabilityPolicy.BEST_EFFORT),
                                  reported)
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

    import numpy as np

    out.send(p.READY, version("ros-rclpy").encode())
    n = len(names)
    published = dropped = 0
    # The trajectory last published: (its start [s, monotonic], times, q, qd, the time on the
    # plan the parent sent of each point (a stopping segment's lie on the plan it slows),
    # its stamp [s, ROS time] or None: started on arrival)
    running = None

    def publish(times, q, qd, plan_times=None, stamp=None, lead=0.0) -> float:
        """Publish a trajectory (stamped ``lead`` ahead, or on arrival) and keep it."""
        nonlocal published, running
        message = _trajectory(times, q, qd, names, JointTrajectory, JointTrajectoryPoint)
        if stamp is not None:
            message.header.stamp = stamp.to_msg()
        publisher.publish(message)
        published += 1
        now = time.monotonic()
        running = (now + lead, times, q, qd, times if plan_times is None else plan_times,
                   None if stamp is None else stamp.nanoseconds * 1e-9)
        return now

    def stop(kind: str) -> None:
        """The stopping segment of the running trajectory, or a hold where the robot is
        reported; answered with ``D`` whatever happens (a stop never goes unanswered)."""
        nonlocal running
        now = time.monotonic()
        answer = None
        if running is not None and now < running[0] + running[1][-1] and len(running[1]) > 2:
            try:
                answer = slow_down(running, decel.get(kind) or decel["stop"], now)
            except Exception:  # a fault computing it: hold where the robot is, below
                answer = None
        if answer is None:
            at, held = now, reported["q"]
            if held is not None:
                at = publish(np.array([HOLD_AFTER_S]), np.array([held]), np.zeros((1, n)))
            running = None  # held: nothing runs that a next stop would slow
            answer = (at, 0.0, math.nan, 0)
        out.send(p.STOPPED, p.doubles(*answer))

    def slow_down(run, limits, now) -> tuple:
        """Publish the stopping segment of ``run``: (published at, duration, where on the
        parent's plan it rests, samples)."""
        from motion.stopping import rest_index, stopping_samples
        from motion.trajectory import JointPath

        nonlocal running
        t0, times, q, qd, plan_times, started_s = run
        plan = _Plan(times, q, qd)
        ros_now = node.get_clock().now()
        ros_s = ros_now.nanoseconds * 1e-9
        # Stamped STOP_LEAD_S ahead (its delivery), when the reports are stamped on this
        # clock: the controller splines from its state at arrival to the first point at its
        # absolute time, which lies on the plan where the robot will be then, whenever it
        # arrives. Otherwise (simulated time) started on arrival, placed by this clock.
        stamped = started_s is not None or _same_clock(reported, ros_now)
        lead = STOP_LEAD_S if stamped else 0.0
        if started_s is not None:  # a stamped one (a plan, a pause's segment): exact
            at_s = ros_s + lead - started_s
        elif stamped:  # started on arrival: placed by the latest report
            at_s = _robot_at(plan, now - t0 + lead, reported, ros_s + lead)
        else:  # another clock (simulated time): placed by this one
            at_s = now - t0
        at_s = min(max(at_s, float(times[1])), float(times[-2]))
        stamp = ros_now + Duration(seconds=lead) if stamped else None
        period = float(times[1] - times[0])
        samples = list(stopping_samples(plan, rest_index(plan, at_s), limits,
                                        after=(at_s - period, at_s)))
        if samples:
            on_plan = np.interp([s.path_time_s for s in samples], times, plan_times)
            at = publish(period * np.arange(1, len(samples) + 1),
                         np.array([s.q for s in samples]), np.array([s.qd for s in samples]),
                         on_plan, stamp, lead)
            return at, period * len(samples), float(on_plan[-1]), len(samples)
        # Slow enough to hold at once (within the limits): where the plan has it then.
        held = JointPath(times, q, qd).at(np.array([at_s]))
        at = publish(np.array([HOLD_AFTER_S]), held, np.zeros((1, n)), stamp=stamp, lead=lead)
        running = None
        return at, 0.0, float(np.interp(at_s, times, plan_times)), 0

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
                elif kind == p.TRAJECTORY:  # stamped: it starts then, known to the stop
                    points, now_ros = _points(payload, n), node.get_clock().now()
                    # ... when the controller's clock is ours (its reports stamped on it):
                    # a simulator's time would read our stamp as far off; then on arrival
                    lead = PLAN_LEAD_S if _same_clock(reported, now_ros) else 0.0
                    at = publish(*points, stamp=now_ros + Duration(seconds=lead) if lead
                                 else None, lead=lead)
                    out.send(p.PUBLISHED, p.doubles(at + lead))
                elif kind == p.STOP:
                    stop(payload.decode())
                elif kind == p.QUERY:
                    sources = node.count_publishers("/joint_states") \
                        if args.mode == "controller" else 0
                    out.send(p.COUNTS, struct.pack("<4q", publisher.get_subscription_count(),
                                                   published, dropped, sources))
    except (_Terminated, OSError):
        pass  # killed, or the controlling process gone (its pipes broken)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # the stop below is not cut short
        if args.mode == "controller" and running is not None and \
                time.monotonic() < running[0] + running[1][-1]:
            try:
                stop("stop")
            except OSError:
                pass  # the parent gone (its answer undelivered): the stop is published
            publisher.wait_for_all_acked(Duration(seconds=LAST_STOP_ACK_S))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _forward_joint_states(node, names, out, JointState, qos, reported) -> None:
    """Every /joint_states message naming all our joints, in our order, to the controller
    (and the latest one's joints in ``reported["q"]``)."""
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
        reported["q"], reported["stamp"] = q, stamp
        out.send(p.JOINTS, p.doubles(stamp, now, *q, *qd))

    node.create_subscription(JointState, "/joint_states", received, qos)


# Where the controller is on a trajectory is looked for this far around where this node's
# clock puts it [s] (the controller started it on arrival, the hand-over's time later).
SEARCH_S = 1.0
# A stop's stamp is this far ahead of its publication: more than its delivery takes [s];
STOP_LEAD_S = 0.02
# a trajectory's, more than a long one's delivery (megabytes of fragments) takes [s]. With
# the start stamped, where the robot is on it at any time is known (a stop starts there).
PLAN_LEAD_S = 0.1


def _same_clock(reported: dict, now) -> bool:
    """Whether the latest /joint_states report is stamped on this node's clock (within
    SEARCH_S of now): the controller then reads this node's stamps as meant."""
    return reported["q"] is not None and \
        0.0 <= now.nanoseconds * 1e-9 - reported["stamp"] < SEARCH_S


def _robot_at(plan, guess_s: float, reported: dict, when_s: float) -> float:
    """Where on the plan's time axis the robot will be at ROS time ``when_s`` [s]: the plan's
    point nearest the latest /joint_states report (near the clock's guess), moved on by the
    time from the report's stamp."""
    import numpy as np

    q = reported["q"]
    times = np.asarray(plan.times, dtype=float)
    if q is None or len(times) < 3 or not 0.0 <= when_s - reported["stamp"] < SEARCH_S:
        return guess_s  # no report, or not stamped on this clock: the clock's guess
    period = float(times[1] - times[0])
    guess = int(np.searchsorted(times, guess_s))
    span = int(SEARCH_S / period)
    low, high = max(guess - span, 0), min(guess + span + 1, len(times))
    q = np.asarray(q, dtype=float)
    k = low + int(np.argmin(np.abs(plan.q[low:high] - q).max(axis=1)))
    velocity = np.asarray(plan.qd[k], dtype=float)
    speed = float(velocity @ velocity)
    # between the samples: along the plan's velocity there (at rest: the sample itself)
    offset = 0.0 if speed < 1e-12 else float((q - plan.q[k]) @ velocity) / speed
    at = float(times[k]) + min(max(offset, -period), period)
    at += when_s - reported["stamp"]
    return min(max(at, float(times[1])), float(times[-2]))


class _Plan:
    """A published trajectory as :mod:`motion.stopping` reads one."""

    def __init__(self, times, q, qd):
        self.times, self.q, self.qd, self.tcp = times, q, qd, None


def _points(payload: bytes, n: int):
    """A ``P`` frame's (times, q, qd) as arrays."""
    import numpy as np

    (m,) = struct.unpack_from("<I", payload)
    values = np.frombuffer(payload, "<f8", offset=4)
    return (values[:m].copy(), values[m:m + m * n].reshape(m, n).copy(),
            values[m + m * n:m + 2 * m * n].reshape(m, n).copy())


def _trajectory(times, q, qd, names, JointTrajectory, JointTrajectoryPoint):
    message = JointTrajectory()
    message.joint_names = names  # header.stamp zero (unless set): started on arrival
    points = []
    for k in range(len(times)):
        point = JointTrajectoryPoint()
        point.positions = [float(v) for v in q[k]]
        point.velocities = [float(v) for v in qd[k]]
        seconds = math.floor(times[k])
        point.time_from_start.sec = int(seconds)
        point.time_from_start.nanosec = min(int(round((times[k] - seconds) * 1e9)), 999_999_999)
        points.append(point)
    message.points = points
    return message


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
