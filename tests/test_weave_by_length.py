"""Weave by length, dwells, direction angle, tilt and bias (issue 22, "What to build" 3).

The pattern's positions are checked against values derived by hand from the definitions in
docs/weld-programs.md (the derivations beside them); planned weaves are read through the
Robotics Toolbox's fkine.
"""

import math

import numpy as np
import pytest

from motion.weave import Weave
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import ProgramError, parse_program
from programs.weave_form import weave_of
from units import pose_to_operator

CELL = parse_cell({}, "cell")
MM = 1e-3


def weave(text: str) -> Weave:
    return weave_of(parse_program(text, "w.weld")[0].args)


def lateral_mm(w: Weave, x_mm, total_mm=100.0) -> np.ndarray:
    """The signed offset [mm] at x mm along a 100 mm seam (fades: 5 mm, half a cycle)."""
    return w.lateral_m(np.asarray(x_mm, float) * MM, total_mm * MM) / MM


def test_edge_dwells_hold_the_offset_over_their_length_of_seam():
    # zigzag, cycle 10 mm, dwells 2 mm left and right: the two crossings (edge to edge)
    # share 10 - 2 - 2 = 6 mm, 3 mm each, and the centre line is the middle of the rising
    # one. From the centre line at x = 30 (a whole cycle, past the 5 mm fade): rising until
    # 31.5, right edge +3 mm over 31.5..33.5, falling through the centre at 35 until 36.5,
    # left edge -3 mm over 36.5..38.5, rising through the centre at 40.
    w = weave("weave shape=zigzag width=6 length=10 dwell_left=2 dwell_right=2")
    right = np.linspace(31.5, 33.5, 21)
    left = np.linspace(36.5, 38.5, 21)
    assert lateral_mm(w, right) == pytest.approx(np.full(21, 3.0), abs=1e-9)
    assert lateral_mm(w, left) == pytest.approx(np.full(21, -3.0), abs=1e-9)
    assert lateral_mm(w, [30.0, 35.0, 40.0]) == pytest.approx([0, 0, 0], abs=1e-9)
    # just outside a dwell the torch is still crossing
    assert np.all(np.abs(lateral_mm(w, [31.4, 33.6, 36.4, 38.6])) < 3.0)


def test_centre_dwell_holds_on_the_centre_line_at_each_pass():
    # zigzag, cycle 10 mm, dwells 1 mm left, right and at the centre (twice a cycle): the
    # four half crossings share 10 - 1 - 1 - 2 = 6 mm, 1.5 mm each. From x = 30: out to +3
    # by 31.5, held to 32.5, back to 0 by 34, held to 35, out to -3 by 36.5, held to 37.5,
    # back by 39, held to 40.
    w = weave("weave shape=zigzag width=6 length=10 dwell_left=1 dwell_centre=1 "
              "dwell_right=1")
    expected = {(31.5, 32.5): 3.0, (34.0, 35.0): 0.0, (36.5, 37.5): -3.0, (39.0, 40.0): 0.0}
    for (start, end), value in expected.items():
        x = np.linspace(start, end, 11)
        assert lateral_mm(w, x) == pytest.approx(np.full(11, value), abs=1e-9)
    # half-way through a half crossing (the middles of 32.5..34 and 37.5..39): half the edge
    assert lateral_mm(w, [33.25, 38.25]) == pytest.approx([1.5, -1.5], abs=1e-9)


def test_dwells_by_time_are_seconds():
    # freq 2 Hz (0.5 s), dwell_right 0.1 s, dwell_left 0: crossings share 0.4 s, 0.2 s
    # each; from the centre line at t = 1.0: rising to 1.1, +2 mm held over 1.1..1.2.
    w = weave("weave shape=zigzag width=4 freq=2 dwell_right=0.1")
    t = np.linspace(1.1, 1.2, 11)
    assert w.lateral_m(t, 10.0) / MM == pytest.approx(np.full(11, 2.0), abs=1e-9)
    assert w.lateral_m(np.array([1.3]), 10.0)[0] / MM == pytest.approx(0.0, abs=1e-9)


def test_bias_moves_the_extremes_to_bias_plus_minus_half_the_width():
    # offset = bias + width / 2 * unit, unit in -1..1: extremes 1 + 3 = 4 and 1 - 3 = -2.
    w = weave("weave shape=sine width=6 length=5 bias=1")
    x = np.linspace(20, 80, 6001)
    got = lateral_mm(w, x)
    assert got.max() == pytest.approx(4.0, abs=1e-4)
    assert got.min() == pytest.approx(-2.0, abs=1e-4)


def test_the_old_dwell_keeps_its_meaning():
    # dwell=S: at each edge; the triangle's on the centre line too
    assert weave("weave shape=triangle width=4 freq=2 dwell=0.05") == weave(
        "weave shape=triangle width=4 freq=2 dwell_left=0.05 dwell_centre=0.05 "
        "dwell_right=0.05")
    assert weave("weave shape=zigzag width=4 freq=2 dwell=0.05") == weave(
        "weave shape=zigzag width=4 freq=2 dwell_left=0.05 dwell_right=0.05")


def test_angle_and_tilt_turn_the_lateral_direction_as_defined():
    # Travel t = +x with the tool's z pointing down (-z): y = z x t = (-z) x x = -y,
    # h = t x y = x x (-y) = -z. tilt 30 turns y toward h about t, angle 20 then toward t:
    # d = cos20 (cos30 (0,-1,0) + sin30 (0,0,-1)) + sin20 (1,0,0).
    w = weave("weave shape=zigzag width=4 length=5 angle=20 tilt=30")
    down = np.diag([1.0, -1.0, -1.0])[None]  # Rx(180): the tool's z is -z
    got = w.directions(np.array([[2.0, 0.0, 0.0]]), down)[0]
    a, b = math.radians(20), math.radians(30)
    assert got == pytest.approx([math.sin(a), -math.cos(a) * math.cos(b),
                                 -math.cos(a) * math.sin(b)], abs=1e-12)
    plain = weave("weave shape=zigzag width=4 length=5").directions(
        np.array([[2.0, 0.0, 0.0]]), down)[0]
    assert plain == pytest.approx([0.0, -1.0, 0.0], abs=1e-12)


def seam_program(er50, settings: str, length_mm=40.0):
    """A MoveL of length_mm across the home TCP's z axis, with a weave."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    tool_z = er50.fk(er50.home)[:3, 2]
    travel = np.cross(tool_z, [1.0, 0.0, 0.0])
    travel /= np.linalg.norm(travel)
    end = np.asarray(xyz) + length_mm * travel
    text = (f"weave {settings}\nmovel p=[" + ", ".join(f"{v:.6f}" for v in (*end, *rpy))
            + "] speed=10\nweave off\n")
    program = resolve(parse_program(text, "w.weld"), "w.weld", er50, CELL)
    return program, np.asarray(xyz), travel, tool_z


def fkine_mm(er50, q) -> np.ndarray:
    return np.asarray(er50.robot.fkine(q).t).reshape(-1, 3) * 1000.0


@pytest.fixture(scope="module")
def pitches(er50):
    """Per override: (pitch [mm] from the fkine samples, cruise speed along the seam [mm/s])."""
    program, start, travel, tool_z = seam_program(er50, "shape=zigzag width=4 length=5")
    lateral_axis = np.cross(tool_z, travel)
    found = {}
    for override in (0.25, 0.5, 1.0):
        plan = plan_program(er50, program, er50.home, speed_override=override)
        assert plan.ok, plan.message
        trajectory = plan.motions[0].trajectory
        rel = fkine_mm(er50, trajectory.q) - start
        along, across = rel @ travel, rel @ lateral_axis
        middle = (along > 5) & (along < 35)  # clear of the fades (half a cycle each)
        x, s = across[middle], along[middle]
        up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
        crossings = s[up] - x[up] * (s[up + 1] - s[up]) / (x[up + 1] - x[up])
        speed = np.median(np.gradient(along, trajectory.times)[middle])
        found[override] = (float(np.diff(crossings).mean()), float(speed), len(crossings))
    return found


@pytest.mark.parametrize("override", [0.25, 0.5, 1.0])
def test_weave_by_length_keeps_its_pitch_at_any_override(pitches, override):
    pitch, speed, crossings = pitches[override]
    assert crossings >= 5
    assert pitch == pytest.approx(5.0, rel=0.01)
    assert speed == pytest.approx(10.0 * override, rel=0.01)  # the override did slow it


def test_planned_offsets_lie_along_the_turned_direction_between_bias_and_width(er50):
    # angle 15, tilt 20, bias 0.5, width 4: every sample's offset from the programmed path is
    # along d (see the definition above, t the travel, y = z x t, h = t x y), its extremes
    # 0.5 + 2 and 0.5 - 2 mm.
    program, _, t, z = seam_program(er50, "shape=zigzag width=4 length=5 angle=15 tilt=20 "
                                          "bias=0.5")
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    motion = plan.motions[0]
    offset = fkine_mm(er50, motion.trajectory.q) - motion.centre * 1000.0
    y = np.cross(z, t)
    y /= np.linalg.norm(y)
    h = np.cross(t, y)
    a, b = math.radians(15), math.radians(20)
    d = math.cos(a) * (math.cos(b) * y + math.sin(b) * h) + math.sin(a) * t
    assert np.abs(np.cross(offset, d)).max() < 1e-4  # parallel to d, within 0.1 um
    along_d = offset @ d
    assert along_d.max() == pytest.approx(2.5, abs=0.01)
    assert along_d.min() == pytest.approx(-1.5, abs=0.01)


@pytest.mark.parametrize(("text", "column", "found", "allowed"), [
    ("weave shape=zigzag width=6 length=5 freq=2", 28, "both freq= and length=",
     "one of freq=HZ"),
    ("weave shape=zigzag width=6", 27, "no freq= in weave (nor length=)",
     "freq=HZ|length=MM"),
    ("weave shape=zigzag width=6 length=5 dwell_left=3 dwell_centre=1", 37,
     "dwells of 5 mm a cycle (left 3 + right 0 + 2 x centre 1)",
     "left + right + 2 x centre < 5 mm"),
    ("weave shape=zigzag width=6 freq=2 dwell_right=0.5", 35, "dwells of 0.5 s a cycle",
     "< 0.5 s"),
    ("weave shape=zigzag width=6 length=5 bias=-3.5", 37, "bias=-3.5",
     "half the width, 3 mm"),
    ("weave shape=zigzag width=6 length=5 dwell=0.1", 37, "dwell= (seconds) with length=",
     "in mm of seam with length="),
    ("weave shape=zigzag width=6 freq=5 dwell=0.01 dwell_left=0.01", 46,
     "dwell= and dwell_left=", "either dwell=S"),
    ("weave shape=zigzag width=6 length=0.1", 35, "'0.1'", "0.5 <= l <= 100 mm"),
    ("weave shape=zigzag width=6 length=5 angle=85", 43, "'85'", "|a| <= 80 deg"),
    ("weave shape=zigzag width=6 length=5 tilt=-81", 42, "'-81'", "|a| <= 80 deg"),
    ("weave shape=zigzag width=6 length=5 dwell_right=-1", 49, "'-1'", "0 <= d"),
    ("weave off length=5", 11, "length= after weave off", "weave off alone"),
])
def test_each_weave_problem_is_one_error_saying_what_is_allowed(text, column, found,
                                                                allowed):
    with pytest.raises(ProgramError) as caught:
        parse_program(text, "w.weld")
    error = caught.value
    assert (error.line, error.column) == (1, column), str(error)
    assert found in error.found and allowed in error.allowed, str(error)
