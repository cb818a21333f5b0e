"""The operator's window without a display: every workflow through the one state model.

Each test under "what was seen" reproduces a defect found when the window was
tried as a new user would (issue 9): the screen and the robot disagreeing.
See tests/gui_testing.py for the virtual clock and the recording output.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gui_testing import (
    WAIT_S,
    delivered_q,
    finish,
    freeze_at,
    move_to_joints,
    started,
    toolbox_tcp,
    type_fk_of,
    type_pose,
)

from er50_gui.controllers.jog import Frame, JogAxis, JogMode
from er50_gui.controllers.motion_runner import Activity
from er50_gui.controllers.operator_log import Level
from er50_gui.controllers.path import ReplayState
from er50_gui.controllers.poses import Confirmation
from er50_gui.controllers.target import MoveMode
from units import deg_to_rad, matrix_to_rpy, rpy_to_matrix

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def arm():
    state = started()
    yield state
    state.close()


@pytest.fixture
def leg_state():
    state = started("leg")
    yield state
    state.close()


def status(state) -> str:
    return state.log.status_line


# ---------------------------------------------------------------- structure
def test_controllers_import_with_tkinter_blocked(arm):
    """Every controller (and the app's entry) imports where tkinter cannot be imported."""
    modules = sorted("er50_gui.controllers." + p.stem
                     for p in (ROOT / "er50_gui" / "controllers").glob("*.py")
                     if p.stem != "__init__") + ["er50_gui.app"]
    assert len(modules) >= 12
    script = f"""
import importlib, importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('tkinter', '_tkinter') or 'backend_tk' in name \\
                or name.endswith('_backend_tk'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
for name in {modules!r}:
    importlib.import_module(name)
try:
    importlib.import_module('er50_gui.views.window')
except ImportError as exc:
    print('view blocked:', exc)
print('imported', len({modules!r}))
"""
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"imported {len(modules)}" in done.stdout
    assert "view blocked: blocked: tkinter" in done.stdout  # the block is real


def test_no_controller_writes_another_controllers_fields():
    """The path and poses controllers depend on the runner, never on each other or the state."""
    for name in ("path", "poses", "jog", "target", "kinematics"):
        source = (ROOT / "er50_gui" / "controllers" / f"{name}.py").read_text()
        assert "operator_state" not in source, name
        for other in ("target", "path", "poses", "jog"):
            if other != name:
                assert f"controllers.{other} import" not in source, (name, other)


# ---------------------------------------------------------------- the form
def test_form_adapts_to_the_robot(arm):
    assert [f.label for f in arm.target.fields] == ["X [mm]", "Y [mm]", "Z [mm]", "Roll [deg]",
                                                    "Pitch [deg]", "Yaw [deg]"]
    assert arm.runner.choose_robot("leg")
    finish(arm)
    assert arm.runner.model.position_only
    assert [f.label for f in arm.target.fields] == ["X [mm]", "Y [mm]", "Z [mm]"]
    np.testing.assert_allclose(arm.runner.q, arm.runner.model.home)


@pytest.mark.parametrize("field, text, reason", [
    ("x", "abc", "'abc' is not a number"),
    ("y", "", "empty: type a number in mm"),
    ("z", "nan", "'nan' is not a finite number"),
    ("roll", "inf", "'inf' is not a finite number"),
    ("x", "1e9", "outside -6000..6000 mm"),
    ("pitch", "720", "outside -360..360 deg"),
])
def test_a_bad_value_is_marked_at_its_field_and_nothing_moves(arm, field, text, reason):
    arm.target.set_text(field, text)
    assert reason in arm.target.errors[field]  # marked as typed, before any command
    assert arm.target.solve() is None
    assert set(arm.target.errors) == {field}
    assert status(arm).startswith("Not solved; fix the marked fields.")
    for mode in MoveMode:
        arm.target.set_mode(mode)
        assert not arm.target.move()
        assert status(arm).startswith("Not moved; fix the marked fields.")
    assert arm.runner.output.delivered == []


def test_use_current_pose_fills_the_form_with_the_tcp(arm):
    arm.target.set_text("x", "garbage")
    assert arm.target.use_current_pose()
    tcp = toolbox_tcp(arm.runner.model, arm.runner.q)
    assert float(arm.target.texts["x"]) == pytest.approx(tcp[0, 3] * 1000, abs=1e-3)
    assert float(arm.target.texts["z"]) == pytest.approx(tcp[2, 3] * 1000, abs=1e-3)
    assert arm.target.errors == {}


def test_bad_motion_settings_are_marked(arm):
    type_fk_of(arm, arm.runner.model.home)
    arm.target.solve()
    arm.settings.set_text("speed_percent", "0")
    assert not arm.target.move()
    assert "outside 1..100 %" in arm.settings.errors["speed_percent"]
    arm.settings.set_text("speed_percent", "fast")
    assert not arm.jog.press(JogAxis(joint=0), +1)
    assert arm.settings.errors["speed_percent"] == "'fast' is not a number"
    assert arm.runner.output.delivered == []


# ---------------------------------------------------------------- solving
def test_solve_shows_every_solution_and_selects_the_nearest_valid(arm):
    model = arm.runner.model
    q_goal = deg_to_rad([20, -40, 160, 30, 50, -20])
    type_fk_of(arm, q_goal)
    view = arm.target.solve()
    result = arm.target.solved.ik
    assert view is not None and view.status == "ok"
    assert len(view.rows) == len(result.solutions) >= 4
    assert [row.number for row in view.rows] == list(range(1, len(view.rows) + 1))
    for row in view.rows:
        reached = toolbox_tcp(model, deg_to_rad(row.joints_deg))
        np.testing.assert_allclose(reached, arm.target.target, atol=1e-6)
        assert row.configuration.count("/") == 2
        assert (row.note == "within limits") == row.valid
        if not row.valid:
            assert row.note.startswith("outside: joint_")
    valid = [r for r in view.rows if r.valid]
    assert view.selected == min(valid, key=lambda r: r.distance_s).index
    np.testing.assert_allclose(view.rows[view.selected].joints_deg, np.degrees(q_goal),
                               atol=1e-6)  # from home, the typed pose's own joints are nearest
    info = arm.target.selection_info()
    assert info.manipulability == pytest.approx(model.manipulability(q_goal), rel=1e-6)
    assert info.warning == ""
    assert arm.target.shows_solved()


def test_an_unreachable_target_says_why_and_cannot_be_moved_to(arm):
    type_pose(arm, [4000, 0, 1000], [180, 0, 180])
    view = arm.target.solve()
    assert view.status == "unreachable" and view.rows == () and view.selected is None
    assert "out of reach" in view.message and "mm outside the workspace" in view.message
    assert not arm.target.move()
    assert "no solution within the joint limits" in status(arm)


def test_choosing_another_solution_and_a_blocked_one(arm):
    type_fk_of(arm, deg_to_rad([20, -40, 160, 30, 50, -20]))
    view = arm.target.solve()
    other = next(r for r in view.rows if r.valid and r.index != view.selected)
    info = arm.target.select(other.index)
    assert info.valid and arm.target.selected == other.index
    assert info.condition_number == pytest.approx(
        arm.runner.model.condition_number(deg_to_rad(other.joints_deg)), rel=1e-6)
    blocked = next(r for r in view.rows if not r.valid)
    assert not arm.target.select(blocked.index).valid
    assert f"Solution {blocked.number} cannot be used" in status(arm)
    assert not arm.target.move()
    assert "outside the joint ranges" in status(arm)
    assert arm.runner.output.delivered == []
    assert arm.target.select(99) is None


def test_a_solution_near_the_wrist_singularity_is_flagged(arm):
    type_fk_of(arm, deg_to_rad([10, -50, 160, 0, 1.0, 0]))
    arm.target.solve()
    warning = arm.target.selection_info().warning
    assert "wrist singularity" in warning and "condition number" in warning


# ---------------------------------------------------------------- moving
def test_movej_reaches_the_selected_solution_through_the_output(arm):
    model = arm.runner.model
    q_goal = deg_to_rad([20, -40, 160, 30, 50, -20])
    type_fk_of(arm, q_goal)
    arm.target.solve()
    assert arm.target.move()
    finish(arm)
    sent = delivered_q(arm)
    assert len(sent) == len(arm.runner.last_trajectory) > 10
    np.testing.assert_allclose(sent[0], model.home, atol=1e-12)
    np.testing.assert_allclose(sent[-1], q_goal, atol=1e-9)
    np.testing.assert_allclose(arm.runner.q, q_goal, atol=1e-9)
    state = arm.state_dict()
    np.testing.assert_allclose(state["tcp_mm"], toolbox_tcp(model, q_goal)[:3, 3] * 1000,
                               atol=1e-3)
    assert state["activity"] == "idle" and not state["moving"]
    assert status(arm) == "MoveJ to solution 1: done."
    assert len(arm.runner.trace) == len(sent)


def test_movel_keeps_the_tcp_on_the_straight_line(arm):
    model = arm.runner.model
    start_tcp = model.fk(arm.runner.q)
    goal = start_tcp.copy()
    goal[:3, 3] += [0.0, 0.3, -0.2]
    type_fk_of(arm, model.ik(goal, arm.runner.q).q)
    arm.target.set_mode(MoveMode.MOVEL)
    assert arm.target.move()
    finish(arm)
    tcp = np.array([toolbox_tcp(model, q)[:3, 3] for q in delivered_q(arm)])
    direction = (goal[:3, 3] - start_tcp[:3, 3]) / np.linalg.norm(goal[:3, 3] - start_tcp[:3, 3])
    offsets = tcp - start_tcp[:3, 3]
    off_line = offsets - np.outer(offsets @ direction, direction)
    assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-6
    np.testing.assert_allclose(tcp[-1], goal[:3, 3], atol=1e-6)


def test_the_speed_override_slows_the_motion(arm):
    q_goal = deg_to_rad([40, -30, 150, 0, 40, 0])
    durations = {}
    for percent in ("100", "25"):
        arm.settings.set_text("speed_percent", percent)
        type_fk_of(arm, q_goal)
        arm.target.solve()
        assert arm.target.move()
        finish(arm)
        durations[percent] = arm.runner.last_trajectory.duration
        move_to_joints(arm, arm.runner.model.home)
    assert durations["25"] == pytest.approx(4 * durations["100"], rel=0.03)


def test_stop_halts_mid_move_and_holds_the_last_sample(arm):
    state, clock = arm, arm.clock
    type_fk_of(state, deg_to_rad([60, -30, 150, 0, 40, 0]))
    state.target.solve()
    clock.arm(gate_at_s=0.5)
    assert state.target.move()
    assert clock.reached.wait(WAIT_S)
    state.poll()
    assert state.runner.moving and state.runner.progress > 0
    assert not state.target.move()  # refused while moving
    state.stop()
    clock.release()
    finish(state)
    sent = delivered_q(state)
    assert 0 < len(sent) < len(state.runner.last_trajectory)
    np.testing.assert_allclose(state.runner.q, sent[-1])
    assert status(state) == "MoveJ to solution 1: stopped; the robot holds its position."
    assert state.log.status_level is Level.WARNING


# ---------------------------------------------------------------- what was seen: the target
def test_movel_to_a_typed_target_without_solve_goes_there(arm):
    """Seen: Y 300, Z 900 typed, MoveL pressed: 'Sent 1 samples', nothing moved."""
    model = arm.runner.model
    here = model.fk(arm.runner.q)
    arm.target.set_text("y", "300")
    arm.target.set_text("z", "900")
    arm.target.set_mode(MoveMode.MOVEL)
    assert arm.target.move()
    finish(arm)
    reached = toolbox_tcp(model, arm.runner.q)
    np.testing.assert_allclose(reached[:3, 3], [here[0, 3], 0.300, 0.900], atol=1e-6)
    np.testing.assert_allclose(reached[:3, :3], here[:3, :3], atol=1e-9)
    assert arm.target.shows_solved()  # the table shows the target moved to


def test_movej_with_a_changed_form_solves_shows_and_asks_again(arm):
    """Seen: a solved target, then X typed over: Move went to the old target."""
    type_fk_of(arm, deg_to_rad([20, -40, 160, 30, 50, -20]))
    arm.target.solve()
    old_target = arm.target.target.copy()
    arm.target.set_text("z", str(float(arm.target.texts["z"]) - 100.0))
    assert not arm.target.shows_solved()
    assert not arm.target.move()
    assert "changed since its solutions were shown" in status(arm)
    assert arm.runner.output.delivered == []
    assert arm.target.shows_solved()  # the new solutions are on the screen now
    assert arm.target.target[2, 3] == pytest.approx(old_target[2, 3] - 0.1)
    assert arm.target.move()  # the second press moves to what is shown
    finish(arm)
    np.testing.assert_allclose(toolbox_tcp(arm.runner.model, arm.runner.q),
                               arm.target.target, atol=1e-6)


def test_an_invalid_field_after_solve_refuses_and_stays_marked(arm):
    """Seen: 'abc' typed into X after a Solve: the arm made a MoveJ to the old target."""
    type_fk_of(arm, deg_to_rad([20, -40, 160, 30, 50, -20]))
    arm.target.solve()
    arm.target.set_text("x", "abc")
    assert not arm.target.move()
    assert arm.target.errors == {"x": "'abc' is not a number"}
    arm.target.set_text("x", "abc")  # a key release with the text unchanged (Alt+M)
    arm.settings.set_text("tcp_speed_mm_s", "-5")
    arm.settings.set_text("tcp_speed_mm_s", "-5")
    assert "x" in arm.target.errors and "tcp_speed_mm_s" in arm.settings.errors
    assert arm.runner.output.delivered == []


# ---------------------------------------------------------------- what was seen: robots
SEAM = """x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg
1500,-200,1000,180,0,180
1500,0,1000,180,0,180
1500,200,1000,180,0,180
1400,200,1000,180,0,180
"""


def write(tmp_path, name, text) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_robot_change_clears_what_belonged_to_the_old_robot(arm, tmp_path):
    """Seen: the arm's seam checked against the leg; the leg's step drawn at the arm's base."""
    assert arm.path.open_csv(write(tmp_path, "seam.csv", SEAM))
    type_fk_of(arm, deg_to_rad([20, -40, 160, 30, 50, -20]))
    arm.target.solve()
    assert arm.runner.choose_robot("leg")
    finish(arm)
    assert arm.path.waypoints == [] and arm.path.source == ""
    assert arm.target.view is None and arm.runner.planned_path is None
    assert "Cleared the solutions and the path seam.csv of the previous robot" in status(arm)
    assert not arm.path.check()
    assert "Open a path file first" in status(arm)
    assert arm.path.generate_steps({"length": "80", "height": "30", "duration": "1"})
    assert arm.runner.choose_robot("er50")
    finish(arm)
    assert arm.path.waypoints == [] and arm.path.positions().shape == (0, 3)
    assert "the path step 80 mm long" in status(arm)
    assert not arm.path.generate_steps({"length": "80", "height": "30", "duration": "1"})
    assert "ER50-C20 is an arm" in status(arm)


def test_switching_robots_and_a_bad_robot_file(arm, tmp_path):
    runner = arm.runner
    assert runner.choose_robot("leg")
    finish(arm)
    assert runner.model.name == "leg" and runner.output.model is runner.model
    bad = write(tmp_path, "bad.yaml", "name: broken\nkind: arm\n")
    assert runner.choose_robot(str(bad))
    finish(arm)
    assert runner.model.name == "leg" and runner.robot_choice == "leg"
    assert any("bad.yaml" in e.text for e in arm.log.entries if e.level is Level.ERROR)
    assert "Still working with leg" in status(arm)
    assert runner.choose_robot("er50")
    finish(arm)
    assert runner.model.name == "ER50-C20"


# ---------------------------------------------------------------- paths
def test_a_path_with_a_bad_row_is_refused_with_its_row_and_column(arm, tmp_path):
    bad = SEAM.replace("1500,0,1000", "1500,zero,1000")
    assert not arm.path.open_csv(write(tmp_path, "bad.csv", bad))
    assert "row 2" in status(arm) and "y_mm" in status(arm)
    assert arm.path.waypoints == []
    assert not arm.path.replay()


def test_the_preview_marks_unreachable_waypoints(arm, tmp_path):
    far = SEAM.replace("1500,0,1000", "3500,0,1000")
    assert arm.path.open_csv(write(tmp_path, "far.csv", far))
    assert arm.path.reachable.tolist() == [True, False, True, True]
    assert "1 unreachable" in status(arm) and "rows 2" in status(arm)
    np.testing.assert_allclose(arm.path.positions()[1], [3.5, 0, 1.0])
    assert arm.path.check()
    finish(arm)
    assert arm.path.check_message.startswith("Row 2:")


def test_check_replay_and_export_a_weld_path(arm, tmp_path):
    path = arm.path
    assert path.open_csv(write(tmp_path, "seam.csv", SEAM))
    assert path.check()
    finish(arm)
    assert arm.log.status_level is Level.INFO, status(arm)
    assert arm.runner.planned_path is not None  # the checked plan is drawn
    assert path.replay()
    finish(arm)
    assert path.state is ReplayState.IDLE and path.progress() == 1.0 and path.completed
    tcp = np.array([toolbox_tcp(arm.runner.model, q)[:3, 3] for q in delivered_q(arm)])
    for waypoint in path.positions():
        assert np.min(np.linalg.norm(tcp - waypoint, axis=1)) < 1e-6
    np.testing.assert_allclose(tcp[-1], path.positions()[-1], atol=1e-6)
    assert path.export(tmp_path / "seam_traj.csv", tmp_path / "seam_traj.png")
    rows = (tmp_path / "seam_traj.csv").read_text().splitlines()
    assert len(rows) == len(path.trajectory) + 1 and not rows[0].startswith("#")
    assert (tmp_path / "seam_traj.png").read_bytes()[:4] == b"\x89PNG"


def _segment_distance(p, a, b) -> float:
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def _seam_rotation_error_deg(model, seam_poses, tcp_pose) -> float:
    """Angle between the TCP's rotation and the seam's SLERP at the TCP's point [deg]."""
    from scipy.spatial.transform import Rotation, Slerp

    best = np.inf
    for a, b in zip(seam_poses, seam_poses[1:], strict=False):
        p, pa, pb = tcp_pose[:3, 3], a[:3, 3], b[:3, 3]
        s = float(np.clip(np.dot(p - pa, pb - pa) / np.dot(pb - pa, pb - pa), 0.0, 1.0))
        if np.linalg.norm(p - (pa + s * (pb - pa))) > 1e-5:
            continue
        planned = Slerp([0, 1], Rotation.from_matrix([a[:3, :3], b[:3, :3]]))([s])
        error = (planned.inv() * Rotation.from_matrix(tcp_pose[:3, :3])).magnitude()[0]
        best = min(best, np.degrees(error))
    return best


def pause_the_seam(state, tmp_path, after_s: float):
    """Replay the SEAM on ``state`` (its virtual clock) and pause it ``after_s`` in."""
    path = state.path
    assert path.open_csv(write(tmp_path, "seam.csv", SEAM))
    freeze_at(state, state.clock, path.replay, after_s)
    assert path.pause()
    state.clock.release()
    finish(state)
    assert path.state is ReplayState.PAUSED
    return path


def test_pause_jog_resume_regains_the_seam_then_follows_it(tmp_path, arm):
    """Seen: paused, jogged Z +10 mm, resumed: the torch went straight to the next waypoint."""
    state, model = arm, arm.runner.model
    path = pause_the_seam(state, tmp_path, 3.0)
    said = " ".join(e.text for e in state.log.entries[-4:] if e.level is not Level.DETAIL)
    assert "replay path: paused; the robot holds its position." in said
    assert "STOP pressed" not in said and "Stopped by the operator" not in said
    assert "Paused at" in status(state)
    stop_pose = model.fk(state.runner.q)
    # Jog while paused: allowed; Resume then regains first.
    state.jog.set_mode(JogMode.INCREMENTAL)
    assert state.jog.press(JogAxis(tcp="z"), +1)
    finish(state)
    np.testing.assert_allclose(model.fk(state.runner.q)[:3, 3],
                               stop_pose[:3, 3] + [0, 0, 0.010], atol=1e-7)
    assert path.state is ReplayState.PAUSED
    before_resume = len(state.runner.output.delivered)
    assert path.resume()
    assert "Resuming: regaining 10.0 mm" in status(state)
    finish(state)
    assert path.state is ReplayState.IDLE and path.progress() == 1.0 and path.completed
    sent = delivered_q(state)[before_resume:]
    poses = [toolbox_tcp(model, q) for q in sent]
    regained = next(i for i, pose in enumerate(poses)
                    if np.linalg.norm(pose[:3, 3] - stop_pose[:3, 3]) < 1e-7)
    # The regain is a straight line down to the stop point ...
    for pose in poses[:regained]:
        assert _segment_distance(pose[:3, 3], stop_pose[:3, 3] + [0, 0, 0.010],
                                 stop_pose[:3, 3]) < 1e-8
    # ... and from there on every sample lies on the seam with the seam's orientation.
    seam = path.positions()
    for pose in poses[regained:]:
        distance = min(_segment_distance(pose[:3, 3], a, b)
                       for a, b in zip(seam, seam[1:], strict=False))
        assert distance < 1e-5  # 0.01 mm
        assert _seam_rotation_error_deg(model, path.waypoints, pose) < 0.01
    np.testing.assert_allclose(poses[-1][:3, 3], seam[-1], atol=1e-6)


def test_export_after_pause_and_resume_writes_the_whole_executed_motion(tmp_path, arm):
    """Seen: Export after Pause/Resume wrote only the resumed remainder (822 of 1075 samples)."""
    state = arm
    start = len(state.runner.output.delivered)
    path = pause_the_seam(state, tmp_path, 2.0)
    assert path.export(tmp_path / "paused.csv", tmp_path / "paused.png")
    paused = (tmp_path / "paused.csv").read_text().splitlines()
    assert paused[0].startswith("# partial:") and "paused" in paused[0]
    assert path.resume()
    finish(state)
    assert path.export(tmp_path / "whole.csv", tmp_path / "whole.png")
    rows = (tmp_path / "whole.csv").read_text().splitlines()
    assert not rows[0].startswith("#")
    exported = np.radians(np.array([[float(v) for v in r.split(",")[1:]] for r in rows[1:]]))
    delivered = delivered_q(state)[start:]
    # Every motion starts with the position held: that sample is delivered again, once.
    repeated = np.flatnonzero(np.abs(np.diff(delivered, axis=0)).max(axis=1) == 0.0) + 1
    assert len(repeated) == 1
    delivered = np.delete(delivered, repeated, axis=0)
    assert len(exported) == len(delivered)
    np.testing.assert_allclose(exported, delivered, atol=1e-9)


def test_leg_step_generator_and_foot_path(leg_state, tmp_path):
    leg, path = leg_state, leg_state.path
    model = leg.runner.model
    foot = model.fk(leg.runner.q)[:3, 3].copy()
    assert path.generate_steps({"length": "100", "height": "40", "duration": "1"})
    assert path.reachable.all()
    assert path.replay()
    finish(leg)
    assert path.progress() == 1.0
    heights = np.array([model.fk(q)[2, 3] for q in delivered_q(leg)])
    assert heights.max() == pytest.approx(foot[2] + 0.040, abs=1e-4)
    np.testing.assert_allclose(model.fk(leg.runner.q)[:3, 3], foot, atol=1e-6)
    assert not path.generate_steps({"length": "x", "height": "40", "duration": "1"})
    assert "Step length [mm]: 'x' is not a number" in status(leg)
    x, y, z = np.round(foot * 1000, 3)
    csv = f"x_mm,y_mm,z_mm\n{x},{y},{z}\n{x + 50},{y},{z}\n{x + 50},{y},{z + 30}\n"
    assert path.open_csv(write(tmp_path, "foot.csv", csv))
    assert path.replay()
    finish(leg)
    np.testing.assert_allclose(model.fk(leg.runner.q)[:3, 3], foot + [0.05, 0, 0.03], atol=1e-6)


# ---------------------------------------------------------------- jogging
def test_hold_to_jog_moves_at_the_jog_speed_and_decelerates_on_release(arm):
    """Released, a held jog decelerates at once within the joint's limit: it ramps up and
    down at the acceleration limit, so it covers the jog speed times the hold time."""
    state, clock = arm, arm.clock
    model, runner = state.runner.model, state.runner
    start = runner.q.copy()
    state.settings.set_text("jog_percent", "10")
    clock.arm(gate_at_s=1.0)
    assert state.jog.press(JogAxis(joint=0), +1)
    assert clock.reached.wait(WAIT_S)
    state.poll()
    assert state.jog.press(JogAxis(joint=0), +1)  # the key's auto-repeat: merged
    state.jog.release(JogAxis(joint=0), +1)
    at_release = len(runner.output.delivered)
    clock.release()
    finish(state)
    speed, decel = model.max_speed[0] * 0.10, model.max_decel[0]
    after = len(runner.output.delivered) - at_release
    assert after <= int(np.ceil(speed / decel / 0.01)) + 2  # slowing from the next sample
    sent = np.array([q for _, q in runner.output.delivered])
    accel = np.abs(np.diff(np.vstack([sent, sent[-1:], sent[-1:]]), 2, axis=0)) / 0.01 ** 2
    assert (accel <= model.max_decel * (1 + 1e-9)).all()
    moved = runner.q[0] - start[0]
    # a ramp up and one down at the same rate: the speed times the hold, to a period's travel
    assert moved == pytest.approx(speed * 1.0, abs=speed * 0.02)
    np.testing.assert_allclose(runner.q[1:], start[1:], atol=1e-12)


def test_a_held_jog_stops_at_the_soft_limit_and_says_so(arm):
    runner = arm.runner
    arm.settings.set_text("jog_percent", "100")
    assert arm.jog.press(JogAxis(joint=1), -1)
    finish(arm)  # the virtual clock lets it run until the limit
    assert runner.q[1] == pytest.approx(runner.model.limits[1, 0], abs=1e-12)
    assert "stopped at the end of the jog range" in status(arm)
    assert not arm.jog.press(JogAxis(joint=1), -1)
    assert "joint_2 is at the end of its range -90.0..90.0 deg" in status(arm)


def test_incremental_presses_are_merged_and_clamped_at_the_limit(arm):
    state, clock = arm, arm.clock
    runner, jog = state.runner, state.jog
    jog.set_mode(JogMode.INCREMENTAL)
    state.settings.set_text("joint_step_deg", "2")
    start = runner.q.copy()
    clock.arm(gate_at_s=0.05)
    assert jog.press(JogAxis(joint=3), +1)
    assert clock.reached.wait(WAIT_S)
    for _ in range(4):  # four fast clicks while the first step runs: none refused
        assert jog.press(JogAxis(joint=3), +1)
    clock.release()
    finish(state)
    assert runner.q[3] - start[3] == pytest.approx(np.radians(10.0), abs=1e-12)
    state.settings.set_text("joint_step_deg", "90")
    for _ in range(3):
        jog.press(JogAxis(joint=1), -1)
        finish(state)
    assert runner.q[1] == pytest.approx(runner.model.limits[1, 0], abs=1e-12)
    assert "joint_2 stopped at the end of its range, short of the step" in \
        " ".join(state.log.tail(6))


@pytest.mark.parametrize("frame", [Frame.BASE, Frame.TOOL])
@pytest.mark.parametrize("axis, sign", [("x", 1), ("z", -1), ("roll", 1), ("yaw", -1)])
def test_jog_tcp_steps_along_and_about_the_chosen_frame(arm, frame, axis, sign):
    model = arm.runner.model
    before = toolbox_tcp(model, arm.runner.q)
    arm.jog.set_mode(JogMode.INCREMENTAL)
    arm.jog.set_frame(frame)
    assert arm.jog.press(JogAxis(tcp=axis), sign)
    finish(arm)
    after = toolbox_tcp(model, arm.runner.q)
    delta = np.eye(4)
    if axis in "xyz":
        delta[:3, 3] = sign * 0.010 * np.eye(3)["xyz".index(axis)]
    else:
        rpy = np.zeros(3)
        rpy[("roll", "pitch", "yaw").index(axis)] = sign * np.radians(5)
        delta[:3, :3] = rpy_to_matrix(rpy)
    if frame is Frame.TOOL:
        expected = before @ delta
    else:
        expected = before.copy()
        expected[:3, :3] = delta[:3, :3] @ before[:3, :3]
        expected[:3, 3] += delta[:3, 3]
    np.testing.assert_allclose(after, expected, atol=1e-7)


def test_base_frame_rotations_turn_about_the_world_axes_by_the_readme_convention(arm):
    """Seen: base-frame 'roll +' at R 180 showed R 174.7. By the RPY convention of the README
    (R = Rz(yaw) Ry(pitch) Rx(roll)) a turn of +d about the world X axis is Rx(d) R; at
    yaw 180 deg that is Rz(180) Rx(roll - d): the displayed roll goes down, as the numbers say.
    At yaw 0 the same jog raises the displayed roll by d."""
    model, runner = arm.runner.model, arm.runner
    arm.jog.set_mode(JogMode.INCREMENTAL)
    for yaw, roll_change in ((180.0, -5.0), (0.0, +5.0)):
        goal = np.eye(4)
        goal[:3, :3] = rpy_to_matrix(np.radians([170.0, 0.0, yaw]))
        goal[:3, 3] = [1.5, 0.0, 1.0]
        move_to_joints(arm, model.ik(goal, runner.q).q)
        roll_before = np.degrees(matrix_to_rpy(model.fk(runner.q)[:3, :3]))[0]
        assert arm.jog.press(JogAxis(tcp="roll"), +1)
        finish(arm)
        after = toolbox_tcp(model, runner.q)
        expected = rpy_to_matrix(np.radians([5.0, 0, 0])) @ goal[:3, :3]
        np.testing.assert_allclose(after[:3, :3], expected, atol=1e-9)
        roll_after = np.degrees(matrix_to_rpy(after[:3, :3]))[0]
        assert roll_after - roll_before == pytest.approx(roll_change, abs=1e-6)


def test_leg_jogs_positions_only(leg_state):
    leg = leg_state
    model = leg.runner.model
    before = toolbox_tcp(model, leg.runner.q)[:3, 3]
    leg.jog.set_mode(JogMode.INCREMENTAL)
    assert leg.jog.press(JogAxis(tcp="z"), +1)
    finish(leg)
    np.testing.assert_allclose(model.fk(leg.runner.q)[:3, 3], before + [0, 0, 0.010], atol=1e-7)
    assert not leg.jog.press(JogAxis(tcp="roll"), +1)
    assert "jogs along x, y, z" in status(leg)


# ---------------------------------------------------------------- named poses
def test_named_poses_save_overwrite_go_to_rename_delete_undo(tmp_path):
    state = started(poses_file=tmp_path / "poses.json")
    try:
        poses, runner = state.poses, state.runner
        q_saved = deg_to_rad([30, -20, 140, 10, 60, 5])
        move_to_joints(state, q_saved)
        assert poses.save("above seam") is True
        assert poses.names() == ["above seam"]
        move_to_joints(state, runner.model.home)
        question = poses.save("above seam")  # never overwritten silently: asked first
        assert isinstance(question, Confirmation) and "Replace it" in question.question
        stored = state.poses.store.get(runner.model.name, "above seam")
        np.testing.assert_allclose(stored.joints, q_saved)
        assert question.confirm()
        np.testing.assert_allclose(state.poses.store.get(runner.model.name, "above seam").joints,
                                   runner.model.home)
        assert poses.save("   ") is False
        move_to_joints(state, q_saved)
        assert poses.save("seam start") is True
        assert poses.go_to("above seam")
        finish(state)
        np.testing.assert_allclose(runner.q, runner.model.home, atol=1e-9)
        assert poses.rename("seam start", "seam begin")
        assert poses.names() == ["above seam", "seam begin"]
        question = poses.delete("seam begin")
        assert poses.names() == ["above seam", "seam begin"]  # nothing before "yes"
        assert question.confirm()
        assert poses.names() == ["above seam"] and "Undo brings it back" in status(state)
        assert poses.undo_delete()
        assert poses.names() == ["above seam", "seam begin"]
        np.testing.assert_allclose(state.poses.store.get(runner.model.name, "seam begin").joints,
                                   q_saved)
        assert not poses.undo_delete()
        stored = json.loads((tmp_path / "poses.json").read_text())
        assert set(stored["robots"]["ER50-C20"]) == {"above seam", "seam begin"}
    finally:
        state.close()


# ---------------------------------------------------------------- operator language
def test_a_late_stream_is_said_in_operator_words():
    """Seen: '122 samples were more than one period late ... shifted by 1989.2 ms'."""
    from er50_gui.controllers.motion_runner import MotionStatus, _operator_sentence, _Run
    from outputs.base import StreamResult, StreamStatus

    result = StreamResult(StreamStatus.COMPLETED, "Sent 100 samples ... shifted by 1189.2 ms",
                          100, None, None, late_samples=12, max_lateness_s=0.4,
                          shifted_s=1.1892)
    text = _operator_sentence(_Run(1, "MoveJ", None), MotionStatus.COMPLETED, result)
    assert text == ("MoveJ: done. It took 1.2 s longer than planned because the computer was "
                    "busy.")


def test_the_state_file_has_what_the_operator_sees(arm, tmp_path):
    from er50_gui.controllers.state_file import write_state

    type_fk_of(arm, arm.runner.model.home)
    arm.target.solve()
    arm.target.set_text("x", "abc")
    write_state(tmp_path / "state.json", arm.state_dict())
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["robot"] == "er50" and state["activity"] == "idle"
    assert state["solutions"] == len(arm.target.view.rows) and state["selected"] == 1
    assert state["field_errors"] == {"x": "'abc' is not a number"}
    assert state["form_shows_solutions"] is False
    assert state["joint_names"] == list(arm.runner.model.joint_names)
    np.testing.assert_allclose(state["joints_deg"], np.degrees(arm.runner.model.home), atol=1e-6)
    guide = (ROOT / "docs" / "window.md").read_text()
    for key in state:
        assert f"`{key}`" in guide, f"docs/window.md documents the state file's {key!r}"


# ---------------------------------------------------------------- outputs and failures
def test_an_output_that_cannot_open_falls_back_to_the_preview():
    from outputs import OutputError, make_output

    def unreachable(name, model):
        if name == "ros":
            raise OutputError("no ROS master at http://127.0.0.1:1")
        return make_output(name, model)

    state = started(output="ros", make_output=unreachable)
    try:
        assert state.runner.output_name == "none"
        assert any("cannot be opened (no ROS master" in e.text for e in state.log.entries)
        assert "preview only" in state.runner.output_text()
    finally:
        state.close()


def test_an_unexpected_failure_is_a_sentence_not_a_traceback(arm):
    def broken_plan():
        raise ZeroDivisionError("division by zero")

    assert arm.runner.run_motion("MoveJ", broken_plan)
    finish(arm)
    assert status(arm).startswith("MoveJ: Unexpected problem while moving (ZeroDivisionError")
    assert "Traceback" not in status(arm) and arm.runner.activity is Activity.IDLE


def test_the_real_pybullet_output_executes_a_move():
    """The embedded default: PyBullet DIRECT, streamed in real time on the real clock."""
    from er50_gui.controllers.operator_state import OperatorState

    state = OperatorState("er50", "sim")
    state.start()
    try:
        assert state.wait_idle(WAIT_S) and state.runner.output_name == "sim", status(state)
        q_goal = state.runner.model.home + deg_to_rad([8, 5, -5, 0, 5, 10])
        type_fk_of(state, q_goal)
        state.target.solve()
        state.settings.set_text("speed_percent", "100")
        assert state.target.move()
        finish(state)
        assert "done (the robot followed within" in status(state)
        np.testing.assert_allclose(state.runner.q, q_goal, atol=1e-9)
        measured = state.runner.output.measured_q()
        np.testing.assert_allclose(measured, q_goal, atol=np.radians(0.5))
    finally:
        state.close()


# ---------------------------------------------------------------- stop always wins (review)
def test_one_held_jog_at_a_time_and_its_release_stops_it(arm):
    state, clock = arm, arm.clock
    clock.arm(gate_at_s=0.5)
    assert state.jog.press(JogAxis(joint=0), +1)
    assert clock.reached.wait(WAIT_S)
    state.poll()
    assert not state.jog.press(JogAxis(joint=1), +1)  # refused while the first is held
    assert "One jog at a time" in status(state)
    state.jog.release(JogAxis(joint=1), +1)  # not the held one: nothing happens
    assert state.runner.moving
    state.jog.release(JogAxis(joint=0), +1)
    clock.release()
    finish(state)
    assert "stopped; the robot holds its position" in status(state)


def test_stop_drops_queued_jog_steps(arm):
    state, clock = arm, arm.clock
    state.jog.set_mode(JogMode.INCREMENTAL)
    start = state.runner.q.copy()
    clock.arm(gate_at_s=0.05)
    assert state.jog.press(JogAxis(joint=3), +1)
    assert clock.reached.wait(WAIT_S)
    assert state.jog.press(JogAxis(joint=3), +1) and state.jog.press(JogAxis(joint=3), +1)
    assert not state.jog.press(JogAxis(joint=2), +1)  # another button waits its turn
    state.stop()
    clock.release()
    finish(state)
    moved = state.runner.q[3] - start[3]
    assert 0 < moved < np.radians(5.0)  # part of the first step, none of the queued ones


def test_a_stop_between_a_motion_and_its_follow_on_starts_nothing(arm):
    from trajectory_planner import plan_movej

    runner = arm.runner
    started_follow_on = []

    def follow_on(outcome):
        q = runner.q.copy()
        started_follow_on.append(runner.run_motion(
            "follow-on", lambda: plan_movej(runner.model, q, runner.model.home)))

    goal = runner.model.home + np.radians([5, 0, 0, 0, 0, 0])
    q0 = runner.q.copy()
    assert runner.run_motion("first", lambda: plan_movej(runner.model, q0, goal), follow_on)
    assert runner._jobs.join(WAIT_S)  # the motion ended; its on_finish has not run yet
    arm.stop()
    finish(arm)
    assert started_follow_on == [False]
    assert "follow-on: not started, STOP was pressed." in status(arm)
    np.testing.assert_allclose(runner.q, goal, atol=1e-9)


def test_pause_during_the_regain_keeps_the_replay_paused(tmp_path, arm):
    state, clock = arm, arm.clock
    path = pause_the_seam(state, tmp_path, 3.0)
    state.jog.set_mode(JogMode.INCREMENTAL)
    state.settings.set_text("linear_step_mm", "100")
    assert state.jog.press(JogAxis(tcp="z"), +1)
    finish(state)
    clock.arm(gate_at_s=0.5)
    assert path.resume() and path.state is ReplayState.REGAINING
    assert clock.reached.wait(WAIT_S)
    assert path.pause()  # Pause during the regain
    clock.release()
    finish(state)
    assert path.state is ReplayState.PAUSED and not state.runner.moving
    assert "stays paused" in status(state)
    assert path.resume()  # and Resume regains from where it is now
    finish(state)
    assert path.state is ReplayState.IDLE and path.completed
