"""The Program tab in a real window: open, check, run with the current line highlighted, edits."""

from __future__ import annotations

import gc
import threading

import pytest
from test_gui_widgets import open_window, pump_until

from er50_gui.controllers.program import ProgramState
from er50_gui.views.program_view import CURRENT_COLOUR
from units import pose_to_operator

pytestmark = pytest.mark.display


def test_open_check_run_and_touch_up_from_the_tab(xvfb_display, tmp_path, artifacts_dir):
    view = open_window(xvfb_display, tmp_path)
    try:
        model = view.state.runner.model
        xyz, rpy = pose_to_operator(model.fk(model.home))
        pose = "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + 80, xyz[2], *rpy)) + "]"
        program_file = tmp_path / "tab.weld"
        program_file.write_text(f"speed 200\nmovel p={pose}\nset do=clamp value=1\n")
        view.tools_tabs.select(view.program_tab)
        program = view.state.program
        assert program.open(program_file)
        pump_until(view, lambda: view.program_view.listing.size() == 3)
        assert view.program_view.listing.get(1).strip().startswith("2  movel p=[")
        view.program_view.from_line.insert(0, "2")
        buttons = {b.cget("text"): b for b in _buttons(view.program_tab)}
        buttons["Run"].invoke()
        pump_until(view, lambda: program.state is ProgramState.IDLE and program.events
                   and not view.state.runner.busy)
        assert program.outputs == {"clamp": 1} and program.current_line == 3
        pump_until(view, lambda: view.program_view.listing.itemcget(2, "background")
                   == CURRENT_COLOUR)
        view.program_view.listing.selection_set(1)
        view.program_view.listing.event_generate("<<ListboxSelect>>")
        pump_until(view, lambda: program.current_line == 2)
        def answer_yes():  # the operator reads the question and says yes
            xvfb_display.run("xdotool", "search", "--sync", "--name", "Touch up",
                             timeout_s=30)
            xvfb_display.run("xdotool", "key", "Return")

        answering = threading.Thread(target=answer_yes)
        answering.start()
        buttons["Touch up"].invoke()  # asks; returns once answered
        answering.join(30)
        pump_until(view, lambda: "Touched up line 2" in " ".join(
            e.text for e in view.state.log.entries[-5:]) and not view.state.runner.busy)
        assert program_file.read_text().splitlines()[1] != f"movel p={pose}"
        view.root.update()
        xvfb_display.screenshot(artifacts_dir / "program_tab.png")
    finally:
        view.close()
        gc.collect()


def _buttons(widget):
    for child in widget.winfo_children():
        if child.winfo_class() == "TButton":
            yield child
        yield from _buttons(child)
