"""The real window on a virtual screen: an operator types a pose, solves, moves.

The app runs as its own process (``python -m er50_gui``) on Xvfb with the
PyBullet output; xdotool types into the form and presses the keyboard
shortcuts, exactly as a person at the keyboard would. The result is read from
the ``--state-file`` the app keeps for supervisors, and a screenshot is left
in artifacts/.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from units import deg_to_rad, pose_to_operator

ROOT = Path(__file__).resolve().parent.parent
START_TIMEOUT_S = 60.0
MOVE_TIMEOUT_S = 60.0
# From a key press to the first sample moving on a machine at a load of 20 (the X event,
# the plan in its job, the output process): 0.1 s was measured.
JOG_START_LATENCY_S = 0.35

pytestmark = pytest.mark.display


def read_state(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def wait_for(path: Path, predicate, timeout_s: float, what: str, process) -> dict:
    deadline = time.monotonic() + timeout_s
    state = None
    while time.monotonic() < deadline:
        assert process.poll() is None, f"the app exited early ({process.returncode})"
        state = read_state(path)
        if state is not None and predicate(state):
            return state
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}; last state: {state}")


def launch(display, tmp_path, *extra):
    """The app in its own process on the virtual screen, its state file and its terminal log."""
    state_file = tmp_path / "state.json"
    log_file = tmp_path / "app.log"
    with log_file.open("w") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "er50_gui", "--output", "sim", "--state-file",
             str(state_file), "--poses", str(tmp_path / "poses.json"), *extra],
            cwd=ROOT, env=display.env(), stdout=log, stderr=subprocess.STDOUT)
    return process, state_file, log_file


def close(process, log_file) -> None:
    process.terminate()  # SIGTERM: the app closes as with its close button
    try:
        process.wait(timeout=15.0)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
    assert process.returncode == 0, log_file.read_text()[-2000:]
    assert "Traceback" not in log_file.read_text()


def focus(display) -> None:
    window = display.run("xdotool", "search", "--sync", "--name", "ER50 Controller").split()[0]
    # No window manager: keyboard focus follows the pointer, so put it on the window.
    display.run("xdotool", "mousemove", "--window", window, "700", "500")


def test_type_a_pose_solve_and_move_in_the_real_window(xvfb_display, artifacts_dir, er50,
                                                       tmp_path):
    display = xvfb_display
    process, state_file, log_file = launch(display, tmp_path)
    try:
        state = wait_for(state_file, lambda s: s["window"]["usable_after_s"] is not None,
                         START_TIMEOUT_S, "the window to become usable", process)
        assert "ER50 Controller" in state["window"]["title"]
        focus(display)
        q_goal = er50.home + deg_to_rad([25, 10, -15, 20, -25, 30])
        xyz_mm, rpy_deg = pose_to_operator(er50.fk(q_goal))
        texts = [f"{v:.3f}" for v in xyz_mm] + [f"{v:.4f}" for v in rpy_deg]
        # The X field has the focus with its text selected; Tab selects the next field's.
        for i, text in enumerate(texts):
            display.run("xdotool", "type", "--delay", "15", "--", text)
            if i < len(texts) - 1:
                display.run("xdotool", "key", "Tab")
        display.run("xdotool", "key", "alt+s")
        state = wait_for(state_file, lambda s: s["solutions"], 20.0, "the IK solutions",
                         process)
        assert state["field_errors"] == {}
        assert [float(state["target_fields"][k]) for k in
                ("x", "y", "z", "roll", "pitch", "yaw")] == [float(t) for t in texts]
        display.run("xdotool", "key", "alt+m")
        wait_for(state_file, lambda s: s["moving"], 20.0, "the move to start", process)
        state = wait_for(state_file, lambda s: not s["moving"] and s["activity"] == "idle",
                         MOVE_TIMEOUT_S, "the move to end", process)
        # The typed values are rounded to 1 um and 0.0001 deg: the joints agree to 0.01 deg.
        np.testing.assert_allclose(state["joints_deg"], np.degrees(q_goal), atol=0.01)
        np.testing.assert_allclose(state["tcp_mm"], xyz_mm, atol=0.01)
        assert state["output"] == "sim"
        assert state["status_line"].startswith("MoveJ to solution 1: done"), state["status_line"]
        assert state["window"]["view_fps"] is not None
        shot = display.screenshot(artifacts_dir / "gui_window_test.png")
        assert shot.stat().st_size > 10_000

        # A long move (J1 swings 145 deg), halted by Escape as soon as it runs.
        q_far = er50.home + deg_to_rad([-120, 0, 0, 0, 0, 0])
        xyz_far, rpy_far = pose_to_operator(er50.fk(q_far))
        display.run("xdotool", "key", "--delay", "30", *["shift+Tab"] * 5)  # back to X
        for i, text in enumerate([f"{v:.3f}" for v in xyz_far] + [f"{v:.4f}" for v in rpy_far]):
            display.run("xdotool", "type", "--delay", "15", "--", text)
            if i < 5:
                display.run("xdotool", "key", "Tab")
        display.run("xdotool", "key", "alt+s")
        display.run("xdotool", "key", "alt+m")
        wait_for(state_file, lambda s: s["moving"], 20.0, "the long move to start", process)
        display.run("xdotool", "key", "Escape")
        state = wait_for(state_file, lambda s: not s["moving"], 10.0, "Escape to stop the move",
                         process)
        assert "stopped; the robot holds its position" in state["status_line"], \
            state["status_line"]
        assert abs(state["joints_deg"][0] - np.degrees(q_far[0])) > 10.0  # stopped well short
    finally:
        close(process, log_file)
    final = read_state(state_file)
    assert final is not None and final["activity"] == "idle"


def test_a_changed_field_is_solved_and_shown_before_anything_moves(xvfb_display, er50,
                                                                   tmp_path):
    display = xvfb_display
    process, state_file, log_file = launch(display, tmp_path)
    try:
        wait_for(state_file, lambda s: s["window"]["usable_after_s"] is not None,
                 START_TIMEOUT_S, "the window to become usable", process)
        focus(display)
        display.run("xdotool", "key", "alt+s")  # solve the pose the form shows (home)
        wait_for(state_file, lambda s: s["solutions"], 20.0, "the IK solutions", process)
        display.run("xdotool", "key", "Tab", "Tab")  # X -> Y -> Z, its text selected
        display.run("xdotool", "type", "--delay", "15", "--", "850")
        display.run("xdotool", "key", "alt+m")
        state = wait_for(state_file, lambda s: "changed since" in s["status_line"], 20.0,
                         "Move to refuse the unsolved target", process)
        assert state["form_shows_solutions"] and not state["moving"]
        np.testing.assert_allclose(state["joints_deg"], np.degrees(er50.home), atol=1e-6)
        display.run("xdotool", "key", "alt+m")  # the solutions are shown now: it moves
        state = wait_for(state_file, lambda s: s["status_line"].startswith("MoveJ to solution")
                         and "done" in s["status_line"], MOVE_TIMEOUT_S, "the move", process)
        assert state["tcp_mm"][2] == pytest.approx(850.0, abs=1e-3)
        assert state["tcp_mm"][0] == pytest.approx(float(state["target_fields"]["x"]), abs=1e-3)
    finally:
        close(process, log_file)


SEAM_Y_MM = (-300.0, 0.0, 300.0)
SEAM_X_MM, SEAM_Z_MM = 1500.0, 1000.0


def _off_seam_mm(tcp_mm) -> float:
    """Distance [mm] of a TCP position from the straight seam along y."""
    x, y, z = tcp_mm
    along = min(max(y, SEAM_Y_MM[0]), SEAM_Y_MM[-1])
    return float(np.linalg.norm([x - SEAM_X_MM, y - along, z - SEAM_Z_MM]))


def test_pause_jog_resume_a_held_jog_key_and_a_robot_change(xvfb_display, er50, tmp_path,
                                                            artifacts_dir):
    display = xvfb_display
    seam = tmp_path / "seam.csv"
    seam.write_text("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n" + "".join(
        f"{SEAM_X_MM},{y},{SEAM_Z_MM},180,0,180\n" for y in SEAM_Y_MM))
    process, state_file, log_file = launch(display, tmp_path, "--path", str(seam))
    try:
        state = wait_for(state_file, lambda s: s["path"]["waypoints"] == 3, START_TIMEOUT_S,
                         "the seam to be loaded", process)
        focus(display)
        # Replay, pause on the seam, jog the TCP up (hold Ctrl+F3: z +), resume.
        display.run("xdotool", "key", "F9")
        wait_for(state_file, lambda s: s["motion"] == "replay path" and
                 s["path"]["progress"] > 0.5, MOVE_TIMEOUT_S, "the replay to reach the seam",
                 process)
        display.run("xdotool", "key", "F10")
        paused = wait_for(state_file, lambda s: s["path"]["state"] == "paused" and
                          not s["moving"], 20.0, "the pause", process)
        assert _off_seam_mm(paused["tcp_mm"]) < 0.01
        display.run("xdotool", "keydown", "ctrl+F3")
        time.sleep(0.4)
        display.run("xdotool", "keyup", "ctrl+F3")
        jogged = wait_for(state_file, lambda s: not s["moving"] and
                          s["tcp_mm"][2] > paused["tcp_mm"][2] + 5.0, 20.0, "the jog up",
                          process)
        assert jogged["path"]["state"] == "paused"
        display.run("xdotool", "key", "F11")
        wait_for(state_file, lambda s: s["motion"] == "regain path", 20.0, "the regain",
                 process)
        samples = []
        deadline = time.monotonic() + MOVE_TIMEOUT_S
        while time.monotonic() < deadline:
            state = read_state(state_file)
            if state is not None and state["motion"] == "resume path":
                samples.append(state["tcp_mm"])
            if state is not None and state["path"]["state"] == "idle":
                break
            time.sleep(0.03)
        assert state["path"]["progress"] == 1.0, state["log_tail"]
        assert len(samples) >= 4, samples  # the state file is written 4 times a second
        assert max(_off_seam_mm(tcp) for tcp in samples) < 0.01
        # Hold F1 (joint 1 +) for 1.5 s: it moves at the jog speed while held and stops
        # on the release. Its start waits for the X event and the plan, which a loaded
        # machine delays by up to JOG_START_LATENCY_S; its acceleration and its stop's
        # deceleration add and take about as much, so no margin is given for them.
        # A loop stalled past the deadman's timeout (a loaded machine) releases the jog, as
        # its log says: hold it again.
        for _ in range(3):
            before = wait_for(state_file, lambda s: not s["moving"], 20.0, "idle", process)
            display.run("xdotool", "keydown", "F1")
            held = time.monotonic()
            time.sleep(1.5)
            display.run("xdotool", "keyup", "F1")
            held = time.monotonic() - held
            after = wait_for(state_file, lambda s: not s["moving"], 20.0, "the jog to stop",
                             process)
            if stalls(after) == stalls(before):
                break
        jog_speed_deg_s = np.degrees(er50.max_speed[0]) * 0.10  # the default 10 %
        moved = after["joints_deg"][0] - before["joints_deg"][0]
        assert jog_speed_deg_s * (held - JOG_START_LATENCY_S) <= moved \
            <= jog_speed_deg_s * held * 1.05, (moved, held)
        display.screenshot(artifacts_dir / "gui_window_paused_and_jogged.png")
        # Switch to the leg from the keyboard and back: the seam goes with its robot.
        display.run("xdotool", "key", "--delay", "150", "alt+r", "Down", "Down", "Return")
        state = wait_for(state_file, lambda s: s["robot"] == "leg" and s["activity"] == "idle",
                         START_TIMEOUT_S, "the leg", process)
        assert state["path"]["waypoints"] == 0
        assert "Cleared the path seam.csv" in state["status_line"]
        display.run("xdotool", "key", "--delay", "150", "alt+r", "Down", "Up", "Return")
        state = wait_for(state_file, lambda s: s["robot"] == "er50" and s["activity"] == "idle",
                         START_TIMEOUT_S, "the ER50 again", process)
        assert state["path"]["waypoints"] == 0
    finally:
        close(process, log_file)


def test_without_a_display_the_window_says_so_in_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    done = subprocess.run([sys.executable, "-m", "er50_gui", "--output", "none"], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("error: cannot open the window")
    assert "Traceback" not in done.stderr and len(done.stderr.splitlines()) == 1


def type_the_far_pose_and_solve(display, er50, state_file, process):
    """Type the pose of J1 swung 120 deg from home into the form (its X field focused) and
    solve it (Alt+S): a long MoveJ to stop; its joints."""
    q_far = er50.home + deg_to_rad([-120, 0, 0, 0, 0, 0])
    xyz_far, rpy_far = pose_to_operator(er50.fk(q_far))
    for i, text in enumerate([f"{v:.3f}" for v in xyz_far] + [f"{v:.4f}" for v in rpy_far]):
        display.run("xdotool", "type", "--delay", "15", "--", text)
        if i < 5:
            display.run("xdotool", "key", "Tab")
    display.run("xdotool", "key", "alt+s")
    wait_for(state_file, lambda s: s["solutions"], 20.0, "the IK solutions", process)
    return q_far


def click(display, x: int, y: int) -> None:
    """A mouse click at a point of the screen (the window lies at +0+0, no window manager)."""
    display.run("xdotool", "mousemove", str(x), str(y), "click", "1")


def widget_centre(display, process, state_file, name: str) -> tuple[int, int]:
    """Where a named control of the top bar is, from the state file's geometry."""
    state = wait_for(state_file, lambda s: name in s["window"].get("controls", {}), 20.0,
                     f"the geometry of {name}", process)
    x, y, width, height = state["window"]["controls"][name]
    return x + width // 2, y + height // 2


@pytest.mark.parametrize("dialog", ["file", "question"])
def test_stop_works_while_a_dialog_is_open(xvfb_display, er50, tmp_path, dialog):
    """A long MoveJ runs; a file dialog (Open robot YAML...) or the Ctrl+Q question opens
    over it; a click on the window's STOP button stops the robot at once, the dialog still
    open (the stock dialogs grab the pointer: the click used to be dropped and the MoveJ
    ran to its end)."""
    display = xvfb_display
    process, state_file, log_file = launch(display, tmp_path)
    try:
        wait_for(state_file, lambda s: s["window"]["usable_after_s"] is not None,
                 START_TIMEOUT_S, "the window to become usable", process)
        focus(display)
        q_far = type_the_far_pose_and_solve(display, er50, state_file, process)
        stop_at = widget_centre(display, process, state_file, "stop")
        display.run("xdotool", "key", "alt+m")
        wait_for(state_file, lambda s: s["moving"], 20.0, "the long move to start", process)
        if dialog == "file":
            click(display, *widget_centre(display, process, state_file, "open_robot"))
            display.run("xdotool", "search", "--sync", "--name", "Robot file", timeout_s=20)
        else:
            display.run("xdotool", "key", "ctrl+q")
            display.run("xdotool", "search", "--sync", "--class", "Dialog",
                        timeout_s=20)  # Tk's question
        assert wait_for(state_file, lambda s: True, 5.0, "the state", process)["moving"]
        clicked = time.monotonic()
        click(display, *stop_at)
        state = wait_for(state_file, lambda s: not s["moving"], 10.0,
                         "STOP to stop the move with the dialog open", process)
        # the stop itself is a deceleration of ~0.1 s at 50 % override; the state file is
        # written every STATE_EVERY_S: well within 1.5 s, where the MoveJ needed seconds more
        assert time.monotonic() - clicked < 1.5
        assert abs(state["joints_deg"][0] - np.degrees(q_far[0])) > 10.0  # stopped short
        assert "stopped" in state["status_line"], state["status_line"]
        display.run("xdotool", "key", "Escape")  # the dialog goes (or says no)
    finally:
        close(process, log_file)


def stalls(state) -> int:
    """How often the deadman released a hold (the window's loop gone past its timeout),
    by the log's tail."""
    return sum(text.startswith("The window stopped answering") for text in state["log_tail"])


def test_t1_runs_a_move_only_while_f12_is_held_and_caps_it(xvfb_display, er50, tmp_path):
    """--mode t1: Alt+M alone is refused; with F12 held (the real key, X's auto-repeat and
    all) the MoveJ runs, its TCP at most 250 mm/s; letting F12 go stops it short."""
    display = xvfb_display
    process, state_file, log_file = launch(display, tmp_path, "--mode", "t1")
    try:
        state = wait_for(state_file, lambda s: s["window"]["usable_after_s"] is not None,
                         START_TIMEOUT_S, "the window to become usable", process)
        assert state["mode"] == "t1"
        focus(display)
        q_far = type_the_far_pose_and_solve(display, er50, state_file, process)
        display.run("xdotool", "key", "alt+m")
        state = wait_for(state_file, lambda s: "hold the enabling key" in s["status_line"],
                         10.0, "the refusal without F12", process)
        assert not state["moving"]
        for _ in range(3):
            seen = stalls(state)
            display.run("xdotool", "keydown", "F12")
            wait_for(state_file, lambda s: s["enabled"], 10.0, "F12 to enable", process)
            display.run("xdotool", "key", "alt+m")
            first = wait_for(state_file, lambda s, seen=seen: s["moving"] or stalls(s) > seen,
                             20.0, "the move to start", process)
            began = time.monotonic()
            time.sleep(2.0)
            moving = wait_for(state_file, lambda s: True, 5.0, "the state", process)
            elapsed = time.monotonic() - began
            if stalls(moving) == seen:
                break
            # The loop stalled past the deadman's timeout (compiling at start-up on a loaded
            # machine): the hold was released, as its log says; press F12 again.
            display.run("xdotool", "keyup", "F12")
            state = wait_for(state_file, lambda s: not s["moving"], 10.0, "the stop", process)
        travelled = np.linalg.norm(np.subtract(moving["tcp_mm"], first["tcp_mm"]))
        assert moving["moving"] and travelled > 100.0  # it runs while F12 is held
        assert travelled / elapsed <= 250.0 * 1.15  # mm/s, the state file's timing aside
        display.run("xdotool", "keyup", "F12")
        state = wait_for(state_file, lambda s: not s["moving"], 10.0,
                         "the release of F12 to stop the move", process)
        assert abs(state["joints_deg"][0] - np.degrees(q_far[0])) > 10.0  # stopped short
        assert not state["enabled"]
    finally:
        close(process, log_file)


def test_quick_step_taps_each_move_a_step(xvfb_display, er50, tmp_path):
    """Seen: five Ctrl+F1 taps (x +, step mode) 0.1 s apart moved 20-40 mm instead of 50:
    taps during a step were lost. Each press is a step: merged into the next motion."""
    display = xvfb_display
    process, state_file, log_file = launch(display, tmp_path)
    try:
        wait_for(state_file, lambda s: s["window"]["usable_after_s"] is not None,
                 START_TIMEOUT_S, "the window to become usable", process)
        click(display, *widget_centre(display, process, state_file, "jog_step"))
        before = wait_for(state_file, lambda s: s["jog"]["mode"] == "incremental", 10.0,
                          "step mode", process)
        focus(display)
        for _ in range(5):
            display.run("xdotool", "key", "ctrl+F1")
            time.sleep(0.1)
        after = wait_for(state_file, lambda s: not s["moving"] and s["tcp_mm"][0]
                         > before["tcp_mm"][0] + 49.0, 60.0, "five steps of 10 mm", process)
        time.sleep(1.0)  # nothing more follows
        settled = read_state(state_file)
        assert settled["tcp_mm"][0] - before["tcp_mm"][0] == pytest.approx(50.0, abs=1e-3)
        assert after["tcp_mm"][1:] == pytest.approx(before["tcp_mm"][1:], abs=1e-3)
    finally:
        close(process, log_file)
