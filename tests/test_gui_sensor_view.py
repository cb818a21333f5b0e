"""The Sensor tab in a real window (Xvfb) on the real sim in its process: a displaced plate
found by a search, what the tab and the 3D view show against what the engine found, and
STOP during a search clearing the tab at the next run."""

from __future__ import annotations

import gc
import tkinter

import numpy as np
import pytest
from test_gui_touch import SHIFT_MM, one_search
from test_gui_widgets import pump_until
from touch_scenes import TABLE, write_scene

from er50_gui.controllers.operator_state import OperatorState
from er50_gui.controllers.program import ProgramState
from er50_gui.views.window import OperatorWindow

pytestmark = pytest.mark.display
TOUCHES, SHIFTS = ("Touches found (in the work object's frame)",
                   "Work-object shifts applied (in the work object's frame)")


@pytest.fixture
def window(xvfb_display, tmp_path):
    root = tkinter.Tk(screenName=xvfb_display.name)
    state = OperatorState("er50", "sim", poses_file=tmp_path / "poses.json",
                          scene=write_scene(tmp_path / "scene.json", SHIFT_MM))
    state.start()
    view = OperatorWindow(root, state, ["er50"], ["none", "sim"])
    pump_until(view, lambda: view.usable_after_s is not None and state.runner.ready, 60)
    yield view
    view.close()
    gc.collect()


def run_to_end(view):
    program = view.state.program
    buttons = {b.cget("text"): b for b in _buttons(view.program_tab)}
    buttons["Run"].invoke()
    pump_until(view, lambda: program.run_id and program.state is ProgramState.IDLE
               and not view.state.runner.busy and program._reported, 60)
    return program._engine.result


def test_the_sensor_tab_shows_the_touches_the_engine_found(window, tmp_path, xvfb_display,
                                                             artifacts_dir):
    view, state = window, window.state
    path = tmp_path / "touch.weld"
    path.write_text(one_search(speed=20, start_x=70))
    view.tools_tabs.select(view.program_tab)
    assert state.program.open(path)
    result = run_to_end(view)
    assert result.ok, result.message
    view.tools_tabs.select(view.sensor_tab)
    touches = state.program.touches
    pump_until(view, lambda: len(view.sensor_view.shown().get(TOUCHES, ())) == 1)
    shown = view.sensor_view.shown()
    (row,) = shown[TOUCHES]
    assert row[:2] == ("sx", "table")
    # What is shown is what was found: the engine's touch in the table's frame, 0.001 mm.
    found = touches["sx"]
    local = (np.linalg.inv(TABLE) @ np.append(found.found, 1.0))[:3]
    np.testing.assert_allclose([float(v) for v in row[2:5]], local * 1000, atol=1e-3)
    offset = (found.found - found.nominal) @ [1, 0, 0]
    assert float(row[5]) == pytest.approx(offset * 1000, abs=1e-3)
    assert float(row[5]) == pytest.approx(SHIFT_MM[0], abs=0.05)  # the scene's displacement
    (shift,) = shown[SHIFTS]
    assert shift[:2] == ("table", "7")
    np.testing.assert_allclose([float(v) for v in shift[2:]], [*SHIFT_MM, 0, 0, 0], atol=0.05)
    # The 3D view: the found point as a marker, the corrected table's frame at its origin.
    view.view_tabs.select(view.scene_tab)
    view.root.update()
    np.testing.assert_allclose(np.array(view.scene.found_points.get_data_3d()).T,
                               [found.found * 1000], atol=1e-6)
    origin = view.scene.sensed_segments[0, 0]
    np.testing.assert_allclose(origin, (TABLE[:3, 3] + np.array(SHIFT_MM) / 1000) * 1000,
                               atol=0.05)
    view.tools_tabs.select(view.sensor_tab)
    view.root.update()
    xvfb_display.screenshot(artifacts_dir / "sensor_tab.png")

    # The next run is stopped during its search: a controlled stop, the arc off, the tab
    # cleared (it shows the current run's touches: none).
    view.tools_tabs.select(view.program_tab)
    buttons = {b.cget("text"): b for b in _buttons(view.program_tab)}
    buttons["Run"].invoke()
    pump_until(view, lambda: state.runner.running_label == "program line 6"
               and (state.runner.samples_passed or 0) > 20, 60)
    view.stop_button.invoke()  # the top bar's STOP
    pump_until(view, lambda: state.program.state is ProgramState.IDLE
               and not state.runner.busy and state.program._reported, 60)
    result = state.program._engine.result
    assert result.status.value == "stopped" and result.line == 6, result.message
    assert result.stop is not None and state.program.arc == 0
    pump_until(view, lambda: view.sensor_view.shown()[TOUCHES] == [])
    assert view.sensor_view.shown()[SHIFTS] == []
    assert len(view.scene.found_points.get_data_3d()[0]) == 0


def _buttons(widget):
    for child in widget.winfo_children():
        if child.winfo_class() == "TButton":
            yield child
        yield from _buttons(child)
