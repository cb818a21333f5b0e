"""Slow-downs below 80 % of the programmed speed: found in the plan, with line and cause.

The speeds are checked against the samples' finite differences through the toolbox's
fkine; the singular pass is found from joints whose wrist is singular (q5 = 0 on the ER50,
whose MDH offsets are 0), the joint speed limit by an ER50 whose joint_1 is made slow.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from main import main
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.slowdowns import SLOW_SHARE, Cause
from programs.syntax import parse_program
from robot_model import load_robot
from units import pose_to_operator

ROBOTS = Path(__file__).resolve().parent.parent / "config" / "robots"
# Wrist singular: J4 and J6 aligned (q5 = 0). Its TCP: (1908.44, 0, 218.59) mm, rpy 180, 40, 180.
SINGULAR_Q_DEG = [0, -30, 170, 0, 0, 0]
PASS_MM = 10.0  # the line passes this far above the singular point
HALF_MM = 150.0  # and runs this far either side of it, along y


def plan_text(model, text):
    program = resolve(parse_program(text, "t.weld"), "t.weld", model, parse_cell({}, "cell"))
    return plan_program(model, program, model.home)


def pose_text(xyz, rpy):
    return "[" + ", ".join(f"{v:.4f}" for v in (*xyz, *rpy)) + "]"


def singular_line(model, speed=100):
    """A MoveJ to the line's start, then a MoveL past the wrist singularity (line 2)."""
    xyz, rpy = pose_to_operator(model.fk(np.radians(SINGULAR_Q_DEG)))
    start, end = xyz + [0, -HALF_MM, PASS_MM], xyz + [0, HALF_MM, PASS_MM]
    return (f"movej p={pose_text(start, rpy)} speed=50%\n"
            f"movel p={pose_text(end, rpy)} speed={speed}\n")


def sampled_speeds_mm_s(model, motion):
    """TCP speed of every sample [mm/s]: central differences of the toolbox's fkine."""
    tcp = np.array([model.robot.fkine(row).t for row in motion.trajectory.q]) * 1000.0
    return np.linalg.norm(np.gradient(tcp, axis=0), axis=1) * motion.trajectory.rate_hz


def stretch_samples(model, motion, down, start_point_mm):
    """The samples whose TCP lies in the reported stretch (distance from the move's start)."""
    tcp = np.array([model.robot.fkine(row).t for row in motion.trajectory.q]) * 1000.0
    along = np.linalg.norm(tcp - start_point_mm, axis=1)
    return (along >= down.start_mm - 1e-6) & (along <= down.start_mm + down.length_mm + 1e-6)


@pytest.fixture(scope="module")
def singular_plan(er50):
    return plan_text(er50, singular_line(er50))


def test_a_movel_past_the_wrist_singularity_slows_down_and_is_said_with_its_cause(
        er50, singular_plan):
    plan = singular_plan
    assert plan.ok  # a warning, not a refusal
    (down,) = plan.slow_downs
    assert down.line == 2 and down.programmed_mm_s == pytest.approx(100)
    assert down.share < SLOW_SHARE
    assert down.singularity_kind == "wrist" and down.singular and down.condition_number > 100
    assert down.joint in ("joint_4", "joint_6") and down.limit_share > 0.8
    assert down.cause in (Cause.JOINT_SPEED, Cause.JOINT_ACCELERATION)
    # the stretch lies around the closest pass (half way along the 300 mm move)
    assert down.start_mm < HALF_MM < down.start_mm + down.length_mm <= 2 * HALF_MM
    assert f"Line 2: the TCP slows to {down.lowest_mm_s:.0f} mm/s" in down.message
    assert "the wrist singularity" in down.message and down.joint in down.message
    assert down.message in plan.warnings
    assert "1 slow-down below 80 % of the programmed speed (line 2)." in plan.message
    # at the slowest sample the wrist is near singular, as the toolbox's joints say
    motion = plan.motions[-1]
    speeds = sampled_speeds_mm_s(er50, motion)
    slowest = int(np.argmin(np.where(motion.lines == 2, speeds, np.inf)[5:-5])) + 5
    assert abs(math.degrees(motion.trajectory.q[slowest, 4])) < 5.0


def test_the_lowest_speed_agrees_with_the_samples_finite_differences(er50, singular_plan):
    (down,) = singular_plan.slow_downs
    motion = singular_plan.motions[-1]
    speeds = sampled_speeds_mm_s(er50, motion)
    start = np.array(er50.robot.fkine(motion.trajectory.q[0]).t) * 1000.0
    inside = stretch_samples(er50, motion, down, start)
    assert inside.sum() > 10
    assert down.lowest_mm_s == pytest.approx(speeds[inside].min(), rel=0.01)
    # and below 80 % all along the stretch's inner part, above it well before and after
    assert speeds[inside].max() < SLOW_SHARE * 100 * 1.02
    outside = ~inside & (motion.lines == 2)
    assert speeds[outside & (speeds > 0.95 * 100)].size > 0


def test_every_sample_below_80_percent_is_in_the_stretch_or_a_fine_stops_ramp(
        er50, singular_plan):
    """Reported once, and nothing left out: outside the stretch, the 300 mm line runs below
    80 mm/s only on its ramps from and to its fine ends. By hand: the chain accelerates at
    100 mm/s / 0.25 s = 0.4 m/s^2 (DEFAULT_RAMP_S, below the 50 m/s^2 cap), so v^2 = 2 a s
    is below 80 mm/s for s < 0.08^2 / 0.8 = 8 mm from either end (0.5 mm allowed for the
    samples' spacing and the central differences)."""
    (down,) = singular_plan.slow_downs
    motion = singular_plan.motions[-1]
    speeds = sampled_speeds_mm_s(er50, motion)
    tcp = np.array([er50.robot.fkine(row).t for row in motion.trajectory.q]) * 1000.0
    line = motion.lines == 2
    along = np.linalg.norm(tcp - tcp[np.flatnonzero(line)[0]], axis=1)
    inside = stretch_samples(er50, motion, down, tcp[np.flatnonzero(line)[0]])
    slow = line & ~inside & (speeds < SLOW_SHARE * 100)
    ramp_mm = 8.5
    assert np.all((along[slow] < ramp_mm) | (along[slow] > 2 * HALF_MM - ramp_mm))


@pytest.fixture(scope="module")
def slow_joint_1(tmp_path_factory):
    """The ER50 with joint_1 limited to 20 deg/s (its accelerations unchanged)."""
    text = (ROBOTS / "er50.yaml").read_text()
    slowed = text.replace("name: joint_1, a_m: 0.0,    alpha_deg: 0,   d_m: 0.603,  "
                          "limits_deg: [-170, 170], max_speed_deg_s: 170",
                          "name: joint_1, a_m: 0.0,    alpha_deg: 0,   d_m: 0.603,  "
                          "limits_deg: [-170, 170], max_speed_deg_s: 20")
    assert slowed != text
    path = tmp_path_factory.mktemp("robot") / "er50_slow_j1.yaml"
    path.write_text(slowed)
    return load_robot(path)


def test_a_movel_bound_by_a_joints_velocity_limit_names_that_joint(slow_joint_1):
    model = slow_joint_1
    rpy = [180, 10, 180]
    # across the base at 1.6 m: joint_1 turns at about v / 1.6 m, 20 deg/s allows ~560 mm/s
    text = (f"movej p={pose_text([1600, -300, 973], rpy)} speed=50%\n"
            f"movel p={pose_text([1600, 300, 973], rpy)} speed=1000\n")
    plan = plan_text(model, text)
    assert plan.ok
    (down,) = plan.slow_downs
    assert down.line == 2 and down.cause is Cause.JOINT_SPEED and down.joint == "joint_1"
    assert "joint_1 at" in down.message and "of its velocity limit" in down.message
    assert not down.singular and "singularity" not in down.message
    motion = plan.motions[-1]
    speeds = sampled_speeds_mm_s(model, motion)
    inside = stretch_samples(model, motion, down, np.array([1600.0, -300.0, 973.0]))
    assert down.lowest_mm_s == pytest.approx(speeds[inside].min(), rel=0.01)
    # joint_1 at its limit there (the planner keeps 97 % of it): r * w = 1.6 m * 20 deg/s
    assert down.limit_share == pytest.approx(0.97, abs=0.03)
    assert down.lowest_mm_s == pytest.approx(1600 * math.radians(20) * 0.97, rel=0.03)


@pytest.mark.parametrize("ori, ori_deg_s", [("", 90), (" ori_speed=45", 45)])
def test_an_orientation_turn_too_fast_for_its_move_is_said_as_the_orientation_speed(
        er50, ori, ori_deg_s):
    """90 deg over 10 mm at 100 mm/s: at 90 deg/s (the default) the turn takes 1 s, so the
    TCP goes 10 mm/s (10 % of the programmed speed); at ori_speed=45, 2 s and 5 mm/s."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    text = f"movel p={pose_text(xyz + [0, 10, 0], rpy + [0, 0, 90])} speed=100{ori}\n"
    plan = plan_text(er50, text)
    assert plan.ok
    (down,) = plan.slow_downs
    assert down.cause is Cause.ORIENTATION_SPEED and down.joint is None
    assert down.lowest_mm_s == pytest.approx(10.0 * ori_deg_s / 90, rel=0.03)
    assert "the orientation speed at" in down.message
    assert f"of its {ori_deg_s} °/s" in down.message


@pytest.mark.parametrize("body", [
    "movel p={a} speed=100\n",  # a plain line near home
    "movel p={a} speed=100\nmovel p={b} speed=100\n",  # a fine corner: stops, no slow-down
    "movel p={a} speed=100 zone=10\nmovel p={b} speed=100\n",  # a corner through a zone
    "movel p={a} speed=250 zone=5\nmovel p={b} speed=250\n",  # a slow zone: said once, as such
    "movec via={v} to={b} speed=100\n",
])
def test_moves_at_a_modest_speed_report_no_slow_down(er50, body):
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    text = body.format(a=pose_text(xyz + [0, 200, 0], rpy),
                       b=pose_text(xyz + [-200, 200, 0], rpy),
                       v=pose_text(xyz + [-60, 140, 0], rpy))
    plan = plan_text(er50, text)
    assert plan.ok and plan.slow_downs == ()
    assert "slow-down" not in plan.message
    if "zone=5" in body:
        assert len(plan.slow_zones) == 1 and plan.warnings == [plan.slow_zones[0].message]
    else:
        assert plan.warnings == []


def test_run_says_the_slow_down_before_the_run_in_json_and_in_the_summary(
        capsys, er50, tmp_path):
    path = tmp_path / "singular.weld"
    path.write_text(singular_line(er50))
    code = main(["run", str(path), "--json"])
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert code == 0 and summary["status"] == "completed"
    (warning,) = summary["warnings"]
    assert warning["kind"] == "slow_down" and warning["line"] == 2
    assert set(warning) == {"kind", "line", "start_mm", "length_mm", "programmed_mm_s",
                            "lowest_mm_s", "share", "cause", "joint", "limit_share",
                            "singularity", "condition_number", "message"}
    assert warning["singularity"] == "wrist" and warning["joint"] in ("joint_4", "joint_6")
    assert warning["share"] < SLOW_SHARE and warning["programmed_mm_s"] == 100
    assert warning["lowest_mm_s"] == pytest.approx(warning["share"] * 100, rel=1e-3)
    assert err == f"warning: {warning['message']}\n"
    assert "1 slow-down below 80 % of the programmed speed (line 2)." in summary["message"]
    code = main(["run", str(path)])
    out, err = capsys.readouterr()
    assert code == 0 and err == f"warning: {warning['message']}\n"
    assert "warnings: 1 slow-down(s) below 80 % of the programmed speed:" in out
    assert f"  {warning['message']}" in out.splitlines()


def test_the_window_check_logs_each_slow_down_as_a_warning(tmp_path):
    from gui_testing import VirtualClock, started
    from test_gui_program import settle

    clock = VirtualClock()
    state = started(clock=clock)
    try:
        path = tmp_path / "singular.weld"
        path.write_text(singular_line(state.runner.model))
        program = state.program
        assert program.open(path) and program.check()
        settle(state, clock)
        assert program.plan.ok and len(program.plan.slow_downs) == 1
        message = program.plan.slow_downs[0].message
        said = [line for line in state.log.tail(5) if message in line]
        assert len(said) == 1 and "Program check:" in said[0]
    finally:
        state.close()


def test_the_move_start_is_measured_along_the_move_after_a_zone(er50):
    """A zone joins the next move its radius after the corner: the stretch is placed from
    the move's programmed start, not from the zone's."""
    xyz, rpy = pose_to_operator(er50.fk(np.radians(SINGULAR_Q_DEG)))
    before = xyz + [0, -HALF_MM - 100, PASS_MM + 100]
    start, end = xyz + [0, -HALF_MM, PASS_MM], xyz + [0, HALF_MM, PASS_MM]
    text = (f"movej p={pose_text(before, rpy)} speed=50%\n"
            f"movel p={pose_text(start, rpy)} speed=100 zone=20\n"
            f"movel p={pose_text(end, rpy)} speed=100\n")
    plan = plan_text(er50, text)
    (down,) = [d for d in plan.slow_downs if d.line == 3]
    (alone,) = plan_text(er50, singular_line(er50)).slow_downs
    assert down.start_mm == pytest.approx(alone.start_mm, abs=2.0)
    assert down.lowest_mm_s == pytest.approx(alone.lowest_mm_s, rel=0.03)


def random_lines(count, seed=22):
    """Lines along y past the wrist singularity at random heights, x offsets and speeds
    (seeded; a line tilted much from y takes joint_4 past its limit)."""
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(2, 60)), float(rng.uniform(-40, 40)), float(rng.uniform(60, 300)))
            for _ in range(count)]


@pytest.mark.parametrize("pass_mm, x_mm, speed", random_lines(8))
def test_random_singular_passes_agree_with_the_samples_and_leave_nothing_out(
        er50, pass_mm, x_mm, speed):
    """Whatever is reported agrees with the toolbox's fkine within 1 %, and every sample below
    80 % of the programmed speed lies in a reported stretch or on a ramp from or to the line's
    fine ends: v^2 = 2 a s at a = speed / 0.25 s (DEFAULT_RAMP_S) is below 0.8 speed for
    s < 0.64 speed^2 / (2 a) = 0.08 s * speed (0.5 mm more for the samples' spacing)."""
    xyz, rpy = pose_to_operator(er50.fk(np.radians(SINGULAR_Q_DEG)))
    start, end = xyz + [x_mm, -HALF_MM, pass_mm], xyz + [x_mm, HALF_MM, pass_mm]
    plan = plan_text(er50, f"movej p={pose_text(start, rpy)} speed=50%\n"
                           f"movel p={pose_text(end, rpy)} speed={speed:.3f}\n")
    assert plan.ok
    motion = plan.motions[-1]
    speeds = sampled_speeds_mm_s(er50, motion)
    tcp = np.array([er50.robot.fkine(row).t for row in motion.trajectory.q]) * 1000.0
    line = motion.lines == 2
    first = tcp[np.flatnonzero(line)[0]]
    covered = np.zeros(len(speeds), bool)
    for down in plan.slow_downs:
        inside = stretch_samples(er50, motion, down, first)
        assert down.line == 2 and down.share < SLOW_SHARE
        assert down.lowest_mm_s == pytest.approx(speeds[inside].min(), rel=0.01)
        assert down.message in plan.warnings
        covered |= inside
    along = np.linalg.norm(tcp - first, axis=1)
    ramp_mm = 0.08 * speed + 0.5
    slow = line & ~covered & (speeds < SLOW_SHARE * speed)
    assert np.all((along[slow] < ramp_mm) | (along[slow] > 2 * HALF_MM - ramp_mm))


def test_a_slow_down_in_a_loop_names_its_line_and_its_pass(er50):
    """Unrolled, each pass's slow-down is said at its source line with the loop's counter."""
    xyz, rpy = pose_to_operator(er50.fk(np.radians(SINGULAR_Q_DEG)))
    start, end = xyz + [0, -HALF_MM, PASS_MM], xyz + [0, HALF_MM, PASS_MM]
    text = (f"movej p={pose_text(start, rpy)} speed=50%\n"
            "for i from 1 to 2\n"
            f"  movel p={pose_text(end, rpy)} speed=100\n"
            f"  movel p={pose_text(start, rpy)} speed=100\n"
            "endfor\n")
    program = resolve(parse_program(text, "t.weld"), "t.weld", er50, parse_cell({}, "cell"))
    plan = plan_program(er50, program, er50.home)
    assert plan.ok
    named = ["3 (i=1)", "4 (i=1)", "3 (i=2)", "4 (i=2)"]
    assert [d.where for d in plan.slow_downs] == named
    assert [program.structure.listing_line(d.line) for d in plan.slow_downs] == [3, 4, 3, 4]
    assert all(d.message.startswith(f"Line {w}: the TCP slows to ")
               for d, w in zip(plan.slow_downs, named))
    assert (f"4 slow-downs below 80 % of the programmed speed (lines {', '.join(named)})."
            in plan.message)
