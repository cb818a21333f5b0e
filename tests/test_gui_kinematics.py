"""The Kinematics tab: the Jacobian, its singular conditions and a manipulability slice.

The controller is driven headless with the operator's state, the fake
output and the virtual clock of tests/gui_testing.py; every
derivation goes through the lab tests' session cache (tests/lab_testing.py),
so each robot is derived once per test session. What is shown is checked
against the lab itself (``lab.summary``, ``lab.manipulability_slice``) and
the slice's values against Yoshikawa's measure of the toolbox's own ``jacob0``
(independent of the generated Jacobian the window switches to). The last
test renders the tab on Xvfb and leaves a screenshot in artifacts/.
"""

from __future__ import annotations

import gc
import time

import numpy as np
import pytest
from gui_testing import VirtualClock, finish, move_to_joints, started
from lab_testing import SESSION_CACHE

import lab
from er50_gui.controllers.kinematics import (
    KinematicsController,
    KinematicsState,
    LineStyle,
    role_name,
)
from errors import DataFileError
from lab.cache import DerivationCache
from units import deg_to_rad, m_to_mm, rad_to_deg

WAIT_S = 60.0


def toolbox_manipulability(model, q) -> float:
    """sqrt(det(J J^T)) of the toolbox's jacob0 (the position rows for a leg)."""
    jacobian = model.ets.jacob0(np.asarray(q, float))
    task = jacobian[:3] if model.position_only else jacobian
    return float(np.sqrt(max(np.linalg.det(task @ task.T), 0.0)))


def shown(operator, cache=SESSION_CACHE) -> KinematicsController:
    """The tab shown and its derivation run to its end."""
    kinematics = KinematicsController(operator.log, operator.runner, cache)
    kinematics.tab_shown()
    assert kinematics.wait_idle(WAIT_S), kinematics.message
    return kinematics


@pytest.fixture(scope="module", autouse=True)
def tk_leftovers_collected_here():
    """Collect the Tk objects earlier window tests left in reference cycles, on this thread.

    Otherwise the garbage collector may run them in a worker thread (the derivation
    allocates a lot), where Tk refuses to delete them and pytest reports it.
    """
    gc.collect()


@pytest.fixture(params=["er50", "leg"])
def operator(request):
    operator = started(request.param)
    yield operator
    operator.close()


def start_movej(state, goal) -> None:
    from trajectory_planner import plan_movej

    runner = state.runner
    start = runner.q.copy()
    assert runner.run_motion("MoveJ", lambda: plan_movej(runner.model, start, goal, 0.5))


def test_nothing_is_derived_until_the_tab_is_shown(operator):
    kinematics = KinematicsController(operator.log, operator.runner, SESSION_CACHE)
    kinematics.poll()
    assert kinematics.state is KinematicsState.INACTIVE and not kinematics.busy
    assert kinematics.slice is None and kinematics.marker() is None
    kinematics.tab_shown()
    assert kinematics.state is KinematicsState.DERIVING
    assert kinematics.message.startswith(f"Deriving the Jacobian of {operator.runner.model.name}")
    assert kinematics.wait_idle(WAIT_S)
    assert kinematics.state is KinematicsState.READY


def test_the_text_is_the_labs_summary(operator):
    kinematics = shown(operator)
    model = operator.runner.model
    expected = lab.summary(model, SESSION_CACHE)
    assert kinematics.summary == expected
    text = [line.text for line in kinematics.lines]
    formulas = {line.text for line in kinematics.lines if line.style is LineStyle.FORMULA}
    assert text[0] == f"{model.name}: singular conditions"
    assert f"Geometric Jacobian J(q), 6 x {model.n}, world frame" in text
    for row, entries in zip(("vx", "vy", "vz", "wx", "wy", "wz"), expected.jacobian, strict=True):
        for j, entry in enumerate(entries):
            assert f"J[{row}, q{j + 1}] = {entry}" in formulas
    assert "det = " + " * ".join(f"({f})" for f in expected.det_factors) in formulas
    for condition in expected.singularities:
        name = role_name(condition.role, model.position_only)
        assert f"{name}: {condition.condition}" in formulas
        if model.position_only:  # a leg's factors are named for a leg, not an arm
            assert name in ("knee", "hip")
        assert condition.meaning in text and condition.solution in text
    assert "Jacobian ready after" in kinematics.message
    assert "the window now uses the generated Jacobian" in operator.log.status_line


def test_the_model_switches_to_the_generated_jacobian(operator):
    model = operator.runner.model
    shown(operator)
    # The attribute RobotModel.use_jacobian sets: the lab's function, not jacob0.
    assert model._jacobian is lab.fast_jacobian(model, SESSION_CACHE)
    for q in np.random.default_rng(5).uniform(model.limits[:, 0], model.limits[:, 1],
                                              (20, model.n)):
        np.testing.assert_allclose(model.jacobian(q), model.ets.jacob0(q), atol=1e-12)


def test_the_slice_marks_the_current_configuration(operator):
    model = operator.runner.model
    goal = model.home + deg_to_rad([7.0, -12.0, -9.0, 20.0, -25.0, 11.0][: model.n])
    move_to_joints(operator, goal)
    q = operator.runner.q.copy()
    np.testing.assert_allclose(q, goal, atol=1e-12)
    kinematics = shown(operator)
    view = kinematics.slice
    found = lab.manipulability_slice(model, q, cache=SESSION_CACHE)
    assert found.current_value == pytest.approx(model.manipulability(q), rel=1e-9)
    np.testing.assert_array_equal(view.q, q)
    np.testing.assert_allclose(view.values, found.values, rtol=1e-12, equal_nan=True)
    marker = kinematics.marker()
    assert marker.manipulability == pytest.approx(toolbox_manipulability(model, q), rel=1e-9)
    assert marker.condition_number == pytest.approx(model.condition_number(q), rel=1e-9)
    if model.position_only:  # the leg: foot positions in the sagittal plane, in mm
        assert (view.x_label, view.y_label, view.unit) == ("x [mm]", "z [mm]", "mm")
        np.testing.assert_allclose(view.x, found.x * 1000.0)
        foot_mm = model.robot.fkine(q).A[:3, 3] * 1000.0
        assert (marker.x, marker.y) == pytest.approx((foot_mm[0], foot_mm[2]), abs=1e-9)
        assert f"y = {foot_mm[1]:.1f} mm" in view.title
    else:  # the arm: J2 x J3 over their ranges, in degrees
        assert (view.x_label, view.y_label) == ("joint_2 [deg]", "joint_3 [deg]")
        np.testing.assert_allclose(view.x, np.degrees(np.linspace(*model.limits[1], 61)))
        np.testing.assert_allclose(view.y, np.degrees(np.linspace(*model.limits[2], 61)))
        assert (marker.x, marker.y) == pytest.approx(tuple(np.degrees(q[1:3])), abs=1e-9)
    assert (marker.x, marker.y) == pytest.approx(
        tuple(float(rad_to_deg(v) if view.unit == "deg" else m_to_mm(v)) for v in found.current))
    # Each value of the grid is the manipulability of its configuration (toolbox jacob0).
    rows, columns = np.nonzero(np.isfinite(view.values))
    for i, j in list(zip(rows, columns, strict=True))[:: max(len(rows) // 25, 1)]:
        if model.position_only:
            target = np.array([found.x[j], model.fk(q)[1, 3], found.y[i]])
            solutions = model.ik_all(target)
            best = solutions[np.argmin(model.joint_distance(solutions, q))]
            assert model.robot.fkine(best).A[:3, 3] == pytest.approx(target, abs=1e-9)
        else:
            best = q.copy()
            best[1], best[2] = found.x[j], found.y[i]
        assert view.values[i, j] == pytest.approx(toolbox_manipulability(model, best),
                                                  rel=1e-9, abs=1e-12)


def test_the_marker_follows_a_move_and_the_slice_is_recomputed_after_it():
    clock = VirtualClock()
    operator = started(clock=clock)
    try:
        kinematics = shown(operator)
        first = kinematics.slice
        goal = operator.runner.q + deg_to_rad([30.0, 25.0, -20.0, 0.0, 15.0, 0.0])
        clock.arm(gate_at_s=0.6)  # freeze the stream mid-move
        start_movej(operator, goal)
        assert clock.reached.wait(WAIT_S)
        operator.poll()
        kinematics.poll()
        moved = np.max(np.abs(operator.runner.q - first.q))
        assert operator.runner.moving and moved > deg_to_rad(5.0)
        assert not kinematics.busy and kinematics.slice is first  # never during a stream
        marker = kinematics.marker()
        assert (marker.x, marker.y) == pytest.approx(tuple(np.degrees(operator.runner.q[1:3])))
        clock.release()
        finish(operator)
        kinematics.poll()
        assert kinematics.busy  # the robot stands still: the slice is due
        assert kinematics.wait_idle(WAIT_S)
        np.testing.assert_array_equal(kinematics.slice.q, goal)
        assert kinematics.marker().manipulability == pytest.approx(
            toolbox_manipulability(operator.runner.model, goal), rel=1e-9)
        small = kinematics.slice
        move_to_joints(operator, goal + deg_to_rad([2.0, 0, 0, 0, 0, 0]))
        kinematics.poll()
        assert not kinematics.busy and kinematics.slice is small  # below the threshold
        assert kinematics.refresh()  # the button recomputes anyway
        assert kinematics.wait_idle(WAIT_S) and kinematics.slice is not small
        np.testing.assert_array_equal(kinematics.slice.q, operator.runner.q)
    finally:
        operator.close()


def test_switching_robots_restarts_the_derivation():
    operator = started("er50")
    try:
        kinematics = KinematicsController(operator.log, operator.runner, SESSION_CACHE)
        kinematics.tab_shown()  # the ER50's derivation starts ...
        assert operator.runner.choose_robot("leg")  # ... and the operator does not wait for it
        finish(operator)
        kinematics.poll()
        assert kinematics.state is KinematicsState.DERIVING
        assert kinematics.summary is None and kinematics.slice is None
        assert "Deriving the Jacobian of leg" in kinematics.message
        assert kinematics.wait_idle(WAIT_S)
        leg = operator.runner.model
        assert kinematics.summary == lab.summary(leg, SESSION_CACHE)
        assert kinematics.lines[0].text.startswith("leg:") and kinematics.slice.unit == "mm"
        assert operator.runner.choose_robot("er50")
        finish(operator)
        kinematics.poll()
        assert kinematics.state is KinematicsState.DERIVING
        assert kinematics.wait_idle(WAIT_S)
        assert kinematics.summary.robot == "ER50-C20" and kinematics.slice.unit == "deg"
        assert kinematics.marker().manipulability == pytest.approx(
            operator.runner.model.manipulability(operator.runner.q))
    finally:
        operator.close()


class FailingCache(DerivationCache):
    """The session's cache directory, whose first read raises ``error``."""

    def __init__(self, error: BaseException):
        super().__init__(SESSION_CACHE.directory)
        self.error = error

    def load(self, key):
        if self.error is not None:
            error, self.error = self.error, None
            raise error
        return super().load(key)


@pytest.mark.parametrize("error, sentence", [
    (OSError(5, "Input/output error"),
     "The kinematics of leg could not be derived (OSError: [Errno 5] Input/output error); "
     "details are in the program log. Press Derive again to retry."),
    (DataFileError("the lab cache entry is not JSON"),
     "The kinematics of leg could not be derived: the lab cache entry is not JSON. "
     "Press Derive again to retry."),
])
def test_a_failure_is_a_sentence_and_derive_again_retries(error, sentence):
    operator = started("leg")
    try:
        kinematics = shown(operator, FailingCache(error))
        assert kinematics.state is KinematicsState.FAILED
        assert kinematics.message == sentence and operator.log.status_line == sentence
        assert "Traceback" not in sentence and kinematics.slice is None
        assert kinematics.refresh()
        assert kinematics.wait_idle(WAIT_S)
        assert kinematics.state is KinematicsState.READY and kinematics.slice is not None
    finally:
        operator.close()


# ---------------------------------------------------------------- the tab on a virtual screen
@pytest.mark.display
def test_the_tab_shows_the_jacobian_and_the_slice_with_a_marker(xvfb_display, artifacts_dir,
                                                                 tmp_path):
    from matplotlib.image import AxesImage
    from test_gui_widgets import open_window, pump_until

    view = open_window(xvfb_display, tmp_path, lab_cache=SESSION_CACHE)
    kinematics, operator = view.state.kinematics, view.state
    tab = view.kinematics_view
    try:
        assert kinematics.state is KinematicsState.INACTIVE  # the tab was never shown
        view.view_tabs.select(view.kinematics_tab)
        pump_until(view, lambda: tab._slice_drawn is not None and tab._marker_drawn
                   is not None, timeout_s=WAIT_S)
        text = tab.text.get("1.0", "end")
        summary = kinematics.summary
        assert text.startswith("ER50-C20: singular conditions\nshoulder: ")
        assert "Geometric Jacobian J(q), 6 x 6, world frame" in text
        assert f"J[vx, q1] = {summary.jacobian[0][0]}" in text
        assert summary.singularities[0].meaning in text
        assert tab.text.cget("state") == "disabled"
        axes = tab.figure.axes[0]
        (image,) = [a for a in axes.get_children() if isinstance(a, AxesImage)]
        assert image.get_array().shape == kinematics.slice.values.shape
        assert axes.get_xlabel() == "joint_2 [deg]" and axes.get_ylabel() == "joint_3 [deg]"
        assert len(tab.figure.axes) == 2  # the image and its colour bar
        x, y = tab._marker_artist.get_data()
        assert (x[0], y[0]) == pytest.approx(tuple(np.degrees(operator.runner.q[1:3])))
        marker = kinematics.marker()
        assert tab._marker_text.get_text() == (f"current: {marker.manipulability:.4f}, "
                                               f"condition number {marker.condition_number:.1f}")
        assert "Jacobian ready after" in tab.label.cget("text")
        view.root.update()
        tab.canvas.draw()
        view.root.update()
        xvfb_display.screenshot(artifacts_dir / "kinematics_tab.png")
        assert view.window_state()["window"]["kinematics"] == "ready"
    finally:
        view.close()
        gc.collect()  # its Tk objects, here rather than in a later test's worker thread


def test_a_new_robot_file_is_derived_in_a_process_of_its_own(tmp_path):
    """Seen: the window half drawn for 15 s while SymPy derived in the window's interpreter."""
    import multiprocessing

    operator = started("leg")
    try:
        cache = DerivationCache(tmp_path / "lab")  # empty: SymPy must run
        kinematics = KinematicsController(operator.log, operator.runner, cache)
        kinematics.tab_shown()
        gaps, children, messages = [], 0, set()
        last = time.monotonic()
        deadline = last + WAIT_S
        while kinematics.busy and time.monotonic() < deadline:
            kinematics.poll()
            messages.add(kinematics.message)
            children = max(children, len(multiprocessing.active_children()))
            time.sleep(0.01)
            now = time.monotonic()
            gaps.append(now - last)
            last = now
        assert kinematics.state is KinematicsState.READY, kinematics.message
        assert children >= 1  # SymPy ran in a child process
        assert list(cache.directory.glob("*.json"))  # ... into the disk cache
        assert max(gaps) < 0.25  # this thread (the window's) was never held up meanwhile
        assert any("s so far; the other tabs work meanwhile" in m for m in messages)
        assert kinematics.summary == lab.summary(operator.runner.model, cache)
    finally:
        operator.close()
