"""Seam tracking across the window's process boundary (outputs/process_output.py,
outputs/process_child.py): the CLI's engine and runner hooks on a ProcessOutput, the
SeamCorrection armed in the child. The weld follows tests/seam_runs.py's bent seam (FK of
the joints delivered against the scene's root line), the child's latest reading comes
back with the progress (the seam lost as the program's stop: tests/test_gui_seam_tracking.py)."""

from __future__ import annotations

import numpy as np
from seam_runs import START_MM, seam_scene
from test_seam_tracking_program import CELL, program_text

from outputs.process_output import ProcessOutput
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.runner import RecordingIO, run_program
from programs.syntax import parse_program


def run_in_child(er50, text, gap_mm=None):
    cell = parse_cell(CELL, "cell")
    program = resolve(parse_program(text, "seam.weld"), "seam.weld", er50, cell)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    # pace fast (in the child): the claims are the weld's path and the views the parent
    # heard, the same samples and readings at any wall-clock pace
    output = ProcessOutput("sim", er50, scene=seam_scene(gap_mm=gap_mm),
                           check_collisions=False, pace="fast")
    tcp, io, views = [], RecordingIO(), []
    try:
        output.open(start_q=plan.start_q)

        def heard(line, q):
            tcp.append((line, er50.fk(q)[:3, 3]))
            views.append(output.seam_view())

        result = run_program(plan, er50, output, io, program=program, sensors=cell.sensors,
                             on_sample=heard)
        assert output.tracking is None  # the run's tracking ended with it
    finally:
        output.close()
    return result, tcp, [v for v in views if v is not None], io


def test_a_tracked_weld_in_the_child_follows_the_bent_seam(er50):
    result, tcp, views, _io = run_in_child(er50, program_text())
    assert result.status.value == "completed", result.message
    truth = seam_scene().seams[0]
    welded = np.array([p for line, p in tcp if line == 4])
    errors = [np.linalg.norm(truth.root_nearest(p)[0] - p) for p in welded]
    assert len(welded) > 290 and max(errors) < 0.5e-3, max(errors)
    assert (welded[:, 0] * 1000 - START_MM[0]).max() > 4.5  # out to the bend's apex
    assert views and all(v.lost is None for v in views)
    found = [v for v in views if v.reading is not None and v.reading.found]
    assert found and np.abs(views[-1].step.correction).max() > 1e-3  # on the bend

