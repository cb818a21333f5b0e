"""The monitor page's seam offset plot in headless Chromium: a tracked run on the real sim
over tests/seam_runs.py's bent seam, recorded and watched at once (the output's one observer
is monitor.readings.Observers, as ``run --monitor --record`` makes it); the plot's data on
the page equal the /seam/offset the recording holds, read back by mcap-ros2-support."""

from __future__ import annotations

import math

import numpy as np
import pytest
from monitor_fixtures import browser_session, wait_for
from recording_reader import read_mcap_ros2
from seam_runs import tracked_run

from monitor.readings import Observers, Readings, SeamOffsets
from outputs.seam_sensor import SensorConfig, reading_from_ranges, sensor_frame
from recording.recorder import Recorder

pytestmark = pytest.mark.browser

PLOT = "return window.__seamPlot === undefined ? 'none' : window.__seamPlot;"


@pytest.fixture(scope="module")
def browser():
    yield from browser_session()


def test_the_page_plots_the_seam_offsets_the_run_recorded(monitor, browser, er50,
                                                          tmp_path):
    from monitor.channel import Publisher, channel_path
    from monitor.snapshot import StateSource

    path = tmp_path / "seam.mcap"
    recorder, seam = Recorder(path, er50.spec, output="sim"), SeamOffsets()
    run = tracked_run(er50, speed_mm_s=30.0, noise_mm=0.1, latency_ms=30.0, length_mm=30.0,
                      observer=Observers(recorder, Readings("sim", er50.n), seam))
    recorder.close("completed")
    assert run.result.ok
    recorded = [m.vector for _, m in read_mcap_ros2(path)["/seam/offset"]]
    assert 50 < len(recorded) == len(run.correction.readings) <= 400  # all of them sent

    source = StateSource(Publisher(channel_path(monitor.port)), "test")
    browser.get(monitor.url)

    def plotted():
        source.publish({**source.kinematics(er50, er50.home), **seam.state()}, force=True)
        return browser.execute_script(PLOT)

    wait_for(lambda: isinstance(plotted(), dict), 10.0, "the page to plot the seam offsets")
    shown = plotted()
    assert browser.execute_script("return document.getElementById('seam-panel').hidden") \
        is False
    lateral = [round(v.y * 1000, 3) for v in recorded]
    height = [round(-v.z * 1000, 3) for v in recorded]
    assert shown["lateral_mm"] == pytest.approx(lateral, abs=1e-9)
    assert shown["height_mm"] == pytest.approx(height, abs=1e-9)
    times = [r.time_s - run.correction.readings[0].time_s for r in run.correction.readings]
    np.testing.assert_allclose(shown["t_s"], times, atol=6e-5)
    assert max(abs(v) for v in lateral) > 0.5  # the bend seen across, not a flat line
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
        seam.on_seam(reading_from_ranges(config, frame, 2.0 + k / 250, ranges))
    state = seam.state()["seam_offsets"]
    assert state["count"] == 1000 and len(state["t_s"]) == 400
    assert state["t_s"][0] == 0.0 and state["t_s"][-1] == pytest.approx(999 / 250)
    assert None in state["lateral_mm"] and None in state["height_mm"]  # flat: no groove
    found = [(a, h) for a, h in zip(state["lateral_mm"], state["height_mm"]) if h is not None]
    assert found and all(math.isclose(a, 0.0, abs_tol=1e-9) and math.isclose(h, -4.0)
                         for a, h in found)  # the root 4 mm farther than the line: height -4
