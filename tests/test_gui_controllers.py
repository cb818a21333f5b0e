"""The operator's window without a display: every workflow through the controllers.

Time is driven by hand: the controller's clock and sleep are a virtual clock
that the stream's pacing advances, so a 2 s move runs in milliseconds and a
test can stop it at a chosen sample. The fake output is the real
``outputs.base.Output`` with only its delivery hook replaced, so the safety
gate and the real-time pacing are the production ones. FK is checked against
the toolbox's own ``fkine`` (independent of the analytic IK under test).
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from er50_gui.operator_controller import Activity, Frame, Level, MoveMode, OperatorController
from er50_gui.path_controller import PathController, ReplayState
from er50_gui.poses_controller import PosesController
from outputs.base import Output
from units import deg_to_rad, rpy_to_matrix

ROOT = Path(__file__).resolve().parent.parent
WAIT_S = 60.0


class VirtualClock:
    """clock() and sleep(): sleeping advances the time at once.

    With ``gate_at_s`` set, the sleep that would pass that time blocks until
    the test calls :meth:`release`: the stream is frozen mid-move there.
    """

    def __init__(self, gate_at_s: float | None = None):
        self.now = 100.0
        self.gate_at_s = gate_at_s
        self._origin = None
        self.reached = threading.Event()
        self._released = threading.Event()

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        if self.gate_at_s is not None and self._origin is not None and \
                self.now - self._origin >= self.gate_at_s and not self._released.is_set():
            self.reached.set()
            assert self._released.wait(WAIT_S), "the test never released the clock"
        self.now += seconds

    def arm(self, gate_at_s: float) -> None:
        """Freeze the next stream ``gate_at_s`` seconds after now."""
        self.gate_at_s, self._origin = gate_at_s, self.now
        self.reached.clear()
        self._released.clear()

    def release(self) -> None:
        self._released.set()


class FakeOutput(Output):
    """The production Output with a recording delivery: what would reach a robot."""

    name = "fake"

    def __init__(self, model):
        super().__init__(model)
        self.delivered: list[tuple[float, np.ndarray]] = []

    def _deliver(self, time_s, q, first) -> None:
        self.delivered.append((time_s, np.array(q)))


def make_fake(name, model):
    return FakeOutput(model)


def started(robot="er50", output="sim", clock=None, make_output=make_fake):
    clock = clock or VirtualClock()
    operator = OperatorController(robot, output, clock=clock, sleep=clock.sleep,
                                  make_output=make_output)
    operator.start()
    assert operator.wait_idle(WAIT_S)
    assert operator.ready, operator.status_line
    return operator


@pytest.fixture
def arm():
    operator = started()
    yield operator
    operator.close()


@pytest.fixture
def leg_operator():
    operator = started("leg")
    yield operator
    operator.close()


def type_pose(operator, xyz_mm, rpy_deg=None):
    for key, value in zip(("x", "y", "z"), xyz_mm, strict=True):
        operator.set_text(key, str(value))
    if rpy_deg is not None:
        for key, value in zip(("roll", "pitch", "yaw"), rpy_deg, strict=True):
            operator.set_text(key, str(value))


def type_fk_of(operator, q):
    """Type the TCP pose of joints q into the form, as the operator would read it."""
    from units import pose_to_operator

    xyz, rpy = pose_to_operator(operator.model.fk(q))
    type_pose(operator, [f"{v:.6f}" for v in xyz],
              None if operator.model.position_only else [f"{v:.8f}" for v in rpy])


def toolbox_tcp(model, q) -> np.ndarray:
    return np.asarray(model.robot.fkine(q).A)


def delivered_q(operator) -> np.ndarray:
    return np.array([q for _, q in operator.output.delivered])


def finish(operator):
    assert operator.wait_idle(WAIT_S)
    assert not operator.moving
    return operator


# ---------------------------------------------------------------- structure
def test_controllers_import_with_tkinter_blocked():
    """Every module but the tk_* views imports in a Python where tkinter cannot be imported."""
    modules = sorted(p.stem for p in (ROOT / "er50_gui").glob("*.py")
                     if not p.stem.startswith(("tk_", "__")))
    assert {"operator_controller", "path_controller", "poses_controller", "app"} <= set(modules)
    script = f"""
import importlib, importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('tkinter', '_tkinter') or 'backend_tk' in name \\
                or name.endswith('_backend_tk'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
for name in {modules!r}:
    importlib.import_module('er50_gui.' + name)
try:
    importlib.import_module('er50_gui.tk_window')
except ImportError as exc:
    print('view blocked:', exc)
print('imported', len({modules!r}))
"""
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"imported {len(modules)}" in done.stdout
    assert "view blocked: blocked: tkinter" in done.stdout  # the block is real


# ---------------------------------------------------------------- the form
def test_form_adapts_to_the_robot(arm):
    assert [f.label for f in arm.fields] == ["X [mm]", "Y [mm]", "Z [mm]", "Roll [deg]",
                                             "Pitch [deg]", "Yaw [deg]"]
    assert arm.choose_robot("leg")
    finish(arm)
    assert arm.model.position_only
    assert [f.label for f in arm.fields] == ["X [mm]", "Y [mm]", "Z [mm]"]
    np.testing.assert_allclose(arm.q, arm.model.home)


@pytest.mark.parametrize("field, text, reason", [
    ("x", "abc", "'abc' is not a number"),
    ("y", "", "empty: type a number in mm"),
    ("z", "nan", "'nan' is not a finite number"),
    ("roll", "inf", "'inf' is not a finite number"),
    ("x", "1e9", "outside -6000..6000 mm"),
    ("pitch", "720", "outside -360..360 deg"),
])
def test_a_bad_value_is_marked_at_its_field_and_nothing_moves(arm, field, text, reason):
    arm.set_text(field, text)
    assert arm.solve() is None
    assert reason in arm.field_errors[field]
    assert set(arm.field_errors) == {field}
    assert arm.status_line.startswith("Not moved; fix the marked fields.")
    assert not arm.move()
    assert arm.output.delivered == []


def test_use_current_pose_fills_the_form_with_the_tcp(arm):
    arm.set_text("x", "garbage")
    assert arm.use_current_pose()
    tcp = toolbox_tcp(arm.model, arm.q)
    assert float(arm.texts["x"]) == pytest.approx(tcp[0, 3] * 1000, abs=1e-3)
    assert float(arm.texts["z"]) == pytest.approx(tcp[2, 3] * 1000, abs=1e-3)
    assert arm.field_errors == {}


def test_bad_motion_settings_are_marked(arm):
    type_fk_of(arm, arm.model.home)
    arm.solve()
    arm.set_text("speed_percent", "0")
    assert not arm.move()
    assert "outside 1..100 %" in arm.setting_errors["speed_percent"]
    arm.set_text("speed_percent", "fast")
    assert not arm.jog_joint(0, +1)
    assert arm.setting_errors["speed_percent"] == "'fast' is not a number"
    assert arm.output.delivered == []


# ---------------------------------------------------------------- solving
def test_solve_shows_every_solution_and_selects_the_nearest_valid(arm):
    q_goal = deg_to_rad([20, -40, 160, 30, 50, -20])
    type_fk_of(arm, q_goal)
    view = arm.solve()
    result = arm.ik
    assert view is not None and view.status == "ok"
    assert len(view.rows) == len(result.solutions) >= 4
    target = arm.target
    for row in view.rows:
        reached = toolbox_tcp(arm.model, deg_to_rad(row.joints_deg))
        np.testing.assert_allclose(reached, target, atol=1e-6)
        assert row.configuration.count("/") == 2
        assert (row.note == "within limits") == row.valid
        if not row.valid:
            assert row.note.startswith("blocked by joint_")
    valid = [r for r in view.rows if r.valid]
    assert view.selected == min(valid, key=lambda r: r.distance_s).index
    np.testing.assert_allclose(view.rows[view.selected].joints_deg, np.degrees(q_goal),
                               atol=1e-6)  # from home, the typed pose's own joints are nearest
    info = arm.selection_info()
    assert info.manipulability == pytest.approx(arm.model.manipulability(q_goal), rel=1e-6)
    assert info.warning == ""


def test_an_unreachable_target_says_why_and_cannot_be_moved_to(arm):
    type_pose(arm, [4000, 0, 1000], [180, 0, 180])
    view = arm.solve()
    assert view.status == "unreachable" and view.rows == () and view.selected is None
    assert "out of reach" in view.message and "mm outside the workspace" in view.message
    assert not arm.move()
    assert "Solve a target first" in arm.status_line


def test_choosing_another_solution_and_a_blocked_one(arm):
    type_fk_of(arm, deg_to_rad([20, -40, 160, 30, 50, -20]))
    view = arm.solve()
    other = next(r for r in view.rows if r.valid and r.index != view.selected)
    info = arm.select(other.index)
    assert info.valid and arm.selected == other.index
    assert info.condition_number == pytest.approx(
        arm.model.condition_number(deg_to_rad(other.joints_deg)), rel=1e-6)
    blocked = next(r for r in view.rows if not r.valid)
    assert not arm.select(blocked.index).valid
    assert not arm.move()
    assert "blocked by" in arm.status_line
    assert arm.output.delivered == []
    assert arm.select(99) is None


def test_a_solution_near_the_wrist_singularity_is_flagged(arm):
    type_fk_of(arm, deg_to_rad([10, -50, 160, 0, 1.0, 0]))
    arm.solve()
    warning = arm.selection_info().warning
    assert "wrist singularity" in warning and "condition number" in warning


# ---------------------------------------------------------------- moving
def test_movej_reaches_the_selected_solution_through_the_output(arm):
    q_goal = deg_to_rad([20, -40, 160, 30, 50, -20])
    type_fk_of(arm, q_goal)
    arm.solve()
    assert arm.move()
    finish(arm)
    sent = delivered_q(arm)
    assert len(sent) == len(arm.last_trajectory) > 10
    np.testing.assert_allclose(sent[0], arm.model.home, atol=1e-12)
    np.testing.assert_allclose(sent[-1], q_goal, atol=1e-9)
    np.testing.assert_allclose(arm.q, q_goal, atol=1e-9)
    live = arm.live_state()
    np.testing.assert_allclose(live.tcp_mm, toolbox_tcp(arm.model, q_goal)[:3, 3] * 1000,
                               atol=1e-6)
    assert live.activity is Activity.IDLE and live.progress is None
    assert "MoveJ: Sent" in arm.status_line
    assert len(arm.trace) == len(sent)


def test_movel_keeps_the_tcp_on_the_straight_line(arm):
    start_tcp = arm.model.fk(arm.q)
    goal = start_tcp.copy()
    goal[:3, 3] += [0.0, 0.3, -0.2]
    type_fk_of(arm, arm.model.ik(goal, arm.q).q)
    arm.solve()
    arm.set_mode(MoveMode.MOVEL)
    assert arm.move()
    finish(arm)
    tcp = np.array([toolbox_tcp(arm.model, q)[:3, 3] for q in delivered_q(arm)])
    direction = (goal[:3, 3] - start_tcp[:3, 3]) / np.linalg.norm(goal[:3, 3] - start_tcp[:3, 3])
    offsets = tcp - start_tcp[:3, 3]
    off_line = offsets - np.outer(offsets @ direction, direction)
    assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-6
    np.testing.assert_allclose(tcp[-1], goal[:3, 3], atol=1e-6)


def test_the_speed_override_slows_the_motion(arm):
    q_goal = deg_to_rad([40, -30, 150, 0, 40, 0])
    durations = {}
    for percent in ("100", "25"):
        arm.set_text("speed_percent", percent)
        type_fk_of(arm, q_goal)
        arm.solve()
        assert arm.move()
        finish(arm)
        durations[percent] = arm.last_trajectory.duration
        arm.move_to_joints(arm.model.home, "back home")
        finish(arm)
    assert durations["25"] == pytest.approx(4 * durations["100"], rel=0.03)


def test_stop_halts_mid_move_and_holds_the_last_sample():
    clock = VirtualClock()
    operator = started(clock=clock)
    try:
        q_goal = deg_to_rad([60, -30, 150, 0, 40, 0])
        type_fk_of(operator, q_goal)
        operator.solve()
        clock.arm(gate_at_s=0.5)
        assert operator.move()
        assert clock.reached.wait(WAIT_S)
        operator.poll()
        assert operator.moving and operator.live_state().progress > 0
        assert not operator.jog_joint(0, +1)  # refused while moving
        operator.stop()
        clock.release()
        finish(operator)
        sent = delivered_q(operator)
        total = len(operator.last_trajectory)
        assert 0 < len(sent) < total
        np.testing.assert_allclose(operator.q, sent[-1])
        assert "Stopped by the operator" in operator.status_line
        entry = operator.log_entries[-1]
        assert entry.level is Level.WARNING
    finally:
        operator.close()


# ---------------------------------------------------------------- jogging
def test_jog_joint_moves_exactly_one_step_and_refuses_past_the_limit(arm):
    arm.set_text("joint_step_deg", "7.5")
    assert arm.jog_joint(1, -1)
    finish(arm)
    expected = arm.model.home.copy()
    expected[1] -= np.radians(7.5)
    np.testing.assert_allclose(arm.q, expected, atol=1e-12)
    sent_before = len(arm.output.delivered)
    arm.set_text("joint_step_deg", "90")
    assert not arm.jog_joint(1, -1)  # -67.5 - 90 < -90
    assert "joint_2 would leave its range -90.0..90.0 deg" in arm.status_line
    assert len(arm.output.delivered) == sent_before


@pytest.mark.parametrize("frame", [Frame.BASE, Frame.TOOL])
@pytest.mark.parametrize("axis, sign", [("x", 1), ("z", -1), ("roll", 1), ("yaw", -1)])
def test_jog_tcp_steps_along_and_about_the_chosen_frame(arm, frame, axis, sign):
    before = toolbox_tcp(arm.model, arm.q)
    arm.set_jog_frame(frame)
    assert arm.jog_tcp(axis, sign)
    finish(arm)
    after = toolbox_tcp(arm.model, arm.q)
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


def test_leg_jogs_positions_only(leg_operator):
    leg = leg_operator
    before = toolbox_tcp(leg.model, leg.q)[:3, 3]
    assert leg.jog_tcp("z", +1)
    finish(leg)
    np.testing.assert_allclose(leg.model.fk(leg.q)[:3, 3], before + [0, 0, 0.010], atol=1e-7)
    assert not leg.jog_tcp("roll", +1)
    assert "jogs along x, y, z" in leg.status_line


# ---------------------------------------------------------------- named poses
def test_named_poses_save_go_to_rename_delete(arm, tmp_path):
    from motion.pose_store import PoseStore

    poses = PosesController(arm, PoseStore(tmp_path / "poses.json"))
    q_saved = deg_to_rad([30, -20, 140, 10, 60, 5])
    arm.move_to_joints(q_saved, "setup")
    finish(arm)
    assert poses.save("above seam")
    assert poses.names() == ["above seam"]
    assert not poses.save("above seam")  # never overwritten silently
    assert "already exists" in arm.status_line
    assert not poses.save("   ")
    arm.move_to_joints(arm.model.home, "home")
    finish(arm)
    assert poses.go_to("above seam")
    finish(arm)
    np.testing.assert_allclose(arm.q, q_saved, atol=1e-9)
    assert poses.rename("above seam", "seam start")
    assert poses.names() == ["seam start"]
    assert not poses.go_to("above seam")
    assert poses.delete("seam start")
    assert poses.names() == []
    stored = json.loads((tmp_path / "poses.json").read_text())
    assert stored["robots"] in ({}, {"ER50-C20": {}})


# ---------------------------------------------------------------- paths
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


def test_a_path_with_a_bad_row_is_refused_with_its_row_and_column(arm, tmp_path):
    paths = PathController(arm)
    bad = SEAM.replace("1500,0,1000", "1500,zero,1000")
    assert not paths.open_csv(write(tmp_path, "bad.csv", bad))
    assert "row 2" in arm.status_line and "y_mm" in arm.status_line
    assert paths.waypoints == []
    assert not paths.replay()


def test_the_preview_marks_unreachable_waypoints(arm, tmp_path):
    paths = PathController(arm)
    far = SEAM.replace("1500,0,1000", "3500,0,1000")
    assert paths.open_csv(write(tmp_path, "far.csv", far))
    assert paths.reachable.tolist() == [True, False, True, True]
    assert "1 unreachable" in arm.status_line and "rows 2" in arm.status_line
    np.testing.assert_allclose(paths.positions()[1], [3.5, 0, 1.0])
    assert paths.check()
    finish(arm)
    assert paths.check_message.startswith("Row 2:")


def test_check_replay_and_export_a_weld_path(arm, tmp_path):
    paths = PathController(arm)
    assert paths.open_csv(write(tmp_path, "seam.csv", SEAM))
    assert paths.check()
    finish(arm)
    assert arm.log_entries[-1].level is Level.INFO, arm.status_line
    assert paths.replay()
    finish(arm)
    assert paths.state is ReplayState.IDLE and paths.progress() == 1.0
    tcp = np.array([toolbox_tcp(arm.model, q)[:3, 3] for q in delivered_q(arm)])
    for waypoint in paths.positions():
        assert np.min(np.linalg.norm(tcp - waypoint, axis=1)) < 1e-6
    np.testing.assert_allclose(tcp[-1], paths.positions()[-1], atol=1e-6)
    assert paths.export(tmp_path / "seam_traj.csv", tmp_path / "seam_traj.png")
    rows = (tmp_path / "seam_traj.csv").read_text().splitlines()
    assert len(rows) == len(paths.trajectory) + 1
    assert (tmp_path / "seam_traj.png").read_bytes()[:4] == b"\x89PNG"


def test_pause_and_resume_continue_along_the_seam(tmp_path):
    clock = VirtualClock()
    operator = started(clock=clock)
    try:
        paths = PathController(operator)
        assert paths.open_csv(write(tmp_path, "seam.csv", SEAM))
        assert paths.replay()
        clock.arm(gate_at_s=3.0)
        assert clock.reached.wait(WAIT_S)
        assert paths.pause()
        clock.release()
        finish(operator)
        assert paths.state is ReplayState.PAUSED
        paused_at = len(operator.output.delivered)
        assert 0 < paths.progress() < 1
        assert paths.resume()
        finish(operator)
        assert paths.state is ReplayState.IDLE and paths.progress() == 1.0
        tcp = np.array([toolbox_tcp(operator.model, q)[:3, 3] for q in delivered_q(operator)])
        np.testing.assert_allclose(tcp[-1], paths.positions()[-1], atol=1e-6)
        # After the pause every TCP position lies on the seam's polyline.
        seam = paths.positions()
        distances = [min(_segment_distance(p, a, b) for a, b in zip(seam, seam[1:], strict=False))
                     for p in tcp[paused_at:]]
        assert max(distances) < 1e-6
    finally:
        operator.close()


def _segment_distance(p, a, b) -> float:
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def test_leg_step_generator_and_foot_path(leg_operator, tmp_path):
    leg = leg_operator
    paths = PathController(leg)
    foot = leg.model.fk(leg.q)[:3, 3].copy()
    assert paths.generate_steps(100.0, 40.0, 1.0)
    assert paths.reachable.all()
    assert paths.replay()
    finish(leg)
    assert paths.progress() == 1.0
    heights = np.array([leg.model.fk(q)[2, 3] for q in delivered_q(leg)])
    assert heights.max() == pytest.approx(foot[2] + 0.040, abs=1e-4)
    np.testing.assert_allclose(leg.model.fk(leg.q)[:3, 3], foot, atol=1e-6)
    x, y, z = np.round(foot * 1000, 3)
    csv = f"x_mm,y_mm,z_mm\n{x},{y},{z}\n{x + 50},{y},{z}\n{x + 50},{y},{z + 30}\n"
    assert paths.open_csv(write(tmp_path, "foot.csv", csv))
    assert paths.replay()
    finish(leg)
    np.testing.assert_allclose(leg.model.fk(leg.q)[:3, 3], foot + [0.05, 0, 0.03], atol=1e-6)
    arm = started(output="none")
    try:
        assert not PathController(arm).generate_steps(100, 40, 1)  # arms have no step generator
        assert "for a leg" in arm.status_line
    finally:
        arm.close()


# ---------------------------------------------------------------- robots and outputs
def test_switching_robots_and_a_bad_robot_file(arm, tmp_path):
    assert arm.choose_robot("leg")
    finish(arm)
    assert arm.model.name == "leg" and arm.output.model is arm.model
    bad = write(tmp_path, "bad.yaml", "name: broken\nkind: arm\n")
    assert arm.choose_robot(str(bad))
    finish(arm)
    assert arm.model.name == "leg" and arm.robot_choice == "leg"
    assert any("bad.yaml" in e.text for e in arm.log_entries if e.level is Level.ERROR)
    assert "Still working with leg" in arm.status_line
    assert arm.choose_robot("er50")
    finish(arm)
    assert arm.model.name == "ER50-C20"


def test_an_output_that_cannot_open_falls_back_to_the_preview():
    from outputs import OutputError, make_output

    def unreachable(name, model):
        if name == "ros":
            raise OutputError("no ROS master at http://127.0.0.1:1")
        return make_output(name, model)

    operator = started(output="ros", make_output=unreachable)
    try:
        assert operator.output_name == "none"
        assert any("cannot be opened (no ROS master" in e.text for e in operator.log_entries)
        assert "preview only" in operator.output_text()
    finally:
        operator.close()


def test_an_unexpected_failure_is_a_sentence_not_a_traceback(arm):
    def broken_plan():
        raise ZeroDivisionError("division by zero")

    assert arm.run_motion("MoveJ", broken_plan)
    finish(arm)
    assert arm.status_line.startswith("MoveJ: Unexpected problem while moving "
                                      "(ZeroDivisionError")
    assert "Traceback" not in arm.status_line and arm.activity is Activity.IDLE


def test_the_real_pybullet_output_executes_a_move():
    """The embedded default: PyBullet DIRECT, streamed in real time on the real clock."""
    operator = OperatorController("er50", "sim")
    operator.start()
    try:
        assert operator.wait_idle(WAIT_S) and operator.output_name == "sim", operator.status_line
        q_goal = operator.model.home + deg_to_rad([8, 5, -5, 0, 5, 10])
        type_fk_of(operator, q_goal)
        operator.solve()
        operator.set_text("speed_percent", "100")
        assert operator.move()
        finish(operator)
        assert "Sent" in operator.status_line and "tracking error" in operator.status_line
        np.testing.assert_allclose(operator.q, q_goal, atol=1e-9)
        measured = operator.output.measured_q()
        np.testing.assert_allclose(measured, q_goal, atol=np.radians(0.5))
        assert operator.live_state().tracking_error_deg is not None
    finally:
        operator.close()


def test_state_dict_is_json_for_the_state_file(arm, tmp_path):
    from er50_gui.state_file import write_state

    type_fk_of(arm, arm.model.home)
    arm.solve()
    write_state(tmp_path / "state.json", arm.state_dict())
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["robot"] == "er50" and state["activity"] == "idle"
    assert state["solutions"] == len(arm.solve_view.rows)
    np.testing.assert_allclose(state["joints_deg"], np.degrees(arm.model.home), atol=1e-6)
