"""The window's Record toggle, without a display: the controllers with real outputs.

The file it makes is read back with rosbags (tests/recording_reader.py).
"""

from __future__ import annotations

import numpy as np
from gui_testing import WAIT_S, delivered_q, move_to_joints, started
from recording_reader import compose_tf, read_rosbags

from er50_gui.controllers.operator_state import OperatorState
from recording.summary import RecordingState, summarise
from units import deg_to_rad


def test_record_toggle_records_every_motion_into_one_file(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    state = started()
    try:
        recording = state.recording
        assert recording.folder == tmp_path / "data" / "er50-controller" / "recordings"
        assert recording.start() and recording.on
        model = state.runner.model
        first, second = model.home + deg_to_rad([5, 3, -4, 0, 5, 0]), model.home
        move_to_joints(state, first)
        move_to_joints(state, second)
        sent = delivered_q(state)
        assert recording.stop().startswith("Recorded ")
        assert not recording.on
    finally:
        state.close()
    files = list(recording.folder.iterdir())
    assert files == [recording.folder / recording.last_path.split("/")[-1]]
    assert files[0].name.endswith("_ER50-C20.mcap")
    topics = read_rosbags(files[0])
    commands = np.array([m.position for _, m in topics["/joint_commands"]])
    assert np.abs(commands - sent).max() <= 1e-9  # every sample the output was given
    assert len(topics["/planned_trajectory"]) == 2
    summary = summarise(files[0])
    assert summary.state is RecordingState.COMPLETE and summary.run_status == "ended"
    assert "ended by the operator after 2 motions" in summary.run_message
    motions = [e for e in summary.events if e["kind"] == "motion"]
    assert [e["fields"]["status"] for e in motions] == ["completed", "completed"]


def test_the_real_sim_in_its_process_is_recorded_with_its_joint_readings(tmp_path):
    """The window's default: the sim in a child process; its readings come back to the file."""
    state = OperatorState("er50", "sim", recordings_folder=tmp_path / "rec")
    state.start()
    try:
        assert state.wait_idle(WAIT_S), state.log.status_line
        assert state.recording.start()
        model = state.runner.model
        move_to_joints(state, model.home + deg_to_rad([8, 5, -5, 0, 5, 10]))
        state.recording.stop()
    finally:
        state.close()
    (path,) = (tmp_path / "rec").iterdir()
    topics = read_rosbags(path)
    commands = topics["/joint_commands"]
    (_, plan), = topics["/planned_trajectory"]
    assert len(commands) == len(plan.points) > 10
    q = np.array([m.position for _, m in commands])
    assert np.abs(q - np.array([p.positions for p in plan.points])).max() <= 1e-9
    assert np.all(np.diff([t for t, _ in commands]) > 0)
    readings = np.array([m.position for _, m in topics["/joint_states"]])
    assert len(readings) == len(commands)  # PyBullet's joints after each sample
    assert np.abs(readings - q).max() < np.radians(1.0)
    fk = model.fk(q)
    (_, static), = topics["/tf_static"]  # the fixed frames, once
    assert all(np.abs(compose_tf(m, "base_link", "tool0", static) - fk[k]).max() <= 1e-9
               for k, (_, m) in enumerate(topics["/tf"]))


def test_an_unwritable_folder_is_said_and_nothing_records(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a folder")
    state = started()
    try:
        assert state.recording.set_folder(blocker / "recordings")
        assert not state.recording.start() and not state.recording.on
        assert state.log.status_line.startswith("Not recording:")
    finally:
        state.close()
