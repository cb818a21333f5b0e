"""Operating modes: T1 caps every motion (the TCP at 250 mm/s, each joint at its share),
on the same path, within the joints' limits; Auto and T2 run as planned.

The TCP speed is measured on the samples delivered, with the Robotics Toolbox's FK (an
implementation this project did not write), not with the planner's own TCP.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, seed, settings
from hypothesis import strategies as st

from motion.speed_cap import T1_JOINT_SHARE, T1_TCP_SPEED_M_S, OperatingMode, cap_speed
from programs.plan import Motion, capped_motion
from robot_model import load_robot
from trajectory_planner import plan_movej, plan_movel

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def toolbox_er50():
    return load_robot("er50")  # FK through the Robotics Toolbox


def toolbox_tcp(model, q) -> np.ndarray:
    return np.array([np.asarray(model.robot.fkine(row).A)[:3, 3] for row in q]) \
        if hasattr(model, "robot") else model.fk(q)[:, :3, 3]


def motion(model, kind, a, b, speed_m_s):
    lower, upper = model.spec.limits.T
    start = lower + np.array(a) * (upper - lower)
    if kind == "movej":
        return plan_movej(model, start, lower + np.array(b) * (upper - lower)).trajectory
    goal = model.fk(start)
    goal[:3, 3] += (np.array(b[:3]) - 0.5) * 0.6
    return plan_movel(model, start, goal, speed_m_s).trajectory


@seed(18)
@settings(max_examples=25, deadline=None)
@given(kind=st.sampled_from(["movej", "movel"]),
       a=st.lists(st.floats(0.3, 0.7), min_size=6, max_size=6),
       b=st.lists(st.floats(0.3, 0.7), min_size=6, max_size=6),
       speed=st.floats(0.05, 1.5))
def test_t1_caps_tcp_and_joints_on_the_same_path(toolbox_er50, kind, a, b, speed):
    model = toolbox_er50
    planned = motion(model, kind, a, b, speed)
    if planned is None or len(planned) < 3:
        return
    capped = cap_speed(model, planned, OperatingMode.T1)
    trajectory = capped.trajectory
    dt = 1.0 / trajectory.rate_hz
    tcp = toolbox_tcp(model, trajectory.q)
    tcp_speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1).max() / dt
    assert tcp_speed <= T1_TCP_SPEED_M_S * (1 + 1e-6)
    joint_speed = np.abs(np.diff(trajectory.q, axis=0)).max(axis=0) / dt
    assert (joint_speed <= T1_JOINT_SHARE * model.max_speed * (1 + 1e-3)).all()
    accel = np.abs(np.diff(trajectory.q, 2, axis=0)).max(axis=0) / dt ** 2
    assert (accel <= model.max_accel * (1 + 1e-6)).all()
    np.testing.assert_allclose(trajectory.q[[0, -1]], planned.q[[0, -1]], atol=1e-12)
    if capped.capped:  # only as slow as needed: its fastest interval is at a cap
        share = (joint_speed / (T1_JOINT_SHARE * model.max_speed)).max()
        assert max(tcp_speed / T1_TCP_SPEED_M_S, share) >= 0.98
        assert len(capped.path_times) == len(trajectory)
        assert np.all(np.diff(capped.path_times) >= 0)
    else:
        assert trajectory is planned
    if kind == "movel":  # the same line
        start, end = tcp[0], tcp[-1]
        direction = (end - start) / max(np.linalg.norm(end - start), 1e-12)
        off = tcp - start
        across = off - np.outer(off @ direction, direction)
        assert np.linalg.norm(across, axis=1).max() <= 1e-5


def test_auto_and_t2_run_as_planned(er50):
    planned = plan_movej(er50, er50.home, er50.home + 0.5).trajectory
    for mode in (OperatingMode.AUTO, OperatingMode.T2):
        assert cap_speed(er50, planned, mode).trajectory is planned
    assert OperatingMode.T1.hold_to_run and OperatingMode.T2.hold_to_run
    assert not OperatingMode.AUTO.hold_to_run


def test_a_capped_program_motion_keeps_each_samples_line(er50):
    planned = plan_movej(er50, er50.home, er50.home + 0.8).trajectory
    lines = np.where(np.arange(len(planned)) < len(planned) // 2, 3, 4)
    capped_trajectory = cap_speed(er50, planned, OperatingMode.T1)
    capped = capped_motion(er50, Motion(planned, lines, 1.5), OperatingMode.T1)
    assert len(capped.trajectory) > 2 * len(planned) and capped.t0_s == 1.5
    half = planned.times[len(planned) // 2]  # where the plan's line changes
    change = int(np.argmax(capped.lines == 4))
    assert capped_trajectory.path_times[change - 1] < half <= \
        capped_trajectory.path_times[change] + 1e-12


def test_run_in_t1_delivers_at_most_250_mm_s(tmp_path, toolbox_er50):
    """A real process: a full-speed MoveJ and a 1 m/s MoveL, run in T1 on the sim at pace
    fast (the samples delivered are the real-time run's, the claim is their spacing in
    stream time, not when they went out); the trace's joints through the toolbox's FK never
    exceed the cap."""
    program = tmp_path / "fast.weld"
    program.write_text("movej p=[1400, -400, 600, 180, 0, 180] speed=100%\n"
                       "movel p=[1400, 400, 600, 180, 0, 180] speed=1000\n")
    trace = tmp_path / "trace.csv"
    done = subprocess.run([sys.executable, "main.py", "run", str(program), "--mode", "t1",
                           "--output", "sim", "--sim-pace", "fast", "--trace", str(trace),
                           "--json"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    summary = json.loads(done.stdout)
    assert done.returncode == 0 and summary["status"] == "completed", done.stderr
    assert summary["mode"] == "t1"
    rows = np.loadtxt(trace, delimiter=",", skiprows=1)
    q = np.radians(rows[:, 2:])
    tcp = toolbox_tcp(toolbox_er50, q)
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / 0.01
    assert speed.max() <= T1_TCP_SPEED_M_S * 1.001  # rounding of the trace's 1e-6 deg
    assert speed.max() >= 0.9 * T1_TCP_SPEED_M_S  # the MoveL at 1 m/s runs at the cap
