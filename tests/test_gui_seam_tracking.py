"""Seam tracking in the window's controllers, display-free, on the real sim in its process:
the CLI's engine and hooks (programs.runner.tracking_events/expect_motion) on the window's
ProcessOutput, the SeamCorrection armed in the child. The weld is measured by the model's
FK of the joints the sim was sent against the scene's root line (tests/seam_runs.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gui_testing import WAIT_S
from seam_runs import START_MM, bent_points, seam_scene
from test_gui_touch import ended, open_program, tick_until
from test_seam_tracking_program import program_text
from test_sim_collision_stop import held_accelerations

from er50_gui.controllers.operator_state import OperatorState

TORCH = np.eye(4)
TORCH[2, 3] = 0.250  # a 250 mm torch: the TCP on the seam, the flange above it
CELL = {"tools": {"torch": {"xyz_mm": [0, 0, 250], "rpy_deg": [0, 0, 0]}},
        "sensors": {"laser": {"noise_mm": 0.1, "latency_ms": 30, "seed": 3}}}
WELD = "program line 6"  # the tracked movel


def write_seam_scene(path, gap_mm=None) -> str:
    path.write_text(json.dumps({"seams": [
        {"name": f"bent_{i}", "groove": "v_groove", "points_mm": p.tolist()}
        for i, p in enumerate(bent_points(5.0, gap_mm))]}))
    return str(path)


@pytest.fixture(scope="module")
def window(tmp_path_factory):
    """The window's state on the sim over the bent seam (one per scene, shared by the
    module's tests: each run starts with its own movej)."""
    started = {}

    def start(gap_mm=None):
        if gap_mm in started:
            state, outcomes = started[gap_mm]
            outcomes.clear()
            return state, outcomes
        folder = tmp_path_factory.mktemp("seam")
        scene = write_seam_scene(folder / "scene.json", gap_mm)
        state = OperatorState("er50", "sim", poses_file=folder / "poses.json", scene=scene,
                              recordings_folder=folder / "rec")
        started[gap_mm] = state, []
        state.start()
        assert state.wait_idle(WAIT_S) and state.runner.ready, state.log.status_line
        cell = folder / "cell.json"
        cell.write_text(json.dumps(CELL))
        state.program.cell_file = str(cell)
        state.runner.motion_listeners.append(started[gap_mm][1].append)
        return started[gap_mm]

    yield start
    for state, _outcomes in started.values():
        state.close()


def weld_tcp(er50, outcomes):
    weld = next(o for o in outcomes if o.label == WELD)
    return weld, np.array([(er50.fk(q) @ TORCH)[:3, 3] for q in weld.delivered_q])


def test_a_tracked_program_in_the_window_follows_the_bent_seam(window, tmp_path, er50):
    state, outcomes = window()
    open_program(state, tmp_path, "robot er50\ntool torch\n" + program_text())
    assert state.program.run()
    tick_until(state, ended(state))
    engine = state.program._engine
    assert engine.result.ok, engine.result.message
    _weld, tcp = weld_tcp(er50, outcomes)
    truth = seam_scene().seams[0]
    errors = np.array([np.linalg.norm(truth.root_nearest(p)[0] - p) for p in tcp])
    assert len(tcp) > 290 and errors.max() < 0.5e-3, errors.max()
    assert (tcp[:, 0] * 1000 - START_MM[0]).max() > 4.5  # out to the bend's apex
    assert state.runner.output.tracking is None  # the run's tracking ended with it


def test_stop_while_tracking_comes_to_rest_along_the_path_with_the_arc_off(
        window, tmp_path, er50):
    state, outcomes = window()
    open_program(state, tmp_path, "robot er50\ntool torch\n" + program_text())
    assert state.program.run()
    tick_until(state, lambda: (state.runner.samples_passed or 0) > 150
               and state.runner.output.seam_view() is not None)
    state.program.stop()
    tick_until(state, ended(state))
    engine = state.program._engine
    assert engine.result.status.value == "stopped", engine.result.message
    arcs = [e.value for e in engine.events if e.kind == "arc"]
    assert arcs == [1, 0]  # struck, then put out by the stop
    weld, tcp = weld_tcp(er50, outcomes)
    assert weld.samples_done < len(weld.trajectory.q)  # stopped early
    steps = np.linalg.norm(np.diff(tcp, axis=0), axis=1)
    assert steps.max() < 0.5e-3  # came to rest along the (corrected) path, no jump
    truth = seam_scene().seams[0]
    assert np.linalg.norm(truth.root_nearest(tcp[-1])[0] - tcp[-1]) < 0.5e-3  # on the seam


def test_a_pause_in_the_window_regains_the_corrected_path(window, tmp_path, er50):
    """Paused on the bend (the correction about 3 mm): the regain in the window (its
    runner, the SeamCorrection in the child) ends on the seam, and the rest stays on it
    (tests/test_regain_on_the_seam.py runs the same on the CLI's port)."""
    from er50_gui.controllers.program import ProgramState

    state, outcomes = window()
    open_program(state, tmp_path, "robot er50\ntool torch\n" + program_text())
    assert state.program.run()

    def correction_mm():
        view = state.runner.output.seam_view()
        return 0.0 if view is None else np.linalg.norm(view.step.correction) * 1000

    tick_until(state, lambda: correction_mm() > 2.5)  # on the bend
    assert state.program.pause()
    tick_until(state, lambda: state.program.state is ProgramState.PAUSED
               and not state.runner.busy)
    assert state.program.resume()
    assert "corrected path" in state.log.status_line, state.log.status_line
    tick_until(state, ended(state))
    engine = state.program._engine
    assert engine.result.ok, engine.result.message
    truth = seam_scene().seams[0]
    regain = next(o for o in outcomes if o.label == "regain program")
    end = (er50.fk(regain.delivered_q[-1]) @ TORCH)[:3, 3]
    assert np.linalg.norm(truth.root_nearest(end)[0] - end) < 0.5e-3  # on the seam
    assert end[0] * 1000 - START_MM[0] > 2  # not on the programmed line
    rest = [o for o in outcomes if o.label == WELD][-1]  # the rest of the weld
    tcp = np.array([(er50.fk(q) @ TORCH)[:3, 3] for q in rest.delivered_q])
    errors = np.array([np.linalg.norm(truth.root_nearest(p)[0] - p) for p in tcp])
    assert errors.max() < 0.5e-3, errors.max()


def test_the_seam_lost_in_the_window_stops_the_program_with_the_arc_off(
        window, tmp_path, er50):
    state, outcomes = window(gap_mm=(40, 100))
    open_program(state, tmp_path, "robot er50\ntool torch\n" + program_text())
    assert state.program.run()
    tick_until(state, ended(state))
    engine = state.program._engine
    assert engine.result.status.value == "stopped", engine.result.message
    assert [e.value for e in engine.events if e.kind == "arc"] == [1, 0]
    _weld, tcp = weld_tcp(er50, outcomes)
    assert 35 < tcp[-1][1] * 1000 - START_MM[1] < 45  # in the gap (from 40 mm)



@pytest.mark.parametrize("by", ["pause", "release"])
def test_a_tracked_program_paused_and_resumed_in_the_window_ends_on_the_bent_seam(
        window, tmp_path, er50, by):
    """Paused at ~35 mm along the weld (on the bend, ~2.3 mm off the programmed line) by the
    Program tab's Pause (OperatorState.pause, F10) or the enabling key's release in T1: a
    controlled stop along the corrected path with the arc put out before it decelerates,
    the robot resting on the seam; resumed (the key held again in T1), the program regains,
    strikes the arc again and the weld ends on the seam, within the CLI's 0.5 mm once the
    sensor has looked ahead (30 mm) past the pause (tests/test_seam_tracking_program.py)."""
    from er50_gui.controllers.program import ProgramState
    from motion.speed_cap import OperatingMode

    state, outcomes = window()
    mode, override = state.runner.mode, state.settings.texts["speed_percent"]
    state.settings.set_text("speed_percent", "100")  # at the program's 30 mm/s, as the CLI
    if by == "release":
        assert state.runner.set_mode(OperatingMode.T1)
        state.runner.enable(True)
    try:
        open_program(state, tmp_path, "robot er50\ntool torch\n" + program_text())
        assert state.program.run()
        def along_m() -> float:  # the TCP along the weld (+y from its start) [m]
            return (er50.fk(state.runner.q) @ TORCH)[1, 3] - START_MM[1] / 1000

        tick_until(state, lambda: state.runner.output.tracking is not None
                   and state.runner.output.tracking.latest is not None  # in the weld
                   and along_m() > 0.035)
        if by == "pause":
            assert state.pause()
        else:
            state.runner.enable(False)
        tick_until(state, lambda: state.program.state is ProgramState.PAUSED)
        engine = state.program._engine
        assert [e.value for e in engine.events if e.kind == "arc"] == [1, 0]  # out at once
        held, tcp_held = weld_tcp(er50, outcomes)
        assert held.samples_done < len(held.trajectory.q)  # stopped early
        assert held.stop is not None and held.stop.kind.value == "pause"
        # the arc out (the engine's clock: monotonic) before the child delivered any of
        # the pause's decelerating samples, and at most one planned sample after it (the
        # child polls every 2 ms)
        delivered = state.runner.output.delivery_times  # the weld's, up to the rest
        arc_off_s = engine.t0 + [e for e in engine.events if e.kind == "arc"][-1].t_s
        assert len(delivered) == len(held.delivered_q)
        late = int((delivered > arc_off_s).sum())
        # controlled: to rest (the last sample held) within every joint's acceleration
        # limit, as tests/test_sim_collision_stop.py measures a stop (here the rest comes
        # within one period at 30 mm/s: no decelerating sample is needed)
        accelerations = held_accelerations(held.delivered_q, 1.0 / held.trajectory.rate_hz)
        assert (accelerations / er50.max_accel).max() <= 1.0 + 1e-9
        assert held.stop.samples <= late <= held.stop.samples + 1, (late, held.stop)
        steps = np.linalg.norm(np.diff(tcp_held, axis=0), axis=1)
        assert steps.max() < 0.5e-3  # came to rest along the (corrected) path, no jump
        rest = tcp_held[-1]
        truth = seam_scene().seams[0]
        x0 = START_MM[0] / 1000
        assert 1.5e-3 < rest[0] - x0 < 4.5e-3  # on the bend, off the programmed line
        assert np.linalg.norm(truth.root_nearest(rest)[0] - rest) < 0.5e-3  # on the seam
        at = len(outcomes)
        if by == "release":
            state.runner.enable(True)
        assert state.resume()
        tick_until(state, ended(state))
        assert engine.result.ok, engine.result.message
        assert len(engine.result.pauses) == 1
        assert [e.value for e in engine.events if e.kind == "arc"] == [1, 0, 1, 0]
        # the regain first (the robot rests off the plan by the correction held), from rest
        labels = [o.label for o in outcomes[at:]]
        assert labels[0] == "regain program" and labels[1:] == [WELD], labels
        regain = outcomes[at]
        np.testing.assert_allclose((er50.fk(regain.delivered_q[0]) @ TORCH)[:3, 3], rest,
                                   atol=0.1e-3)
        after = np.concatenate([[(er50.fk(q) @ TORCH)[:3, 3] for q in o.delivered_q]
                                for o in outcomes[at:] if o.delivered_q is not None])
        end = START_MM[1] / 1000 + 0.090
        assert abs(after[-1][1] - end) < 0.5e-3  # the weld's end reached
        tracked = after[after[:, 1] > rest[1] + 0.03 + 0.005]
        assert len(tracked) > 50
        errors = np.array([np.linalg.norm(truth.root_nearest(p)[0] - p) for p in tracked])
        assert errors.max() < 0.5e-3, errors.max()
    finally:
        if state.program.state is not ProgramState.IDLE:  # a failure above: end the run
            state.stop()
            tick_until(state, ended(state))
        state.runner.enable(False)
        state.runner.set_mode(mode)
        state.settings.set_text("speed_percent", override)
