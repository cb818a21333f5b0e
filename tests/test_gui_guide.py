"""Hand guiding from the window's controllers on the real sim, in its own process.

The window's default output (PyBullet in a child process) guides: the
simulated hand pushes the TCP while Guide is held, the child runs the same
hand-guiding loop as ``main.py guide`` (sensor, admittance, gate), and what the
state shows is checked against the joints the simulation measures. Numbers:
T1's 250 mm/s cap; a release rests within v0 M / D + one period (M / D =
20 kg / 400 N s/m = 50 ms; the period 10 ms), plus a period for the let-go to
reach the child; the pose stored by Record and Touch up within 0.01 mm of the
FK of the sim's measured joints.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from gui_testing import WAIT_S, pump

from er50_gui.controllers.motion_runner import MotionStatus
from er50_gui.controllers.operator_state import OperatorState
from er50_gui.controllers.poses import Confirmation
from motion.admittance import AdmittanceParams
from motion.speed_cap import T1_TCP_SPEED_M_S, OperatingMode
from units import m_to_mm

PERIOD_S = 0.01
PUSH_N = (0.0, 80.0, 60.0)  # 100 N: settles at (100 - 5) / 400 = 237.5 mm/s


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    folder = tmp_path_factory.mktemp("guide")
    state = OperatorState("er50", "sim", poses_file=folder / "poses.json",
                          recordings_folder=folder / "rec")
    state.start()
    assert state.wait_idle(WAIT_S), state.log.status_line
    state.outcomes = []
    state.runner.motion_listeners.append(state.outcomes.append)
    yield state
    state.close()


@pytest.fixture
def t1(sim):
    assert sim.runner.set_mode(OperatingMode.T1)
    for key, value in zip(("fx", "fy", "fz"), PUSH_N, strict=True):
        sim.guide.set_text(key, f"{value:g}")
    sim.outcomes.clear()
    return sim


def poll_until(state, condition, timeout_s=WAIT_S):
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, state.log.status_line
        state.poll()
        time.sleep(0.005)


def guide_for(state, travel_mm: float):
    """Hold Guide until the TCP has moved ``travel_mm``, release, wait for rest."""
    start = np.array(state.state_dict()["tcp_mm"])
    assert state.guide.press(), state.log.status_line
    poll_until(state, lambda: state.guide.reading is not None and np.linalg.norm(
        np.array(state.guide.reading.tcp_mm) - start) >= travel_mm)
    state.guide.release()
    poll_until(state, lambda: not state.runner.moving)
    state.poll()
    return start


def measured_tcp_mm(state) -> np.ndarray:
    q = state.runner.output.measured_q()
    return m_to_mm(state.runner.model.fk(q)[:3, 3])


def test_guiding_moves_along_the_push_within_t1_and_rests_on_release(t1):
    state = t1
    start = guide_for(state, 60.0)
    (outcome,) = state.outcomes
    assert outcome.status is MotionStatus.COMPLETED, outcome.message
    assert "after the hand let go" in state.log.status_line
    tcp = outcome.delivered_tcp
    speeds = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / PERIOD_S
    assert speeds.max() <= T1_TCP_SPEED_M_S * (1 + 1e-6)
    assert speeds.max() > 0.9 * (100.0 - 5.0) / 400.0  # it reached the push's speed
    moved = m_to_mm(tcp[-1]) - start
    direction = np.array(PUSH_N) / np.linalg.norm(PUSH_N)
    assert moved @ direction / np.linalg.norm(moved) > 0.999  # along the push
    # Released: at rest within v0 M / D plus a period, and one more for the let-go's way.
    let_go = np.array(state.guide.let_go.tcp_mm)
    params = AdmittanceParams()
    bound = 1000 * T1_TCP_SPEED_M_S * (params.mass_kg / params.damping_n_s_m + 2 * PERIOD_S)
    after = m_to_mm(tcp[np.argmin(np.linalg.norm(m_to_mm(tcp) - let_go, axis=1)):])
    assert np.linalg.norm(np.diff(after, axis=0), axis=1).sum() <= bound
    # What the window shows is what the simulation measures.
    shown = state.state_dict()
    q_measured = state.runner.output.measured_q()
    np.testing.assert_allclose(np.radians(shown["joints_deg"]), q_measured, atol=1e-4)
    np.testing.assert_allclose(shown["tcp_mm"], measured_tcp_mm(state), atol=0.01)
    np.testing.assert_allclose(shown["guide"]["reading"]["tcp_mm"], shown["tcp_mm"],
                               atol=1e-3)
    assert shown["guide"]["guiding"] is False and shown["moving"] is False


def test_the_measured_wrench_is_shown_while_the_hand_pushes(t1):
    state = t1
    seen = []
    assert state.guide.press()
    poll_until(state, lambda: state.guide.reading is not None and (
        seen.append(state.guide.reading) or state.guide.reading.speed_mm_s > 230.0))
    reading = state.guide.reading
    state.guide.release()
    poll_until(state, lambda: not state.runner.moving)
    # Cruising at the push's speed: the sensor reads the hand's 100 N (in the flange frame,
    # so by magnitude) and its torque about the flange, r x F with r the TCP's offset from
    # the flange in the flange frame (the tool's translation).
    assert reading.pushed
    force = np.array(reading.force_n)
    assert np.linalg.norm(force) == pytest.approx(100.0, rel=0.02)
    offset = state.runner.model.spec.tool[:3, 3]
    np.testing.assert_allclose(reading.torque_nm, np.cross(offset, force), atol=0.05)
    assert state.guide.reading.speed_mm_s < 1.0  # and at rest after the release


def test_guide_is_refused_outside_t1_with_the_cli_s_sentence(sim):
    state = sim
    assert state.runner.set_mode(OperatingMode.AUTO)
    q = state.runner.q.copy()
    reason = state.guide.unavailable()
    assert reason == ("hand guiding runs in T1 only (manual reduced speed, 250 mm/s); "
                      "the mode is auto: choose T1")
    assert state.state_dict()["guide"]["unavailable"] == reason
    assert not state.guide.press()
    assert state.log.status_line == f"Not guided: H{reason[1:]}."
    assert not state.runner.moving
    np.testing.assert_array_equal(state.runner.q, q)


def test_a_marked_push_refuses_to_guide(t1):
    state = t1
    state.guide.set_text("fx", "abc")
    assert state.state_dict()["field_errors"]["fx"] == "'abc' is not a number"
    assert not state.guide.press() and not state.runner.moving
    state.guide.set_text("fx", "0")
    for key in ("fy", "fz"):
        state.guide.set_text(key, "2")  # 2.8 N: inside the deadband, it would not move
    assert set(state.guide.errors) == {"fx", "fy", "fz"}
    assert "deadband" in state.guide.errors["fx"]
    assert not state.guide.press()
    for key in ("fx", "fy", "fz"):
        state.guide.set_text(key, "300")  # 520 N: harder than hand guiding takes
    assert state.guide.errors["fz"] == "the push is 520 N: hand guiding allows up to 500 N"
    assert not state.guide.press() and not state.runner.moving


def test_record_and_touch_up_store_the_pose_the_sim_holds(t1):
    state = t1
    guide_for(state, 20.0)
    assert state.guide.record("taught") is True
    stored = state.poses.store.get("ER50-C20", "taught")
    np.testing.assert_allclose(m_to_mm(stored.tcp[:3, 3]), measured_tcp_mm(state), atol=0.01)
    before = m_to_mm(stored.tcp[:3, 3])
    question = state.guide.record("taught")  # the name exists: it asks first
    assert isinstance(question, Confirmation) and "Replace it" in question.question
    guide_for(state, 20.0)
    touch = state.guide.touch_up("taught")
    assert isinstance(touch, Confirmation)
    moved = np.linalg.norm(measured_tcp_mm(state) - before)
    said = float(touch.question.split(" It moves ")[1].split(" mm")[0])
    assert said == pytest.approx(moved, abs=0.051)  # to the 0.1 mm it says
    assert touch.confirm()
    stored = state.poses.store.get("ER50-C20", "taught")
    np.testing.assert_allclose(m_to_mm(stored.tcp[:3, 3]), measured_tcp_mm(state), atol=0.01)
    np.testing.assert_allclose(stored.joints, state.runner.output.measured_q(), atol=1e-5)
    assert not state.guide.touch_up("no such pose")


def test_guiding_is_recorded_with_the_flange_s_wrench(t1):
    from recording_reader import read_rosbags

    state = t1
    assert state.recording.start()
    guide_for(state, 20.0)
    state.recording.stop()
    (path,) = (state.recording.folder).iterdir()
    topics = read_rosbags(path)
    (outcome,) = state.outcomes
    sent = outcome.delivered_q
    commands = np.array([m.position for _, m in topics["/joint_commands"]])
    np.testing.assert_allclose(commands, sent, atol=1e-12)  # every guided sample, in order
    wrench = topics["/flange/wrench"]
    assert len(wrench) == len(topics["/joint_states"]) == len(sent)
    last = wrench[-1][1].wrench  # what the sensor read after the last sample, as shown
    reading = state.guide.reading
    np.testing.assert_allclose([last.force.x, last.force.y, last.force.z], reading.force_n,
                               atol=1e-12)
    np.testing.assert_allclose([last.torque.x, last.torque.y, last.torque.z],
                               reading.torque_nm, atol=1e-12)
    pushing = [np.linalg.norm([m.wrench.force.x, m.wrench.force.y, m.wrench.force.z])
               for _, m in wrench]
    assert max(pushing) == pytest.approx(100.0, rel=0.1)  # the hand's push, read


def test_stop_while_guiding_lets_go_and_the_arm_holds(t1):
    state = t1
    assert state.guide.press()
    poll_until(state, lambda: state.guide.reading is not None
               and state.guide.reading.speed_mm_s > 100.0)
    state.stop()  # Guide still held: STOP wins, the hand does not push again
    poll_until(state, lambda: not state.runner.moving)
    (outcome,) = state.outcomes
    assert outcome.status is MotionStatus.STOPPED
    assert state.log.status_line.endswith("stopped; the robot holds its position.")
    assert not state.guide.guiding
    held = state.runner.q.copy()
    time.sleep(0.1)
    state.poll()
    np.testing.assert_array_equal(state.runner.q, held)
    np.testing.assert_allclose(state.runner.output.measured_q(), held, atol=1e-4)


# ---------------------------------------------------------------- the panel, under Xvfb
@pytest.fixture
def window(xvfb_display, tmp_path):
    import gc
    import tkinter

    from er50_gui.views.window import OperatorWindow

    root = tkinter.Tk(screenName=xvfb_display.name)
    state = OperatorState("er50", "sim", poses_file=tmp_path / "poses.json")
    state.start()
    view = OperatorWindow(root, state, ["er50", "leg"], ["none", "sim"])
    pump(view, lambda: view.usable_after_s is not None and state.runner.ready)
    # The planner's warm-up (compiling kernels beside the loop) can starve the loop past
    # the deadman's timeout, which releases Guide (tests/test_gui_deadman.py): not here.
    pump(view, lambda: not any(t.name == "er50-warm-up" for t in threading.enumerate()))
    # This file's claims are guiding's; a loaded CI machine stalls the loop past the
    # deadman's 300 ms now and then (a 306 ms stall released Guide at load 5), which is the
    # deadman's own claim (tests/test_deadman.py, tests/test_gui_deadman.py): a longer
    # timeout here, still a deadman, the child letting go when the beats stop.
    state.runner.deadman.timeout_s = 2.0
    yield view
    view.close()
    gc.collect()  # the Tk objects collected here, not on a worker thread in a later test


def numbers(text: str) -> list[float]:
    import re

    return [float(v) for v in re.findall(r"-?\d+\.\d+", text)]


@pytest.mark.display
def test_the_jog_tab_s_guide_panel_guides_shows_records_and_stops(window):
    view, state = window, window.state
    panel = view.guide_view
    button = panel.guide_button
    assert state.runner.mode is OperatingMode.AUTO  # the sim starts in Auto: greyed out
    assert button.instate(["disabled"])
    assert panel.reason.cget("text").startswith("Hand guiding runs in T1 only")
    button.event_generate("<ButtonPress-1>")
    view.root.update()
    assert not state.runner.moving
    assert state.runner.set_mode(OperatingMode.T1)
    pump(view, lambda: button.instate(["!disabled"]))
    assert panel.reason.cget("text") == ""
    panel.rows["fz"].set_text("x")
    button.event_generate("<ButtonPress-1>")  # the fields as typed: one is not a number
    button.event_generate("<ButtonRelease-1>")
    pump(view, lambda: panel.rows["fz"].reason != "")
    assert str(panel.rows["fz"].entry.cget("style")) == "Marked.TEntry"
    assert not state.runner.moving and "Push Z" in state.log.status_line
    for key, value in zip(("fx", "fy", "fz"), PUSH_N, strict=True):
        panel.rows[key].set_text(f"{value:g}")
    start = np.array(state.state_dict()["tcp_mm"])
    outcomes = []
    state.runner.motion_listeners.append(outcomes.append)
    button.event_generate("<ButtonPress-1>")  # held ...
    pump(view, lambda: state.guide.reading is not None and np.linalg.norm(
        np.array(state.guide.reading.tcp_mm) - start) >= 40.0)
    pushed = numbers(panel.wrench.cget("text"))  # the wrench shown while guiding
    assert np.linalg.norm(pushed[:3]) == pytest.approx(100.0, abs=3.0)
    button.event_generate("<ButtonRelease-1>")  # ... and released
    pump(view, lambda: not state.runner.moving)
    view.root.update()
    shown = numbers(panel.live.cget("text"))[:3]
    tcp = measured_tcp_mm(state)
    np.testing.assert_allclose(shown, tcp, atol=0.051)  # to the 0.1 mm shown
    # Along the push: its first 40 mm (a window busy at start-up, compiling the planner's
    # kernels, takes the release late, and the arm may by then have run into a joint range).
    guided = m_to_mm(outcomes[0].delivered_tcp)
    first = guided[np.argmax(np.linalg.norm(guided - guided[0], axis=1) >= 40.0)] - guided[0]
    assert first @ np.array(PUSH_N) / (np.linalg.norm(first) * 100.0) > 0.999
    np.testing.assert_allclose(guided[0], start, atol=1.0)
    # Record under a typed name, then STOP while guiding, then Touch up with a yes.
    panel.pose_name.insert(0, "by hand")
    panel.record_button.invoke()
    stored = state.poses.store.get("ER50-C20", "by hand")
    np.testing.assert_allclose(m_to_mm(stored.tcp[:3, 3]), tcp, atol=0.01)
    button.event_generate("<ButtonPress-1>")
    pump(view, lambda: state.guide.reading is not None
         and state.guide.reading.speed_mm_s > 100.0)
    view.stop_button.invoke()
    pump(view, lambda: not state.runner.moving)
    assert state.log.status_line.endswith("stopped; the robot holds its position.")
    button.event_generate("<ButtonRelease-1>")
    asked = []
    panel.ask = lambda confirmation: asked.append(confirmation.question) or \
        confirmation.confirm()
    panel.touch_up_button.invoke()
    assert len(asked) == 1 and asked[0].startswith("Touch up the pose 'by hand'")
    stored = state.poses.store.get("ER50-C20", "by hand")
    np.testing.assert_allclose(m_to_mm(stored.tcp[:3, 3]), measured_tcp_mm(state), atol=0.01)
