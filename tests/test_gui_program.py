"""The Program tab's controller, display-free: check, run, events, waits, step, pause/regain/resume,
touch-up, insert and delete with atomic saves."""

from __future__ import annotations

import numpy as np
import pytest
from gui_testing import (
    WAIT_S,
    VirtualClock,
    delivered_q,
    finish,
    freeze_at,
    started,
    toolbox_tcp,
)

from er50_gui.controllers.jog import JogAxis, JogMode
from er50_gui.controllers.program import ProgramState
from units import pose_to_operator


def write_program(tmp_path, model, body: str):
    xyz, rpy = pose_to_operator(model.fk(model.home))

    def pose(dx=0.0, dy=0.0, dz=0.0):
        return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz,
                                                      *rpy)) + "]"

    path = tmp_path / "p.weld"
    path.write_text(body.format(a=pose(0, 100), b=pose(0, 100, -50), c=pose(0, 0, -50),
                                home=pose()))
    return path, pose


def settle(state, clock, until=lambda: False, steps=2000):
    """Drive the window's tick: worker results, program waits, time passing."""
    for _ in range(steps):
        assert state.wait_idle(WAIT_S)
        state.poll()
        if until() or state.program.state in (ProgramState.IDLE, ProgramState.PAUSED) \
                and not state.runner.busy:
            return
        clock.sleep(0.05)
    raise AssertionError("the program never settled")


@pytest.fixture
def arm():
    clock = VirtualClock()
    state = started(clock=clock)
    yield state, clock
    state.close()


def test_check_and_run_with_events_and_a_waitdi_that_waits_for_its_toggle(arm, tmp_path):
    state, clock = arm
    model, program = state.runner.model, state.program
    path, _ = write_program(tmp_path, model, "speed 200\nzone 10\nmovel p={a}\nmovel p={b}\n"
                                             "set do=clamp value=1\nwait 0.5\n"
                                             "waitdi di=part value=1 timeout=30\n"
                                             "arc on schedule=2\nmovel p={c}\narc off\n")
    assert program.open(path)
    assert program.check()
    settle(state, clock)
    assert program.plan.ok and "Program of 3 moves" in program.check_message
    assert program.run()
    settle(state, clock, until=lambda: program.state is ProgramState.WAITING
           and program.current_line == 7)
    assert program.state is ProgramState.WAITING and program.outputs == {"clamp": 1}
    shown = program.state_dict()  # the state file: the line and its instruction
    assert program.program.steps[shown["instruction"]].line == shown["line"] == 7
    clock.sleep(5.0)
    state.poll()
    assert program.state is ProgramState.WAITING  # the input has not come
    assert program.set_input("part", 1)
    settle(state, clock)
    assert program.state is ProgramState.IDLE and "Program completed" in state.log.status_line
    assert [(e.line, e.kind, e.value) for e in program.events] == [
        (5, "set", 1), (6, "wait", 0.5), (7, "waitdi", 1), (8, "arc", 2), (10, "arc", 0)]
    # each at the time its line began (as on the plan's timeline): the waitdi after the wait
    assert program.events[2].t_s - program.events[1].t_s == pytest.approx(0.5, abs=0.06)
    np.testing.assert_allclose(toolbox_tcp(model, state.runner.q)[:3, 3],
                               program.program.steps[-2].target[:3, 3], atol=1e-6)


def test_a_waitdi_that_times_out_stops_the_program_at_its_line(arm, tmp_path):
    state, clock = arm
    program = state.program
    path, _ = write_program(tmp_path, state.runner.model,
                            "movel p={a}\nwaitdi di=part value=1 timeout=2\nmovel p={home}\n")
    assert program.open(path) and program.run()
    settle(state, clock)
    assert program.state is ProgramState.IDLE and program.current_line == 2
    assert "timed out after 2 s" in state.log.status_line


def test_pause_jog_resume_regains_then_continues_on_the_same_line(arm, tmp_path):
    state, clock = arm
    model, program = state.runner.model, state.program
    path, _ = write_program(tmp_path, model, "speed 50\nmovel p={a}\nset do=x value=1\n")
    assert program.open(path)
    freeze_at(state, clock, program.run, 1.0)  # virtual time passes only while streaming
    assert program.pause()
    clock.release()
    finish(state)
    assert program.state is ProgramState.PAUSED and program.current_line == 2
    stop = model.fk(state.runner.q)
    state.jog.set_mode(JogMode.INCREMENTAL)
    assert state.jog.press(JogAxis(tcp="z"), +1)
    finish(state)
    before = len(state.runner.output.delivered)
    assert program.resume()
    assert "Resuming: regaining 10.0 mm, then on from line 2" in state.log.status_line
    settle(state, clock)
    assert program.state is ProgramState.IDLE and program.outputs == {"x": 1}
    sent = [toolbox_tcp(model, q)[:3, 3] for q in delivered_q(state)[before:]]
    regained = next(i for i, p in enumerate(sent) if np.linalg.norm(p - stop[:3, 3]) < 1e-6)
    start, end = model.fk(model.home)[:3, 3], program.program.steps[0].target[:3, 3]
    direction = (end - start) / np.linalg.norm(end - start)
    for p in sent[regained:]:
        rel = p - start
        assert np.linalg.norm(rel - (rel @ direction) * direction) < 1e-5  # on the line
    np.testing.assert_allclose(sent[-1], end, atol=1e-6)


def test_step_runs_one_instruction_at_a_time_every_move_fine(arm, tmp_path):
    state, clock = arm
    model, program = state.runner.model, state.program
    path, _ = write_program(tmp_path, model, "zone 20\nmovel p={a}\nmovel p={b}\n"
                                             "set do=y value=1\n")
    assert program.open(path) and program.step()
    settle(state, clock)
    assert program.state is ProgramState.PAUSED and program.current_line == 3
    np.testing.assert_allclose(model.fk(state.runner.q)[:3, 3],
                               program.program.steps[0].target[:3, 3], atol=1e-6)
    assert program.step()
    settle(state, clock)
    assert program.current_line == 4 and program.outputs == {}
    assert program.step()
    settle(state, clock)
    assert program.outputs == {"y": 1}


def test_touch_up_insert_and_delete_save_atomically_and_recheck(arm, tmp_path):
    state, clock = arm
    model, program = state.runner.model, state.program
    path, pose = write_program(tmp_path, model, "tool torch\nwobj table\nmovel p={a}  # seam\n"
                                                "movel p={b}\n")
    cell = tmp_path / "cell.yaml"
    cell.write_text("tools: {torch: {xyz_mm: [0, 0, 100]}}\n"
                    "wobjs: {table: {xyz_mm: [1000, 0, 0], rpy_deg: [0, 0, 90]}}\n")
    program.cell_file = cell
    assert program.open(path)
    program.current_line = 3
    original = path.read_text()
    asked = program.touch_up()
    assert asked.question.startswith("Touch up line 3: its point moves ")
    assert " mm and turns " in asked.question and path.read_text() == original  # not yet
    assert asked.confirm()
    settle(state, clock)
    text = path.read_text().splitlines()
    assert text[2].startswith("movel p=[") and text[2].endswith("  # seam")
    # The touched-up point, read back in the table's frame with the torch, is the TCP now.
    step = program.program.steps[0]
    np.testing.assert_allclose(step.target @ step.flange_from_tcp, model.fk(state.runner.q),
                               atol=1e-6)
    assert program.plan is not None
    assert program.insert_point()
    settle(state, clock)
    assert len(path.read_text().splitlines()) == 5
    assert path.read_text().splitlines()[3].startswith("movel p=[")
    program.current_line = 4
    assert program.delete_line()
    settle(state, clock)
    assert len(path.read_text().splitlines()) == 4
    # undo, edit by edit, back to the file as it was before the touch-up
    for _ in range(3):
        assert program.undo_edit()
        settle(state, clock)
    assert path.read_text() == original and program.plan is not None
    assert not program.undo_edit() and "Nothing to undo" in state.log.status_line
    assert not list(tmp_path.glob("*.tmp*"))
    del pose


def test_the_check_finds_a_collision_with_the_outputs_scene_anywhere_in_the_program(tmp_path):
    from outputs.base import Output
    from outputs.pybullet.checks import PYBULLET_CHECKS
    from robot_model import load_robot

    model = load_robot("er50")
    xyz, _ = pose_to_operator(model.fk(model.home))
    scene = tmp_path / "block.yaml"
    scene.write_text("floor_z_mm: 0\nobstacles:\n  - {name: block, shape: box, "
                     f"size_mm: [80, 80, 80], xyz_mm: [{xyz[0]:.1f}, {xyz[1] + 150:.1f}, "
                     f"{xyz[2]:.1f}]}}\n")

    class SceneOutput(Output):
        name = "fake"

        def __init__(self, model):
            super().__init__(model, scene=scene, checks=PYBULLET_CHECKS)

        def _deliver(self, time_s, q, first) -> None:
            pass

    clock = VirtualClock()
    state = started(clock=clock, make_output=lambda name, m: SceneOutput(m))
    try:
        path, pose = write_program(tmp_path, state.runner.model,
                                   "movel p={home}\nset do=x value=1\nmovel p=WIDE\n")
        path.write_text(path.read_text().replace("WIDE", pose(0, 300)))
        program = state.program
        assert program.open(path) and program.run()
        settle(state, clock)
        assert not program.plan.ok and program.plan.line == 3
        assert "block" in program.check_message and program.events == []
        assert program.state is ProgramState.IDLE
    finally:
        state.close()


def test_a_movec_paused_mid_arc_resumes_on_the_same_circle(arm, tmp_path):
    state, clock = arm
    model, program = state.runner.model, state.program
    path, pose = write_program(tmp_path, model, "speed 40\nmovec via=VIA to=END\n")
    path.write_text(path.read_text().replace("VIA", pose(0, 60, -20)).replace(
        "END", pose(0, 120, 0)))
    assert program.open(path)
    freeze_at(state, clock, program.run, 1.5)
    assert program.pause()
    clock.release()
    finish(state)
    assert program.state is ProgramState.PAUSED
    before = len(state.runner.output.delivered)
    assert program.resume()
    settle(state, clock)
    assert program.state is ProgramState.IDLE
    move = program.program.steps[0]
    a = model.fk(model.home)[:3, 3]
    b, c = move.via, move.target[:3, 3]
    u, v = b - a, c - a
    w = np.cross(u, v)
    centre = a + np.cross(u.dot(u) * v - v.dot(v) * u, w) / (2 * w.dot(w))
    normal = w / np.linalg.norm(w)
    radius = np.linalg.norm(a - centre)
    assert len(delivered_q(state)[before:]) > 50  # the rest of the arc, after the stop
    for q in delivered_q(state)[before:]:
        rel = toolbox_tcp(model, q)[:3, 3] - centre
        assert abs(rel @ normal) < 1e-5
        assert abs(np.linalg.norm(rel - (rel @ normal) * normal) - radius) < 1e-5
    np.testing.assert_allclose(toolbox_tcp(model, state.runner.q)[:3, 3], c, atol=1e-6)


def test_the_check_says_each_zone_below_half_speed_before_anything_moves(arm, tmp_path):
    state, clock = arm
    model, program = state.runner.model, state.program
    xyz, rpy = pose_to_operator(model.fk(model.home))
    corner, end = xyz + [0, 200, 0], xyz + [-200, 200, 0]
    path = tmp_path / "corner.weld"
    path.write_text("".join(f"movel p=[{', '.join(f'{v:.4f}' for v in (*p, *rpy))}] speed=250"
                            f"{' zone=5' if p is corner else ''}\n" for p in (corner, end)))
    assert program.open(path) and program.check()
    settle(state, clock)
    assert program.plan.ok and len(program.plan.slow_zones) == 1
    said = [line for line in state.log.tail(5) if "zone is taken at" in line]
    assert len(said) == 1 and "Line 1: the 5 mm zone" in said[0]
    assert program.plan.slow_zones[0].message in said[0]


def test_the_check_with_the_windows_output_process_sees_its_scene(tmp_path):
    """The window's output runs in a child process (ProcessOutput): the pre-check checks
    against the scene that output checks (the floor of sim), so a program whose line 3 hits
    the floor is refused by Check, before anything moves, as the CLI refuses it."""
    from outputs import make_output

    state = started(make_output=lambda name, model: make_output(name, model, isolated=True))
    try:
        program = state.program
        assert state.runner.output.scene.floor_z == 0.0
        path = tmp_path / "floor.weld"
        path.write_text("movej p=[1400, 0, 600, 180, 0, 180] speed=50%\n"
                        "movel p=[1400, 0, 300, 180, 0, 180] speed=200\n"
                        "movel p=[1400, 0, -20, 180, 0, 180] speed=200\n")
        assert program.open(path)
        assert program.check()
        for _ in range(2000):
            assert state.wait_idle(WAIT_S)
            state.poll()
            if program.state is ProgramState.IDLE and program.plan is not None:
                break
        assert not program.plan.ok and program.plan.line == 3
        assert "link_6 touches floor" in program.check_message
    finally:
        state.close()


def test_f10_pauses_a_welded_program_the_arc_out_at_once_and_struck_again(arm, tmp_path):
    """F10 (the window's pause) on a program: the arc is off in the state file from the
    moment it is pressed, the robot decelerates along the line within its acceleration
    limits, Resume strikes the arc again before moving on; the pointer names the moving line
    inside a blended group; STOP puts the arc out too."""
    state, clock = arm
    model, program = state.runner.model, state.program
    path, _ = write_program(tmp_path, model, "speed 100\narc on schedule=2\n"
                                             "movel p={a} zone=20\nmovel p={b}\narc off\n")
    assert program.open(path) and program.check()
    settle(state, clock)
    from programs.plan import Motion

    (group,) = [item for item in program.plan.items if isinstance(item, Motion)]
    assert set(group.lines) == {3, 4}  # one blended motion
    into_line_4 = group.trajectory.times[np.argmax(group.lines == 4)] + 0.1
    freeze_at(state, clock, program.run, into_line_4)
    state.poll()
    assert program.current_line == 4 and state.state_dict()["program"]["arc"] == 2
    assert state.pause()  # F10
    shown = state.state_dict()["program"]
    assert shown["arc"] == 0 and program.events[-1].kind == "arc" \
        and program.events[-1].value == 0
    clock.release()
    finish(state)
    assert program.state is ProgramState.PAUSED and program.current_line == 4
    sent = delivered_q(state)
    accel = np.abs(np.diff(np.vstack([sent, sent[-1:], sent[-1:]]), 2, axis=0)) / 0.01 ** 2
    assert (accel <= model.max_accel * (1 + 1e-9)).all()  # decelerated, no step
    assert np.abs(sent[-1] - sent[-2]).max() < np.abs(sent[-10] - sent[-11]).max()
    assert state.resume()  # F11
    settle(state, clock)
    assert program.state is ProgramState.IDLE
    assert [(e.kind, e.value) for e in program.events] == [
        ("arc", 2), ("arc", 0), ("arc", 2), ("arc", 0)]
    # STOP while welding: the arc goes out with the stop
    freeze_at(state, clock, program.run, 0.5)
    state.stop()
    assert state.state_dict()["program"]["arc"] == 0
    clock.release()
    finish(state)
    assert program.state is ProgramState.IDLE and program.events[-1].value == 0


def test_the_active_tool_and_work_object_are_shown_and_jogged_in(arm, tmp_path):
    """A program in tool torch and work object table: with its pointer on a move, the live
    state shows the torch's TCP in the table's frame, and a work-object jog of +10 mm in x
    moves the torch's TCP 10 mm along the table's x axis (turned 90 deg about z: the world's
    y), its orientation kept; a tool jog turns about the torch's own axes."""
    state, clock = arm
    model, program, jog = state.runner.model, state.program, state.jog
    path, _ = write_program(tmp_path, model, "tool torch\nwobj table\nmovel p={a}\n")
    cell = tmp_path / "cell.yaml"
    cell.write_text("tools: {torch: {xyz_mm: [0, 0, 100]}}\n"
                    "wobjs: {table: {xyz_mm: [1000, 0, 0], rpy_deg: [0, 0, 90]}}\n")
    program.cell_file = cell
    assert program.open(path)
    shown = state.state_dict()
    assert shown["tcp_frame"] == "tool of the robot file, world"  # no line chosen yet
    program.current_line = 3
    shown = state.state_dict()
    assert shown["tcp_frame"] == "tool torch, work object table"
    world_from_table = np.eye(4)
    world_from_table[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    world_from_table[:3, 3] = [1.0, 0.0, 0.0]
    flange_from_torch = np.eye(4)
    flange_from_torch[2, 3] = 0.1

    def torch_in_world(q):  # through the toolbox's FK, the robot file's tool taken off
        flange = toolbox_tcp(model, q) @ np.linalg.inv(model.spec.tool)
        return flange @ flange_from_torch

    expected = np.linalg.inv(world_from_table) @ torch_in_world(state.runner.q)
    np.testing.assert_allclose(shown["tcp_in_frame_mm"], expected[:3, 3] * 1000, atol=1e-3)
    from er50_gui.controllers.jog import JogAxis, JogMode
    from er50_gui.controllers.jog_goals import Frame

    jog.set_mode(JogMode.INCREMENTAL)
    state.settings.set_text("linear_step_mm", "10")
    jog.set_frame(Frame.WOBJ)
    before = torch_in_world(state.runner.q)
    assert jog.press(JogAxis(tcp="x"), +1)
    finish(state)
    state.poll()
    after = torch_in_world(state.runner.q)
    np.testing.assert_allclose(after[:3, 3] - before[:3, 3], [0.0, 0.01, 0.0], atol=1e-6)
    np.testing.assert_allclose(after[:3, :3], before[:3, :3], atol=1e-7)
    jog.set_frame(Frame.TOOL)
    state.settings.set_text("angular_step_deg", "5")
    assert jog.press(JogAxis(tcp="yaw"), +1)
    finish(state)
    state.poll()
    turned = torch_in_world(state.runner.q)
    np.testing.assert_allclose(turned[:3, 3], after[:3, 3], atol=1e-6)  # about the torch tip
    relative = after[:3, :3].T @ turned[:3, :3]
    assert np.degrees(np.arctan2(relative[1, 0], relative[0, 0])) == pytest.approx(5.0, abs=1e-4)
