"""The window's program with the ros output: set and arc published, a waitdi heard from ROS.

The window's state runs in a process of its own (rospy allows one node per
process), with the real ROS output's place taken by the recording fake; the
listener is the one of :mod:`test_program_ros_io`.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_fixtures import listener_ready, require, ros_missing
from test_program_ros_io import LISTENER

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.ros

WINDOW_STATE = r"""
import json, sys, time
sys.path[:0] = [sys.argv[2], sys.argv[3]]
from gui_testing import VirtualClock, make_fake
from er50_gui.controllers.operator_state import OperatorState
from er50_gui.controllers.program import ProgramState
from units import pose_to_operator
state = OperatorState("er50", sys.argv[4], make_output=make_fake)
state.start()
assert state.wait_idle(60)
model = state.runner.model
xyz, rpy = pose_to_operator(model.fk(model.home))
pose = "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + 30, xyz[2], *rpy)) + "]"
path = sys.argv[1]
open(path, "w").write("set do=clamp value=1\narc on schedule=4\nwaitdi di=part value=1 "
                      f"timeout=20\nmovel p={pose} speed=200\narc off\nset do=clamp value=0\n")
program = state.program
assert state.runner.mode.value == "t1"  # a ROS output drives a robot: the window starts in T1
state.runner.enable(True)  # the operator holds the enabling key for the whole program
assert program.open(path) and program.run()
deadline = time.monotonic() + 60
while time.monotonic() < deadline:
    state.wait_idle(5)
    state.poll()
    if program.state is ProgramState.IDLE and program.plan is not None and program.events:
        break
    time.sleep(0.02)
print(json.dumps({"status": state.log.status_line,
                  "events": [(e.kind, e.name, e.value) for e in program.events]}))
state.close()
"""


def test_the_windows_program_publishes_and_waits_on_ros(ros_master, tmp_path):
    require(ros_missing())
    heard = tmp_path / "heard.jsonl"
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(heard)], env=ros_master.env)
    try:
        listener_ready(heard)
        done = subprocess.run([sys.executable, "-c", WINDOW_STATE, str(tmp_path / "w.weld"),
                               str(ROOT), str(ROOT / "tests"), "ros"], cwd=ROOT,
                              env=ros_master.env, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr[-2000:]
        result = json.loads(done.stdout.strip().splitlines()[-1])
        assert "Program completed" in result["status"], result
        assert [e[0] for e in result["events"]] == ["set", "arc", "waitdi", "arc", "set"]
        time.sleep(0.5)
    finally:
        listener.terminate()
        listener.wait(timeout=5)
    messages = [json.loads(line) for line in heard.read_text().splitlines()][1:]
    # In order on each topic; ROS does not order messages across topics (each has its own
    # connection: a CI run heard the clamp's 0 before the arc's), so the program's order is
    # the events' above and only the per-topic sequences are the transport's to keep.
    by_topic = {}
    for message in messages:
        by_topic.setdefault(message["topic"], []).append(message["data"])
    assert by_topic == {"/io/clamp": [1, 0], "/io/arc": [4, 0]}


@pytest.mark.ros2
def test_the_windows_program_publishes_and_waits_on_ros2(ros2_domain, tmp_path):
    """The same program with the ros2 output: the I/O from a ROS 2 node of its own."""
    from ros2_fixtures import Peer

    listener = Peer(tmp_path / "heard.jsonl", "io_listener")
    try:
        done = subprocess.run([sys.executable, "-c", WINDOW_STATE, str(tmp_path / "w.weld"),
                               str(ROOT), str(ROOT / "tests"), "ros2"], cwd=ROOT,
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr[-2000:]
        result = json.loads(done.stdout.strip().splitlines()[-1])
        assert "Program completed" in result["status"], result
        assert [e[0] for e in result["events"]] == ["set", "arc", "waitdi", "arc", "set"]
        heard = listener.wait_for(4, timeout_s=5)
    finally:
        listener.stop()
    by_topic = {}
    for message in heard:
        by_topic.setdefault(message["topic"], []).append(message["data"])
    assert by_topic == {"/io/clamp": [1, 0], "/io/arc": [4, 0]}
