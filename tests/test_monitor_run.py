"""``run --monitor``, on real processes: the program's line, instruction and motion on the
page's state as the run goes, a pause, and the joints the output reads back (PyBullet's,
and ``/joint_states`` in ROS 2 controller mode) beside the commanded ones.

The states are read as a viewer at another desk reads them: ``/state.json`` over HTTP,
polled while the run goes on.
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
import urllib.request

import numpy as np
import pytest
from monitor_fixtures import ROOT, run_cli, start_monitor

FILLET = ROOT / "config" / "programs" / "fillet.weld"
RUN_TIMEOUT_S = 90.0
LINE = re.compile(r"line (\d+): (.+) \(motion (\d+) of (\d+)\)\Z")


def state(monitor) -> dict:
    with urllib.request.urlopen(monitor.url + "state.json", timeout=5) as response:
        return json.loads(response.read())


def watch(monitor, process, on_state=None) -> tuple[list[dict], dict, str]:
    """Every state seen until ``process`` ends (``on_state(state)`` for each), the run's
    JSON summary and its stderr."""
    seen = []
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while process.poll() is None and time.monotonic() < deadline:
        current = state(monitor)
        if current:
            seen.append(current)
            if on_state is not None:
                on_state(current)
        time.sleep(0.1)
    out, err = process.communicate(timeout=10)
    seen.append(state(monitor))
    return seen, json.loads(out), err


@pytest.fixture
def own_monitor():
    server = start_monitor()
    yield server
    server.stop()


def test_run_on_sim_shows_the_line_the_motion_a_pause_and_the_readings(own_monitor):
    paused = {}

    def pause_in_the_weave(current):
        line = current["program"]["line_number"]
        if "sent" not in paused and line == 20 and current["activity"] == "moving":
            os.kill(process.pid, signal.SIGUSR1)  # the run's pause
            paused["sent"] = time.monotonic()
        if "sent" in paused and "resumed" not in paused and current["activity"] == "paused":
            paused["seen_s"] = time.monotonic() - paused["sent"]
            time.sleep(0.3)
            os.kill(process.pid, signal.SIGUSR2)
            paused["resumed"] = True

    process = run_cli("run", str(FILLET), "--json", "--output", "sim", "--monitor",
                      str(own_monitor.port))
    seen, summary, err = watch(own_monitor, process, pause_in_the_weave)
    assert process.returncode == 0 and summary["status"] == "completed", err
    assert len(summary["pauses"]) == 1 and paused.get("seen_s", 9.0) < 2.0, paused

    texts = FILLET.read_text().splitlines()
    moving = [s for s in seen if s["activity"] == "moving"]
    motions = []
    for current in moving:
        program = current["program"]
        assert program["name"] == "run fillet.weld"
        match = LINE.match(program["line"])
        if match is None:  # an event's line (set, wait, arc): no motion of its own
            assert program["line"].startswith(f"line {program['line_number']}: ")
            continue
        number, text = int(match.group(1)), match.group(2)
        assert number == program["line_number"]
        assert " ".join(texts[number - 1].split()).startswith(text.removesuffix("..."))
        motions.append((int(match.group(3)), int(match.group(4))))
    numbers = [k for k, _ in motions]
    assert numbers == sorted(numbers) and numbers[0] == 1 and numbers[-1] == motions[0][1]
    assert len(set(numbers)) == motions[0][1], "every motion was shown"

    # The joints PyBullet reads back, beside the commanded ones: close, not a copy
    read = [s for s in moving if s["readings"] is not None]
    assert len(read) >= 0.8 * len(moving) and len(moving) > 50
    assert all(s["joints_source"] == "commanded" for s in seen)
    assert all(s["readings"]["source"] == "PyBullet joint states" for s in read)
    differences = np.array([s["readings"]["difference_deg"] for s in read])
    gaps = [np.abs(np.subtract(s["readings"]["joints_deg"], s["joints_deg"])).max() for s in read]
    np.testing.assert_allclose(differences, gaps, atol=2e-6)
    assert differences.max() > 1e-4 and differences.max() < 5.0, differences.max()
    assert max(s["readings"]["age_ms"] for s in read) < 1000.0

    activities = [s["activity"] for s in seen]
    assert activities[0] in ("loading", "moving") and "paused" in activities
    assert activities[-1] == "idle" and seen[-1]["program"]["progress"] == 1.0
    messages = [m["text"] for m in seen[-1]["messages"]]
    assert "line 16: set gas 1" in messages and "line 18: arc 1" in messages
    assert messages[-1].startswith("Program completed")
    assert len(seen[-1]["path_mm"]) > 100 and len(seen[-1]["trace_mm"]) > 50
    np.testing.assert_allclose(seen[-1]["joints_deg"], home_deg(), atol=1e-3)


def home_deg() -> list[float]:
    """Where both programs end (``movej pose=home``): the ER50's home [deg]."""
    from robot_model import load_robot

    return np.degrees(load_robot("er50").home).tolist()


def test_run_on_none_publishes_the_checked_program_and_its_end(own_monitor):
    process = run_cli("run", str(FILLET), "--json", "--monitor", str(own_monitor.port))
    seen, summary, err = watch(own_monitor, process)
    assert process.returncode == 0, err
    final = seen[-1]
    assert final["activity"] == "idle" and final["readings"] is None
    assert final["output_text"].startswith("none on a virtual clock")
    assert final["program"]["progress"] == 1.0
    assert final["messages"][-1]["text"] == summary["message"]
    np.testing.assert_allclose(final["joints_deg"], home_deg(), atol=1e-3)


def test_run_refuses_a_bad_monitor_port_in_one_line():
    done = run_cli("run", str(FILLET), "--monitor", "0")
    _, err = done.communicate(timeout=60)
    assert done.returncode == 2 and "allowed 1 <= port <= 65535" in err
    assert len(err.strip().splitlines()) == 1, err


@pytest.mark.ros2
def test_controller_mode_shows_joint_states_beside_the_commands(own_monitor, controller,
                                                                tmp_path):
    """The stand-in controller reports /joint_states: the page's readings are those, the
    commanded joints the samples sent; at the end both at the program's last point."""
    program = tmp_path / "two_moves.weld"
    program.write_text("robot er50\nmovej joints=[25, -50, 160, 10, 50, 20] speed=50%\n"
                       "movej pose=home speed=50%\n")
    process = run_cli("run", str(program), "--json", "--output", "ros2", "--monitor",
                      str(own_monitor.port))
    seen, summary, err = watch(own_monitor, process)
    assert process.returncode == 0 and summary["status"] == "completed", err
    assert seen[-1]["output_text"].startswith("ros2 (controller mode)")
    read = [s for s in seen if s.get("readings")]
    assert read and all(s["readings"]["source"] == "/joint_states" for s in read)
    moving = [s for s in read if s["activity"] == "moving"]
    assert len(moving) >= 5, [s["activity"] for s in seen]
    assert max(s["readings"]["difference_deg"] for s in moving) > 1e-3  # measured, not sent
    final = seen[-1]
    assert final["readings"]["count"] > 50  # the controller's 100 Hz reports
    np.testing.assert_allclose(final["readings"]["joints_deg"], final["joints_deg"], atol=0.01)
    np.testing.assert_allclose(final["joints_deg"], home_deg(), atol=1e-3)
