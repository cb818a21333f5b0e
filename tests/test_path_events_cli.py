"""Events on the path through ``python main.py run`` (issue 22, item 4): a trigger fires
within one sample of its distance on the ``none`` (real time) and ``sim`` outputs, after a
pause and resume, and with ``--from-line``. Each delivered sample's TCP is taken through
the toolbox's fkine from ``--trace`` or ``--export`` (not from the planner); the ROS 1 and
ROS 2 runs of the same check are in test_program_ros_io.py and test_ros2_output.py.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from path_event_runs import trigger_program, trigger_sample_times
from test_cli_program import run_json
from test_cli_program_pause import ROOT, finished, said, start

from units import deg_to_rad, pose_to_operator


@pytest.mark.parametrize("output", [["none", "--realtime"], ["sim"]])
def test_a_trigger_is_kept_between_its_sample_and_the_next(er50, tmp_path, output):
    program, trace = trigger_program(er50, tmp_path), tmp_path / "trace.csv"
    done = subprocess.run([sys.executable, "main.py", "run", str(program), "--output", *output,
                           "--trace", str(trace), "--json"], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    before, due, after, kept = trigger_sample_times(er50, trace)
    assert before < due <= kept < after


def test_a_trigger_after_a_pause_and_resume_on_sim_is_kept_at_its_distance(er50, tmp_path):
    """Paused 1 s into a 4 s MoveL (50 mm/s), resumed after 0.5 s: the trigger 150 mm along
    the move fires after the resume, once the sample at 150 mm along the TCP's path (the
    deceleration and the rest included) is out, before the next."""
    program = trigger_program(er50, tmp_path, length_mm=200.0, at_mm=150.0, speed_mm_s=50.0)
    trace = tmp_path / "trace.csv"
    process = start(str(program), trace, "--output", "sim")
    said(process, "running trigger.weld on sim")
    time.sleep(1.0)
    process.send_signal(signal.SIGUSR1)
    said(process, "Paused at line ")
    time.sleep(0.5)
    resumed_at = time.monotonic()
    process.send_signal(signal.SIGUSR2)
    code, summary, err = finished(process)
    assert code == 0, (summary, err)
    assert len(summary["pauses"]) == 1
    (event,) = summary["events"]
    assert (event["name"], event["value"], event["path_mm"]) == ("clamp", 1, 150.0)
    before, due, after, kept = trigger_sample_times(er50, trace, at_mm=150.0)
    assert resumed_at < due and before < due <= kept < after


def pose(model, dy: float) -> str:
    xyz, rpy = pose_to_operator(model.fk(model.home))
    return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + dy, xyz[2], *rpy)) + "]"


@pytest.mark.parametrize("from_line", [None, 3, 5])
def test_triggers_with_from_line_fire_at_their_distances_along_the_move(er50, tmp_path, capsys,
                                                                       from_line):
    """Lines 3 and 4 trigger on the MoveL of line 5 (A to B, 100 mm): from line 3 or 5 the
    run goes to A by a MoveJ, then the triggers fire at 25 mm from A and 10 mm before B, at
    the plan's first sample at or after each (``--export``: the TCP of its joints by fkine),
    as without --from-line."""
    program, export = tmp_path / "p.weld", tmp_path / "p.csv"
    program.write_text(f"speed 100\nmovel p={pose(er50, -40)}\n"
                       "trigger at=25 do=clamp value=1\ntrigger at=10 do=clamp value=0 from=end\n"
                       f"movel p={pose(er50, 60)}\n")
    extra = [] if from_line is None else ["--from-line", str(from_line)]
    code, summary, err = run_json(capsys, "run", str(program), "--export", str(export), *extra)
    assert code == 0, err
    rows = np.loadtxt(export, delimiter=",", skiprows=1)
    tcp = np.array([er50.robot.fkine(q).t for q in deg_to_rad(rows[:, 1:])])
    a = er50.robot.fkine(er50.home).t + [0.0, -0.040, 0.0]
    j0 = int(np.flatnonzero(np.linalg.norm(tcp - a, axis=1) < 1e-6)[-1])  # leaves A
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tcp[j0:], axis=0), axis=1))])
    assert s[-1] == pytest.approx(0.100, abs=1e-6)
    events = summary["events"]
    assert [(e["line"], e["value"]) for e in events] == [(3, 1), (4, 0)]
    for event, at_m in zip(events, (0.025, 0.090), strict=True):
        k = int(np.searchsorted(s, at_m - 1e-9))
        assert s[k] >= at_m - 1e-6 and s[k - 1] < at_m + 1e-6
        assert event["t_s"] == pytest.approx(rows[j0 + k, 0], abs=2e-6)
        assert event["path_mm"] == pytest.approx(1000 * at_m, abs=1e-6)

