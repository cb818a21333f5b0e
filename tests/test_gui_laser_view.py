"""The Sensor tab's laser line in a real window (Xvfb) on the real sim in its process: a
tracked program over tests/seam_runs.py's bent seam, the latest reading carried from the
child, its correction shown as the tracker's, its profile plotted with the root marked, and
the 3D view's TCP as executed (the corrected path) beside the planned one."""

from __future__ import annotations

import gc
import json
import tkinter

import numpy as np
import pytest
from seam_runs import START_MM, seam_scene
from test_gui_seam_tracking import CELL, write_seam_scene
from test_gui_sensor_view import run_to_end
from test_gui_widgets import pump_until
from test_seam_tracking_program import program_text

from er50_gui.controllers.operator_state import OperatorState
from er50_gui.views.window import OperatorWindow

pytestmark = pytest.mark.display
LASER = "Laser line (seam tracking)"


@pytest.fixture
def window(xvfb_display, tmp_path):
    root = tkinter.Tk(screenName=xvfb_display.name)
    # pace fast: the claims are the last reading shown and the path traced after the run,
    # the same samples and readings at any wall-clock pace (tests/test_sim_pace.py)
    state = OperatorState("er50", "sim", poses_file=tmp_path / "poses.json",
                          scene=write_seam_scene(tmp_path / "scene.json"), sim_pace="fast")
    state.start()
    cell = tmp_path / "cell.json"
    cell.write_text(json.dumps(CELL))
    state.program.cell_file = str(cell)
    view = OperatorWindow(root, state, ["er50"], ["none", "sim"])
    pump_until(view, lambda: view.usable_after_s is not None and state.runner.ready, 60)
    yield view
    view.close()
    gc.collect()


def test_the_sensor_tab_shows_the_laser_reading_and_the_3d_view_the_corrected_path(
        window, tmp_path):
    view, state = window, window.state
    path = tmp_path / "seam.weld"
    path.write_text("robot er50\ntool torch\n" + program_text())
    assert state.program.open(path)
    view.tools_tabs.select(view.sensor_tab)
    result = run_to_end(view)
    assert result.ok, result.message
    seam = state.runner.output.seam_view()  # the child's latest: the tracker's step
    pump_until(view, lambda: len(view.sensor_view.shown().get(LASER, ())) == 1)
    ((status, root_across, root_up, across, up),) = view.sensor_view.shown()[LASER]
    assert status == seam.reading.status.name == "FOUND"
    frame, correction = seam.reading.frame, np.asarray(seam.step.correction)
    # the tracker's correction (world [m]) across the seam and up, against what is shown
    assert float(across) == pytest.approx(correction @ frame.lateral * 1000, abs=0.01)
    assert float(up) == pytest.approx(-(correction @ frame.axis) * 1000, abs=0.01)
    assert abs(float(across)) > 0.5  # the bend moved the weld across
    assert float(root_across) == pytest.approx(seam.reading.lateral_m * 1000, abs=0.01)
    assert float(root_up) == pytest.approx(seam.reading.height_m * 1000, abs=0.01)
    # the profile plotted: a point for every ray that hit, the root marked
    plot = view.sensor_view.plot
    assert plot is not None and plot.find_withtag("root")
    assert len(view.sensor_view.plotted) == int(
        (~np.isnan(seam.reading.profile_m[:, 1])).sum()) > 10
    # the root in the 3D view's marks, where the sensor found it
    marks = state.sensors.marks()
    np.testing.assert_allclose(marks.points[-1], seam.reading.root, atol=1e-12)

    # the 3D view: the TCP as executed beside the planned path
    pump_until(view, lambda: len(view.scene.trace.get_data_3d()[0]) > 290)
    executed = np.array(view.scene.trace.get_data_3d()).T / 1000  # [m]
    planned = np.array(view.scene.path.get_data_3d()).T / 1000
    # the trace is the program's TCP by FK of the joints delivered (the torch's 250 mm)
    truth = seam_scene().seams[0]
    errors = np.array([np.linalg.norm(truth.root_nearest(p)[0] - p) for p in executed])
    assert errors.max() < 0.5e-3, errors.max()
    # beside the programmed straight line: out to the bend's apex, 5 mm off it
    assert np.abs(planned[:, 0] * 1000 - START_MM[0]).max() < 0.01
    assert (executed[:, 0] * 1000 - START_MM[0]).max() > 4.5
