"""A search on ``ros``: the touch is the digital input ``di=NAME`` on a real ROS 1 master.

The listener is a process of its own: once the program sets /io/probe it waits 0.4 s and
publishes /io/touch (std_msgs/Bool) as a wire touching the part would; the search must
stop there, keep the touch and go on with the rest of the program.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ros_fixtures import listener_ready, require, ros_missing
from touch_scenes import CELL, DOWN, write_scene

from robot_model import load_robot

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.ros

LISTENER = r"""
import json, sys, threading, time, rospy
from std_msgs.msg import Bool
out = open(sys.argv[1], "a", buffering=1)
rospy.init_node("touch_listener", disable_signals=True)
touch = rospy.Publisher("/io/touch", Bool, queue_size=1, latch=True)
def heard(message):
    if message.data:
        threading.Timer(0.4, lambda: touch.publish(Bool(True))).start()
rospy.Subscriber("/io/probe", Bool, heard)
out.write(json.dumps({"topic": "ready"}) + "\n")
rospy.spin()
"""


def test_the_touch_is_the_search_s_input_on_ros(ros_master, tmp_path):
    require(ros_missing())
    program = tmp_path / "touch.weld"
    program.write_text(f"robot er50\ntool torch\nwobj table\nspeed 500\n"
                       f"movej p=[200, 100, 60, {DOWN}] speed=100%\nset do=probe value=1\n"
                       f"search sz p=[200, 100, 40, {DOWN}] dir=[0, 0, -1] dist=35 speed=10 "
                       f"di=touch\nset do=probe value=0\nmovel p=[200, 100, 60, {DOWN}]\n")
    scene = write_scene(tmp_path / "scene.json")
    trace = tmp_path / "trace.csv"
    heard = tmp_path / "heard.jsonl"
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(heard)], env=ros_master.env)
    try:
        listener_ready(heard)
        done = subprocess.run([sys.executable, "main.py", "run", str(program), "--output", "ros",
                               "--scene", scene, "--trace", str(trace), "--json"], cwd=ROOT,
                              env=ros_master.env, capture_output=True, text=True, timeout=120)
    finally:
        listener.terminate()
        listener.wait(timeout=5)
    assert done.returncode == 0, (done.stdout, done.stderr)
    summary = json.loads(done.stdout)
    assert summary["status"] == "completed", summary
    assert [e["kind"] for e in summary["events"]] == ["set", "search", "set"]
    with open(trace) as handle:
        rows = [row for row in csv.reader(handle) if row and not row[0].startswith("#")][1:]
    model = load_robot("er50")
    torch = CELL.tools["torch"]
    searched = [np.radians([float(v) for v in row[2:]]) for row in rows if row[1] == "7"]
    rest_z = (model.fk(searched[-1]) @ torch)[2, 3]
    # Stopped by the input about 0.4 s in at 10 mm/s, far above the search's end at
    # 300 + 40 - 35 = 305 mm and the plate's nominal top at 310 mm, never reached.
    assert rest_z > 0.320
    # The nominal touch is the plate's top, 10 mm above the table: the offset is the stop's
    # height above it, as the event says.
    offset = next(e["value"] for e in summary["events"] if e["kind"] == "search")
    assert offset == pytest.approx(-(rest_z - 0.310) * 1000, abs=1.0)
