"""A tracked program recorded from a real window (Xvfb) on the real sim in its process: the
child's seam readings reach the window's recorder as ``/laser/points`` and ``/seam/offset``
(as ``run --record`` writes them, tests/test_recording_seam.py), one per reading the child's
tracker took, and the window's monitor state plots them. Read back with mcap-ros2-support
(tests/recording_reader.py); the last offset against the Sensor tab's row, the monitor's
plot against the file, received on a UNIX socket of the test's own."""

from __future__ import annotations

import gc
import json
import socket
import tkinter

import numpy as np
import pytest
from recording_reader import read_mcap_ros2, stamp_ns
from test_gui_laser_view import LASER
from test_gui_seam_tracking import CELL, write_seam_scene
from test_gui_sensor_view import run_to_end
from test_gui_widgets import pump_until
from test_seam_tracking_program import program_text

from er50_gui.controllers.operator_state import OperatorState
from er50_gui.views.window import OperatorWindow
from monitor.channel import MAX_DATAGRAM_BYTES, Publisher
from monitor.window_source import WindowSource

pytestmark = pytest.mark.display
WELD = "program line 6"  # the tracked movel


@pytest.fixture
def window(xvfb_display, tmp_path):
    root = tkinter.Tk(screenName=xvfb_display.name)
    # the child's sim at pace fast: the claims are counts (a reading a sample, a command
    # between two readings), the readings' values and the plot against the file, the same
    # samples and readings at any wall-clock pace; their stamps are in order at either
    state = OperatorState("er50", "sim", poses_file=tmp_path / "poses.json",
                          scene=write_seam_scene(tmp_path / "scene.json"),
                          recordings_folder=tmp_path / "rec", sim_pace="fast")
    state.start()
    cell = tmp_path / "cell.json"
    cell.write_text(json.dumps(CELL))
    state.program.cell_file = str(cell)
    view = OperatorWindow(root, state, ["er50"], ["none", "sim"])
    pump_until(view, lambda: view.usable_after_s is not None and state.runner.ready, 60)
    yield view
    view.close()
    gc.collect()


@pytest.fixture
def monitor_socket(tmp_path):
    """A datagram socket standing where the monitor's would: what the window publishes."""
    receiver = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    receiver.bind(str(tmp_path / "monitor.sock"))
    receiver.setblocking(False)
    yield receiver, tmp_path / "monitor.sock"
    receiver.close()


def _received(receiver) -> list[dict]:
    states = []
    while True:
        try:
            states.append(json.loads(receiver.recv(MAX_DATAGRAM_BYTES)))
        except BlockingIOError:
            return states


def test_a_window_recording_of_a_tracked_program_holds_every_laser_reading(
        window, tmp_path, monitor_socket):
    view, state = window, window.state
    receiver, path = monitor_socket
    source = WindowSource(state, Publisher(path))
    outcomes = []
    state.runner.motion_listeners.append(outcomes.append)
    program = tmp_path / "seam.weld"
    program.write_text("robot er50\ntool torch\n" + program_text())
    assert state.program.open(program)
    view.tools_tabs.select(view.sensor_tab)
    assert state.recording.start()
    result = run_to_end(view)
    assert result.ok, result.message
    seam = state.runner.output.seam_view()
    pump_until(view, lambda: len(view.sensor_view.shown().get(LASER, ())) == 1)
    ((status, root_across, root_up, _across, _up),) = view.sensor_view.shown()[LASER]
    source.publish(force=True)
    record = state.recording.last_path
    state.recording.stop()

    topics = read_mcap_ros2(record)
    clouds, offsets = topics["/laser/points"], topics["/seam/offset"]
    # The tracker reads before each sample of the tracked movel but its first (the robot's
    # joints measured after the sample before): one reading a sample delivered, less one.
    weld = next(o for o in outcomes if o.label == WELD)
    assert len(clouds) == len(offsets) == weld.samples_done - 1 > 250
    for (log_ns, cloud), (offset_ns, offset) in zip(clouds, offsets):
        assert cloud.header.frame_id == offset.header.frame_id == "laser"
        assert stamp_ns(cloud.header.stamp) == stamp_ns(offset.header.stamp) == log_ns \
            == offset_ns
        assert cloud.width > 10  # the rays that hit the groove and the plates
    stamps = np.array([t for t, _ in offsets])
    assert np.all(np.diff(stamps) > 0)
    # one a sample: exactly one commanded sample between two readings (both dated on the
    # child's clock; each reading taken after its sample before was delivered)
    commands = np.array([t for t, _ in topics["/joint_commands"]])
    assert np.all(np.diff(np.searchsorted(commands, stamps)) == 1)
    vectors = np.array([[m.vector.x, m.vector.y, m.vector.z] for _, m in offsets])
    assert np.isfinite(vectors).all() and not vectors[:, 0].any()
    # the last one is the Sensor tab's reading: root across = y, root up = -z [mm]
    assert status == seam.reading.status.name == "FOUND"
    assert float(root_across) == pytest.approx(vectors[-1, 1] * 1000, abs=0.01)
    assert float(root_up) == pytest.approx(-vectors[-1, 2] * 1000, abs=0.01)
    assert vectors[-1, 1] == pytest.approx(seam.reading.lateral_m, abs=1e-12)
    assert np.ptp(vectors[:, 1]) > 0.5e-3  # the bend seen across (noise is 0.1 mm)

    # the window's monitor state plots the same readings: count, times and values
    (last,) = [s for s in _received(receiver) if s.get("seam_offsets")][-1:]
    plot = last["seam_offsets"]
    assert plot["count"] == len(offsets)
    picked = np.linspace(0, len(offsets) - 1, len(plot["t_s"])).round().astype(int)
    np.testing.assert_allclose(plot["lateral_mm"], vectors[picked, 1] * 1000, atol=0.0015)
    np.testing.assert_allclose(plot["height_mm"], -vectors[picked, 2] * 1000, atol=0.0015)
    np.testing.assert_allclose(plot["t_s"], (stamps[picked] - stamps[0]) / 1e9, atol=2e-4)
