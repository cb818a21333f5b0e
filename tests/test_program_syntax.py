"""The weld program text: instructions parsed, and every class of error with its line and column."""

import pytest

from programs.cell import CellFileError, load_cell, parse_cell
from programs.resolve import EventKind, MoveKind, resolve
from programs.syntax import ProgramError, parse_program

EXAMPLE = """\
robot er50                     # optional
tool torch
wobj table
speed 200
zone fine
movej pose=home
movej joints=[0, -60, 170, 0, 60, 0]
movej p=[500, 0, 300, 180, 0, 0] speed=50%
MoveL p=[500, 0, 50, 180, 0, 0] speed=150 zone=10
movec via=[600, 100, 50, 180, 0, 0] to=[500, 200, 50, 180, 0, 0] speed=8 zone=fine
weave shape=zigzag width=4 freq=2 dwell=0.05
weave off
arc on schedule=1
arc off
set do=clamp value=1
waitdi di=part_present value=1 timeout=5
wait 0.5

# a comment line
"""


def test_the_issue_example_parses_with_values_in_operator_units():
    instructions = parse_program(EXAMPLE, "example.weld")
    assert [i.keyword for i in instructions] == [
        "robot", "tool", "wobj", "speed", "zone", "movej", "movej", "movej", "movel", "movec",
        "weave", "weave", "arc", "arc", "set", "waitdi", "wait"]
    movel = instructions[8]
    assert movel.line == 9 and movel.args["p"].value == (500, 0, 50, 180, 0, 0)
    assert movel.args["zone"].value == 10 and movel.args["speed"].value == 150
    assert instructions[4].args[""].value == 0.0  # fine
    assert instructions[7].args["speed"].value == 50
    assert instructions[15].args["timeout"].value == 5


def test_resolved_moves_carry_the_modal_state_and_events(er50):
    cell = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}},
                       "wobjs": {"table": {"xyz_mm": [1000, 0, 0], "rpy_deg": [0, 0, 90]}}}, "c")
    program = resolve(parse_program(EXAMPLE, "example.weld"), "example.weld", er50, cell)
    moves = [s for s in program.steps if hasattr(s, "kind") and isinstance(s.kind, MoveKind)]
    assert [m.kind for m in moves] == [MoveKind.MOVEJ] * 3 + [MoveKind.MOVEL, MoveKind.MOVEC]
    movel = moves[3]
    assert movel.tool == "torch" and movel.wobj == "table"
    assert movel.speed_m_s == pytest.approx(0.15) and movel.zone_m == pytest.approx(0.01)
    # The table turns x onto y: table x = 500 mm lies at world y = 500 mm.
    assert movel.target[:3, 3] == pytest.approx([1.0, 0.5, 0.05])
    assert moves[4].speed_m_s == pytest.approx(0.008) and moves[4].zone_m == 0.0
    assert moves[2].joint_share == pytest.approx(0.5)
    events = [s for s in program.steps if isinstance(s.kind, EventKind)]
    assert [(e.kind, e.name, e.value) for e in events] == [
        (EventKind.ARC, "arc", 1), (EventKind.ARC, "arc", 0), (EventKind.SET, "clamp", 1),
        (EventKind.WAITDI, "part_present", 1), (EventKind.WAIT, "wait", 0)]
    assert events[3].timeout_s == 5 and events[4].duration_s == 0.5


# (text, line, column, found, allowed): one case per class of error.
ERRORS = [
    ("speed 10\nmovel = 5", 2, 7, "'='", "key=value"),  # a line that cannot be tokenised
    ("movx p=[1, 2, 3, 0, 0, 0]", 1, 1, "'movx'", "an instruction: robot"),  # unknown keyword
    ("movel q=[1, 2, 3, 0, 0, 0]", 1, 7, "argument 'q' of movel", "p=, speed=, zone="),
    ("movel speed=5", 1, 14, "no p= in movel", "movel needs p="),  # missing argument
    ("movec via=[1, 2, 3, 0, 0, 0]", 1, 29, "no to= in movec", "via=, to="),
    ("wait", 1, 5, "wait without its value", "0 <= t <= 3600 s"),
    ("speed nan", 1, 7, "'nan'", "0 < v <= 5000 mm/s"),  # not a finite number
    ("speed 1e999", 1, 7, "'1e999'", "0 < v <= 5000 mm/s"),
    ("speed 0", 1, 7, "'0'", "0 < v <= 5000 mm/s"),  # out of range
    ("zone -3", 1, 6, "'-3'", "'fine' or a blend radius"),
    ("movel p=[1, 2, 3, 0, 0, 0] speed=6000", 1, 34, "'6000'", "0 < v <= 5000 mm/s"),
    ("movel p=[1, 2, 3, 0, 0]", 1, 9, "5 values", "[x, y, z, roll, pitch, yaw]"),
    ("movel p=[1, 2, x, 0, 0, 0]", 1, 16, "'x'", "[x, y, z, roll, pitch, yaw]"),
    ("movej joints=[0, 0] speed=150%", 1, 27, "'150'", "0 < v <= 100 %"),
    ("movej p=[1, 2, 3, 0, 0, 0] joints=[0, 0, 0]", 1, 28, "p= and joints=", "exactly one"),
    ("movel p=[1, 2, 3, 0, 0, 0] p=[1, 2, 3, 0, 0, 0]", 1, 28, "'p' given twice", "each key"),
    ("weave shape=wobble width=4 freq=2", 1, 13, "'wobble'", "zigzag | sine | triangle"),
    ("weave shape=sine width=4 freq=2 dwell=0.2", 1, 33, "dwell=0.2", "a quarter period"),
    ("weave shape=sine width=4", 1, 25, "no freq= in weave", "weave shape="),
    ("arc maybe", 1, 5, "'maybe'", "on or off"),
    ("arc off schedule=2", 1, 9, "schedule= with arc off", "arc off alone"),
    ("set do=clamp value=2", 1, 20, "'2'", "0 or 1"),
    ("waitdi di=part value=1 timeout=0", 1, 32, "'0'", "0 < t <= 3600 s"),
    ("tool 9lives", 1, 6, "'9lives'", "a name of letters"),
]


@pytest.mark.parametrize(("text", "line", "column", "found", "allowed"), ERRORS)
def test_every_error_names_file_line_column_what_was_found_and_allowed(text, line, column,
                                                                       found, allowed):
    with pytest.raises(ProgramError) as caught:
        parse_program(text, "bad.weld")
    error = caught.value
    assert (error.source, error.line, error.column) == ("bad.weld", line, column), str(error)
    assert found in error.found, str(error)
    assert allowed in error.allowed, str(error)
    assert str(error).startswith(f"bad.weld:{line}:{column}: found ")


@pytest.mark.parametrize(("text", "column", "found", "allowed"), [
    ("tool laser", 6, "tool 'laser'", "torch"),
    ("wobj fixture", 6, "work object 'fixture'", "table, world"),
    ("movej pose=nowhere", 7, "pose 'nowhere'", "home or a pose saved"),
    ("movej joints=[0, 0, 0]", 7, "3 joint values", "6 joint angles"),
    ("robot puma", 7, "robot 'puma'", "er50"),
])
def test_names_the_cell_and_pose_store_do_not_define_are_errors_at_their_column(
        er50, tmp_path, text, column, found, allowed):
    from programs.pose_store import PoseStore

    cell = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}},
                       "wobjs": {"table": {"xyz_mm": [1000, 0, 0]}}}, "cell.yaml")
    with pytest.raises(ProgramError) as caught:
        resolve(parse_program("speed 10\n" + text, "p.weld"), "p.weld", er50, cell,
                PoseStore(tmp_path / "poses.json"))
    error = caught.value
    assert (error.line, error.column) == (2, column), str(error)
    assert found in error.found and allowed in error.allowed, str(error)


@pytest.mark.parametrize(("raw", "says"), [
    ([1, 2], "allowed a mapping"),
    ({"tool": {}}, "unknown key 'tool'"),
    ({"tools": {"torch": {"xyz_mm": [0, 0]}}}, "tools.torch.xyz_mm"),
    ({"tools": {"torch": {"xyz_mm": [0, 0, float("nan")]}}}, "3 finite numbers"),
    ({"wobjs": {"t": {"rpy_deg": [0, 0, 400]}}}, "|v| <= 360 deg"),
    ({"wobjs": {"t": {"xyz": [0, 0, 0]}}}, "allowed {xyz_mm"),
])
def test_a_cell_file_is_validated_on_load(raw, says):
    with pytest.raises(CellFileError, match=None) as caught:
        parse_cell(raw, "cell.yaml")
    assert says in str(caught.value)


def test_the_shipped_cell_and_programs_load(er50):
    from pathlib import Path

    from programs.syntax import read_program

    cell = load_cell()
    assert set(cell.tools) == {"torch"} and set(cell.wobjs) == {"table"}
    for path in sorted(Path("config/programs").glob("*.weld")):
        resolve(read_program(path), str(path), er50, cell)
