"""The Tk views in this process on the virtual screen: what the operator sees, and where.

As IDLE tests its dialogs, buttons are invoked and events generated on the
real widgets; the fake output and the virtual clock of tests/gui_testing.py
keep motions instant. Checked: the form's marks, the table, the bars, the
pose list with its questions, a robot change, and the layout: at 1280 x 720
and 1024 x 700 every control can be brought into view, and texts that change
never move the controls around them.
"""

from __future__ import annotations

import gc
import time
import tkinter
from tkinter import ttk

import numpy as np
import pytest
from gui_testing import VirtualClock, make_fake, type_fk_of

from er50_gui.controllers.operator_state import OperatorState
from er50_gui.views.window import OperatorWindow
from units import deg_to_rad

pytestmark = pytest.mark.display

CONTROL_CLASSES = ("TButton", "Button", "TEntry", "TCombobox", "TRadiobutton", "Treeview",
                   "Listbox", "TCheckbutton")


def open_window(display, tmp_path, robot="er50", lab_cache=None) -> OperatorWindow:
    clock = VirtualClock()
    root = tkinter.Tk(screenName=display.name)
    state = OperatorState(robot, "sim", clock=clock, sleep=clock.sleep, make_output=make_fake,
                          poses_file=tmp_path / "poses.json", lab_cache=lab_cache)
    state.start()
    view = OperatorWindow(root, state, ["er50", "leg"], ["none", "sim"])
    view.clock = clock
    pump_until(view, lambda: view.usable_after_s is not None)
    return view


@pytest.fixture
def window(xvfb_display, tmp_path):
    view = open_window(xvfb_display, tmp_path)
    yield view
    view.close()
    gc.collect()  # collect the Tk objects here, not on a worker thread in a later test


def pump_until(view, condition, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, view.state.log.status_line
        view.root.update()
        time.sleep(0.005)
    view.root.update()


def idle(view):
    return lambda: view.state.runner.ready and not view.state.runner.moving


def type_into_form(view, q):
    type_fk_of(view.state, q)
    view.target_view.fill()


def test_the_form_the_table_and_the_live_state(window):
    assert window.root.title() == "ER50 Controller: ER50-C20"
    rows = window.target_view.rows
    rows["x"].entry.delete(0, "end")
    rows["x"].entry.insert(0, "abc")
    window.target_view.solve_button.invoke()
    window.root.update()
    assert rows["x"].error.cget("text") == "'abc' is not a number"
    assert str(rows["x"].entry.cget("style")) == "Marked.TEntry"
    assert window.status_label.cget("text").startswith("Not solved; fix the marked fields.")
    q_goal = deg_to_rad([20, -40, 160, 30, 50, -20])
    type_into_form(window, q_goal)
    window.target_view.solve_button.invoke()
    window.root.update()
    assert rows["x"].error.cget("text") == ""
    table = window.solutions_view.table
    assert len(table.get_children()) == len(window.state.target.view.rows)
    assert table.selection() == (str(window.state.target.selected),)
    assert table.set(table.get_children()[0], "#") == "1"  # numbered from 1
    assert list(table["columns"][1:7]) == list(window.state.runner.model.joint_names)
    assert "manipulability" in window.solutions_view.selection_label.cget("text")
    window.target_view.move_button.invoke()
    pump_until(window, idle(window))
    for (value, _bar, _marker), q in zip(window.live_view.bars, np.degrees(q_goal), strict=True):
        assert value.cget("text").split()[0] == f"{q:.3f}"
    assert "MoveJ to solution 1: done." in window.log_text.get("1.0", "end")


def test_escape_stops_a_move(window):
    clock = window.clock
    type_into_form(window, deg_to_rad([80, -30, 150, 0, 40, 0]))
    window.target_view.solve_button.invoke()
    clock.arm(gate_at_s=0.3)
    window.target_view.move_button.invoke()
    assert clock.reached.wait(30)
    window.target_view.rows["x"].entry.event_generate("<Escape>")
    clock.release()
    pump_until(window, idle(window))
    assert "stopped; the robot holds its position" in window.status_label.cget("text")


def test_named_poses_ask_before_replacing_or_deleting(window, tmp_path):
    from programs.pose_store import PoseStore

    model = window.state.runner.model
    PoseStore(tmp_path / "poses.json").save(model.name, "saved earlier", model.home,
                                            model.fk(model.home))
    poses = window.poses_view
    assert poses.list.size() == 0  # the file is read when the poses are shown
    window.tools_tabs.select(window.poses_tab)
    pump_until(window, lambda: poses.list.size() == 1)
    asked = []
    answers = iter([False, True, True])

    def answer(confirmation):
        asked.append(confirmation.question)
        return next(answers) and confirmation.confirm()

    poses.ask = answer
    poses.name.insert(0, "saved earlier")
    poses.buttons["Save current as name"].invoke()  # asked, "no": nothing replaced
    assert asked and "Replace it with the current pose?" in asked[-1]
    poses.list.selection_set(0)
    poses.buttons["Delete..."].invoke()  # asked, "yes"
    assert "Delete the pose 'saved earlier'" in asked[-1]
    pump_until(window, lambda: poses.list.size() == 0)
    assert str(poses.buttons["Undo delete"].cget("state")) != "disabled"
    poses.buttons["Undo delete"].invoke()
    pump_until(window, lambda: poses.list.size() == 1)
    assert poses.list.get(0) == "saved earlier"
    poses.list.selection_set(0)
    assert poses.list.cget("selectbackground") == "#1565c0"  # the selected row is visible


def test_switching_to_the_leg_adapts_every_panel(window):
    type_into_form(window, window.state.runner.model.home)
    window.solve()
    pump_until(window, lambda: window.solutions_view.table.get_children())
    window._choose_robot("leg")
    pump_until(window, lambda: window.state.runner.model.name == "leg" and
               window.state.runner.ready)
    pump_until(window, lambda: window._model is window.state.runner.model)
    assert window.root.title() == "ER50 Controller: leg"
    assert list(window.target_view.rows) == ["x", "y", "z"]
    assert len(window.live_view.bars) == 3
    table = window.solutions_view.table
    assert list(table["columns"][1:4]) == list(window.state.runner.model.joint_names)
    window._render()
    assert table.get_children() == ()  # the ER50's rows went with it, as the state says
    assert window.state.state_dict()["solutions"] is None
    assert window.path_view.step_box.winfo_manager() == "pack"
    window.state.path.generate_steps({"length": "80", "height": "30", "duration": "1"})
    window.state.path.replay()
    pump_until(window, idle(window))
    window.view_tabs.select(window.plots_tab)
    pump_until(window, lambda: window._plotted is window.state.runner.last_trajectory)
    assert len(window.plot_figure.axes) == 2
    assert window.path_view.progress.cget("value") == pytest.approx(1.0)


# ---------------------------------------------------------------- layout
def _controls(widget):
    for child in widget.winfo_children():
        if child.winfo_class() in CONTROL_CLASSES:
            yield child
        yield from _controls(child)


def _inside(widget, area) -> bool:
    x, y = widget.winfo_rootx() - area.winfo_rootx(), widget.winfo_rooty() - area.winfo_rooty()
    return (x >= 0 and y >= 0 and x + widget.winfo_width() <= area.winfo_width()
            and y + widget.winfo_height() <= area.winfo_height())


def _under(widget, ancestor) -> bool:
    return str(widget).startswith(str(ancestor) + ".")


def _unreachable(view) -> list[str]:
    """Controls of the shown tabs that lie outside the window even when scrolled to."""
    root = view.root
    root.update()
    missing = []
    for control in _controls(root):
        if not control.winfo_ismapped():
            continue  # on a tab not shown
        viewport = root
        if _under(control, view.left.inner):
            view.left.show(control)
            root.update()
            viewport = view.left.canvas  # what the scrolled column shows of it
        if not (_inside(control, root) and _inside(control, viewport)) or \
                control.winfo_width() < 8 or control.winfo_height() < 8:
            missing.append(f"{control.winfo_class()} {control} at "
                           f"{control.winfo_rootx() - root.winfo_rootx()},"
                           f"{control.winfo_rooty() - root.winfo_rooty()} "
                           f"{control.winfo_width()}x{control.winfo_height()}")
    return missing


@pytest.mark.parametrize("size", [(1280, 720), (1024, 700)])
@pytest.mark.parametrize("robot", ["er50", "leg"])
def test_every_control_can_be_reached_at_small_sizes(xvfb_display, tmp_path, artifacts_dir,
                                                    size, robot):
    view = open_window(xvfb_display, tmp_path, robot)
    try:
        view.root.geometry(f"{size[0]}x{size[1]}+0+0")
        pump_until(view, lambda: (view.root.winfo_width(), view.root.winfo_height()) == size)
        missing = []
        for tools in (view.jog_tab, view.poses_tab, view.path_tab, view.program_tab):
            view.tools_tabs.select(tools)
            for views in (view.scene_tab, view.plots_tab, view.kinematics_tab):
                view.view_tabs.select(views)
                missing += _unreachable(view)
        assert not missing, "\n".join(sorted(set(missing)))
        for always in (view.stop_button, view.activity_label, view.status_label):
            assert _inside(always, view.root)  # never scrolled away
        view.tools_tabs.select(view.jog_tab)
        view.view_tabs.select(view.scene_tab)
        view.root.update()
        xvfb_display.screenshot(artifacts_dir / f"window_{robot}_{size[0]}x{size[1]}.png")
    finally:
        view.close()
        gc.collect()


def test_changing_texts_never_move_the_controls(window):
    path_view, root = window.path_view, window.root
    window.tools_tabs.select(window.path_tab)
    root.update()
    before = (path_view.label.winfo_height(), window.live_view.bars[0][1].winfo_rootx(),
              window.target_view.move_button.winfo_rootx())
    state = window.state
    state.log.say(state.log.status_level, "x " * 400)
    path_view.label.show("A very long path status " * 30)
    assert path_view.label.tooltip.text.startswith("A very long path status")  # all of it
    type_into_form(window, deg_to_rad([20, -40, 160, 30, 50, -20]))
    window.target_view.solve_button.invoke()
    window.target_view.move_button.invoke()
    pump_until(window, idle(window))
    root.update()
    after = (path_view.label.winfo_height(), window.live_view.bars[0][1].winfo_rootx(),
             window.target_view.move_button.winfo_rootx())
    assert after == before
    assert isinstance(window.solutions_view.table, ttk.Treeview)
