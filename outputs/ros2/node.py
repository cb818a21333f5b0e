"""The ROS 2 node of the ``ros2`` output: a child process run by the ROS 2 venv's Python.

``python -m outputs.ros2.node --mode controller --controller NAME --joints a,b,...``
delivers the plans it is given on ``/NAME/joint_trajectory``
(``trajectory_msgs/JointTrajectory``: their knots, in pieces that end at rest when they
are many, :mod:`outputs.ros2.delivery`), judges from ``/joint_states`` whether the
controller follows, and forwards every ``/joint_states`` message it receives;
``--mode state --topic T`` publishes the samples it is given as ``sensor_msgs/JointState``
on ``T``. Frames: :mod:`outputs.ros2.protocol`. Only this process imports rclpy. It keeps
the plan it delivers, so that a stop is computed here (:mod:`motion.stopping`, numpy only):
the stopping segment, a deceleration along the same path to rest within the joints'
limits (``--pause-decel``, ``--stop-decel``) ending at zero velocity, replaces the running
trajectory on arrival, as a joint_trajectory_controller takes a new one (an empty
trajectory it would reject). It ends at the end of its input or on SIGTERM, and then, if a
trajectory it published is still running (the controlling process was killed, or ended
without a stop), stops it first.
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

import numpy as np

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


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog="outputs.ros2.node")
    parser.add_argument("--mode", choices=("controller", "state"), required=True)
    parser.add_argument("--controller", default="joint_trajectory_controller")
    parser.add_argument("--topic", default="/joint_states")
    parser.add_argument("--joints", required=True)
    parser.add_argument("--pause-decel", help="rad/s^2 a joint, comma-separated")
    parser.add_argument("--stop-decel", help="rad/s^2 a joint, comma-separated")
    parser.add_argument("--max-points", type=int, default=1000,
                        help="points a trajectory message carries (a plan with more knots "
                             "goes in pieces)")
    args = parser.parse_args(argv)
    names = args.joints.split(",")
    decel = {kind: None if text is None else [float(v) for v in text.split(",")]
             for kind, text in (("pause", args.pause_decel), ("stop", args.stop_decel))}
    reported = {"q": None, "stamp": 0.0}  # the latest /joint_states (our order), its stamp
    out = p.FrameWriter(sys.stdout.fileno())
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

    out.send(p.READY, version("ros-rclpy").encode())
    controller = _Controller(node, publisher, names, decel, args.max_points, out, reported,
                             Duration, JointTrajectory, JointTrajectoryPoint) \
        if args.mode == "controller" else None
    if controller is not None:
        reported["listener"] = controller.on_report
    n = len(names)
    published = dropped = 0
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
                    controller.plan(*_points(payload, n))
                elif kind == p.STOP:
                    controller.stop(payload.decode())
                elif kind == p.QUERY:
                    sources = node.count_publishers("/joint_states") \
                        if args.mode == "controller" else 0
                    count = published if controller is None else controller.published
                    out.send(p.COUNTS, struct.pack("<4q", publisher.get_subscription_count(),
                                                   count, dropped, sources))
    except (_Terminated, OSError):
        pass  # killed, or the controlling process gone (its pipes broken)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # the stop below is not cut short
        if controller is not None and controller.finish():
            controller.send_last_again()
            publisher.wait_for_all_acked(Duration(seconds=LAST_STOP_ACK_S))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


class _Controller:
    """Controller mode: each plan delivered in pieces (:mod:`outputs.ros2.delivery`), its
    following judged from /joint_states, and a stop computed here from the trajectory the
    controller runs. Called from the main thread (frames), the executor's (reports) and a
    sender thread of its own (the later pieces); one lock guards it all."""

    def __init__(self, node, publisher, names, decel, max_points, out, reported, Duration,
                 JointTrajectory, JointTrajectoryPoint):
        self._node, self._publisher, self._names, self._decel = node, publisher, names, decel
        self._max_points, self._out, self._reported = max_points, out, reported
        self._Duration, self._JointTrajectory = Duration, JointTrajectory
        self._JointTrajectoryPoint = JointTrajectoryPoint
        self._cond = threading.Condition(threading.RLock())
        self.published = 0
        self._last = None  # the last JointTrajectory published
        # What the controller runs as far as this node knows: (its start [s, monotonic],
        # times from it (uniform), q, qd, the time on the plan the parent sent of each point
        # (a stopping segment's lie on the plan it slows), its stamp [s, ROS time] or None:
        # started on arrival)
        self._running = None
        self._delivery: _Delivery | None = None
        self._generation = 0  # a new plan or a stop ends the sending of the last one's pieces

    # ------------------------------------------------------------ frames
    def plan(self, times, q, qd, knots) -> None:
        """A ``P`` frame: deliver the plan (its knots; every sample when it has none)."""
        from outputs.ros2 import delivery

        now_ros = self._node.get_clock().now()
        # Stamped ahead when the controller's clock is ours (its reports stamped on it): a
        # simulator's time would read our stamp as far off; then started on arrival, whole.
        stamped = _same_clock(self._reported, now_ros)
        knots = np.arange(len(times)) if len(knots) == 0 else knots
        with self._cond:
            self._generation += 1
            self._delivery = None
            if not stamped or len(times) < 3:
                at = self._publish(times[knots], q[knots], qd[knots], None)
                self._running = (at, times, q, qd, times, None)
                self._out.send(p.PUBLISHED, p.doubles(at, math.nan))
                return
            pieces = delivery.split(times, q, qd, knots, self._decel["stop"], self._max_points)
            stamp = now_ros + self._Duration(seconds=PLAN_LEAD_S)
            first = pieces[0]
            at = self._publish(first.times, first.q, first.qd, stamp) + PLAN_LEAD_S
            stamp_s = stamp.nanoseconds * 1e-9
            self._running = (at, times, q, qd, times, stamp_s)
            self._delivery = _Delivery(pieces, stamp, stamp_s, at,
                                       delivery.FollowCheck(times, q, qd), self._generation)
            self._out.send(p.PUBLISHED, p.doubles(at, stamp_s))
            if len(pieces) > 1:
                threading.Thread(target=self._send_pieces, args=(self._generation,),
                                 daemon=True, name="ros2-pieces").start()

    def stop(self, kind: str) -> None:
        """A ``T`` frame: the stopping segment of the running trajectory, or a hold where the
        robot is reported; answered with ``D`` whatever happens (never unanswered)."""
        with self._cond:
            self._generation += 1
            self._delivery = None
            self._out.send(p.STOPPED, p.doubles(*self._stop(kind)))

    def finish(self) -> bool:
        """At the end: stop a trajectory that still runs (the controlling process gone, or
        ended without a stop). True if a stop was published."""
        with self._cond:
            running = self._running
            if running is None or time.monotonic() >= running[0] + running[1][-1]:
                return False
            try:
                self.stop("stop")
            except OSError:
                pass  # the parent gone (its answer undelivered): the stop is published
            return True

    # ----------------------------------------------------------- reports
    def on_report(self, stamp_s: float, q) -> None:
        """Every /joint_states report (the executor's thread): does the robot follow?"""
        from outputs.ros2.delivery import (
            COPIES,
            FOLLOW_TOLERANCE_RAD,
            START_CONFIRM_S,
            Verdict,
        )

        with self._cond:
            d = self._delivery
            if d is None or d.failed:
                return
            t = stamp_s - d.stamp_s
            verdict, gap = d.check.verdict(t, q)
            if verdict is Verdict.FOLLOWING:
                d.confirmed = d.confirmed or not d.check.still(q)
                if t >= d.check.end_s + START_CONFIRM_S:  # at its end, settled: delivered
                    self._delivery = None
            elif verdict is Verdict.NOT_STARTED and not d.confirmed and not d.restamped:
                self._restamp(d)
            elif verdict is Verdict.NOT_STARTED and not d.confirmed:
                self._hold(q)
                self._fail(d, (
                    f"the controller did not start the trajectory: /joint_states shows the "
                    f"robot at its start {t:.2f} s after its stamp, sent twice (the second "
                    "time with a new stamp). Is the controller active?"))
            elif verdict is not Verdict.WAITING:
                k = d.in_tail(t, q)
                if k is not None:
                    self._running = d.tail_as_running(k)
                    reason = (f"the controller did not receive piece {k + 2} of "
                              f"{len(d.pieces)} of the trajectory (sent {COPIES} times): it "
                              f"stopped along the path at the end of piece {k + 1}")
                    self._fail(d, reason)
                else:
                    self._stop("stop", robot_q=q)
                    self._fail(d, (
                        f"the controller does not follow the trajectory: /joint_states shows "
                        f"the robot {math.degrees(gap):.3f} deg from where the plan has it "
                        f"{t:.2f} s after its stamp (at most "
                        f"{math.degrees(FOLLOW_TOLERANCE_RAD):.3f} deg); stopped along the "
                        "path from where it is"))

    # --------------------------------------------------------- internals
    def _send_pieces(self, generation: int) -> None:
        """The sender thread: each later piece at its times, until a new plan or a stop."""
        from outputs.ros2.delivery import sending_times

        with self._cond:
            d = self._delivery
            if d is None or d.generation != generation:
                return
            for when, k in sending_times(d.pieces):
                while True:
                    if self._generation != generation:
                        return
                    wait = d.start + when - time.monotonic()  # (a restamp moves it)
                    if wait <= 0:
                        break
                    self._cond.wait(wait)
                piece = d.pieces[k]
                self._publish(piece.times, piece.q, piece.qd, d.stamp)

    def _restamp(self, d) -> None:
        """The first piece again, stamped anew: nothing moved when the plan had."""
        stamp = self._node.get_clock().now() + self._Duration(seconds=PLAN_LEAD_S)
        first = d.pieces[0]
        d.start = self._publish(first.times, first.q, first.qd, stamp) + PLAN_LEAD_S
        d.stamp, d.stamp_s, d.restamped = stamp, stamp.nanoseconds * 1e-9, True
        run = self._running
        self._running = (d.start, run[1], run[2], run[3], run[4], d.stamp_s)
        self._out.send(p.RESTAMPED, p.doubles(d.start, d.stamp_s))
        self._cond.notify_all()

    def _fail(self, d, reason: str) -> None:
        """The delivery failed: no more pieces; the parent told (its stream fails)."""
        d.failed = True
        self._generation += 1
        self._out.send(p.FAULT, reason.encode())

    def _hold(self, q) -> None:
        """A one-point trajectory at ``q`` (the robot at rest there): nothing else runs."""
        n = len(self._names)
        self._publish(np.array([HOLD_AFTER_S]), np.asarray(q, dtype=float)[None, :],
                      np.zeros((1, n)), None)
        self._running = None

    def _stop(self, kind: str, robot_q=None) -> tuple:
        """Publish the stop: (when its deceleration starts [s, monotonic], its duration [s],
        where on the parent's plan it rests (NaN: a hold), samples). ``robot_q``: place it
        where the robot is reported rather than where the running trajectory has it (the
        robot is not following it)."""
        now = time.monotonic()
        running = self._running
        if running is not None and now < running[0] + running[1][-1] and len(running[1]) > 2:
            try:
                return self._slow_down(running, self._decel.get(kind) or self._decel["stop"],
                                       now, robot_q)
            except Exception:  # a fault computing it: hold where the robot is, below
                pass
        at, held = now, self._reported["q"] if robot_q is None else robot_q
        if held is not None:
            n = len(self._names)
            at = self._publish(np.array([HOLD_AFTER_S]), np.array([held]), np.zeros((1, n)),
                               None)
        self._running = None  # held: nothing runs that a next stop would slow
        return at, 0.0, math.nan, 0

    def _slow_down(self, run, limits, now, robot_q) -> tuple:
        """Publish the stopping segment of ``run``."""
        from motion.stopping import rest_index, sample_times, stopping_samples
        from motion.trajectory import JointPath, SampledPlan

        t0, times, q, qd, plan_times, started_s = run
        plan = SampledPlan(times, q, qd)
        ros_now = self._node.get_clock().now()
        ros_s = ros_now.nanoseconds * 1e-9
        # The stop's first point is the running trajectory's own (position and velocity)
        # where the deceleration starts, at path time at_s; the controller splines from its
        # state at arrival to that point, which lies on what it runs, so an early arrival
        # changes nothing; the deceleration starts from there. Stamped STOP_LEAD_S ahead (its
        # delivery), when the reports are stamped on this clock; otherwise (simulated time)
        # started on arrival, its first point one period on, placed by this clock.
        period = float(times[1] - times[0])
        stamped = started_s is not None or _same_clock(self._reported, ros_now)
        lead = STOP_LEAD_S if stamped else period
        if robot_q is not None:  # where the robot is, not where the plan has it
            at_s = _robot_at(plan, now - t0, {"q": robot_q, "stamp": ros_s}, ros_s + lead)
        elif started_s is not None:  # a stamped one (a plan, a pause's segment): exact
            at_s = ros_s + lead - started_s
        elif stamped:  # started on arrival: placed by the latest report
            at_s = _robot_at(plan, now - t0 + lead, self._reported, ros_s + lead)
        else:  # another clock (simulated time): placed by this one
            at_s = now - t0 + lead
        placed = min(max(at_s, float(times[1])), float(times[-2]))
        # Its time zero one period before its first point, which is due when the robot is at
        # path time ``placed``: later than planned when that was too early (a stop right
        # after another's start: the stopping samples start from the running one's second).
        delay = lead - period + max(placed - at_s, 0.0)
        at_s = placed
        stamp = ros_now + self._Duration(seconds=delay) if stamped else None
        path = JointPath(times, q, qd)
        samples = list(stopping_samples(plan, rest_index(plan, at_s), limits,
                                        after=(at_s - period, at_s), splined=True))
        if samples:
            on_plan = np.interp([at_s] + [s.path_time_s for s in samples], times, plan_times)
            stop_times = period + np.concatenate([[0.0], sample_times(samples, period)])
            stop_q = np.array([path.at(np.array([at_s]))[0]] + [s.q for s in samples])
            stop_qd = np.array([path.velocity(np.array([at_s]))[0]] + [s.qd for s in samples])
            start = self._publish(stop_times, stop_q, stop_qd, stamp) + (
                delay if stamped else 0.0)  # its time zero
            self._running = (start, stop_times, stop_q, stop_qd, on_plan,
                             None if stamp is None else stamp.nanoseconds * 1e-9)
            return (start + period, float(stop_times[-1]) - period, float(on_plan[-1]),
                    len(samples))
        # Slow enough to hold at once (within the limits): where the plan has it then.
        held = path.at(np.array([at_s]))
        start = self._publish(np.array([HOLD_AFTER_S]), held,
                              np.zeros((1, len(self._names))), stamp)
        self._running = None
        return (start + (delay + period if stamped else period), 0.0,
                float(np.interp(at_s, times, plan_times)), 0)

    def _publish(self, times, q, qd, stamp) -> float:
        """Publish one JointTrajectory (stamped, or started on arrival): when [s, monotonic]."""
        message = _trajectory(times, q, qd, self._names, self._JointTrajectory,
                              self._JointTrajectoryPoint)
        if stamp is not None:
            message.header.stamp = stamp.to_msg()
        self._publisher.publish(message)
        self.published += 1
        self._last = message
        return time.monotonic()

    def send_last_again(self) -> None:
        """The last message (the stop at the end) again, as a plan's pieces are sent: a
        best-effort subscriber may lose one. A copy that arrives during the stop replaces
        it with itself; one after its end is rejected by the controller, harmlessly."""
        from outputs.ros2.delivery import COPIES, COPY_INTERVAL_S

        for _ in range(COPIES - 1):
            time.sleep(COPY_INTERVAL_S)
            with self._cond:
                self._publisher.publish(self._last)


class _Delivery:
    """A plan being delivered: its pieces, stamp and what its following has shown."""

    def __init__(self, pieces, stamp, stamp_s: float, start: float, check, generation: int):
        self.pieces, self.stamp, self.stamp_s, self.start = pieces, stamp, stamp_s, start
        self.check, self.generation = check, generation
        self.confirmed = False  # the robot seen moving with the plan
        self.restamped = False
        self.failed = False

    def in_tail(self, t_s: float, q) -> int | None:
        """The piece whose tail the robot follows at ``t_s`` after the stamp, if any (the next
        piece lost)."""
        from motion.trajectory import JointPath
        from outputs.ros2.delivery import FOLLOW_TOLERANCE_RAD

        for k, piece in enumerate(self.pieces[:-1]):
            if piece.tail_s <= t_s <= piece.end_s + SEARCH_S:
                on_tail = JointPath(piece.times, piece.q, piece.qd).at(np.array([t_s]))[0]
                if np.abs(np.asarray(q) - on_tail).max() <= FOLLOW_TOLERANCE_RAD:
                    return k
        return None

    def tail_as_running(self, k: int) -> tuple:
        """Piece ``k``'s tail (from its last knot) as the running trajectory: a stop slows it."""
        piece = self.pieces[k]
        first = int(np.searchsorted(piece.times, piece.tail_s))
        times = piece.times[first:] - piece.tail_s
        return (self.start + piece.tail_s, times, piece.q[first:], piece.qd[first:],
                piece.times[first:], self.stamp_s + piece.tail_s)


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
        listener = reported.get("listener")
        if listener is not None:
            try:
                listener(stamp, q)
            except Exception as exc:  # the executor's thread lives on; unwatched, it stops
                out.send(p.FAULT, f"the ROS 2 node could not judge the following "
                                  f"({exc.__class__.__name__}: {exc})".encode())

    node.create_subscription(JointState, "/joint_states", received, qos)


# Where the controller is on a trajectory is looked for this far around where this node's
# clock puts it [s] (the controller started it on arrival, the hand-over's time later).
SEARCH_S = 1.0
# A stop's stamp is this far ahead of its publication: more than its delivery takes [s]
# (a stop that arrives after its stamp meets a controller already on its segments: a step
# in velocity; 20 ms was exceeded on a loaded machine);
STOP_LEAD_S = 0.05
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


def _points(payload: bytes, n: int):
    """A ``P`` frame's (times, q, qd, knots) as arrays."""
    m, k = struct.unpack_from("<II", payload)
    values = np.frombuffer(payload, "<f8", count=m * (1 + 2 * n), offset=8)
    knots = np.frombuffer(payload, "<u4", count=k, offset=8 + 8 * m * (1 + 2 * n))
    return (values[:m].copy(), values[m:m + m * n].reshape(m, n).copy(),
            values[m + m * n:m + 2 * m * n].reshape(m, n).copy(), knots.astype(np.int64))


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
