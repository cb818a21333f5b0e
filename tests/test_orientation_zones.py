"""Turning the torch through blended moves (issue 22): orientation speed and zones.

The issue's case: a 45 deg + 45 deg torch turn over two 10 mm moves with 5 mm
zones at 10 mm/s was refused ("a joint still needs 155 % of its acceleration
limit", naming no joint), and the turn rate jumped at the zone edges. Checked on
the samples: the joints' speeds and accelerations by finite differences against
the robot file's own limits, the torch's orientation through the toolbox's fkine.
"""

import math

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation, Slerp
from spatialmath import SE3

from motion.retiming import not_converged_text, worst_sample
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import ProgramError, parse_program
from units import rpy_to_matrix

CELL = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250], "rpy_deg": [0, 0, 0]}},
                   "wobjs": {"table": {"xyz_mm": [1300, -300, 300], "rpy_deg": [0, 0, 0]}}},
                  "cell")
TORCH = SE3.Trans(0, 0, 0.250)
TABLE_MM = np.array([1300.0, -300.0, 300.0])
RATE_HZ = 100.0


def limits_of_the_robot_file():
    """(max speed, max acceleration) per joint [rad/s, rad/s^2], read from the YAML."""
    with open("config/robots/er50.yaml", encoding="utf-8") as stream:
        joints = yaml.safe_load(stream)["joints"]
    return (np.radians([j["max_speed_deg_s"] for j in joints]),
            np.radians([j["max_accel_deg_s2"] for j in joints]))


def turn_program(zone: str, speed_line="speed 10", extra=""):
    """The torch tilted about its x axis by 45 deg on each of two 10 mm moves, then 10 mm on."""
    return (f"tool torch\nwobj table\n{speed_line}\nzone {zone}\n"
            "movej p=[100, 200, 5, 135, 0, 180]\n"
            f"movel p=[110, 200, 5, 180, 0, 180]{extra}\n"
            f"movel p=[120, 200, 5, 225, 0, 180]{extra}\n"
            "movel p=[130, 200, 5, 225, 0, 180] zone=fine\n")


def corner_program(zone: str):
    """A 90 deg corner of two 10 mm moves, the torch turning 90 deg about the vertical on
    the second (to follow the seam), then 10 mm on."""
    return (f"tool torch\nwobj table\nspeed 10\nzone {zone}\n"
            "movej p=[100, 200, 5, 180, 0, 180]\n"
            "movel p=[110, 200, 5, 180, 0, 180]\n"
            "movel p=[110, 210, 5, 180, 0, 270]\n"
            "movel p=[110, 220, 5, 180, 0, 270] zone=fine\n")


CASES = [(program, zone) for program in ("turn", "corner") for zone in ("2", "5", "10")]


def plan_text(model, text):
    program = resolve(parse_program(text, "t.weld"), "t.weld", model, CELL)
    return plan_program(model, program, model.home)


def turn_rates_deg_s(model, q):
    """The torch's turn rate between consecutive samples [deg/s] (fkine of the joints)."""
    rotations = np.array([(model.robot.fkine(row) * TORCH).R for row in q])
    turn = Rotation.from_matrix(np.swapaxes(rotations[:-1], 1, 2) @ rotations[1:])
    return np.degrees(turn.magnitude()) * RATE_HZ, rotations


@pytest.fixture(scope="module")
def turns(er50):
    """The blended turn's motion per zone: (q, torch rotations, turn rates)."""
    out = {}
    for program, zone in CASES:
        text = (turn_program if program == "turn" else corner_program)(zone)
        plan = plan_text(er50, text)
        assert plan.ok, f"{program}, zone {zone}: {plan.message}"
        q = plan.motions[1].trajectory.q
        rates, rotations = turn_rates_deg_s(er50, q)
        out[program, zone] = (q, rotations, rates)
    return out


def joint_ranges_of_the_robot_file():
    """(lower, upper) per joint [rad], read from the YAML."""
    with open("config/robots/er50.yaml", encoding="utf-8") as stream:
        joints = yaml.safe_load(stream)["joints"]
    return np.radians([j["limits_deg"] for j in joints]).T


def within_every_limit(q) -> bool:
    """The joints within their ranges, speeds and accelerations (finite differences of the
    samples, at rest at both ends) as the robot file gives them."""
    vmax, amax = limits_of_the_robot_file()
    lower, upper = joint_ranges_of_the_robot_file()
    dt = 1.0 / RATE_HZ
    rest = np.zeros((1, q.shape[1]))
    velocity = np.vstack([rest, np.diff(q, axis=0) / dt, rest])
    return bool(np.all(q >= lower) and np.all(q <= upper)
                and np.all(np.abs(velocity) <= vmax * (1 + 1e-9))
                and np.all(np.abs(np.diff(velocity, axis=0)) / dt <= amax * (1 + 1e-9)))


@pytest.mark.parametrize("case", CASES)
def test_a_90_deg_turn_over_a_10_mm_corner_runs_within_every_joint_limit(turns, case):
    assert within_every_limit(turns[case][0])


@pytest.mark.parametrize("case", CASES)
def test_the_turn_rate_has_no_step_at_any_zone_edge(turns, case):
    """Sample by sample, the torch's angular velocity (a vector in its own frame, so a
    change of axis counts too) changes by no more than the orientation's ramp allows (the
    default 90 deg/s reached in 0.25 s: 3.6 deg/s per sample at 100 Hz) anywhere, zone
    edges included; before, its size jumped 0 -> 11.25 -> 22.5 -> 27.7 deg/s from one
    sample to the next at the edges of the 10 mm/s turn (the first step alone 3 times the
    bound)."""
    _, rotations, rates = turns[case]
    # it does turn: 45 (90) deg per 10 mm at 10 mm/s is 45 (90) deg/s, within the 90 allowed
    assert 40.0 < rates.max() <= 90.0 * 1.001
    omega = np.degrees(Rotation.from_matrix(np.swapaxes(rotations[:-1], 1, 2)
                                            @ rotations[1:]).as_rotvec()) * RATE_HZ
    assert np.linalg.norm(np.diff(omega, axis=0), axis=1).max() < 3.6


@pytest.mark.parametrize("speed", [100, 500])
@pytest.mark.parametrize("ori", [90, 360])
@pytest.mark.parametrize("tilt_deg", [0, 30])
def test_the_corner_turn_stays_within_the_limits_at_higher_speeds(er50, speed, ori, tilt_deg):
    """The 90 deg corner turn with a 5 mm zone, faster and with the torch tilted 30 deg about
    its x axis: the planner slows where it must instead of exceeding a limit."""
    text = corner_program("5").replace("speed 10", f"speed {speed} ori={ori}") \
        .replace(", 5, 180, 0,", f", 5, {180 + tilt_deg}, 0,")
    plan = plan_text(er50, text)
    assert plan.ok, plan.message
    assert within_every_limit(np.vstack([m.trajectory.q for m in plan.motions[1:]]))


def spin_corner_program(yaw_deg: float) -> str:
    """The corner of :func:`corner_program` with the torch spun by yaw_deg on line 7."""
    return corner_program("5").replace("270]", f"{180 + yaw_deg:g}]")


def test_a_corner_turn_past_a_joint_range_is_refused_naming_the_joint_and_the_line(er50):
    """A 178 deg spin about the torch over the 10 mm corner (5 mm zone). The torch points
    down with joint_4 at 0, so joint_6 alone carries the spin: it ends near its start minus
    the turn. Measured on the mirror turn (-178 deg, which runs): joint_6 starts at about
    -4 deg, so +178 deg needs about -182 deg, past its -180 deg end: truly infeasible in
    this configuration, and refused at the line the robot is on there (line 8, the move
    after the corner whose zone turns the torch on into it)."""
    mirror = plan_text(er50, spin_corner_program(-178.0))
    assert mirror.ok, mirror.message
    q = np.degrees(np.vstack([m.trajectory.q for m in mirror.motions[1:]]))
    assert np.abs(q[:, 3]).max() < 1e-6  # joint_4 stays at 0
    assert q[-1, 5] - q[0, 5] == pytest.approx(178.0, abs=1.5)
    lower, upper = np.degrees(joint_ranges_of_the_robot_file())
    assert np.all(q >= lower) and np.all(q <= upper)
    assert q[0, 5] - 178.0 < lower[5] - 1.0
    refused = plan_text(er50, spin_corner_program(178.0))
    assert not refused.ok and refused.line == 8
    assert refused.message.startswith("Line 8: ")
    assert "joint_6 reaches its limit of -180 deg" in refused.message


def test_the_turn_follows_each_move_outside_its_orientation_zone(er50):
    """zone 2 ori=4: the second move's orientation is its SLERP until 4 mm before its end
    (the first corner, whose moves turn alike, leaves it on the SLERP), and turns off it
    within those 4 mm toward the third move, which does not turn (hand-derived: at the
    corner the zone's Bezier lags 4.5 deg behind the SLERP's 225 deg)."""
    plan = plan_text(er50, turn_program("2 ori=4"))
    assert plan.ok, plan.message
    q = plan.motions[1].trajectory.q
    poses = [er50.robot.fkine(row) * TORCH for row in q]
    x_mm = np.array([p.t[0] for p in poses]) * 1000.0 - TABLE_MM[0]
    rotations = np.array([p.R for p in poses])
    start, end = (rpy_to_matrix(np.radians([r, 0, 180])) for r in (180.0, 225.0))
    line = Slerp([0.0, 1.0], Rotation.from_matrix([start, end]))

    def off_line(rows):
        wanted = line(np.clip((x_mm[rows] - 110.0) / 10.0, 0.0, 1.0)).as_matrix()
        return np.degrees(Rotation.from_matrix(np.swapaxes(rotations[rows], 1, 2) @ wanted)
                          .magnitude())

    assert off_line((x_mm >= 110.0) & (x_mm <= 116.0 - 1e-6)).max() < 1e-3
    assert off_line((x_mm > 119.5) & (x_mm < 120.5)).max() == pytest.approx(4.5, abs=0.3)


@pytest.mark.parametrize(("speed_line", "extra", "limit_deg_s"), [
    ("speed 10 ori=30", "", 30.0),
    ("speed 10", " ori_speed=20", 20.0),
])
def test_the_programmed_orientation_speed_bounds_the_turn(er50, speed_line, extra,
                                                          limit_deg_s):
    plan = plan_text(er50, turn_program("5", speed_line, extra))
    assert plan.ok, plan.message
    rates, _ = turn_rates_deg_s(er50, plan.motions[1].trajectory.q)
    assert limit_deg_s * 0.9 < rates.max() <= limit_deg_s * 1.01
    default = plan_text(er50, turn_program("5"))
    assert plan.motions[1].trajectory.duration > default.motions[1].trajectory.duration


ORI_SPEED = "an orientation speed 0 < w <= 360 deg/s"
ORI_ZONE = "an orientation zone 0 < r <= 1000 mm (taken as at least the zone)"
FINE = "an orientation zone with a zone MM (zone MM ori=MM), none at a fine point"


@pytest.mark.parametrize(("text", "found", "allowed"), [
    ("speed 100 ori=0", "'0'", ORI_SPEED),
    ("speed 100 ori=-45", "'-45'", ORI_SPEED),
    ("speed 100 ori=400", "'400'", ORI_SPEED),
    ("speed 100 ori=1e308", "'1e308'", ORI_SPEED),
    ("speed 100 ori=fast", "'fast'", ORI_SPEED),
    ("speed 100 ori=nan", "'nan'", ORI_SPEED),
    ("speed 100 ori=inf", "'inf'", ORI_SPEED),
    ("speed 100 ori=45deg", "'45deg'", ORI_SPEED),
    ("zone 5 ori=0", "'0'", ORI_ZONE),
    ("zone 5 ori=-1", "'-1'", ORI_ZONE),
    ("zone 5 ori=1e6", "'1e6'", ORI_ZONE),
    ("zone 5 ori=wide", "'wide'", ORI_ZONE),
    ("zone fine ori=5", "ori= with zone fine", FINE),
    ("movel p=[1, 2, 3, 0, 0, 0] ori_speed=361", "'361'", ORI_SPEED),
    ("movel p=[1, 2, 3, 0, 0, 0] ori_speed=-10", "'-10'", ORI_SPEED),
    ("movel p=[1, 2, 3, 0, 0, 0] ori_zone=0", "'0'", ORI_ZONE),
    ("movec via=[1, 2, 3, 0, 0, 0] to=[4, 0, 3, 0, 0, 0] ori_zone=x", "'x'", ORI_ZONE),
    ("movel p=[1, 2, 3, 0, 0, 0] zone=fine ori_zone=5", "ori_zone= with zone fine", FINE),
])
def test_orientation_speeds_and_zones_out_of_range_are_errors(text, found, allowed):
    """One error naming the line, the column of the bad value and what is allowed."""
    with pytest.raises(ProgramError) as caught:
        parse_program("wait 0\n" + text, "t.weld")
    error = caught.value
    # a word or a number out of range as the parser says it; the language's form where the
    # text could be an expression: "the name 'fast', which nothing defines here", "'1e308 =
    # 1e+308'" and "..., or an expression: ..." after the allowed values
    assert error.line == 2 and found.strip("'") in error.found, error
    assert error.allowed.startswith(allowed), error
    key = "ori_zone=" if "ori_zone=" in found else ("ori=" if "ori=" in found else None)
    column = text.rindex(key) + 1 if key else text.rindex("=" + found.strip("'")) + 2
    assert error.column == column


def test_an_orientation_zone_on_a_move_that_stops_by_the_modal_zone_is_an_error(er50):
    text = "zone fine\nmovel p=[1400, -100, 400, 180, 0, 180] ori_zone=5\n"
    with pytest.raises(ProgramError) as caught:
        resolve(parse_program(text, "t.weld"), "t.weld", er50, CELL)
    assert (caught.value.line, caught.value.column) == (2, text.split("\n")[1].index("ori") + 1)
    assert caught.value.allowed == ("an orientation zone on a move with a zone MM, none at a "
                                    "fine point")


def test_the_command_line_refuses_a_bad_orientation_speed_in_one_line(capsys, tmp_path):
    from main import main

    program = tmp_path / "p.weld"
    program.write_text("tool torch\nspeed 10 ori=fast\nmovel p=[1400, -100, 400, 180, 0, 180]\n")
    code = main(["run", str(program)])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1
    assert f"{program}:2:14: found the name 'fast'" in err and f"allowed {ORI_SPEED}" in err


def test_modal_and_per_move_orientation_settings_resolve(er50):
    text = ("speed 100 ori=45\nzone 5 ori=10\nmovel p=[1400, -100, 400, 180, 0, 180]\n"
            "movel p=[1410, -100, 400, 180, 0, 180] ori_speed=30 ori_zone=8\n"
            "movel p=[1420, -100, 400, 180, 0, 180] zone=6\n"
            "speed 50\nzone 3\nmovel p=[1430, -100, 400, 180, 0, 180]\n")
    moves = resolve(parse_program(text, "t.weld"), "t.weld", er50, CELL).steps
    assert [round(math.degrees(m.ori_speed_rad_s), 9) for m in moves] == [45, 30, 45, 90]
    assert [m.ori_zone_m for m in moves] == [pytest.approx(0.010), pytest.approx(0.008), None,
                                             None]


def test_an_acceleration_refusal_names_the_joint():
    """The joint the worst sample is worst for, and the text that names it."""
    q = np.zeros((6, 3))
    q[3:, 1] = 0.02  # joint 2 steps by 0.02 rad between samples 2 and 3
    vmax, amax = np.full(3, 10.0), np.full(3, 10.0)
    # the step's velocity enters at sample 3 and leaves at 4: 2 rad/s in 10 ms each way,
    # 20x the acceleration limit at samples 2 and 3, the first of them reported
    assert worst_sample(q, 0.01, vmax, amax) == (2, 1)
    text = not_converged_text(1.0, 1.55, "joint_2")
    assert text.startswith("joint_2 still needs 155 % of its acceleration limit")
