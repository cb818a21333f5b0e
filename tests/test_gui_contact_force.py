"""Constant contact force in a real window (Xvfb) on the real sim in its process: a weld
program's ``contact force=50 dir=[0, 0, -1]`` run from the Program tab presses the cell's
torch on a scene's compliant plate (contactStiffness 1e5 N/m, contactDamping 2e3 N s/m, as
tests/test_compliant_scene.py's) in the output's child, the CLI's ContactCorrection there.

The force is measured independently of what the window shows: the flange's wrench as the
window's recording has it (geometry_msgs/WrenchStamped, decoded by rosbags), turned to world
by the model's FK of the recorded joint states (normal force = F_world . (0, 0, 1) for the
pressing direction (0, 0, -1)). Pause while pressing decelerates along the path, releases the
press at rest and presses again on resume; the plate ending beyond max_mm is a controlled
stop that says why; the Sensor tab shows the child's reading."""

from __future__ import annotations

import gc
import json
import time
import tkinter

import numpy as np
import pytest
from recording_reader import read_rosbags, stamp_ns
from test_gui_widgets import pump_until

from er50_gui.controllers.operator_state import OperatorState
from er50_gui.controllers.program import ProgramState
from er50_gui.views.window import OperatorWindow
from motion.cartesian_step import flange_to_world

pytestmark = pytest.mark.display
FORCE_N = 50.0
PERIOD_S = 0.01
CONTACT, WRENCH = "Contact force (along the pressing direction)", \
    "Flange force/torque (flange frame)"
# The plate: y from -250 to 0 mm, its top at z = 500 mm (where the wire's tip starts).
SCENE = {"floor_z_mm": 0, "obstacles": [
    {"name": "plate", "shape": "box", "size_mm": [400, 250, 40], "xyz_mm": [1500, -125, 480],
     "weldable": True, "compliance": {"stiffness_n_per_mm": 100, "damping_n_s_per_mm": 2}}]}
CELL = {"tools": {"torch": {"xyz_mm": [0, 0, 250], "rpy_deg": [0, 0, 0]}}}
X_MM = 1500.0


def program_text(y0_mm, y1_mm, max_mm=10) -> str:
    """Over the plate at y0, down onto its top, pressed along y to y1 at 30 mm/s. max_mm
    stays under the wire's 15 mm stick-out: the pre-check refuses a press whose reach would
    put the torch's nozzle into the plate (docs/weld-programs.md, contact force)."""
    at = f"{X_MM:g}, {{y:g}}, {{z:g}}, 180, 0, 180"
    bound = f" max_mm={max_mm:g}"
    return ("robot er50\ntool torch\n"
            f"movej p=[{at.format(y=y0_mm, z=520)}] speed=50%\n"
            f"movel p=[{at.format(y=y0_mm, z=500)}] speed=50\n"
            f"contact force={FORCE_N:g} dir=[0, 0, -1]{bound}\n"
            f"movel p=[{at.format(y=y1_mm, z=500)}] speed=30\n"
            "contact off\n")


PRESSED = "program line 6"  # the pressed movel's motion


@pytest.fixture(scope="module")
def window(xvfb_display, tmp_path_factory):
    """One window on the sim over the plate, shared by the module's tests (each program
    starts with its own movej)."""
    folder = tmp_path_factory.mktemp("contact")
    (folder / "scene.json").write_text(json.dumps(SCENE))
    (folder / "cell.json").write_text(json.dumps(CELL))
    root = tkinter.Tk(screenName=xvfb_display.name)
    state = OperatorState("er50", "sim", poses_file=folder / "poses.json",
                          scene=str(folder / "scene.json"), recordings_folder=folder / "rec")
    state.start()
    state.program.cell_file = str(folder / "cell.json")
    state.settings.set_text("speed_percent", "100")  # the programmed speeds, as the CLI's
    view = OperatorWindow(root, state, ["er50"], ["none", "sim"])
    outcomes = []
    state.runner.motion_listeners.append(outcomes.append)
    pump_until(view, lambda: view.usable_after_s is not None and state.runner.ready, 60)
    view.tools_tabs.select(view.sensor_tab)
    yield view, outcomes, folder
    view.close()
    gc.collect()


def run(window, text, during=None):
    """``text`` run from the Program tab, recorded: (the run's result, the pressed movel's
    outcome, recorded (stamps [ns], normal forces [N], wrenches as recorded)). ``during``
    (view) -> True when it is done, pumped with the window while the program runs."""
    view, outcomes, folder = window
    state = view.state
    outcomes.clear()
    path = folder / "press.weld"
    path.write_text(text)
    assert state.program.open(path), state.log.status_line
    assert state.recording.start()
    run_id = state.program.run_id

    def ended():
        return state.program.run_id > run_id and state.program._reported \
            and state.program.state is ProgramState.IDLE and not state.runner.busy

    try:
        assert state.program.run()
        if during is not None:
            pump_until(view, lambda: during(view) or ended(), 60)
        pump_until(view, ended, 60)
    finally:
        state.recording.stop()
    topics = read_rosbags(state.recording.last_path)
    joints, wrenches = topics["/joint_states"], topics["/flange/wrench"]
    assert len(joints) == len(wrenches)
    model = state.runner.model
    stamps = np.array([stamp_ns(m.header.stamp) for _, m in wrenches])
    force = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
                      for _, m in wrenches])
    normal = np.array([(flange_to_world(model, np.array(j.position)) @ f)[2]
                       for (_, j), f in zip(joints, force, strict=True)])
    pressed = next(o for o in outcomes if o.label == PRESSED)
    return state.program._engine.result, pressed, (stamps, normal, wrenches)


def assert_no_step(model, q):
    """Every joint's second difference within its deceleration limit, the TCP's steps within
    30 mm/s plus the correction's own 50 mm/s (as tests/test_contact_program.py's)."""
    accel = np.abs(np.diff(q, 2, axis=0)) / PERIOD_S ** 2
    assert (accel / np.asarray(model.max_decel)).max() <= 1.0
    tcp = model.fk(q)[:, :3, 3]
    assert np.linalg.norm(np.diff(tcp, axis=0), axis=1).max() <= (0.03 + 0.05) * PERIOD_S


def shown_now(view):
    """The Sensor tab's contact rows and the child's ContactView they were drawn from."""
    output = view.state.runner.output
    if output is None:  # the sim's robot taking the torch: reopened
        return [], [], None
    while True:
        seen = output.contact_view()
        view.sensor_view.render()
        if output.contact_view() is seen:  # no newer reading arrived meanwhile
            shown = view.sensor_view.shown()
            return shown.get(CONTACT, []), shown.get(WRENCH, []), seen


def test_the_window_presses_50_n_within_10_percent_after_0_3_s_shown_in_the_sensor_tab(
        window):
    view = window[0]
    model = view.state.runner.model
    tab = []

    def pressing_shown(view):  # once the force has settled, what the tab shows
        contact, wrench, seen = shown_now(view)
        if seen is None or not contact or contact[0][0] != "PRESSING" \
                or (view.state.runner.samples_passed or 0) < 100:
            return False
        tab.append((contact, wrench, seen))
        return True

    result, pressed, (stamps, normal, wrenches) = run(window, program_text(-200, -140),
                                                      pressing_shown)
    assert result.ok, result.message
    start = stamps[np.argmax(normal > 1.0)]  # the first touch: the pressed move's start
    held = (stamps > start + 0.3e9) & (stamps < start + 0.06 / 0.03 * 1e9)
    assert held.sum() > 150
    assert np.all(np.abs(normal[held] - FORCE_N) <= 0.1 * FORCE_N), normal[held]
    assert abs(normal[-1]) < 0.02 * FORCE_N  # released at the end, on the path again
    q = np.array(pressed.delivered_q)
    assert_no_step(model, q)
    np.testing.assert_allclose(model.fk(q[-1])[:3, 3], [1.5 + 0, -0.14, 0.5 + 0.25],
                               atol=1e-6)  # the flange: 250 mm above the TCP's goal
    # the Sensor tab: the child's reading while pressing, as recorded
    ((contact, wrench, seen),) = tab
    ((state, set_n, measured, offset_mm),) = contact
    assert state == "PRESSING" and float(set_n) == FORCE_N
    assert float(measured) == pytest.approx(seen.normal_force_n, abs=0.006)
    assert abs(float(measured) - FORCE_N) <= 0.1 * FORCE_N
    assert float(offset_mm) == pytest.approx(seen.offset_m * 1000, abs=1e-4)
    recorded = [m.wrench for _, m in wrenches]
    same = [w for w in recorded if np.allclose([w.force.x, w.force.y, w.force.z],
                                               seen.wrench.force_n, rtol=0, atol=1e-9)]
    assert same, "the wrench shown is not one the child recorded"
    shown = np.array([float(v) for v in wrench[0]])
    np.testing.assert_allclose(shown, [same[0].force.x, same[0].force.y, same[0].force.z,
                                       same[0].torque.x, same[0].torque.y, same[0].torque.z],
                               atol=0.006)


def test_a_pause_while_pressing_releases_and_presses_again_on_resume(window):
    view = window[0]
    model, program = view.state.runner.model, view.state.program
    at_pause, resumed_ns = [], []

    def pause_then_resume(view):
        contact, _wrench, seen = shown_now(view)
        if not at_pause:
            if seen is not None and contact and contact[0][0] == "PRESSING" \
                    and (view.state.runner.samples_passed or 0) > 100:
                assert program.pause()
                at_pause.append(None)
            return False
        if program.state is not ProgramState.PAUSED or view.state.runner.busy:
            return False
        at_pause[0] = (contact, seen)
        resumed_ns.append(time.time_ns())
        assert program.resume()
        return True

    result, _pressed, (stamps, normal, _) = run(window, program_text(-200, -110),
                                                pause_then_resume)
    assert result.ok, result.message
    assert len(program._engine.pauses) == 1
    contact, seen = at_pause[0]
    assert seen.state.name == "RELEASED" and abs(seen.normal_force_n) < 0.02 * FORCE_N
    assert contact[0][0] == "RELEASED"  # the tab says so
    (resumed,) = resumed_ns
    before = stamps < resumed
    assert abs(normal[before][-1]) < 0.02 * FORCE_N  # released at rest while paused
    touched = stamps[np.argmax(normal > 1.0)]
    paused_at = stamps[before][np.flatnonzero(normal[before] > 0.5 * FORCE_N)[-1]]
    assert np.all(np.abs(normal[(stamps > touched + 0.3e9) & (stamps < paused_at - 0.05e9)]
                         - FORCE_N) <= 0.1 * FORCE_N)
    # pressing again after the resume, held to the end of the path
    after = stamps > resumed
    pressed_again = np.flatnonzero(after & (normal > 1.0))
    again = stamps[pressed_again[0]]
    last = stamps[np.flatnonzero(normal > 0.5 * FORCE_N)[-1]]
    held = (stamps > again + 0.3e9) & (stamps < last - 0.05e9)
    assert held.sum() > 30
    assert np.all(np.abs(normal[held] - FORCE_N) <= 0.1 * FORCE_N), normal[held]
    # the pause came to rest along the path: the pressed move's samples before it
    outcome = next(o for o in window[1] if o.label == PRESSED)
    q = np.array(outcome.delivered_q)
    assert_no_step(model, q)
    assert np.abs(model.fk(q)[:, 0, 3] - X_MM / 1000).max() < 2e-4  # on the line across


def test_the_plate_ending_beyond_max_mm_is_a_controlled_stop_that_says_why(window):
    view = window[0]
    model = view.state.runner.model
    result, pressed, _ = run(window, program_text(-40, 40, max_mm=3))
    assert result.status.value == "stopped", result.message
    assert "no contact 3 mm along the pressing direction" in result.message
    assert [e.value for e in view.state.program._engine.events if e.kind == "contact"][0] == 1
    q = np.array(pressed.delivered_q)
    assert_no_step(model, q)
    tcp = model.fk(q)[:, :3, 3] - [0, 0, 0.25]  # the torch's 250 mm: the wire's tip
    assert tcp[:, 2].min() >= 0.5 - 0.003 - 1e-6  # never beyond max_mm
    assert 0.0 < tcp[-1, 1] < 0.04  # stopped past the plate's end, short of the goal
    np.testing.assert_allclose(tcp[-1, 2], 0.5, atol=1e-6)  # released
    assert view.state.runner.output.pressing is None  # the run's contact ended with it


def test_stop_while_pressing_comes_to_rest_along_the_path_and_releases(window):
    view = window[0]
    model, program = view.state.runner.model, view.state.program
    stopped = []

    def stop_while_pressing(view):
        contact, _wrench, seen = shown_now(view)
        if seen is not None and contact and contact[0][0] == "PRESSING" \
                and (view.state.runner.samples_passed or 0) > 80:
            program.stop()
            stopped.append(seen)
            return True
        return False

    result, pressed, (stamps, normal, _) = run(window, program_text(-200, -140),
                                               stop_while_pressing)
    assert result.status.value == "stopped", result.message
    assert abs(stopped[0].normal_force_n - FORCE_N) <= 0.1 * FORCE_N  # it was pressing
    q = np.array(pressed.delivered_q)
    assert pressed.samples_done < len(pressed.trajectory.q)  # stopped early
    assert_no_step(model, q)
    assert np.abs(model.fk(q)[:, 0, 3] - X_MM / 1000).max() < 2e-4  # on the line across
    np.testing.assert_allclose(model.fk(q[-1])[2, 3], 0.75, atol=1e-6)  # released: on it
    assert abs(normal[-1]) < 0.02 * FORCE_N
    assert view.state.runner.output.contact_view().state.name == "RELEASED"
