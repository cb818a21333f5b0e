"""The Tk view's wiring, in this process on the virtual screen: widgets render the controllers.

As IDLE tests its dialogs, buttons are invoked and events generated on the
real widgets; the fake output and the virtual clock of the controller tests
keep motions instant. What is checked is what the operator sees: the form's
rows, the error beside a field, the table, the bars, the pose list, the plots.
"""

from __future__ import annotations

import gc
import time
import tkinter

import numpy as np
import pytest
from test_gui_controllers import VirtualClock, make_fake, type_fk_of

from er50_gui.operator_controller import OperatorController
from er50_gui.tk_window import OperatorWindow
from units import deg_to_rad

pytestmark = pytest.mark.display


@pytest.fixture
def window(xvfb_display, tmp_path):
    clock = VirtualClock()
    root = tkinter.Tk(screenName=xvfb_display.name)
    operator = OperatorController("er50", "sim", clock=clock, sleep=clock.sleep,
                                  make_output=make_fake)
    operator.start()
    view = OperatorWindow(root, operator, tmp_path / "poses.json", ["er50", "leg"],
                          ["none", "sim"])
    view.clock = clock
    pump_until(view, lambda: view.usable_after_s is not None)
    yield view
    view.close()
    gc.collect()  # collect the Tk objects here, not on a worker thread in a later test


def pump_until(view, condition, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, view.operator.status_line
        view.root.update()
        time.sleep(0.005)
    view.root.update()


def idle(view):
    return lambda: view.operator.ready and not view.operator.moving


def type_into_form(view, q):
    type_fk_of(view.operator, q)
    for key, entry in view.entries.items():
        entry.delete(0, "end")
        entry.insert(0, view.operator.texts.get(key, ""))


def test_the_form_the_table_and_the_live_state(window):
    assert window.root.title() == "ER50 Controller: ER50-C20"
    window.entries["x"].delete(0, "end")
    window.entries["x"].insert(0, "abc")
    window.solve_button.invoke()
    window.root.update()
    assert window.entry_errors["x"].cget("text") == "'abc' is not a number"
    assert window.status_label.cget("text").startswith("Not moved; fix the marked fields.")
    q_goal = deg_to_rad([20, -40, 160, 30, 50, -20])
    type_into_form(window, q_goal)
    window.solve_button.invoke()
    window.root.update()
    assert window.entry_errors["x"].cget("text") == ""
    rows = window.table.get_children()
    assert len(rows) == len(window.operator.ik.solutions)
    assert window.table.selection() == (str(window.operator.ik.best),)
    assert "manipulability" in window.selection_label.cget("text")
    window.move_button.invoke()
    pump_until(window, idle(window))
    for (value, _bar, _marker), q in zip(window.bars, np.degrees(q_goal), strict=True):
        assert value.cget("text").split()[0] == f"{q:.2f}"
    assert "MoveJ: Sent" in window.log_text.get("1.0", "end")


def test_escape_stops_a_move(window):
    clock = window.clock
    type_into_form(window, deg_to_rad([80, -30, 150, 0, 40, 0]))
    window.solve_button.invoke()
    clock.arm(gate_at_s=0.3)
    window.move_button.invoke()
    assert clock.reached.wait(30)
    window.entries["x"].event_generate("<Escape>")
    clock.release()
    pump_until(window, idle(window))
    assert "Stopped by the operator" in window.status_label.cget("text")


def test_named_poses_in_the_list(window, tmp_path):
    from motion.pose_store import PoseStore

    model = window.operator.model
    PoseStore(tmp_path / "poses.json").save(model.name, "saved earlier", model.home,
                                            model.fk(model.home))
    assert window.pose_list.size() == 0  # the file is read when the poses are shown
    window.tools_tabs.select(1)
    pump_until(window, lambda: window.pose_list.size() == 1)
    assert window.pose_list.get(0) == "saved earlier"
    window.pose_name.insert(0, "above seam")
    window._save_pose()
    pump_until(window, lambda: window.pose_list.size() == 2)
    assert window.pose_list.get(1) == "above seam"
    window.pose_list.selection_set(0)
    window._delete_pose()
    pump_until(window, lambda: window.pose_list.size() == 1)
    window.pose_list.selection_set(0)
    window.pose_name.delete(0, "end")
    window.pose_name.insert(0, "seam start")
    window._rename_pose()
    pump_until(window, lambda: window.pose_list.get(0) == "seam start")
    window.pose_list.selection_set(0)
    window._delete_pose()
    pump_until(window, lambda: window.pose_list.size() == 0)


def test_switching_to_the_leg_adapts_the_form_jog_and_bars(window):
    window._choose_robot("leg")
    pump_until(window, lambda: window.operator.model.name == "leg" and window.operator.ready)
    pump_until(window, lambda: window._model is window.operator.model)
    assert window.root.title() == "ER50 Controller: leg"
    shown = [key for key, (label, _e, _m) in window.entry_rows.items() if label.winfo_manager()]
    assert shown == ["x", "y", "z"]
    assert len(window.bars) == 3
    assert window.step_box.winfo_manager() == "pack"
    window.paths.generate_steps(80, 30, 1.0)
    window.paths.replay()
    pump_until(window, idle(window))
    window.view_tabs.select(1)
    pump_until(window, lambda: window._plotted is window.operator.last_trajectory)
    assert len(window.plot_figure.axes) == 2
    assert window.path_progress.cget("value") == pytest.approx(1.0)
