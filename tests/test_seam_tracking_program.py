"""``track on`` ... ``track off`` in weld programs (programs/syntax.py, resolve.py, the engine,
the runner) on the sim output over tests/seam_runs.py's bent seam: the weld follows the
seam (errors by FK of the joints delivered against the scene's root line), a seam lost
longer than the look-ahead stops the program with the arc off; bad input says where."""

from __future__ import annotations

import numpy as np
import pytest
from cli_run import run_main
from seam_runs import START_MM, seam_scene

from outputs.pybullet.sim_output import SimOutput
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import EventKind, resolve
from programs.runner import RecordingIO, run_program
from programs.syntax import ProgramError, parse_program

# the torch straight down, its x along +y: R = Rz(90) Ry(0) Rx(180)
ORIENTATION = "180, 0, 90"
CELL = {"sensors": {"laser": {"noise_mm": 0.1, "latency_ms": 30, "seed": 3}}}


def program_text(length_mm=90, gain=0.3):
    """Out to the bend's +5 mm apex at 75 mm and on, at 30 mm/s (the run is in real time)."""
    x, y, z = START_MM
    return (f"movej p=[{x:g}, {y:g}, {z:g}, {ORIENTATION}] speed=50%\n"
            f"track on sensor=laser gain={gain:g} max_mm=8\n"
            "arc on\n"
            f"movel p=[{x:g}, {y + length_mm:g}, {z:g}, {ORIENTATION}] speed=30\n"
            "arc off\n"
            "track off\n")


def run_on_sim(er50, text, gap_mm=None, cell=CELL, tool=None, scene="bent"):
    """The program run on the sim over the bent seam: its result and each sample's (line,
    TCP) by FK of the joints delivered, the TCP ``fk(q) @ tool``."""
    cell = parse_cell(cell, "cell")
    flange_tcp = tool is None
    tool = np.eye(4) if tool is None else tool
    program = resolve(parse_program(text, "seam.weld"), "seam.weld", er50, cell)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    # With the flange as the TCP (no tool) the wrist's housing stands in the groove's plates,
    # a collision the checks would refuse and stop for: those runs go without them.
    output = SimOutput(er50, scene=seam_scene(gap_mm=gap_mm) if scene == "bent" else scene,
                       check_collisions=not flange_tcp)
    tcp, io = [], RecordingIO()
    try:
        output.open(start_q=plan.start_q)
        result = run_program(plan, er50, output, io, program=program, sensors=cell.sensors,
                             on_sample=lambda line, q: tcp.append(
                                 (line, (er50.fk(q) @ tool)[:3, 3])))
        assert output._correction is None  # the run's tracking ended with it
    finally:
        output.close()
    return result, tcp


def test_a_tracked_weld_follows_the_bent_seam(er50):
    result, tcp = run_on_sim(er50, program_text())
    assert result.status.value == "completed", result.message
    truth = seam_scene().seams[0]
    welded = np.array([p for line, p in tcp if line == 4])
    errors = [np.linalg.norm(truth.root_nearest(p)[0] - p) for p in welded]
    assert len(welded) > 290 and max(errors) < 0.5e-3
    assert (welded[:, 0] * 1000 - START_MM[0]).max() > 4.5  # out to the bend's apex
    kinds = [(e.kind, e.value) for e in result.events if e.kind in ("track", "arc")]
    assert kinds == [("track", 1), ("arc", 1), ("arc", 0), ("track", 0)]


def weld_errors(tcp, lines):
    truth = seam_scene().seams[0]
    welded = np.array([p for line, p in tcp if line in lines])
    return welded, np.array([np.linalg.norm(truth.root_nearest(p)[0] - p) for p in welded])


def test_a_tracked_weld_with_a_cell_tool_senses_from_its_tcp(er50):
    # a 250 mm torch: the program's TCP is on the seam, the flange 250 mm above it; the
    # sensor looks from the TCP and the flange is moved for it
    torch = np.eye(4)
    torch[2, 3] = 0.250
    cell = {**CELL, "tools": {"torch": {"xyz_mm": [0, 0, 250], "rpy_deg": [0, 0, 0]}}}
    result, tcp = run_on_sim(er50, "tool torch\n" + program_text(), cell=cell, tool=torch)
    assert result.status.value == "completed", result.message
    welded, errors = weld_errors(tcp, {5})
    assert len(welded) > 290 and errors.max() < 0.5e-3, errors.max()
    assert (welded[:, 0] * 1000 - START_MM[0]).max() > 4.5  # out to the bend's apex


def test_one_tracking_goes_on_across_two_motions(er50):
    # the bent seam as two fine movels under one track on: the second starts where the
    # first left the corrected robot, the tracker going on (its apexes at 75 and 225 mm)
    x, y, z = START_MM
    text = program_text(length_mm=150).replace(
        f"movel p=[{x:g}, {y + 150:g}, {z:g}, {ORIENTATION}] speed=30\n",
        f"movel p=[{x:g}, {y + 75:g}, {z:g}, {ORIENTATION}] speed=30 zone=fine\n"
        f"movel p=[{x:g}, {y + 150:g}, {z:g}, {ORIENTATION}] speed=30 zone=fine\n")
    result, tcp = run_on_sim(er50, text)
    assert result.status.value == "completed", result.message
    first, errors_first = weld_errors(tcp, {4})
    second, errors_second = weld_errors(tcp, {5})
    assert len(first) > 200 and len(second) > 200
    assert max(errors_first.max(), errors_second.max()) < 0.5e-3
    # the first ends at the apex, 5 mm off the programmed line, the second goes on from it
    assert first[-1, 0] * 1000 - START_MM[0] > 4.5
    np.testing.assert_allclose(second[0], first[-1], atol=0.2e-3)
    steps = np.linalg.norm(np.diff(np.array([p for line, p in tcp if line in (4, 5)]),
                                   axis=0), axis=1)
    assert steps.max() < 0.5e-3  # one continuous stream of samples (30 mm/s: 0.3 mm)


def test_the_weave_rides_on_the_corrected_path(er50):
    # a 2 mm sine weave at 2 Hz: the readings are referred to its centre, so the weave
    # stays (taken for the seam moving, the correction would cancel it)
    text = program_text().replace("arc on\n", "weave shape=sine width=2 freq=2\narc on\n")
    result, tcp = run_on_sim(er50, text)
    assert result.status.value == "completed", result.message
    truth = seam_scene().seams[0]
    welded = np.array([p for line, p in tcp if line == 5])
    across = np.array([(p - truth.root_nearest(p)[0])[0] for p in welded])  # the seam's x
    cycle = 50  # samples of one weave cycle at 100 Hz
    centre = np.convolve(across, np.ones(cycle) / cycle, mode="valid")
    assert np.abs(centre).max() < 0.5e-3  # the weave's centre on the seam
    middle = across[cycle:-cycle]  # the weave's own ramps at the ends left out
    assert 0.85e-3 < np.abs(middle).max() < 1.15e-3  # its half width, 1 mm, kept


def test_the_seam_lost_stops_the_program_with_the_arc_off(er50):
    result, tcp = run_on_sim(er50, program_text(), gap_mm=(40, 100))
    assert result.status.value == "stopped", result.message
    arcs = [e.value for e in result.events if e.kind == "arc"]
    assert arcs == [1, 0]  # struck, then put out by the stop
    rest_y = tcp[-1][1][1] * 1000 - START_MM[1]
    assert 35 < rest_y < 43, rest_y


def test_a_seam_never_seen_stops_the_program_with_the_arc_off(er50):
    # no seam in the scene: the sensor never reads one; once the torch has gone the
    # look-ahead (30 mm) from the track on, the program's stop
    result, tcp = run_on_sim(er50, program_text(), scene=None)
    assert result.status.value == "stopped", result.message
    assert "never seen" in result.message and result.line == 4
    assert [e.value for e in result.events if e.kind == "arc"] == [1, 0]
    rest_y = tcp[-1][1][1] * 1000 - START_MM[1]
    assert 29.5 < rest_y < 33, rest_y  # at 30 mm (a sample: 0.3 mm), a stop from 30 mm/s


def test_a_tracked_move_faster_than_the_sensor_sees_is_refused_at_plan_time(er50):
    # 30 mm/s x 500 ms = 15 mm: under a 30 mm look-ahead; at 60 mm/s, 30 mm: refused
    cell = parse_cell({"sensors": {"laser": {"latency_ms": 500}}}, "cell")
    for speed, ok in ((30, True), (60, False)):
        text = program_text().replace("speed=30", f"speed={speed}")
        program = resolve(parse_program(text, "seam.weld"), "seam.weld", er50, cell)
        plan = plan_program(er50, program, er50.home)
        assert plan.ok is ok, plan.message
    assert plan.line == 4 and plan.message.startswith("Line 4: tracked at 60 mm/s")
    assert "latency of 500 ms" in plan.message and "below 60 mm/s" in plan.message
    assert "\n" not in plan.message


@pytest.mark.parametrize("text, found", [
    ("track on\nmovej p=[1500, 0, 800, 180, 0, 90]\ntrack off\n",
     r"bad.weld:2:1: found movej while tracking is on \(track on at line 1\)"),
    ("track on\nsearch s p=[1500, 0, 800, 180, 0, 90] dir=[0, 0, -1] dist=25 speed=20\n"
     "track off\n", r"bad.weld:2:1: found search while tracking is on \(track on at line 1\)"),
    ("track on sensor=camera\n", "sensor 'camera'"),
    ("track off max_mm=3\n", "max_mm= with track off"),
    ("track on gain=1.5\n", "'1.5'"),
])
def test_bad_tracking_statements_say_where(er50, text, found):
    with pytest.raises(ProgramError, match=found):
        resolve(parse_program(text, "bad.weld"), "bad.weld", er50, parse_cell(CELL, "cell"))


def test_track_on_needs_the_sim_output(er50, tmp_path):
    program = resolve(parse_program("track on\ntrack off\n", "t.weld"), "t.weld", er50,
                      parse_cell({}, "cell"))
    assert program.steps[0].kind is EventKind.TRACK and program.steps[0].name == "laser"
    assert program.steps[0].tracking.max_offset == pytest.approx(0.010)
    path = tmp_path / "t.weld"
    path.write_text(program_text())
    run_main("run", path, "--output", "none").assert_refused(
        "t.weld:2: track on needs --output sim")
