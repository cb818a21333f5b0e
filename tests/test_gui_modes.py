"""The window's operating modes, display-free: T1 caps every motion at 250 mm/s at the TCP,
T1 and T2 run an automatic motion only while the enabling key is held and stop it (a program
or a replay: pause it) when it is released; jogs are steered by their own key.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from gui_testing import (
    WAIT_S,
    VirtualClock,
    delivered_q,
    finish,
    freeze_at,
    started,
    type_pose,
)

from er50_gui.controllers.jog import JogAxis
from er50_gui.controllers.program import ProgramState
from er50_gui.controllers.target import MoveMode
from motion.speed_cap import T1_TCP_SPEED_M_S, OperatingMode
from units import pose_to_operator


@pytest.fixture
def arm():
    clock = VirtualClock()
    state = started(clock=clock)
    yield state
    state.close()


def tcp_speeds(state, q):
    """[m/s] between delivered samples, through the toolbox's FK."""
    model = state.runner.model
    tcp = np.array([np.asarray(model.robot.fkine(row).A)[:3, 3] for row in q])
    return np.linalg.norm(np.diff(tcp, axis=0), axis=1) / 0.01


def a_fast_movel(state):
    """A 300 mm MoveL at 1000 mm/s from home."""
    model = state.runner.model
    xyz, rpy = pose_to_operator(model.fk(model.home))
    state.target.set_mode(MoveMode.MOVEL)
    state.settings.set_text("tcp_speed_mm_s", "1000")
    type_pose(state, xyz + np.array([0.0, 300.0, 0.0]), rpy)


def test_sim_starts_in_auto_and_a_robot_output_switches_to_t1(arm):
    runner = arm.runner
    assert runner.mode is OperatingMode.AUTO and arm.state_dict()["mode"] == "auto"
    assert runner.choose_output("ros")  # the fake output stands for it here
    assert runner.mode is OperatingMode.T1
    assert any(e.text.startswith("Mode T1") for e in arm.log.entries)
    finish(arm)
    assert runner.set_mode(OperatingMode.T2) and arm.state_dict()["mode"] == "t2"


def test_t1_refuses_without_the_hold_then_caps_the_tcp_at_250_mm_s(arm):
    a_fast_movel(arm)
    assert arm.runner.set_mode(OperatingMode.T1)
    assert not arm.target.move()
    assert "hold the enabling key (F12)" in arm.log.status_line
    before = len(arm.runner.output.delivered)
    arm.runner.enable(True)
    assert arm.target.move()
    finish(arm)
    q = delivered_q(arm)[before:]
    speeds = tcp_speeds(arm, q)
    assert speeds.max() <= T1_TCP_SPEED_M_S * (1 + 1e-6)
    assert speeds.max() >= 0.95 * T1_TCP_SPEED_M_S
    assert "T1 (reduced speed, hold to run): takes" in " ".join(
        e.text for e in arm.log.entries[-5:])


def test_releasing_the_hold_decelerates_a_move_and_pauses_a_program(arm, tmp_path):
    state, clock = arm, arm.clock
    model = state.runner.model
    a_fast_movel(state)
    assert state.runner.set_mode(OperatingMode.T2)  # full speed, hold to run
    state.runner.enable(True)
    clock.arm(gate_at_s=0.4)
    before = len(state.runner.output.delivered)
    assert state.target.move()
    assert clock.reached.wait(WAIT_S)
    state.runner.enable(False)  # released mid-move
    clock.release()
    finish(state)
    state.poll()
    q = delivered_q(state)[before:]
    accel = np.abs(np.diff(np.vstack([q, q[-1:], q[-1:]]), 2, axis=0)) / 0.01 ** 2
    assert (accel <= model.max_decel * (1 + 1e-9)).all()
    assert tcp_speeds(state, q).max() > 0.3  # it was moving fast when released
    goal = state.target.target_pose()[:3, 3] if hasattr(state.target, "target_pose") else None
    tcp = model.fk(q[-1])[:3, 3]
    start = model.fk(q[0])[:3, 3]
    assert np.linalg.norm(tcp - start) < 0.2  # short of the 300 mm: stopped, not finished
    del goal
    assert "stopped" in state.log.status_line.lower()
    # a program: the release pauses it (Resume goes on)
    xyz, rpy = pose_to_operator(model.fk(state.runner.q))
    path = tmp_path / "p.weld"
    path.write_text("movel p=[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] - 200,
                                                                    xyz[2], *rpy))
                    + "] speed=500\n")
    assert state.program.open(path)
    state.runner.enable(True)
    freeze_at(state, clock, state.program.run, 0.3)
    state.runner.enable(False)
    clock.release()
    finish(state)
    state.poll()
    assert state.program.state is ProgramState.PAUSED


def test_a_jog_needs_no_hold_but_t1_caps_it(arm):
    """joint_1 at 100 % (170 deg/s) swings the TCP at metres a second: in T1 at most 250
    mm/s and 25 % of the joint's speed, without the enabling key."""
    state, clock = arm, arm.clock
    assert state.runner.set_mode(OperatingMode.T1)
    state.settings.set_text("jog_percent", "100")
    before = len(state.runner.output.delivered)
    clock.arm(gate_at_s=2.0)
    assert state.jog.press(JogAxis(joint=0), +1)
    assert clock.reached.wait(WAIT_S)
    state.jog.release(JogAxis(joint=0), +1)
    clock.release()
    finish(state)
    q = delivered_q(state)[before:]
    speeds = tcp_speeds(state, q)
    assert speeds.max() <= T1_TCP_SPEED_M_S * (1 + 1e-6)
    assert speeds.max() >= 0.9 * T1_TCP_SPEED_M_S


def test_releasing_the_hold_between_motions_pauses_the_program(arm, tmp_path):
    """During a program's wait no motion runs; letting the enabling key go still pauses the
    program (it would else start its next motion without the hold, and be refused)."""
    state = arm
    model = state.runner.model
    xyz, rpy = pose_to_operator(model.fk(model.home))
    path = tmp_path / "w.weld"
    path.write_text("movel p=[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + 50, xyz[2],
                                                                    *rpy))
                    + "] speed=200\nwait 30\nmovel p=[" + ", ".join(
                        f"{v:.4f}" for v in (xyz[0], xyz[1], xyz[2], *rpy)) + "] speed=200\n")
    assert state.runner.set_mode(OperatingMode.T1)
    state.runner.enable(True)
    assert state.program.open(path) and state.program.run()
    deadline = time.monotonic() + WAIT_S
    while state.program.state is not ProgramState.WAITING and time.monotonic() < deadline:
        state.wait_idle(WAIT_S)
        state.poll()
    assert state.program.state is ProgramState.WAITING
    state.runner.enable(False)
    assert state.program.state is ProgramState.PAUSED and state.program.current_line == 2
