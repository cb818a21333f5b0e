"""The deadman heartbeat in the real window under Xvfb, on the real sim in its own process.

The event loop is stalled for 1.5 s by an ``after`` callback that sleeps, while a
hold-to-run control is held (the control's release could not be taken then): the
side that moves lets go on its own once the window's beats are older than
:data:`~er50_gui.controllers.deadman.TIMEOUT_S` (300 ms). Bounds: the let-go
comes after the last beat plus the timeout (the last beat at most one 50 ms beat
before the stall), heard within a guiding period (10 ms), a batch (20 ms) and a turn
of the worker later; the arm at rest within 0.5 s of the stall's start, not 1.5 s (the
timeout plus the stop: guiding's exponential one, M / D = 50 ms, leaves at most 1 mm
of its 12 mm to go by then; a program's pause, within the joints' acceleration limits
from T1's speed, has ended, the arc out as it began); nothing moves after.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from gui_testing import pump

from er50_gui.controllers.deadman import BEAT_S, TIMEOUT_S
from er50_gui.controllers.operator_state import OperatorState
from er50_gui.controllers.program import ProgramState
from motion.admittance import AdmittanceParams
from motion.speed_cap import T1_TCP_SPEED_M_S, OperatingMode
from outputs.hand_guiding import PERIOD_S
from units import pose_to_operator

STALL_S = 1.5
AT_REST_WITHIN_S = 0.5  # of the stall's start
LATE_S = 0.05  # a guiding period, a progress batch, a worker's turn on a loaded machine
ATTEMPTS = 5  # presses, when the machine's load (not the test) stalls the loop first

pytestmark = pytest.mark.display


@pytest.fixture(scope="module")
def window(xvfb_display, tmp_path_factory):
    import gc
    import tkinter

    from er50_gui.views.window import OperatorWindow

    folder = tmp_path_factory.mktemp("deadman")
    root = tkinter.Tk(screenName=xvfb_display.name)
    state = OperatorState("er50", "sim", poses_file=folder / "poses.json")
    state.start()
    view = OperatorWindow(root, state, ["er50", "leg"], ["none", "sim"])
    pump(view, lambda: view.usable_after_s is not None and state.runner.ready)
    pump(view, lambda: not any(t.name == "er50-warm-up" for t in threading.enumerate()))
    assert state.runner.set_mode(OperatingMode.T1)
    view.folder = folder
    yield view
    view.close()
    gc.collect()  # the Tk objects collected here, not on a worker thread in a later test


def released_by_load(view, control) -> None:
    """The machine's load stalled the loop past the timeout before the test's stall (said
    in the log; seen at a load of 7 on 2 CPUs): let go, wait for rest, try again."""
    assert "The window stopped answering for " in " ".join(view.state.log.tail(6))
    control.event_generate("<ButtonRelease-1>")
    pump(view, lambda: not view.state.runner.busy)


def stall(view) -> float:
    """The event loop stalled for STALL_S by one of its own callbacks; when it began."""
    began = []

    def busy():
        began.append(time.monotonic())
        time.sleep(STALL_S)

    view.root.after(0, busy)
    pump(view, lambda: began)  # returns once the stall has ended
    return began[0]


def said_the_stall(state) -> str:
    """The operator log's last word on a stall, its gap checked against the stall's."""
    text = [e.text for e in state.log.entries
            if e.text.startswith("The window stopped answering for ")][-1]
    gap_ms = float(text.split(" for ")[1].split(" ms")[0])
    assert 1000 * STALL_S <= gap_ms <= 1000 * (STALL_S + 0.3)
    return text


def test_guide_held_through_a_stalled_window_lets_go_and_stays_let_go(window):
    view, state = window, window.state
    panel, output = view.guide_view, state.runner.output
    for key, value in zip(("fx", "fy", "fz"), (0, 80, 60), strict=True):
        panel.rows[key].set_text(f"{value:g}")
    pump(view, lambda: panel.guide_button.instate(["!disabled"]))
    heard = []  # (when the worker heard it [monotonic s], GuideSample)
    guide = output.guide

    def guide_heard(*args, on_sample=None, **kwargs):
        def on(sample, reading):
            heard.append((time.monotonic(), sample))
            on_sample(sample, reading)
        return guide(*args, on_sample=on, **kwargs)

    output.guide = guide_heard  # the test listens beside the controller
    outcomes = []
    state.runner.motion_listeners.append(outcomes.append)
    try:
        for _ in range(ATTEMPTS):
            panel.guide_button.event_generate("<ButtonPress-1>")  # held through the stall
            pump(view, lambda: not state.guide.guiding or state.guide.reading is not None
                 and state.guide.reading.speed_mm_s > 200.0)
            if state.guide.guiding:
                break
            released_by_load(view, panel.guide_button)
            heard.clear()
            outcomes.clear()
        else:
            pytest.fail(f"the loop stalled past the timeout at each of {ATTEMPTS} presses")
        last_beat = state.runner.deadman.last_beat_s
        began = stall(view)
        pump(view, lambda: not state.runner.moving)
    finally:
        del output.guide
    assert began - last_beat <= BEAT_S + LATE_S
    # When the worker heard each sample (monotonic): a sample is heard after it was sent,
    # within a batch (and a turn of the worker). The child lets go past the timeout, so
    # the first sample not pushed is heard after it.
    at = np.array([when for when, _ in heard])
    pushed = np.array([sample.pushed for _, sample in heard])
    first = int(np.argmin(pushed))  # the first sample the hand did not push
    assert pushed[:first].all() and not pushed[first:].any()
    let_go = at[first]
    assert last_beat + TIMEOUT_S <= let_go <= last_beat + TIMEOUT_S + LATE_S
    # Then the law's exponential stop (time constant M / D = 50 ms): its travel within the
    # bound test_gui_guide.py derives, and 0.5 s after the stall began at most 1 mm of it
    # left, its exponential tail (the 1.5 s stall at 237 mm/s would have been 355 mm); its
    # end (under 0.1 mm/s) within the stall.
    tcp = np.array([sample.tcp_m for _, sample in heard])
    travel = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(tcp, axis=0), axis=1))]
    params = AdmittanceParams()
    bound = T1_TCP_SPEED_M_S * (params.mass_kg / params.damping_n_s_m + 2 * PERIOD_S)
    assert travel[-1] - travel[first] <= bound
    sent_by = at <= began + AT_REST_WITHIN_S  # heard by then: sent by then
    assert travel[-1] - travel[sent_by][-1] <= 1e-3
    assert at[-1] < began + STALL_S and heard[-1][1].speed_m_s < 1e-3
    (outcome,) = outcomes
    assert "after the hand let go" in outcome.message
    assert "released (Guide)" in said_the_stall(state)
    assert not state.guide.guiding and not state.runner.deadman.held()
    held = state.runner.q.copy()  # the button still down: no push again
    pump(view, lambda: True)
    time.sleep(0.2)
    pump(view, lambda: True)
    assert not state.runner.moving
    np.testing.assert_allclose(state.runner.output.measured_q(), held, atol=1e-4)
    panel.guide_button.event_generate("<ButtonRelease-1>")
    view.root.update()


def test_a_t1_program_held_by_the_enabling_key_pauses_when_the_window_stalls(window):
    view, state = window, window.state
    model, program, output = state.runner.model, state.program, state.runner.output
    xyz, rpy = pose_to_operator(model.fk(state.runner.q))
    goal = [xyz[0], xyz[1] - 300.0, xyz[2], *rpy]
    path = view.folder / "seam.weld"
    path.write_text("arc on schedule=2\nmovel p=[" + ", ".join(f"{v:.4f}" for v in goal)
                    + "] speed=250\narc off\n")
    for _ in range(ATTEMPTS):
        assert program.open(path)
        view.hold_button.event_generate("<ButtonPress-1>")  # held through the stall
        view.root.update()
        assert state.runner.enabled
        assert program.run()
        pump(view, lambda: program.state is ProgramState.PAUSED
             or (state.runner.samples_passed or 0) > 30)
        if program.state is not ProgramState.PAUSED:
            break
        released_by_load(view, view.hold_button)
        program.stop()
        pump(view, lambda: not state.runner.busy)
    else:
        pytest.fail(f"the loop stalled past the timeout at each of {ATTEMPTS} runs")
    assert program.arc == 2
    last_beat = state.runner.deadman.last_beat_s
    began = stall(view)
    pump(view, lambda: program.state is ProgramState.PAUSED and not state.runner.busy)
    delivered = output.delivery_times  # the stream's samples, on the monotonic clock
    assert began - last_beat <= BEAT_S + LATE_S
    assert delivered[-1] - began <= AT_REST_WITHIN_S  # at rest within 0.5 s, not 1.5 s
    assert delivered[-1] >= last_beat + TIMEOUT_S  # and not before the timeout
    arc_off = program.events[-1]  # put out by the worker as it stopped, not 1.5 s later
    assert (arc_off.kind, arc_off.value) == ("arc", 0) and program.arc == 0
    arc_off_at = program._engine.t0 + arc_off.t_s
    assert last_beat + TIMEOUT_S <= arc_off_at <= last_beat + TIMEOUT_S + LATE_S
    assert "released (the enabling key)" in said_the_stall(state)
    assert not state.runner.enabled  # the key is still down: it must be pressed again
    held = state.runner.q.copy()
    time.sleep(0.2)
    pump(view, lambda: True)
    assert not state.runner.moving and program.state is ProgramState.PAUSED
    np.testing.assert_allclose(output.measured_q(), held, atol=1e-4)
    view.hold_button.event_generate("<ButtonRelease-1>")
    view.root.update()
    program.stop()
    pump(view, lambda: not state.runner.busy)
