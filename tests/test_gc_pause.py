"""The collector's pause around parsing, resolving and planning (gc_pause): off inside,
restored as found when the last open pause closes, whatever thread, nesting or error."""

import gc
import threading

import pytest

import gc_pause
from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import parse_program


@pytest.fixture(autouse=True)
def collector_restored():
    was = gc.isenabled()
    yield
    (gc.enable if was else gc.disable)()


@pytest.mark.parametrize("enabled", [True, False])
def test_a_pause_turns_the_collector_off_and_restores_its_state(enabled):
    (gc.enable if enabled else gc.disable)()
    with gc_pause.paused():
        assert not gc.isenabled()
        with gc_pause.paused():
            assert not gc.isenabled()
        assert not gc.isenabled()  # the outer pause still open
    assert gc.isenabled() is enabled


def test_an_error_inside_still_restores_the_collector():
    gc.enable()
    with pytest.raises(ValueError), gc_pause.paused():
        raise ValueError("inside")
    assert gc.isenabled()


def test_pauses_overlapping_in_two_threads_end_with_the_collector_on():
    gc.enable()
    inside, release = threading.Event(), threading.Event()

    def other():
        with gc_pause.paused():
            inside.set()
            release.wait(10)

    thread = threading.Thread(target=other)
    with gc_pause.paused():
        thread.start()
        assert inside.wait(10)
    assert not gc.isenabled()  # the other thread's pause is open
    release.set()
    thread.join(10)
    assert gc.isenabled()


def test_parse_resolve_and_plan_run_paused_and_leave_it_on(er50, monkeypatch):
    from programs.cell import parse_cell

    seen = []
    real = gc_pause.paused

    def watching():
        seen.append(gc.isenabled())
        return real()

    gc.enable()
    monkeypatch.setattr(gc_pause, "paused", watching)
    text = "speed 100\nmovej p=[1200, 0, 900, 180, 0, 180]\nmovel p=[1200, 50, 900, 180, 0, 180]\n"
    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, parse_cell({}, "cell"))
    assert plan_program(er50, program, er50.home).ok
    assert seen == [True, True, True]  # each entered from outside a pause
    assert gc.isenabled()
