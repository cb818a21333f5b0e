"""The sim's collision detection in the window's child (outputs/process_child.py): a weld
driving into a part truly where the plan did not think (tests/touch_scenes.py's plate 20 mm
higher, the torch on the sim's robot, as tests/test_sim_collision_stop.py runs it on the
CLI's sim) is the program's stop,
the arc put out before the child delivers the stop's first decelerating sample. Display-free
controllers on the real sim in its process; the samples' delivery times are the child's
(monotonic, the clock the window's engine dates its events by)."""

from __future__ import annotations

from gui_testing import WAIT_S
from test_gui_touch import ended, open_program, tick_until
from test_sim_collision_stop import held_accelerations
from touch_scenes import CELL, DOWN, write_scene

from er50_gui.controllers.operator_state import OperatorState
from outputs.process_child import COLLISION_WAIT_S

WELD = "program line 7"
TORCH = CELL.tools["torch"]  # config/cell.yaml: 250 mm along the flange's z


def test_a_weld_hitting_the_true_part_in_the_window_puts_the_arc_out_before_the_stop(
        tmp_path, er50):
    scene = write_scene(tmp_path / "scene.json", (0, 0, 20))
    state = OperatorState("er50", "sim", poses_file=tmp_path / "poses.json", scene=scene)
    outcomes = []
    try:
        state.start()
        assert state.wait_idle(WAIT_S) and state.runner.ready, state.log.status_line
        state.runner.motion_listeners.append(outcomes.append)
        # the sim's robot carries the torch (its wire tip is what hits), as the CLI's test
        # gives it to the sim; the window mounts it so for a program's searches
        mounted = []
        assert state.runner.carry_tool(TORCH, lambda: mounted.append(True))
        tick_until(state, lambda: mounted and state.runner.ready)
        open_program(state, tmp_path, f"robot er50\ntool torch\nwobj table\nspeed 500\n"
                     f"movej p=[200, 100, 60, {DOWN}] speed=100%\narc on\n"
                     f"movel p=[200, 100, 12, {DOWN}] speed=250\narc off\n")
        assert state.program.run()
        tick_until(state, ended(state))
        engine = state.program._engine
        result = engine.result
        assert result.status.value == "rejected", result.message
        assert "wire_tip hit plate" in result.message, result.message
        arcs = [e for e in engine.events if e.kind == "arc"]
        assert [e.value for e in arcs] == [1, 0] and state.program._io.arc == 0
        weld = outcomes[-1]
        assert weld.label == WELD and weld.stop is not None and weld.stop.samples >= 1
        delivered = state.runner.output.delivery_times  # the weld's, as the child sent them
        assert len(delivered) == len(weld.delivered_q)
        arc_off_s = engine.t0 + arcs[-1].t_s  # the engine's clock: monotonic
        decelerating_s = delivered[-weld.stop.samples]
        assert arc_off_s < decelerating_s, (arc_off_s - decelerating_s,
                                            arc_off_s - delivered[-1])
        # the parent's stop reached the child before its wait ran out (the arc off by the
        # program, not by the child's own stop), and the stop was the controlled one
        held_s = decelerating_s - delivered[-weld.stop.samples - 1]
        assert held_s < COLLISION_WAIT_S, held_s
        print(f"collision to the stop's first sample: {held_s * 1000:.1f} ms")
        accelerations = held_accelerations(weld.delivered_q, 1.0 / weld.trajectory.rate_hz)
        assert (accelerations / er50.max_decel).max() <= 1.0 + 1e-9
        assert state.runner.output.on_collision is None  # the run's hook ended with it
    finally:
        state.close()
