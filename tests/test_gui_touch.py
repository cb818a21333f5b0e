"""Touch sensing in the window's controllers, display-free, on the real sim in its process.

The window's output streams in a child process (ProcessOutput); the wire's touch is read
there and carried to the engine (the CLI's, programs.execution). The scene is built here
(tests/touch_scenes.py): the plate taught at its nominal pose, simulated at its true one.
The weld is measured by the model's FK of the joints the sim was sent against the
scene's true joint line (the scene's geometry, not the shift math)."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import pytest
from cli_run import run_main
from gui_testing import WAIT_S, started
from recording_reader import read_mcap_ros2, read_rosbags, stamp_ns
from touch_scenes import CELL, DOWN, TABLE, joint_line, plate_scene, write_scene

from er50_gui.controllers.operator_state import OperatorState
from er50_gui.controllers.program import ProgramState
from monitor.channel import Publisher
from monitor.window_source import WindowSource

TORCH = CELL.tools["torch"]
SHIFT_MM = (3.0, 0.0, 0.0)  # the plate's true pose: 3 mm along x


def one_search(speed=50, start_x=80):
    """One search onto the plate's -x face (found 3 mm late), the table shifted by it, and
    the weld along the joint (line 9) in the shifted frame."""
    return (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[{start_x}, 20, 5, {DOWN}] speed=100%\n"
            f"search sx p=[{start_x}, 20, 5, {DOWN}] dir=[1, 0, 0] dist=40 speed={speed}\n"
            f"wobj table shift sx\n"
            f"movel p=[100, 20, 10, {DOWN}] speed=100\n"
            f"movel p=[100, 180, 10, {DOWN}] speed=100  # line 9: the weld\n")


@pytest.fixture
def sim(tmp_path):
    """The window's state on the real sim (its process), the plate displaced."""
    scene = write_scene(tmp_path / "scene.json", SHIFT_MM)
    state = OperatorState("er50", "sim", poses_file=tmp_path / "poses.json", scene=scene,
                          recordings_folder=tmp_path / "rec")
    state.start()
    assert state.wait_idle(WAIT_S) and state.runner.ready, state.log.status_line
    outcomes = []
    state.runner.motion_listeners.append(outcomes.append)
    yield state, outcomes
    state.close()


def tick_until(state, condition, timeout_s=WAIT_S):
    """The window's tick (20 ms) until ``condition()``; real time: the child paces."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, state.log.status_line
        state.poll()
        time.sleep(0.02)


def ended(state):
    return lambda: state.program.state is ProgramState.IDLE and not state.runner.busy \
        and state.program._reported


def open_program(state, tmp_path, text):
    path = tmp_path / "touch.weld"
    path.write_text(text)
    assert state.program.open(path), state.log.status_line
    return path


def test_a_search_in_the_window_finds_the_plate_and_the_weld_lies_on_its_real_joint(
        sim, tmp_path, er50):
    state, outcomes = sim
    open_program(state, tmp_path, one_search())
    assert state.recording.start()
    assert state.program.run()
    tick_until(state, ended(state))
    state.recording.stop()
    engine = state.program._engine
    assert engine.result.ok, engine.result.message
    found = engine.touches["sx"]
    # Found 3 mm past the nominal face along the search (+x): the plate's true shift.
    assert (found.found - found.nominal) @ [1, 0, 0] == pytest.approx(3e-3, abs=0.05e-3)
    assert [e.name for e in engine.events if e.kind == "search"] == ["sx"]
    weld = next(o for o in outcomes if o.label == "program line 9")
    tcp = np.array([(er50.fk(q) @ TORCH)[:3, 3] for q in weld.delivered_q])
    start, end = joint_line(plate_scene(SHIFT_MM))
    along = (end - start) / np.linalg.norm(end - start)
    offset = tcp - start
    across = offset - np.outer(offset @ along, along)  # the program's z=10 mm: the top
    assert np.linalg.norm(across, axis=1).max() < 0.2e-3
    # The search stopped at the touch (a controlled stop): its motion ended STOPPED early.
    search = next(o for o in outcomes if o.label == "program line 6" and o.stop is not None)
    assert search.samples_done < len(search.trajectory.q)
    assert "program line 6: stopped at the wire's touch." in [e.text for e in state.log.entries]
    # The Sensor tab's tables hold the engine's touch, in the table's frame (the cell's).
    touches, shifts = state.sensors.sections()
    local = np.linalg.inv(TABLE) @ np.append(found.found, 1.0)
    assert touches.rows == ((
        "sx", "table", *(f"{v * 1000:.4f}" for v in local[:3]),
        f"{(found.found - found.nominal) @ [1, 0, 0] * 1000:.4f}"),)
    (shift,) = shifts.rows  # the table moved 3 mm along x, not turned
    assert shift[:2] == ("table", "7")
    np.testing.assert_allclose([float(v) for v in shift[2:]], [3, 0, 0, 0, 0, 0], atol=0.05)
    marks = state.sensors.marks()
    np.testing.assert_allclose(marks.points, [found.found], atol=1e-12)
    (frame,) = marks.frames
    np.testing.assert_allclose(frame[:3, 3] - TABLE[:3, 3], [3e-3, 0, 0], atol=0.05e-3)
    assert state.state_dict()["sensors"][0]["rows"] == [list(touches.rows[0])]
    # The recording holds the touch as a PointStamped (world [m]), read by rosbags and by
    # mcap-ros2-support, at the time of the search's event.
    (path,) = (tmp_path / "rec").iterdir()
    for read in (read_rosbags, read_mcap_ros2):
        topics = read(path)
        ((stamp, point),) = topics["/touch/found"]
        assert point.header.frame_id == "base_link"
        np.testing.assert_allclose([point.point.x, point.point.y, point.point.z], found.found,
                                   atol=1e-12)
        assert stamp_ns(point.header.stamp) == stamp
        (event,) = [t for t, m in topics["/events"] if m.name == "sx"]
        assert event == stamp
    # The monitor's message from the window carries the touch (world mm, offset mm).
    receiver = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    receiver.bind(str(tmp_path / "monitor.sock"))
    try:
        assert WindowSource(state, Publisher(tmp_path / "monitor.sock")).publish(force=True)
        message = json.loads(receiver.recv(1 << 20))
    finally:
        receiver.close()
    assert message["touches"] == [{
        "name": "sx", "found_mm": np.round(found.found * 1000, 3).tolist(),
        "offset_mm": round(float((found.found - found.nominal) @ [1, 0, 0] * 1000), 3)}]


def test_stop_during_a_search_is_a_controlled_stop_with_the_arc_off(sim, tmp_path):
    state, outcomes = sim
    open_program(state, tmp_path, one_search(speed=10, start_x=60))  # 4 s to the face
    assert state.program.run()
    tick_until(state, lambda: state.runner.running_label == "program line 6"
               and (state.runner.samples_passed or 0) > 20)
    state.stop()
    tick_until(state, ended(state))
    result = state.program._engine.result
    assert result.status.value == "stopped" and result.line == 6, result.message
    assert state.program.arc == 0 and state.program.touches == {}
    assert [s.rows for s in state.sensors.sections()] == [(), ()]
    stopped = outcomes[-1]
    assert stopped.status.value == "stopped" and stopped.stop is not None
    assert stopped.samples_done < len(stopped.trajectory.q)


def test_pause_during_a_search_holds_and_resume_finds_the_touch(sim, tmp_path):
    state, _ = sim
    open_program(state, tmp_path, one_search(speed=20, start_x=70))
    assert state.program.run()
    tick_until(state, lambda: state.runner.running_label == "program line 6"
               and (state.runner.samples_passed or 0) > 20)
    assert state.program.pause()
    tick_until(state, lambda: state.program.state is ProgramState.PAUSED
               and not state.runner.busy)
    assert state.program.arc == 0 and state.program._engine.touches == {}
    assert state.program.resume()
    tick_until(state, ended(state))
    engine = state.program._engine
    assert engine.result.ok, engine.result.message
    found = engine.touches["sx"]
    assert (found.found - found.nominal) @ [1, 0, 0] == pytest.approx(3e-3, abs=0.05e-3)


def test_on_none_a_program_with_a_search_is_marked_with_the_clis_sentence(tmp_path):
    state = started(output="none")
    try:
        path = open_program(state, tmp_path, one_search())
        refused = run_main("run", str(path), "--output", "none")  # the CLI's own sentence
        refused.assert_refused("senses no touch")
        sentence = refused.err_lines[0].removeprefix("error: ")
        assert state.program.check_message == sentence
        assert state.program.current_line == 6
        assert not state.program.run()
        assert sentence in state.log.status_line and not state.runner.busy
    finally:
        state.close()


@pytest.mark.parametrize("text, line, said", [
    ("robot er50\nmovel p=[600, 0, 800, 180, 0, 0]\ntrack on\n"
     "movel p=[650, 0, 800, 180, 0, 0] speed=10\ntrack off\n", 3, "track on needs --output sim"),
    ("robot er50\nmovel p=[600, 0, 800, 180, 0, 0]\ncontact force=20 dir=[0, 0, -1]\n"
     "movel p=[650, 0, 800, 180, 0, 0] speed=10\ncontact off\n", 3,
     "contact needs --output sim")])
def test_on_none_tracking_and_contact_are_marked_with_the_clis_sentence(tmp_path, text, line,
                                                                      said):
    """Refused before anything moves, at their line, as ``run --output none`` refuses them
    (not when the run reaches the line)."""
    state = started(output="none")
    try:
        path = open_program(state, tmp_path, text)
        refused = run_main("run", str(path), "--output", "none")
        refused.assert_refused(said)
        sentence = refused.err_lines[0].removeprefix("error: ")
        assert state.program.check_message == sentence
        assert state.program.current_line == line
        assert not state.program.run()
        assert sentence in state.log.status_line and not state.runner.busy
        assert state.runner.last_trajectory is None  # nothing was planned or sent
    finally:
        state.close()
