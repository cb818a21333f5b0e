"""A search on ``ros2``: the touch is the digital input ``di=NAME`` from another node.

The I/O peer of tests/ros2_peers.py publishes /io/part (latched) once the arc is struck
with schedule 4; the program strikes and puts out the arc before a search on di=part, so
the input is there as the search begins: the search must stop at once, keep the touch
and go on with the rest of the program on the stand-in controller.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from touch_scenes import CELL, DOWN, write_scene

pytestmark = pytest.mark.ros2


def test_the_touch_is_the_search_s_input_on_ros2(er50, controller, tmp_path):
    from ros2_fixtures import Peer
    from test_outputs_cli import PROJECT

    program = tmp_path / "touch.weld"
    program.write_text(f"robot er50\ntool torch\nwobj table\nspeed 500\n"
                       f"movej p=[200, 100, 60, {DOWN}] speed=100%\narc on schedule=4\n"
                       f"arc off\nsearch sz p=[200, 100, 40, {DOWN}] dir=[0, 0, -1] dist=35 "
                       f"speed=10 di=part\nmovel p=[200, 100, 60, {DOWN}]\n")
    scene = write_scene(tmp_path / "scene.json")
    trace = tmp_path / "trace.csv"
    listener = Peer(tmp_path / "heard.jsonl", "io_listener")
    try:
        done = subprocess.run([sys.executable, "main.py", "run", str(program), "--output",
                               "ros2", "--scene", scene, "--trace", str(trace), "--json"],
                              cwd=PROJECT, capture_output=True, text=True, timeout=120)
    finally:
        listener.stop()
    summary = json.loads(done.stdout)
    assert summary["status"] == "completed", summary["message"]
    assert done.returncode == 0, done.stderr
    assert [e["kind"] for e in summary["events"]] == ["arc", "arc", "search"]
    with open(trace) as handle:
        rows = [row for row in csv.reader(handle) if row and not row[0].startswith("#")][1:]
    searched = [np.radians([float(v) for v in row[2:]]) for row in rows if row[1] == "8"]
    rest_z = (er50.fk(searched[-1]) @ CELL.tools["torch"])[2, 3]
    # Stopped by the input above the plate's nominal top (300 + 10 mm) and the search's
    # end (300 + 40 - 35 mm): the offset is the stop's height above that top.
    assert rest_z > 0.311
    offset = next(e["value"] for e in summary["events"] if e["kind"] == "search")
    assert offset == pytest.approx(-(rest_z - 0.310) * 1000, abs=1.0)
