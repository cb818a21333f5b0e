"""``movej ... speed=MM_S`` bounds the MoveJ's TCP speed (RAPID's speeddata on a MoveJ);
``speed=PCT%`` keeps its meaning (issue 22, "What to build" 5).

The TCP speed is measured on the planned samples by finite differences of the Robotics
Toolbox's fkine (composed with the cell's tool where one is selected).
"""

import math

import numpy as np
import pytest
from spatialmath import SE3

from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import parse_program
from trajectory_planner import plan_movej

CELL = parse_cell({"tools": {"torch": {"xyz_mm": [10, 0, 200], "rpy_deg": [0, 15, 0]}}},
                  "cell")
TORCH = SE3.Trans(0.010, 0, 0.200) * SE3.RPY(0, math.radians(15), 0, order="zyx")
TURN_DEG = np.array([90, 20, -30, 40, 30, 60])  # a long joint move from home


def joints_text(deg) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in deg) + "]"


def planned(er50, text, override=1.0):
    program = resolve(parse_program(text, "j.weld"), "j.weld", er50, CELL)
    plan = plan_program(er50, program, er50.home, speed_override=override)
    assert plan.ok, plan.message
    return plan


def peak_mm_s(er50, trajectory, tool=None) -> float:
    poses = er50.robot.fkine(trajectory.q)
    if tool is not None:
        poses = poses * tool
    p = np.asarray(poses.t).reshape(-1, 3) * 1000.0
    return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) * trajectory.rate_hz)


@pytest.mark.parametrize(("override", "tool"), [(1.0, None), (0.5, None), (1.0, "torch")])
def test_a_movej_tcp_speed_bounds_the_tcp_on_every_sample(er50, override, tool):
    goal = np.degrees(er50.home) + TURN_DEG
    selected = f"tool {tool}\n" if tool else ""
    free = planned(er50, f"{selected}movej joints={joints_text(goal)}\n", override)
    bounded = planned(er50, f"{selected}movej joints={joints_text(goal)} speed=250\n",
                      override)
    frame = TORCH if tool else None
    # today's full-speed MoveJ: thousands of mm/s at the TCP
    assert peak_mm_s(er50, free.motions[0].trajectory, frame) > 2000 * override
    peak = peak_mm_s(er50, bounded.motions[0].trajectory, frame)
    assert peak <= 250.0 * override * (1 + 1e-9)
    assert peak >= 0.97 * 250.0 * override  # slowed to the bound, not far below it
    q = bounded.motions[0].trajectory.q
    assert np.allclose(q[-1], np.radians(goal), atol=1e-9)


def test_a_blended_run_of_movejs_keeps_each_tcp_bound(er50):
    home = np.degrees(er50.home)
    text = (f"movej joints={joints_text(home + TURN_DEG / 2)} speed=300 zone=50\n"
            f"movej joints={joints_text(home + TURN_DEG)} speed=300\n")
    plan = planned(er50, text)
    assert len(plan.motions) == 1  # blended: one motion
    assert peak_mm_s(er50, plan.motions[0].trajectory) <= 300.0


def test_a_percent_speed_keeps_its_meaning(er50):
    goal = np.degrees(er50.home) + TURN_DEG
    text = f"movej joints={joints_text(goal)} speed=20%\n"
    plan = planned(er50, text)
    program = resolve(parse_program(text, "j.weld"), "j.weld", er50, CELL)
    alone = plan_movej(er50, er50.home, program.steps[0].joints, speed_override=0.2)
    assert np.array_equal(plan.motions[0].trajectory.q, alone.trajectory.q)
