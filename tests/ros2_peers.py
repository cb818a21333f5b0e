"""ROS 2 peers for the tests, run by the ROS 2 venv's Python (never imported by pytest).

    python tests/ros2_peers.py controller NAME JOINTS START_RAD_CSV OUT.jsonl
        A stand-in joint_trajectory_controller following the topic contract of
        ros2_control's: it takes trajectory_msgs/JointTrajectory on
        /NAME/joint_trajectory, starts each one on arrival (header stamp zero),
        interpolates its positions linearly in time_from_start, publishes
        sensor_msgs/JointState on /joint_states at 100 Hz, and an empty
        trajectory stops it where it is. Every trajectory received is written
        to OUT as one JSON line, with its arrival on the monotonic clock and on
        the clock of the /joint_states stamps.
    python tests/ros2_peers.py dropping_controller NAME JOINTS START_RAD_CSV OUT.jsonl
        The same, recording every trajectory and silently dropping it (it never moves).
    python tests/ros2_peers.py record joint_states|joint_trajectory TOPIC OUT.jsonl
        An independent subscriber writing every message it receives.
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
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

RATE_HZ = 100.0
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _seconds(duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def controller(node, name: str, joints: list[str], start: list[float], out,
               drops: bool = False) -> None:
    """``drops``: every trajectory is recorded and silently dropped (the robot stays)."""
    state = {"q": list(start), "trajectory": None, "t0": 0.0, "from": list(start)}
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
                state["trajectory"] = None
                return
            order = [list(message.joint_names).index(j) for j in joints]
            state["trajectory"] = [(p["t"], [p["q"][i] for i in order]) for p in points]
            state["t0"] = now
            state["from"] = list(state["q"])

    def tick() -> None:
        with lock:
            trajectory = state["trajectory"]
            if trajectory is not None:
                t = time.monotonic() - state["t0"]
                state["q"] = _interpolate(trajectory, state["from"], t)
                if t >= trajectory[-1][0]:
                    state["trajectory"] = None
            q = list(state["q"])
        message = JointState()
        message.header.stamp = node.get_clock().now().to_msg()
        message.name = joints
        message.position = q
        message.velocity = [0.0] * len(q)
        publisher.publish(message)

    node.create_subscription(JointTrajectory, f"/{name}/joint_trajectory", received, RELIABLE)
    node.create_timer(1.0 / RATE_HZ, tick)


def _interpolate(trajectory, start, t: float) -> list[float]:
    """Linear in time between the points; from the position at arrival to the first point."""
    previous_t, previous_q = 0.0, start
    for point_t, q in trajectory:
        if t <= point_t:
            span = point_t - previous_t
            f = 1.0 if span <= 0 else (t - previous_t) / span
            return [a + f * (b - a) for a, b in zip(previous_q, q)]
        previous_t, previous_q = point_t, q
    return list(trajectory[-1][1])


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
    from std_msgs.msg import String

    answers = {}
    arrived = threading.Condition()

    def received(message) -> None:
        now = time.monotonic()
        response = json.loads(message.data)
        with arrived:
            answers[response.get("id")] = (now, response)
            arrived.notify_all()

    publisher = node.create_publisher(String, f"/{name}/ik_request", RELIABLE)
    node.create_subscription(String, f"/{name}/ik_response", received, RELIABLE)

    def run() -> None:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (
                publisher.get_subscription_count() < 1
                or node.count_publishers(f"/{name}/ik_response") < 1):
            time.sleep(0.02)
        time.sleep(0.2)  # the reverse direction's match settles
        for line in open(requests_path).read().splitlines():
            try:
                request_id = json.loads(line).get("id")
            except ValueError:
                request_id = None  # not JSON: the server answers with no id
            sent = time.monotonic()
            publisher.publish(String(data=line))
            with arrived:
                arrived.wait_for(lambda request_id=request_id: request_id in answers, timeout=5.0)
                got = answers.pop(request_id, None)
            out.write(json.dumps({"id": request_id, "sent_mono": sent,
                                  "received_mono": None if got is None else got[0],
                                  "response": None if got is None else got[1]}) + "\n")

    threading.Thread(target=run, daemon=True).start()


def main(argv) -> int:
    rclpy.init(args=[])
    node = rclpy.create_node(f"test_{argv[0]}")
    out = open(argv[-1], "w", buffering=1)
    if argv[0] in ("controller", "dropping_controller"):
        controller(node, argv[1], argv[2].split(","), [float(v) for v in argv[3].split(",")],
                   out, drops=argv[0] == "dropping_controller")
    elif argv[0] == "ik":
        ik_client(node, argv[1], argv[2], out)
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
