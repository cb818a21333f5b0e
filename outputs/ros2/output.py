"""The ``ros2`` output: a ros2_control joint trajectory controller, or JointState samples.

rclpy runs only in a child process of the ROS 2 venv's Python
(:mod:`outputs.ros2.node`, :mod:`outputs.ros2.environment`), fed over a pipe
(:mod:`outputs.ros2.protocol`), as the ROS 1 node is. Joint names come from
the robot's URDF (which must name the model's joints).

**Controller mode** (default). The planned trajectory goes to
``/<controller>/joint_trajectory`` as ``trajectory_msgs/JointTrajectory`` as soon as the
stream starts: its knots only (:mod:`motion.hermite_knots`: the samples the controller's
cubic interpolation turns back into the plan within 0.01 mm at the TCP), stamped by the
node 100 ms ahead, in pieces that end at rest when they are many
(:mod:`outputs.ros2.delivery`; the node confirms that the robot follows, sends the plan
again with a new stamp if nothing moved, and says when delivery failed). The stream is
then paced at the trajectory's rate as for every output (the safety gate sees every
sample, a stop ends it within one period) while progress is followed from
``/joint_states``:

* the robot's position is measured, not declared: open waits for a publisher
  of ``/joint_states`` to be discovered (:data:`DISCOVERY_TIMEOUT_S`), for its
  first message naming our joints (:data:`JOINT_STATES_TIMEOUT_S` plus what
  discovery left of its time: the publisher matches us in its own time), and for
  the controller's subscription; any of them missing is an OutputError; a trajectory whose first
  point is more than :data:`START_TOLERANCE_RAD` from the reported joints is
  refused, and one that starts there is held from its first point;
* the tracking error is the largest ``|reported - commanded|`` over the
  reports received during the stream, the command interpolated at each
  report's stamp, timed from the trajectory's stamp;
* a pause or a stop is the node's: it keeps the trajectory it published and
  publishes its stopping segment (:mod:`motion.stopping`: the same path slowed
  to rest within the joints' deceleration limits, ending at zero velocity),
  which the controller takes as a new trajectory replacing the running one
  (a real joint_trajectory_controller rejects the empty trajectory). The output
  then waits for ``/joint_states`` to show the robot at rest, at the latest
  :data:`REST_CONFIRM_S` after the segment's planned end, else the stream fails;
  the held position is the one reported. Every stream that handed a trajectory
  over and does not complete (stopped, even during the hand-over; failed; an
  error in a callback) stops it so, and the node does when its input ends or it
  gets SIGTERM while a trajectory it published still runs (the controlling
  process killed);
* no report for :data:`LOST_AFTER_S` while streaming (the controller or its
  process gone) fails the stream, a stop is published after it (should only the
  reports have been lost), and the next command starts a new node that waits for
  ``/joint_states`` again.

Collisions are checked on the whole trajectory before anything is sent (a
jog's ``check_ahead`` does not apply: the controller receives it all at once).

**State mode** publishes each paced sample as ``sensor_msgs/JointState`` on
``topic`` (default ``/joint_states``), as the ROS 1 output does; the start must
be declared (``open(start_q=...)``); late samples are dropped by the node,
not published late, and a stop drops what is queued.
"""

from __future__ import annotations

import dataclasses
import enum
import os
import re
import struct
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from errors import InputError, OutputError
from motion.hermite_knots import lever_arms, select_knots
from motion.stopping import StopKind, StopReport, deceleration, rest_index, tcp_distance
from outputs.base import Output, OutputState, StreamStatus
from outputs.node_process import end_node
from outputs.pybullet.checks import PYBULLET_CHECKS
from outputs.ros1.output import urdf_joint_names
from outputs.ros2 import delivery
from outputs.ros2 import protocol as p
from outputs.ros2.environment import PROJECT_DIR, node_environment, ros2_missing, ros2_python
from outputs.safety_gate import SPEED_MARGIN
from outputs.scene import Scene, default_scene

DEFAULT_CONTROLLER = "joint_trajectory_controller"
DEFAULT_TOPIC = "/joint_states"
NODE_START_TIMEOUT_S = 20.0  # the venv's re-executing hook, rclpy's import, on a loaded machine
NODE_STOP_TIMEOUT_S = 1.0
# DDS discovery: a node learns of an existing participant when that one next announces itself
# (Fast DDS: every 3 s by default, measured here 0-2.8 s; the project's own nodes every 0.5 s,
# config/ros2/fastdds_loopback.xml): a publisher of /joint_states must be
# discovered within DISCOVERY_TIMEOUT_S, then send a message within JOINT_STATES_TIMEOUT_S (the
# publisher matches our subscription at its own next announcement: the same tail again).
DISCOVERY_TIMEOUT_S = 3.5
JOINT_STATES_TIMEOUT_S = 3.5
SUBSCRIBER_WAIT_S = 2.0  # the controller's subscription to be matched (DDS discovery)
STATE_SUBSCRIBER_WAIT_S = 1.0  # state mode: a subscriber already there, matched before sending
LOST_AFTER_S = 0.5  # streaming with no /joint_states for this long: the controller is gone
START_TOLERANCE_RAD = 1e-3  # a trajectory starts where /joint_states says the robot is
QUERY_TIMEOUT_S = 2.0
# The node builds a trajectory's message in Python (~25 us a point measured): its answer is
# waited for QUERY_TIMEOUT_S plus this much per point (4x the measured cost).
PUBLISH_S_PER_POINT = 1e-4
STOP_WRITE_TIMEOUT_S = 1.0
# After a stop: the reports show the robot at rest (two in a row this close) at the latest
# this long after the stopping segment's planned end [s].
REST_CONFIRM_S = 0.5
REST_TOLERANCE_RAD = 1e-4
# After a completed stream the reports must reach the last point (a controller that silently
# dropped the trajectory, e.g. for a tolerance or a joint name of its own, has not moved),
# within the tolerance the next trajectory's start is held to: one tolerance, so a motion
# counts as ended exactly where the next one may start.
ARRIVAL_TOLERANCE_RAD = START_TOLERANCE_RAD
ARRIVAL_TIMEOUT_S = 1.0  # the reports to reach the last point after the end
LATE_PERIODS = 2.0  # state mode: a sample this many periods past its send time is dropped
MIN_LATE_S = 0.05
DEFAULT_PERIOD_S = 0.01


_UPGRADED = object()  # _at_rest: a STOP asked while a pause's segment runs out


class Ros2Mode(enum.Enum):
    CONTROLLER = "controller"  # JointTrajectory to a joint_trajectory_controller
    STATE = "state"  # JointState samples (RViz 2 with robot_state_publisher)


# ROS 2 topic and node names: ASCII tokens not starting with a digit, separated by single '/',
# an optional leading '/', no trailing one.
_NAME = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*")


def valid_name(text: str, what: str) -> str:
    if len(text) > 200 or _NAME.fullmatch(text) is None:
        raise InputError(f"{what} {text!r} is not a valid ROS 2 name (ASCII tokens of letters, "
                         "digits and _, each not starting with a digit, separated by single /, "
                         "none at the end), e.g. joint_trajectory_controller")
    return text


class Ros2Output(Output):
    name = "ros2"
    uses_urdf = True

    def __init__(self, model, mode: str = Ros2Mode.CONTROLLER.value,
                 controller: str = DEFAULT_CONTROLLER, topic: str = DEFAULT_TOPIC,
                 urdf: str | Path | None = None, scene: Scene | str | Path | None = None,
                 speed_margin: float = SPEED_MARGIN, max_points: int = delivery.MAX_POINTS):
        try:
            self.mode = Ros2Mode(mode)
        except ValueError:
            raise InputError(f"ROS 2 mode {mode!r}; allowed: "
                             f"{', '.join(m.value for m in Ros2Mode)}") from None
        self.controller = valid_name(controller, "controller name").strip("/")
        topic = valid_name(topic, "topic")
        self.topic = topic if topic.startswith("/") else "/" + topic
        super().__init__(model, speed_margin, scene=default_scene(model) if scene is None
                         else scene, urdf=urdf, checks=PYBULLET_CHECKS)
        names = urdf_joint_names(self.urdf_path)
        if sorted(names) != sorted(model.joint_names):
            raise InputError(f"URDF file {self.urdf_path} names the joints {', '.join(names)}; "
                             f"{model.name} has {', '.join(model.joint_names)}")
        self.joint_names = tuple(model.joint_names)
        self.max_points = int(max_points)  # a trajectory message's points (tests lower it)
        self._lever_arms = lever_arms(model.spec)
        self._node: subprocess.Popen | None = None
        self._reader: threading.Thread | None = None
        self._write_lock = threading.Lock()  # one frame at a time; never taken reentrantly
        self._writer: int | None = None  # the thread writing a frame, if any
        self._cond = threading.Condition()  # guards the reports and answers below
        self._lost_reason: str | None = None
        self._latest: tuple[float, float, np.ndarray, np.ndarray] | None = None
        self._report_count = 0
        self._answers: dict[bytes, list[bytes]] = {}
        self._listeners: list[Callable[[float, float, np.ndarray, np.ndarray], None]] = []
        self._pending = None  # controller mode: the trajectory to publish at its first sample
        self._pending_knots = None  # ... and its knots
        # The plan the controller runs: (its stamp [s, monotonic], times, q, the stamp [s, ROS
        # time] or NaN when it started on arrival)
        self._active: tuple[float, np.ndarray, np.ndarray, float] | None = None
        self._active_until = 0.0
        self._plan_ends_at = 0.0  # when the plan handed over last ends [s, monotonic]
        # A stop racing the trajectory's publication: stop() marks it, and whichever of the
        # two holds _send_lock after the other sends the stop, exactly once (a pause's once,
        # and a stop after it once more: the quicker deceleration).
        self._send_lock = threading.Lock()
        self._halt_requested = False
        # Controller mode, this stream: a trajectory was (or is being) handed to the node, and
        # the kind of stop that went out after it. Unless the stream completes, one must.
        self._handed_over = False
        self._stop_sent: StopKind | None = None
        self._stream_error: float | None = None
        self._dropped_reported = 0

    @property
    def node_pid(self) -> int | None:
        return None if self._node is None else self._node.pid

    @property
    def trajectory_topic(self) -> str:
        return f"/{self.controller}/joint_trajectory"

    # ------------------------------------------------------ reported joints
    def add_joint_state_listener(
            self, listener: Callable[[float, float, np.ndarray, np.ndarray], None]) -> None:
        """Call ``listener(stamp_s, received_s, q, qd)`` for every ``/joint_states`` report
        (controller mode): header stamp [s, ROS time], arrival [s, time.monotonic], joints
        [rad] and velocities [rad/s] (NaN when not reported) in the model's order. Called
        from the output's reader thread: it must return quickly and never raise."""
        with self._cond:
            self._listeners.append(listener)

    def remove_joint_state_listener(self, listener) -> None:
        with self._cond:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def reported(self) -> tuple[float, float, np.ndarray, np.ndarray] | None:
        """The latest ``/joint_states`` report (stamp [s], arrival [s], q, qd), or None."""
        with self._cond:
            return self._latest

    def counts(self) -> dict[str, int]:
        """The node's counts: matched subscribers, messages published, samples dropped late."""
        self._ensure_open()
        matched, published, dropped, _ = struct.unpack("<4q", self._query())
        return {"matched": matched, "published": published, "dropped": dropped}

    def wait_for_subscribers(self, count: int = 1, timeout_s: float = 10.0) -> bool:
        """Wait until the node's publisher is matched with ``count`` subscriptions."""
        self._ensure_open()
        return self._wait_matched(count, timeout_s)

    # ---------------------------------------------------------------- hooks
    def _open(self) -> None:
        missing = ros2_missing()
        if missing is not None:
            raise OutputError(missing)
        self._start_node()
        try:
            if self.mode is Ros2Mode.CONTROLLER:
                started = time.monotonic()
                self._wait_source(DISCOVERY_TIMEOUT_S)
                # The publisher must also match our subscription (it learns of us in its own
                # time): the discovery time left over is given to the first message too.
                left = DISCOVERY_TIMEOUT_S - (time.monotonic() - started)
                self._wait_report(JOINT_STATES_TIMEOUT_S + max(left, 0.0), since=0)
                if not self._wait_matched(1, SUBSCRIBER_WAIT_S):
                    raise OutputError(f"/joint_states is published, but nothing subscribes to "
                                      f"{self.trajectory_topic} within {SUBSCRIBER_WAIT_S:g} s "
                                      f"(is the controller named {self.controller}? "
                                      "--ros2-controller NAME)")
            else:
                self._wait_matched(1, STATE_SUBSCRIBER_WAIT_S)  # none yet is not an error
        except OutputError:
            self._kill_node()
            raise

    def _start_position(self, start_q):
        if self.mode is Ros2Mode.STATE:
            return start_q  # nothing tells this mode where the robot is: the caller must say
        measured = self.reported()[2]
        if start_q is not None and np.abs(np.asarray(start_q) - measured).max() \
                > START_TOLERANCE_RAD:
            raise OutputError(f"/joint_states reports the robot at "
                              f"{np.degrees(measured).round(3).tolist()} deg, not at the declared "
                              f"start {np.degrees(start_q).round(3).tolist()} deg")
        return measured

    def _close(self) -> None:
        self._kill_node(graceful=True)  # the node ends at the end of its input

    def _measured(self) -> np.ndarray | None:
        reported = self.reported() if self.mode is Ros2Mode.CONTROLLER else None
        return None if reported is None else reported[2].copy()

    def _lost(self) -> str | None:
        if self._lost_reason is None and self._active is not None:
            with self._cond:
                last = self._latest[1] if self._latest is not None else self._active[0]
            silent = time.monotonic() - max(last, self._active[0])
            if silent > LOST_AFTER_S:
                self._lost_reason = (f"no /joint_states for {silent:.2f} s while the "
                                     f"trajectory ran (the controller is gone?); only a stop "
                                     "was sent after it (should the controller still be "
                                     "there)")
        return self._lost_reason

    def _deliver_sample(self, time_s, q, qd, first) -> None:
        if self._lost_reason is not None:
            raise OutputError(self._lost_reason)
        if self.mode is Ros2Mode.STATE:
            last = self.gate.last_time
            period = DEFAULT_PERIOD_S if last is None else min(time_s - last, 1.0)
            deadline = time.monotonic() + max(LATE_PERIODS * period, MIN_LATE_S)
            velocities = [np.nan] * len(q) if qd is None else qd
            self._write(p.frame(p.SAMPLE, p.doubles(deadline, *q, *velocities)))
            return
        if self._pending is not None:
            self._publish_trajectory(self._pending)
            self._pending = None
        elif self._active is None:  # a single send(): a one-point trajectory, one period ahead
            self._publish_points(np.array([DEFAULT_PERIOD_S]), q[None, :], np.zeros((1, len(q))))
        self._tracking_error = self._stream_error

    def _stops_along_path(self) -> bool:
        """State mode is fed sample by sample and decelerates in the stream; the controller
        holds the whole trajectory, so its stop is the controller's (``_halt``)."""
        return self.mode is Ros2Mode.STATE

    def _halt(self) -> None:
        if self.mode is Ros2Mode.STATE:
            self._write_nowait(p.frame(p.HALT))
            return
        self._halt_requested = True
        if not self._send_lock.acquire(blocking=False):
            return  # the trajectory is being sent: its sender sends the stop after it
        try:
            kind = self._stop_kind or StopKind.STOP
            if self._stop_needed(kind) and time.monotonic() < self._active_until:
                # The node stops it along its path. If the pipe is busy (a signal handler on
                # the streaming thread, in the middle of a frame), the stream sends it.
                if self._write_nowait(p.frame(p.STOP, kind.value.encode())):
                    self._stop_sent = kind
        finally:
            self._send_lock.release()

    def _stop_needed(self, kind: StopKind) -> bool:
        """No stop sent yet, or a pause's whose deceleration a stop makes quicker."""
        return self._stop_sent is None or (kind is StopKind.STOP
                                           and self._stop_sent is StopKind.PAUSE)

    def _stream_note(self) -> str | None:
        if self.mode is not Ros2Mode.STATE or self._lost_reason is not None:
            return None
        try:
            _, _, dropped, _ = struct.unpack("<4q", self._query(0.1))
        except OutputError:
            return None
        new, self._dropped_reported = dropped - self._dropped_reported, dropped
        if not new:
            return None
        return (f"The ROS 2 node dropped {new} samples that were more than {LATE_PERIODS:g} "
                "periods late (it was blocked) instead of publishing them late.")

    # -------------------------------------------------------------- stream
    def _stream(self, trajectory, on_sample, clock, sleep, token, check_ahead):
        """The base's stream; in controller mode the trajectory must start where
        ``/joint_states`` reports the robot, and all of it is collision-checked first."""
        if self.mode is Ros2Mode.STATE:
            return super()._stream(trajectory, on_sample, clock, sleep, token, check_ahead)
        mine = published = False
        with self._lock:
            if self._state is not OutputState.STREAMING:
                try:
                    self._ensure_open()
                except OutputError:
                    pass  # the base reports it as FAILED
                else:
                    refusal = self._seat_at_reported(trajectory)
                    if refusal is not None:
                        return self._hold_result(StreamStatus.REJECTED,
                                                 f"Refused: {refusal}. Nothing was sent.", 0,
                                                 None)
                    self._pending = trajectory
                    # the samples its messages carry, chosen before the hand-over starts
                    self._pending_knots = select_knots(
                        np.asarray(trajectory.times, dtype=float), trajectory.q, trajectory.qd,
                        self._lever_arms)
                    self._stream_error = None
                    self._halt_requested = False  # a stop from here on is this stream's
                    self._handed_over, self._stop_sent = False, None
                    mine = True
        result = None
        try:
            result = super()._stream(trajectory, on_sample, clock, sleep, token, False)
        finally:
            if mine:  # a refused second call leaves the running stream's state alone
                published = self._handed_over
                active = self._active
                if published and (result is None or result.status
                                  is not StreamStatus.COMPLETED):
                    self._stop_controller(self._stop_kind or StopKind.STOP)
                self._pending = None
                self._active = None
                self._handed_over = False
                with self._send_lock:
                    self._active_until = 0.0
        if mine and result.status is StreamStatus.STOPPED and published:
            result = self._held_after_stop(result, trajectory, active)
        elif mine and result.status is StreamStatus.COMPLETED and published:
            result = self._arrived(trajectory, result)
        return result

    def _arrived(self, trajectory, result):
        """COMPLETED only once the controller's own run of it ended (its stamp plus its
        duration; the pacing started before) and a report received since then shows the last
        point (bounded wait). The node then knows it ended too: closing
        the output right after a completed motion does not stop it short."""
        goal = np.asarray(trajectory.q[-1], dtype=float)
        while True:  # (a plan sent again with a new stamp ends later: ends_at read anew)
            ends_at = self._plan_ends_at
            now = time.monotonic()
            if ends_at <= now or self._lost_reason is not None:
                break
            with self._cond:
                self._cond.wait(min(ends_at - now, 0.05))
        deadline = time.monotonic() + ARRIVAL_TIMEOUT_S
        while True:
            reported = self.reported()
            gap = np.inf if reported is None else float(np.abs(reported[2] - goal).max())
            if self._lost_reason is not None:  # the node judged the delivery failed
                return self._failed_at(result, reported,
                                       f"{self._lost_reason} (the node held or stopped it).")
            if gap <= ARRIVAL_TOLERANCE_RAD and reported[1] >= self._plan_ends_at:
                return result
            if time.monotonic() >= deadline:
                break
            try:
                self._wait_report(min(0.05, max(deadline - time.monotonic(), 0.0)),
                                  since=self._report_count)
            except OutputError:
                pass
        at = "nothing" if reported is None else \
            f"{np.degrees(reported[2]).round(3).tolist()} deg"
        message = (f"the controller did not reach the trajectory's last point "
                   f"{np.degrees(goal).round(3).tolist()} deg: /joint_states reports {at} "
                   f"{ARRIVAL_TIMEOUT_S:g} s after the end ({np.degrees(gap):.3f} deg apart; at "
                   f"most {np.degrees(ARRIVAL_TOLERANCE_RAD):.3f} deg). Did it drop the "
                   "trajectory (its tolerances, its joint names)? A stop was sent.")
        self._stop_sent = None
        self._stop_controller(StopKind.STOP)
        return self._failed_at(result, reported, message)

    def _failed_at(self, result, reported, message: str):
        """The stream FAILED, the robot where /joint_states last reported it."""
        with self._lock:
            self._set(OutputState.FAULT, message)
        return dataclasses.replace(result, status=StreamStatus.FAILED, message=message,
                                   last_q=None if reported is None else reported[2].copy())

    def _stop_controller(self, kind: StopKind) -> None:
        """The stop, once, after a published trajectory that did not complete (stopped,
        failed, lost, an error): the node decelerates it along its path to rest; harmless if
        the controller is gone."""
        if not self._stop_needed(kind):
            return
        node = self._node
        if node is None or node.poll() is not None:
            return
        if not self._write_lock.acquire(timeout=STOP_WRITE_TIMEOUT_S):
            return
        try:
            self._writer = threading.get_ident()
            p.write_all(node.stdin.fileno(), p.frame(p.STOP, kind.value.encode()))
            self._stop_sent = kind
        except (OSError, ValueError):
            pass
        finally:
            self._writer = None
            self._write_lock.release()

    # ----------------------------------------------------------- internals
    def _seat_at_reported(self, trajectory) -> str | None:
        """Refuse a trajectory that does not start where the robot is reported; else hold
        the gate at its first point (within START_TOLERANCE_RAD of the report)."""
        reported = self.reported()
        if reported is None:
            return "no /joint_states report yet"
        age = time.monotonic() - reported[1]
        if age > LOST_AFTER_S:  # where the robot was, not where it is: the controller gone?
            return (f"the last /joint_states report is {age:.2f} s old (at most "
                    f"{LOST_AFTER_S:g} s; is the controller still running?)")
        first = np.asarray(trajectory.q[0], dtype=float)
        gap = float(np.abs(first - reported[2]).max())
        if gap > START_TOLERANCE_RAD:
            return (f"the trajectory starts at {np.degrees(first).round(3).tolist()} deg but "
                    f"/joint_states reports the robot at "
                    f"{np.degrees(reported[2]).round(3).tolist()} deg "
                    f"({np.degrees(gap):.3f} deg apart; at most "
                    f"{np.degrees(START_TOLERANCE_RAD):.3f} deg)")
        if self.gate.last_q is None or np.abs(self.gate.last_q - first).max() > 0:
            last_time = self.gate.last_time
            self.gate.start_at(first, 0.0 if last_time is None else last_time)
        return None

    def _held_after_stop(self, result, trajectory, active):
        """After a stop: the node's stopping segment runs out, the reports show the robot at
        rest (else the stream fails), and the gate holds the reported joints."""
        while True:
            try:
                at, duration, rest_s, samples = p.unpack_doubles(  # (at: it starts)
                    self._last_answer(p.STOPPED, QUERY_TIMEOUT_S))
            except OutputError as exc:
                return self._not_at_rest(result,
                                         f"the ROS 2 node did not publish the stop ({exc})")
            reported = self._at_rest(at + duration + REST_CONFIRM_S, after=at + duration)
            if reported is not _UPGRADED:
                break
            self._stop_controller(StopKind.STOP)  # a STOP during a pause's deceleration
        if reported is None:
            last = self.reported()
            return self._not_at_rest(result, (
                f"/joint_states does not show the robot at rest {REST_CONFIRM_S:g} s after the "
                f"stop's planned end (last report "
                f"{'none' if last is None else np.degrees(last[2]).round(3).tolist()} deg)"))
        with self._lock:
            if self.gate.last_q is not None:
                self.gate.start_at(reported[2], self.gate.last_time)
        stop = None
        if active is not None and not np.isnan(rest_s):  # (NaN: held, nothing was running)
            offset = float(trajectory.times[0])
            stop = StopReport(self._stop_sent or StopKind.STOP, duration,
                              tcp_distance(trajectory, offset + max(at - active[0], 0.0),
                                           offset + rest_s),
                              int(samples), rest_index(trajectory, offset + rest_s),
                              offset + rest_s)
        return dataclasses.replace(result, last_q=reported[2].copy(), stop=stop)

    def _at_rest(self, deadline: float, after: float):
        """The first report after ``after`` [s, monotonic] that follows one within
        REST_TOLERANCE_RAD of it, by ``deadline`` (None: the robot still moves; _UPGRADED: a
        STOP came during a pause's deceleration, which the stream's end no longer relays)."""
        previous = None
        while True:
            if self._stop_kind is StopKind.STOP and self._stop_sent is StopKind.PAUSE:
                return _UPGRADED
            count = self._report_count
            reported = self.reported()
            if reported is not None and reported[1] >= after:
                if previous is not None and previous is not reported and np.abs(
                        reported[2] - previous[2]).max() <= REST_TOLERANCE_RAD:
                    return reported
                previous = reported
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            try:
                self._wait_report(min(remaining, 0.05), since=count)  # (a STOP seen soon)
            except OutputError:
                if self._lost_reason is not None:
                    return None

    def _not_at_rest(self, result, reason: str):
        message = f"Stopped, but {reason}: the controller may still be moving."
        with self._lock:
            self._set(OutputState.FAULT, message)
        return dataclasses.replace(result, status=StreamStatus.FAILED, message=message)

    def _last_answer(self, kind: bytes, timeout_s: float) -> bytes:
        """The latest of the node's answers of ``kind`` (a pause's stop, then a stop's)."""
        answer = self._answer(kind, timeout_s)
        with self._cond:
            queued = self._answers.get(kind) or []
            if queued:
                answer, queued[:] = queued[-1], []
        return answer

    def _publish_trajectory(self, trajectory) -> None:
        times = np.asarray(trajectory.times, dtype=float)
        self._publish_points(times - times[0], np.asarray(trajectory.q, dtype=float),
                             np.asarray(trajectory.qd, dtype=float), self._pending_knots)

    def _publish_points(self, times, q, qd, knots=None) -> None:
        """Hand a plan to the node with its knots (:mod:`motion.hermite_knots`: the samples
        its messages carry; the others serve the stops it computes). Without knots: a
        one-point trajectory, not tracked as a plan."""
        track = knots is not None
        knots = np.zeros(0) if knots is None else knots
        payload = struct.pack("<II", len(times), len(knots)) \
            + np.ascontiguousarray(times, "<f8").tobytes() \
            + np.ascontiguousarray(q, "<f8").tobytes() + np.ascontiguousarray(qd, "<f8").tobytes() \
            + np.ascontiguousarray(knots, "<u4").tobytes()
        with self._cond:
            self._answers.pop(p.PUBLISHED, None)
        timeout_s = QUERY_TIMEOUT_S + PUBLISH_S_PER_POINT * len(times)
        if not track:
            self._write(p.frame(p.TRAJECTORY, payload))
            self._answer(p.PUBLISHED, timeout_s)
            return
        with self._send_lock:
            if self._halt_requested:
                return  # stopped before it left: nothing is sent, the stream sees the stop
            self._active_until = float("inf")  # in flight: a stop now is sent after it
            self._handed_over = True  # from here on, a stream that does not complete stops it
            with self._cond:
                self._answers.pop(p.STOPPED, None)
            self._write(p.frame(p.TRAJECTORY, payload))
            kind = self._stop_kind or StopKind.STOP
            if self._halt_requested and self._stop_needed(kind):  # stop() left it to us
                self._write(p.frame(p.STOP, kind.value.encode()))
                self._stop_sent = kind
        published_at, stamp_s = p.unpack_doubles(self._answer(p.PUBLISHED, timeout_s))
        with self._cond:
            self._active = (published_at, times, q, stamp_s)
            self._plan_ends_at = published_at + float(times[-1])
        with self._send_lock:
            if self._active_until:  # not stopped already
                self._active_until = published_at + float(times[-1]) + 1.0
        if self._halt_requested:  # stopped while it was handed over (or from a signal handler
            self._stop_controller(self._stop_kind or StopKind.STOP)  # that could not write)

    def _query(self, timeout_s: float = QUERY_TIMEOUT_S) -> bytes:
        with self._cond:
            self._answers.pop(p.COUNTS, None)
        self._write(p.frame(p.QUERY))
        return self._answer(p.COUNTS, timeout_s)

    def _answer(self, kind: bytes, timeout_s: float) -> bytes:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not self._answers.get(kind):
                remaining = deadline - time.monotonic()
                if self._lost_reason is not None:
                    raise OutputError(self._lost_reason)
                if remaining <= 0:
                    raise OutputError(f"the ROS 2 node did not answer within {timeout_s:g} s")
                self._cond.wait(remaining)
            return self._answers[kind].pop(0)

    def _wait_matched(self, count: int, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while True:
            matched = struct.unpack("<4q", self._query())[0]
            if matched >= count:
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.02)

    def _wait_source(self, timeout_s: float) -> None:
        """Until a publisher of /joint_states is discovered (or a report came already)."""
        deadline = time.monotonic() + timeout_s
        while self._report_count == 0:
            if struct.unpack("<4q", self._query())[3] > 0:
                return
            if time.monotonic() >= deadline:
                raise OutputError(
                    f"no node publishes /joint_states on ROS_DOMAIN_ID="
                    f"{os.environ.get('ROS_DOMAIN_ID', '0')} (none discovered within "
                    f"{timeout_s:g} s; is the robot's controller running? "
                    "joint_state_broadcaster?)")
            time.sleep(0.02)

    def _wait_report(self, timeout_s: float, since: int) -> None:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._report_count <= since:
                remaining = deadline - time.monotonic()
                if self._lost_reason is not None:
                    raise OutputError(self._lost_reason)
                if remaining <= 0:
                    raise OutputError(
                        f"no /joint_states naming {', '.join(self.joint_names)} within "
                        f"{timeout_s:.1f} s on ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}"
                        " (is it another robot's? is the controller running?)")
                self._cond.wait(remaining)

    def _start_node(self) -> None:
        args = [str(ros2_python()), "-m", "outputs.ros2.node", "--mode", self.mode.value,
                "--joints", ",".join(self.joint_names)]
        for kind in StopKind:  # the node computes a stop itself, with the robot's limits
            limits = deceleration(self.model, kind)
            args.append(f"--{kind.value}-decel={','.join(repr(float(v)) for v in limits)}")
        args += ([f"--controller={self.controller}", f"--max-points={self.max_points}"]
                 if self.mode is Ros2Mode.CONTROLLER else ["--topic", self.topic])
        self._lost_reason = None
        with self._cond:
            self._latest = None
            self._report_count = 0
            self._answers = {}
        self._dropped_reported = 0
        self._node = subprocess.Popen(args, cwd=PROJECT_DIR, env=node_environment(),
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=subprocess.DEVNULL, bufsize=0)
        self._reader = threading.Thread(target=self._read, args=(self._node,), daemon=True,
                                        name="ros2-reader")
        self._reader.start()
        try:
            ready = self._answer_either(NODE_START_TIMEOUT_S)
        except OutputError:
            self._kill_node()
            raise
        if ready[0] == p.ERROR:
            self._kill_node()
            raise OutputError(f"the ROS 2 node did not start: {ready[1].decode()}")

    def _answer_either(self, timeout_s: float) -> tuple[bytes, bytes]:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for kind in (p.READY, p.ERROR):
                    if self._answers.get(kind):
                        return kind, self._answers[kind].pop(0)
                if self._lost_reason is not None:
                    raise OutputError(self._lost_reason)
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise OutputError(f"the ROS 2 node did not start within {timeout_s:g} s")
                self._cond.wait(remaining)

    def _read(self, node: subprocess.Popen) -> None:
        """The reader thread: reports and answers from the node, until it ends."""
        n = len(self.joint_names)
        try:
            for kind, payload in p.frames_from(node):
                if kind == p.JOINTS:
                    self._on_report(p.unpack_doubles(payload), n)
                elif kind == p.RESTAMPED:
                    self._restamped(*p.unpack_doubles(payload))
                elif kind == p.FAULT:
                    self._lost_reason = self._lost_reason or payload.decode()
                    with self._cond:
                        self._cond.notify_all()
                else:
                    with self._cond:
                        self._answers.setdefault(kind, []).append(payload)
                        self._cond.notify_all()
        except (OSError, ValueError):
            pass
        if self._node is node:
            code = node.poll()
            self._lost_reason = self._lost_reason or (
                "the ROS 2 node exited" + ("" if code is None else f" (code {code})"))
        with self._cond:
            self._cond.notify_all()

    def _restamped(self, start: float, stamp_s: float) -> None:
        """The node sent the plan again with a new stamp (the controller had not started
        it): the plan runs from then."""
        with self._cond:
            active = self._active
            if active is not None:
                self._active = (start, active[1], active[2], stamp_s)
                self._plan_ends_at = start + float(active[1][-1])
            self._cond.notify_all()
        with self._send_lock:
            if active is not None and self._active_until:
                self._active_until = start + float(active[1][-1]) + 1.0

    def _on_report(self, values, n: int) -> None:
        stamp, received = values[0], values[1]
        q = np.array(values[2:2 + n])
        qd = np.array(values[2 + n:2 + 2 * n])
        active = self._active
        if active is not None and self._stop_sent is None:  # a stop leaves the plan's timing
            t0, times, commanded, stamp_s = active
            # timed from the trajectory's stamp, on the reports' clock (else from its start on
            # this one, by their arrival)
            t = received - t0 if np.isnan(stamp_s) else stamp - stamp_s
            t = min(max(t, 0.0), float(times[-1]))
            expected = np.array([np.interp(t, times, commanded[:, j]) for j in range(n)])
            error = float(np.abs(q - expected).max())
            self._stream_error = max(self._stream_error or 0.0, error)
        with self._cond:
            self._latest = (stamp, received, q, qd)
            self._report_count += 1
            listeners = list(self._listeners)
            self._cond.notify_all()
        for listener in listeners:
            try:
                listener(stamp, received, q, qd)
            except Exception:  # a recorder's failure must not stop the reports
                pass
        self._reported(q, None if np.isnan(qd).all() else qd, None,
                       None, int(stamp * 1e9) if stamp > 0 else None)  # logged on arrival

    def _write(self, data: bytes) -> None:
        node = self._node
        if node is None or node.poll() is not None:
            raise OutputError(self._lost_reason or "the ROS 2 node is not running")
        try:
            with self._write_lock:
                self._writer = threading.get_ident()
                try:
                    p.write_all(node.stdin.fileno(), data)
                finally:
                    self._writer = None
        except (OSError, ValueError):
            raise OutputError(self._lost_reason or "the ROS 2 node stopped accepting input") \
                from None

    def _write_nowait(self, data: bytes) -> bool:
        """From stop(): never waits for a busy pipe (small frames only); False if not written.
        From a signal handler on the thread in the middle of a frame: not written (a frame
        inside a frame would garble the pipe), and no wait for a lock that thread holds."""
        node = self._node
        if node is None or node.poll() is not None or self._writer == threading.get_ident() \
                or not self._write_lock.acquire(timeout=0.05):
            return False
        try:
            os.write(node.stdin.fileno(), data)
            return True
        except (OSError, ValueError):
            return False
        finally:
            self._write_lock.release()

    def _kill_node(self, graceful: bool = False) -> None:
        node = self._node
        if node is None:
            return
        end_node(node, NODE_STOP_TIMEOUT_S, graceful)
        self._node = None
        if self._reader is not None and self._reader is not threading.current_thread():
            self._reader.join(timeout=1.0)
        self._reader = None
