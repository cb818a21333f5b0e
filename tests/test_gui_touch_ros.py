"""A search from the window's Program tab on ``ros`` and ``ros2``: the touch is the input.

The claims of tests/test_touch_ros.py and tests/test_touch_ros2.py, made of the window's
run: the same programs, the same peers (their listener, imported) and the same robot side
(the real ROS output: on ros 1 streaming to the master alone, on ros 2 to the stand-in
controller), with a ``wobj table shift`` and a weld after the search. The window's state
runs in a process of its own (rospy allows one node per process, as
tests/test_gui_program_ros.py has it) and prints what its run found and delivered.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ros_fixtures import listener_ready, require, ros_missing
from test_touch_ros import LISTENER
from touch_scenes import CELL, DOWN, TABLE, write_scene

ROOT = Path(__file__).resolve().parent.parent
TORCH = CELL.tools["torch"]

WINDOW_STATE = r"""
import json, sys, time
sys.path[:0] = [sys.argv[2], sys.argv[3]]
from er50_gui.controllers.operator_state import OperatorState
from er50_gui.controllers.program import ProgramState
state = OperatorState("er50", sys.argv[4], scene=sys.argv[5])
state.start()
assert state.wait_idle(60) and state.runner.ready, state.log.status_line
outcomes = []
state.runner.motion_listeners.append(outcomes.append)
program = state.program
assert state.runner.mode.value == "t1"  # a ROS output drives a robot: the window starts in T1
state.runner.enable(True)  # the operator holds the enabling key for the whole program
assert program.open(sys.argv[1]) and program.run(), state.log.status_line
deadline = time.monotonic() + 90
while time.monotonic() < deadline and not (
        program.state is ProgramState.IDLE and not state.runner.busy and program._reported):
    state.poll()
    time.sleep(0.02)
engine = program._engine
print(json.dumps({
    "status": state.log.status_line, "ok": engine is not None and engine.result is not None
    and engine.result.ok, "log": [e.text for e in state.log.entries],
    "events": [(e.kind, e.name, e.value) for e in engine.events],
    "touches": {k: [t.found.tolist(), t.nominal.tolist()] for k, t in engine.touches.items()},
    "motions": [{"label": o.label, "stopped": o.stop is not None, "done": o.samples_done,
                 "planned": len(o.trajectory.q), "q": o.delivered_q.tolist()}
                for o in outcomes if o.delivered_q is not None and o.trajectory is not None]}))
state.close()
"""


def program_text(start_z: int, trigger: str, signal: str, search_line: int) -> str:
    """The CLI tests' program (from ``start_z`` [mm] above the table; ``trigger``: what
    makes the peer raise ``signal``), then the table shifted by the search and the weld at
    the plate's nominal top in the shifted frame. ``search_line``: the search's line,
    checked against the text."""
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[200, 100, {start_z}, {DOWN}] speed=100%\n{trigger}"
            f"search sz p=[200, 100, 40, {DOWN}] dir=[0, 0, -1] dist=35 speed=10 "
            f"di={signal}\nwobj table shift sz\nmovel p=[150, 100, 10, {DOWN}] speed=50\n"
            f"movel p=[150, 160, 10, {DOWN}] speed=20  # the weld\n"
            f"movel p=[150, 160, 60, {DOWN}]\n")
    lines = text.splitlines()
    assert lines[search_line - 1].startswith("search"), lines
    return text


def run_window(tmp_path, output: str, text: str, env=None) -> dict:
    path = tmp_path / "touch.weld"
    path.write_text(text)
    scene = write_scene(tmp_path / "scene.json")
    done = subprocess.run([sys.executable, "-c", WINDOW_STATE, str(path), str(ROOT),
                           str(ROOT / "tests"), output, scene], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=150)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def check_run(result: dict, er50, search_line: int, events: list[str], above_m: float,
              moved: int):
    """The search stopped at the input with a controlled stop above ``above_m`` (world z of
    the TCP) after at least ``moved`` samples, the point kept, the weld run in the frame it
    corrected."""
    assert result["ok"], result["status"]
    assert "Program completed" in result["status"], result["status"]
    assert [e[0] for e in result["events"]] == events
    label = f"program line {search_line}"
    assert f"{label}: stopped at the wire's touch." in result["log"], result["log"]
    search = [m for m in result["motions"] if m["label"] == label][-1]  # after its approach
    # A controlled stop (its report) short of the search's end, after `moved` samples.
    assert search["stopped"] and moved <= search["done"] < search["planned"]
    rest_z = (er50.fk(np.array(search["q"][-1])) @ TORCH)[2, 3]
    # Stopped by the input above the plate's nominal top (300 + 10 mm) and far above the
    # search's end (300 + 40 - 35 = 305 mm), both never reached.
    assert above_m < rest_z < 0.3401  # (and below the search's start, 300 + 40 mm)
    found, nominal = (np.array(p) for p in result["touches"]["sz"])
    assert nominal[2] == pytest.approx(0.310, abs=1e-6)  # the nominal top, straight below p
    # Found where the wire stopped, up to the last sample's travel (10 mm/s x one period)
    # and the stop's deceleration at 10 mm/s.
    assert found[2] == pytest.approx(rest_z, abs=1.5e-3)
    offset = next(e[2] for e in result["events"] if e[0] == "search")
    assert offset == pytest.approx((nominal[2] - found[2]) * 1000, abs=1e-6)
    # The weld: 10 mm above the table in the table shifted up by the touch's height over
    # the nominal top, so at the found height, along the table's y at its x = 150 mm.
    weld_line = search_line + 3  # after the shift and the move to its start
    weld = next(m for m in result["motions"] if m["label"] == f"program line {weld_line}")
    tcp = np.array([(er50.fk(np.array(q)) @ TORCH)[:3, 3] for q in weld["q"]])
    local = (np.linalg.inv(TABLE) @ np.c_[tcp, np.ones(len(tcp))].T).T[:, :3]
    assert np.abs(tcp[:, 2] - found[2]).max() < 0.2e-3
    assert np.abs(local[:, 0] - 0.150).max() < 0.2e-3
    assert local[0, 1] == pytest.approx(0.100, abs=0.2e-3)
    assert local[-1, 1] == pytest.approx(0.160, abs=0.2e-3)


@pytest.mark.ros
def test_a_search_from_the_window_stops_at_the_input_on_ros(ros_master, er50, tmp_path):
    """The listener of tests/test_touch_ros.py raises /io/touch 0.4 s after /io/probe, set
    here just before the search (the robot already at its start): the input rises while
    the search moves, still accelerating after the search's planning (measured: stopped
    after 18 samples, 0.07 mm down)."""
    require(ros_missing())
    text = program_text(40, "set do=probe value=1\n", "touch", 7)
    heard = tmp_path / "heard.jsonl"
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, str(heard)], env=ros_master.env)
    try:
        listener_ready(heard)
        result = run_window(tmp_path, "ros", text, env=ros_master.env)
    finally:
        listener.terminate()
        listener.wait(timeout=5)
    check_run(result, er50, 7, ["set", "search"], 0.320, 5)


@pytest.mark.ros2
def test_a_search_from_the_window_stops_at_the_input_on_ros2(er50, controller, tmp_path):
    """The I/O peer of tests/ros2_peers.py latches /io/part once the arc is struck with
    schedule 4: the input is there as the search begins, which stops at once."""
    from ros2_fixtures import Peer

    text = program_text(60, "arc on schedule=4\narc off\n", "part", 8)
    listener = Peer(tmp_path / "heard.jsonl", "io_listener")
    try:
        result = run_window(tmp_path, "ros2", text)
    finally:
        listener.stop()
    check_run(result, er50, 8, ["arc", "arc", "search"], 0.311, 0)
