"""ROS 2 peers for the tests, run by the ROS 2 venv's Python (never imported by pytest).

    python tests/ros2_peers.py controller NAME JOINTS START_RAD_CSV OUT.jsonl
        A stand-in joint_trajectory_controller following the topic contract of
        ros2_control's: it takes trajectory_msgs/JointTrajectory on
        /NAME/joint_trajectory, starts each one on arrival (header stamp zero) or at
        its stamp, interpolates it as the controller does (cubic in positions and
        velocities, velocities by finite differences when absent), publishes
        sensor_msgs/JointState on /joint_states at 100 Hz, and an empty
        trajectory stops it where it is. Every trajectory received is written
        to OUT as one JSON line, with its arrival on the monotonic clock and on
        the clock of the /joint_states stamps.
    python tests/ros2_peers.py dropping_controller NAME JOINTS START_RAD_CSV OUT.jsonl
        The same, recording every trajectory and silently dropping it (it never moves).
    python tests/ros2_peers.py strict_controller NAME JOINTS START_RAD_CSV DELAY_S QOS [LOST] OUT
        A stand-in as strict as the released joint_trajectory_controller (Humble, Jazzy,
        Kilted; ros2_controllers' validate_trajectory_msg): it subscribes with the system
        default QoS (best-effort under Fast DDS), rejects an empty trajectory, one that does
        not name every controller joint (allow_partial_joints_goal: false) or names another,
        times not strictly increasing, positions or velocities of the wrong size, a stamped
        trajectory that ends in the past, and one that ends with a non-zero velocity
        (allow_nonzero_velocity_at_trajectory_end: false); an accepted one replaces the
        running one DELAY_S after arrival (its start delay) and is sampled as
        Trajectory::sample does: before its first point, a spline (cubic in position and
        velocity) from the state then; from its first point on, its own segments. Each
        message is written with "accepted" and "reason". LOST: message numbers (from 1,
        comma-separated) that never arrive.
        QOS: reliable or best_effort, the /joint_states publisher's (sensor-data QoS is
        best effort).
    python tests/ros2_peers.py record joint_states|joint_trajectory TOPIC OUT.jsonl
        An independent subscriber writing every message it receives.
    python tests/ros2_peers.py io_listener OUT.jsonl
        A program's I/O peer: records /io/clamp and /io/arc, and publishes /io/part once the
        arc is on (schedule 4).
    python tests/ros2_peers.py ik NAME REQUESTS.jsonl OUT.jsonl
        An IK client: once /NAME/ik_request and /NAME/ik_response are matched, sends
        each request (one JSON text a line), waits for the answer with its id (5 s)
        and writes {"id", "sent_mono", "received_mono", "response"} per request.

Both print "ready" once their topics exist and run until SIGTERM or the end of their
input (the test process gone: no peer outlives its test run).
"""

from __future__ import annotations

import json
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import (
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
    qos_profile_system_default,
)
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

RATE_HZ = 100.0
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _seconds(duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def controller(node, name: str, joints: list[str], start: list[float], out,
               drops: bool = False) -> None:
    """``drops``: every trajectory is recorded and silently dropped (the robot stays)."""
    state = {"q": list(start), "qd": [0.0] * len(joints), "trajectory": None, "t0": 0.0}
    lock = threading.Lock()
    publisher = node.create_publisher(JointState, "/joint_states", RELIABLE)

    def received(message) -> None:
        now = time.monotonic()
        # On the clock of the /joint_states stamps: a state stamped later was computed later
        # (one executor thread runs this and tick, never both at once).
        stamp_ns = node.get_clock().now().nanoseconds
        points = [{"t": _seconds(p.time_from_start), "q": list(p.positions),
                   "qd": list(p.velocities)} for p in message.points]
        out.write(json.dumps({"received_mono": now, "received_stamp_ns": stamp_ns,
                              "names": list(message.joint_names), "points": points}) + "\n")
        if drops:
            return
        with lock:
            if not points:  # the documented stop: hold where it is
                state["trajectory"], state["qd"] = None, [0.0] * len(joints)
                return
            order = [list(message.joint_names).index(j) for j in joints]
            knots = [(p["t"], [p["q"][i] for i in order],
                      [p["qd"][i] for i in order] if p["qd"] else None) for p in points]
            stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            state["t0"] = now if stamp == 0.0 else now + stamp - stamp_ns * 1e-9
            # as the strict one samples it (without its checks): from the state now to the
            # first point, then the message's own segments
            t = now - state["t0"]
            state["trajectory"] = knots if t >= knots[0][0] else \
                [(t, list(state["q"]), list(state["qd"]))] + knots

    def tick() -> None:
        with lock:
            trajectory = state["trajectory"]
            if trajectory is not None:
                state["q"], state["qd"], done = _spline(trajectory,
                                                        time.monotonic() - state["t0"])
                if done:
                    state["trajectory"], state["qd"] = None, [0.0] * len(joints)
            q, qd = list(state["q"]), list(state["qd"])
        message = JointState()
        message.header.stamp = node.get_clock().now().to_msg()
        message.name = joints
        message.position = q
        message.velocity = qd
        publisher.publish(message)

    node.create_subscription(JointTrajectory, f"/{name}/joint_trajectory", received, RELIABLE)
    node.create_timer(1.0 / RATE_HZ, tick)


def strict_controller(node, name: str, joints: list[str], start: list[float], delay_s: float,
                      qos: str, out, lost: frozenset[int] = frozenset()) -> None:
    """See the module docstring: the released controller's rules. ``lost``: the numbers
    (from 1) of the messages that never arrive, as a best-effort subscription loses some."""
    n = len(joints)
    # Everything on the clock of the /joint_states stamps (ROS time), as the real controller
    # runs on it: a report's stamp is the very instant its state was sampled at.
    # run: (its start [s], [(t, q, qd)], the state at activation first when before its start)
    state = {"q": list(start), "qd": [0.0] * n, "run": None, "queued": None}
    lock = threading.Lock()
    publisher = node.create_publisher(JointState, "/joint_states", RELIABLE if qos == "reliable"
                                      else qos_profile_sensor_data)

    count = [0]

    def received(message) -> None:
        mono = time.monotonic()
        count[0] += 1
        if count[0] in lost:
            return
        stamp_ns = node.get_clock().now().nanoseconds
        now = stamp_ns * 1e-9
        points = [{"t": _seconds(p.time_from_start), "q": list(p.positions),
                   "qd": list(p.velocities)} for p in message.points]
        reason = _rejected(message, joints, now)
        out.write(json.dumps({"received_mono": mono, "received_stamp_ns": stamp_ns,
                              "stamp_ns": message.header.stamp.sec * 10**9
                              + message.header.stamp.nanosec,
                              "names": list(message.joint_names), "points": points,
                              "accepted": reason is None, "reason": reason}) + "\n")
        if reason is not None:
            return
        order = [list(message.joint_names).index(j) for j in joints]
        knots = [(p["t"], [p["q"][i] for i in order],
                  [p["qd"][i] for i in order] if p["qd"] else None) for p in points]
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        with lock:  # its points' times count from its stamp, else from its activation
            state["queued"] = (now + delay_s, None if stamp == 0.0 else stamp, knots)

    def tick() -> None:
        stamp = node.get_clock().now()
        now = stamp.nanoseconds * 1e-9
        with lock:
            queued = state["queued"]
            run = state["run"]
            if run is not None:  # where the running one has the robot now
                q, qd, done = _spline(run[1], now - run[0])
                state["q"], state["qd"] = q, qd
                if done:
                    state["run"], state["qd"] = None, [0.0] * n
            if queued is not None and now >= queued[0]:  # replaces the running one
                start = now if queued[1] is None else queued[1]
                knots = queued[2]
                # Trajectory::sample: before the first point, a spline from the state at
                # activation to it; from then on the message's own segments (a point already
                # past is a segment's start, not skipped: the robot is where they have it)
                state["run"] = (start, knots if now - start >= knots[0][0] else
                                [(now - start, list(state["q"]), list(state["qd"]))] + knots)
                state["queued"] = None
            q, qd = list(state["q"]), list(state["qd"])
        message = JointState()
        message.header.stamp = stamp.to_msg()
        message.name = joints
        message.position = q
        message.velocity = qd
        publisher.publish(message)

    node.create_subscription(JointTrajectory, f"/{name}/joint_trajectory", received,
                             qos_profile_system_default)
    node.create_timer(1.0 / RATE_HZ, tick)


def _rejected(message, joints: list[str], now_s: float) -> str | None:
    """validate_trajectory_msg of the released joint_trajectory_controller: None if valid."""
    names = list(message.joint_names)
    if len(names) != len(joints):
        return "Joints on incoming trajectory don't match the controller joints."
    if not names:
        return "Empty joint names on incoming trajectory."
    if not message.points:
        return "Empty trajectory received."
    stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
    if stamp != 0.0 and stamp + _seconds(message.points[-1].time_from_start) < now_s:
        return "Received trajectory with non-zero start time that ends in the past."
    for name in names:
        if name not in joints:
            return f"Incoming joint {name} doesn't match the controller's joints."
    previous = None
    for i, point in enumerate(message.points):
        t = _seconds(point.time_from_start)
        if previous is not None and t <= previous:
            return f"Time between points {i - 1} and {i} is not strictly increasing."
        previous = t
        if len(point.positions) != len(names):
            return f"Mismatch between joint_names and positions at point #{i}."
        if len(point.velocities) not in (0, len(names)):
            return f"Mismatch between joint_names and velocities at point #{i}."
    last = message.points[-1].velocities
    if any(abs(v) > 1.1920929e-07 for v in last):  # std::numeric_limits<float>::epsilon()
        return "Velocity of last trajectory point is not zero."
    return None


def _spline(knots, t: float):
    """Cubic Hermite between the knots (t, q, qd; qd None: finite differences): (q, qd, done)."""
    if t >= knots[-1][0]:
        return list(knots[-1][1]), [0.0] * len(knots[-1][1]), True
    for (t0, q0, v0), (t1, q1, v1) in zip(knots, knots[1:]):
        if t <= t1:
            h = t1 - t0
            if h <= 0:
                return list(q1), [0.0] * len(q1), False
            v0 = v0 if v0 is not None else [(b - a) / h for a, b in zip(q0, q1)]
            v1 = v1 if v1 is not None else [(b - a) / h for a, b in zip(q0, q1)]
            s = (t - t0) / h
            h00, h10, h01, h11 = (2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s,
                                  -2 * s**3 + 3 * s**2, s**3 - s**2)
            d00, d10, d01, d11 = (6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1,
                                  -6 * s**2 + 6 * s, 3 * s**2 - 2 * s)
            q = [h00 * a + h10 * h * va + h01 * b + h11 * h * vb
                 for a, va, b, vb in zip(q0, v0, q1, v1)]
            qd = [(d00 * a + d10 * h * va + d01 * b + d11 * h * vb) / h
                  for a, va, b, vb in zip(q0, v0, q1, v1)]
            return q, qd, False
    return list(knots[-1][1]), [0.0] * len(knots[-1][1]), True


def record(node, kind: str, topic: str, out) -> None:
    def joint_state(message) -> None:
        out.write(json.dumps({
            "stamp": message.header.stamp.sec + message.header.stamp.nanosec * 1e-9,
            "stamp_ns": message.header.stamp.sec * 10**9 + message.header.stamp.nanosec,
            "received_mono": time.monotonic(), "names": list(message.name),
            "position": list(message.position), "velocity": list(message.velocity)}) + "\n")

    def trajectory(message) -> None:
        out.write(json.dumps({
            "received_mono": time.monotonic(), "names": list(message.joint_names),
            "points": [{"t": _seconds(p.time_from_start), "q": list(p.positions),
                        "qd": list(p.velocities)} for p in message.points]}) + "\n")

    if kind == "joint_states":
        node.create_subscription(JointState, topic, joint_state, RELIABLE)
    else:
        node.create_subscription(JointTrajectory, topic, trajectory, RELIABLE)


def ik_client(node, name: str, requests_path: str, out) -> None:
    """Sends the requests (one JSON text a line) once both topics are matched: one at a time,
    each waiting for the answer with its id (5 s), or, when the first line is ``#burst``, all
    back to back, then every answer awaited until none has come for 10 s. Writes {"id",
    "sent_mono", "received_mono", "response"} per request in the order sent, then one line
    with "sent_mono": null for every answer no request was waiting for."""
    import math

    from std_msgs.msg import String

    answers = {}  # echoed id -> [(received_mono, response)], in arrival order
    arrived = threading.Condition()

    def received(message) -> None:
        now = time.monotonic()
        response = json.loads(message.data)
        with arrived:
            answers.setdefault(response.get("id"), []).append((now, response))
            arrived.notify_all()

    def echoed(line: str):
        """The id the server echoes for this request: its own if valid, else null."""
        try:
            value = json.loads(line).get("id")
        except (ValueError, AttributeError, RecursionError):
            return None
        valid = type(value) in (str, int) or (type(value) is float and math.isfinite(value))
        return value if valid else None

    def take(request_id):
        got = answers.get(request_id)
        return got.pop(0) if got else None

    def write(request_id, sent, got) -> None:
        out.write(json.dumps({"id": request_id, "sent_mono": sent,
                              "received_mono": None if got is None else got[0],
                              "response": None if got is None else got[1]}) + "\n")

    publisher = node.create_publisher(String, f"/{name}/ik_request", RELIABLE)
    node.create_subscription(String, f"/{name}/ik_response", received, RELIABLE)

    def run() -> None:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (
                publisher.get_subscription_count() < 1
                or node.count_publishers(f"/{name}/ik_response") < 1):
            time.sleep(0.02)
        time.sleep(0.2)  # the reverse direction's match settles
        lines = open(requests_path).read().splitlines()
        burst = bool(lines) and lines[0] == "#burst"
        if not burst:
            for line in lines:
                request_id = echoed(line)
                sent = time.monotonic()
                publisher.publish(String(data=line))
                with arrived:
                    arrived.wait_for(lambda request_id=request_id: bool(answers.get(request_id)),
                                     timeout=5.0)
                    write(request_id, sent, take(request_id))
            return
        lines = lines[1:]
        sent = []
        for line in lines:
            sent.append(time.monotonic())
            publisher.publish(String(data=line))
        with arrived:
            while sum(map(len, answers.values())) < len(lines) and arrived.wait(timeout=10.0):
                pass
            for line, at in zip(lines, sent):
                request_id = echoed(line)
                write(request_id, at, take(request_id))
            for request_id, left in answers.items():
                for got in left:
                    write(request_id, None, got)

    threading.Thread(target=run, daemon=True).start()


def io_listener(node, out) -> None:
    """Records /io/clamp (Bool) and /io/arc (Int32) as a plain subscriber (reliable,
    volatile); publishes /io/part (Bool, latched) once the arc is on with schedule 4."""
    from rclpy.qos import DurabilityPolicy
    from std_msgs.msg import Bool, Int32

    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    part = node.create_publisher(Bool, "/io/part", latched)

    def record(topic):
        def heard(message) -> None:
            out.write(json.dumps({"topic": topic, "data": int(message.data),
                                  "mono": time.monotonic()}) + "\n")
            if topic == "/io/arc" and message.data == 4:
                part.publish(Bool(data=True))  # the part arrives once the arc is on
        return heard

    plain = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(Bool, "/io/clamp", record("/io/clamp"), plain)
    node.create_subscription(Int32, "/io/arc", record("/io/arc"), plain)


def main(argv) -> int:
    rclpy.init(args=[])
    node = rclpy.create_node(f"test_{argv[0]}")
    out = open(argv[-1], "w", buffering=1)
    if argv[0] == "strict_controller":
        lost = frozenset(int(v) for v in argv[6].split(",") if v) if len(argv) == 8 \
            else frozenset()
        strict_controller(node, argv[1], argv[2].split(","),
                          [float(v) for v in argv[3].split(",")], float(argv[4]), argv[5], out,
                          lost)
    elif argv[0] in ("controller", "dropping_controller"):
        controller(node, argv[1], argv[2].split(","), [float(v) for v in argv[3].split(",")],
                   out, drops=argv[0] == "dropping_controller")
    elif argv[0] == "ik":
        ik_client(node, argv[1], argv[2], out)
    elif argv[0] == "io_listener":
        io_listener(node, out)
    else:
        record(node, argv[1], argv[2], out)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    print("ready", flush=True)
    sys.stdin.read()  # SIGTERM ends the process; every line written is complete (line-buffered)
    out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
