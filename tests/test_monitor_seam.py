"""The monitor page's seam offset plot in headless Chromium: ``run --monitor --record`` of a
tracked weld on the real sim over tests/seam_runs.py's bent seam (the output's one observer
monitor.readings.Observers, the recorder's and the page's); the plot's data on the page
equal the /seam/offset the recording holds, read back by mcap-ros2-support."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from monitor_fixtures import browser_session, run_cli, wait_for
from recording_reader import read_mcap_ros2
from seam_runs import START_MM, bent_points

from monitor.readings import SeamOffsets
from outputs.seam_sensor import SensorConfig, reading_from_ranges, sensor_frame

pytestmark = pytest.mark.browser

RUN_TIMEOUT_S = 90.0
PLOT = "return window.__seamPlot === undefined ? 'none' : window.__seamPlot;"


@pytest.fixture(scope="module")
def browser():
    yield from browser_session()


def _files(tmp_path):
    """A tracked weld of 40 mm over seam_runs' bent seam, through the CLI's files: the cell
    (the sensor, a 250 mm torch: the wrist clear of the plates), the scene, the program."""
    x, y, z = START_MM
    pose = f"{x:g}, {{y:g}}, {z:g}, 180, 0, 90"  # the torch down, its x along +y
    cell = {"sensors": {"laser": {"noise_mm": 0.1, "latency_ms": 30, "seed": 3}},
            "tools": {"torch": {"xyz_mm": [0, 0, 250], "rpy_deg": [0, 0, 0]}}}
    scene = {"seams": [{"name": "bent", "groove": "v_groove",
                        "points_mm": bent_points()[0].tolist()}]}
    (tmp_path / "cell.yaml").write_text(json.dumps(cell))  # JSON is YAML
    (tmp_path / "scene.yaml").write_text(json.dumps(scene))
    (tmp_path / "seam.weld").write_text(
        f"tool torch\nmovej p=[{pose.format(y=y)}] speed=50%\n"
        "track on sensor=laser gain=0.3 max_mm=8\narc on\n"
        f"movel p=[{pose.format(y=y + 40)}] speed=30\narc off\ntrack off\n")
    return [str(tmp_path / n) for n in ("seam.weld", "cell.yaml", "scene.yaml")]


def test_the_page_plots_live_the_seam_offsets_the_run_recorded(monitor, browser, tmp_path):
    """``run --monitor --record`` of a tracked weld on the sim: the page shows the plot while
    the weld moves, and at the end its data are the recording's /seam/offset, reading for
    reading (lateral = y, height = -z, mm; the times from the log times)."""
    program, cell, scene = _files(tmp_path)
    record = tmp_path / "seam.mcap"
    browser.get(monitor.url)
    process = run_cli("run", program, "--output", "sim", "--cell", cell, "--scene", scene,
                      "--record", str(record), "--json", "--monitor", str(monitor.port))
    live = []
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while process.poll() is None and time.monotonic() < deadline:
        plot = browser.execute_script(PLOT)
        activity = browser.execute_script("return document.getElementById('activity')"
                                          ".textContent")
        if isinstance(plot, dict) and activity == "moving":
            live.append(len(plot["t_s"]))
        time.sleep(0.1)
    out, err = process.communicate(timeout=10)
    assert process.returncode == 0 and json.loads(out)["status"] == "completed", err
    recorded = read_mcap_ros2(record)["/seam/offset"]
    assert 50 < len(recorded) <= 400  # all of them sent
    assert len(live) >= 3 and live[0] < len(recorded), live  # it grew while the weld went

    def final():
        plot = browser.execute_script(PLOT)
        return isinstance(plot, dict) and len(plot["t_s"]) == len(recorded)

    wait_for(final, 10.0, "the page to plot every reading")
    shown = browser.execute_script(PLOT)
    assert browser.execute_script("return document.getElementById('seam-panel').hidden") \
        is False
    vectors = [m.vector for _, m in recorded]
    lateral = [None if math.isnan(v.y) else round(v.y * 1000, 3) for v in vectors]
    height = [None if math.isnan(v.z) else round(-v.z * 1000, 3) for v in vectors]
    assert shown["lateral_mm"] == lateral and shown["height_mm"] == height
    # the plot's times are the readings' log times (one wall-clock stamp for both)
    times = [(t - recorded[0][0]) / 1e9 for t, _ in recorded]
    np.testing.assert_allclose(shown["t_s"], times, atol=6e-5)
    assert max(abs(v) for v in lateral if v is not None) > 1.0  # the bend seen across
    assert browser.get_log("browser") == []


def test_a_lost_reading_is_a_gap_and_many_are_picked_evenly():
    config = SensorConfig(rays=9)
    frame = sensor_frame(np.diag([1.0, -1.0, -1.0, 1.0]), [1.0, 0.0, 0.0], config)
    seam = SeamOffsets()
    assert seam.state() == {"seam_offsets": None}
    flat = np.full(9, config.standoff)
    # a V whose root is 4 mm beyond the line point, on the sensor's axis
    v = config.standoff + 0.004 - np.abs(np.linspace(-0.004, 0.004, 9))
    for k in range(1000):  # a groove on the odd readings, the even ones flat (LOST)
        ranges = np.full(9, np.nan) if k == 501 else (v if k % 2 else flat)
        seam.on_seam(reading_from_ranges(config, frame, 2.0 + k / 250, ranges),
                     1_700_000_000_000_000_000 + k * 4_000_000)
    state = seam.state()["seam_offsets"]
    assert state["count"] == 1000 and len(state["t_s"]) == 400
    assert state["t_s"][0] == 0.0 and state["t_s"][-1] == pytest.approx(999 / 250)
    assert None in state["lateral_mm"] and None in state["height_mm"]  # flat: no groove
    found = [(a, h) for a, h in zip(state["lateral_mm"], state["height_mm"]) if h is not None]
    assert found and all(math.isclose(a, 0.0, abs_tol=1e-9) and math.isclose(h, -4.0)
                         for a, h in found)  # the root 4 mm farther than the line: height -4
