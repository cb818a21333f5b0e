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


def run_on_sim(er50, text, gap_mm=None):
    cell = parse_cell(CELL, "cell")
    program = resolve(parse_program(text, "seam.weld"), "seam.weld", er50, cell)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    output = SimOutput(er50, scene=seam_scene(gap_mm=gap_mm))
    tcp, io = [], RecordingIO()
    try:
        output.open(start_q=plan.start_q)
        result = run_program(plan, er50, output, io, program=program, sensors=cell.sensors,
                             on_sample=lambda line, q: tcp.append((line, er50.fk(q)[:3, 3])))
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


@pytest.mark.parametrize("text, found", [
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


def test_a_pause_and_resume_while_tracking_regains_and_tracks_again(er50):
    """Paused at 45 mm (on the bend, ~3 mm off the programmed line): the robot rests on the
    corrected path (the correction held), the regain goes back to the programmed path (off
    the seam by the correction at the pause), and tracking starts again from zero: once the
    sensor has looked ahead again the weld is back on the seam within 0.5 mm to the end."""
    from programs.resume import rest_of_program
    from programs.run_control import RunControl

    cell = parse_cell(CELL, "cell")
    text = program_text()
    program = resolve(parse_program(text, "seam.weld"), "seam.weld", er50, cell)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    output = SimOutput(er50, scene=seam_scene())
    control, tcp, said = RunControl(), [], []

    def on_sample(line, q):
        tcp.append((line, er50.fk(q)[:3, 3]))
        welded = sum(1 for ln, _ in tcp if ln == 4)
        if welded == 150 and not said:  # 45 mm along, at 30 mm/s
            control.request_pause()

    def say(text):
        said.append(text)
        if text.startswith("Paused"):
            said.append(("rest", tcp[-1][1].copy(), len(tcp)))
            control.request_resume()

    def replan(steps, point, q, fine=False):
        return plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)

    try:
        output.open(start_q=plan.start_q)
        result = run_program(plan, er50, output, RecordingIO(), program=program,
                             sensors=cell.sensors, control=control, replan=replan,
                             on_sample=on_sample, say=say)
    finally:
        output.close()
    assert result.status.value == "completed", result.message
    assert len(result.pauses) == 1
    truth = seam_scene().seams[0]
    _, rest, at = next(s for s in said if isinstance(s, tuple))
    x0 = START_MM[0] / 1000
    assert 2e-3 < rest[0] - x0 < 4e-3  # rested on the corrected path, off the line
    assert np.linalg.norm(truth.root_nearest(rest)[0] - rest) < 0.5e-3
    after = np.array([p for line, p in tcp[at:]])
    assert np.abs(after[:, 0] - x0).min() < 0.2e-3  # regained onto the programmed line
    # tracking again: from a look-ahead (30 mm) past the pause point, on the seam
    resumed_y = rest[1]
    tracked = after[after[:, 1] > resumed_y + 0.03 + 0.005]
    assert len(tracked) > 50
    errors = [np.linalg.norm(truth.root_nearest(p)[0] - p) for p in tracked]
    assert max(errors) < 0.5e-3, max(errors)
