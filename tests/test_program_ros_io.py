"""A program's I/O on a real ROS 1 master: outputs and the arc published, an input awaited.

The listener is a process of its own: it records /io/clamp (std_msgs/Bool)
and /io/arc (std_msgs/Int32) and publishes /io/part once the run asks for it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from path_event_runs import trigger_program, trigger_sample_times
from ros_fixtures import listener_ready, require, ros_missing

from units import pose_to_operator

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.ros

LISTENER = r"""
import json, sys, time, rospy
from std_msgs.msg import Bool, Int32
out = open(sys.argv[1], "a", buffering=1)
rospy.init_node("io_listener", disable_signals=True)
part = rospy.Publisher("/io/part", Bool, queue_size=1, latch=True)
def record(topic):
    def heard(message):
        out.write(json.dumps({"topic": topic, "data": int(message.data),
                              "mono": time.monotonic()}) + "\n")
        if topic == "/io/arc" and message.data == 4:
            part.publish(Bool(True))  # the part arrives once the arc is on
    return heard
rospy.Subscriber("/io/clamp", Bool, record("/io/clamp"))
rospy.Subscriber("/io/arc", Int32, record("/io/arc"))
out.write(json.dumps({"topic": "ready"}) + "\n")
rospy.spin()
"""


def test_set_arc_and_waitdi_on_real_topics(er50, ros_master, tmp_path):
    require(ros_missing())
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    pose = "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + 30, xyz[2], *rpy)) + "]"
    program = tmp_path / "io.weld"
    program.write_text("set do=clamp value=1\narc on schedule=4\n"
                       "waitdi di=part value=1 timeout=10\n"
                       f"movel p={pose} speed=200\narc off\nset do=clamp value=0\n")
    heard = tmp_path / "heard.jsonl"
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(heard)], env=ros_master.env)
    try:
        listener_ready(heard)
        done = subprocess.run([sys.executable, "main.py", "run", str(program), "--output", "ros",
                               "--json"], cwd=ROOT, env=ros_master.env, capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        summary = json.loads(done.stdout)
        assert summary["status"] == "completed"
        assert [e["kind"] for e in summary["events"]] == ["set", "arc", "waitdi", "arc", "set"]
        time.sleep(0.5)
    finally:
        listener.terminate()
        listener.wait(timeout=5)
    messages = [json.loads(line) for line in heard.read_text().splitlines()][1:]
    # In order on each topic; ROS does not order messages across topics (each has its own
    # connection), so only the per-topic sequences are the program's to keep.
    by_topic = {}
    for message in messages:
        by_topic.setdefault(message["topic"], []).append(message["data"])
    assert by_topic == {"/io/clamp": [1, 0], "/io/arc": [4, 0]}


def test_a_trigger_s_output_arrives_between_its_sample_and_the_next(er50, ros_master,
                                                                    tmp_path):
    require(ros_missing())
    program, trace = trigger_program(er50, tmp_path), tmp_path / "trace.csv"
    heard = tmp_path / "heard.jsonl"
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(heard)], env=ros_master.env)
    try:
        listener_ready(heard)
        done = subprocess.run([sys.executable, "main.py", "run", str(program), "--output", "ros",
                               "--trace", str(trace), "--json"], cwd=ROOT, env=ros_master.env,
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        time.sleep(0.5)
    finally:
        listener.terminate()
        listener.wait(timeout=5)
    (event,) = json.loads(done.stdout)["events"]
    assert (event["kind"], event["name"], event["value"], event["path_mm"]) == (
        "set", "clamp", 1, 30.0)
    (clamp,) = [json.loads(line) for line in heard.read_text().splitlines()
                if '"/io/clamp"' in line]
    before, due, after, kept = trigger_sample_times(er50, trace)
    print(f"clamp: {1e3 * (clamp['mono'] - due):.1f} ms after its sample's delivery "
          f"(the next {1e3 * (after - due):.1f} ms after it)")
    assert before < due <= kept < after  # published once its sample went out, before the next
    assert due < clamp["mono"] < after + 0.010  # heard within a sample and the topic's latency
