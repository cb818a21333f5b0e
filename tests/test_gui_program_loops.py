"""The Program tab with a program of loops: the listing follows the running source line, the
engine keys each run of a line apart, and the from-line refuses a line inside a loop."""

from __future__ import annotations

import pytest
from gui_testing import VirtualClock, started
from test_gui_program import settle, write_program

from er50_gui.controllers.operator_log import Level
from er50_gui.controllers.program import ProgramState
from programs.language.structure import listing_line

LOOP = ("speed 200\nzone fine\nfor i from 1 to 2\n  movel p={a}\n"
        "  waitdi di=part value=1 timeout=30\n  movel p={c}\nendfor\n")


@pytest.fixture
def arm():
    clock = VirtualClock()
    state = started(clock=clock)
    yield state, clock
    state.close()


def test_the_listing_highlights_the_source_line_run_inside_a_loop(arm, tmp_path):
    state, clock = arm
    program = state.program
    path, _ = write_program(tmp_path, state.runner.model, LOOP)
    assert program.open(path)
    assert program.run()
    settle(state, clock, until=lambda: program.state is ProgramState.WAITING)
    assert program.current_line == 5  # the waitdi's line, in its first pass
    assert program.state_dict()["line"] == 5
    assert program.set_input("part", 1)
    settle(state, clock)
    assert program.state is ProgramState.IDLE and "Program completed" in state.log.status_line
    keys = [e.line for e in program.events]
    # keyed by place: speed 1, zone 2, then movel, waitdi, movel per pass (3-5, 6-8)
    assert keys == [4, 7]
    assert [listing_line(program.program, k) for k in keys] == [5, 5]


def test_a_from_line_inside_a_loop_is_refused_with_the_reason(arm, tmp_path):
    state, _ = arm
    program = state.program
    path, _ = write_program(tmp_path, state.runner.model, LOOP)
    assert program.open(path)
    program.from_line = 4
    assert not program.check()
    errors = [e.text for e in state.log.entries if e.level is Level.ERROR]
    assert "inside the for loop of lines 3-7" in errors[-1], errors
