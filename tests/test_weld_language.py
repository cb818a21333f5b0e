"""The weld language's front end: targets, variables and expressions, offs/reltool, loops,
ifs, procedures, includes, inline tools and work objects, bounds and errors.

Everything is unrolled into the instructions the resolver always took; the poses of
offs and reltool are derived by hand below (and reltool cross-checked with
spatialmath's SE3), a loop is checked against the same program written out by hand.
"""

import math
import os
import re
import time

import numpy as np
import pytest
from hypothesis import given, seed, settings
from hypothesis import strategies as st
from spatialmath import SE3

from errors import InputError
from programs.cell import CellFileError, parse_cell
from programs.language.poses import reltool
from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import ProgramError, parse_program, read_program
from units import pose_from_operator

CELL = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}},
                   "wobjs": {"table": {"xyz_mm": [1300, -300, 300], "rpy_deg": [0, 0, 30]}}},
                  "cell")


def values(instructions, keyword="movel", key="p"):
    return [i.args[key].value for i in instructions if i.keyword == keyword]


def refused(text, *fragments, source="p.weld", inputs=None):
    with pytest.raises(ProgramError) as caught:
        parse_program(text, source, inputs)
    message = str(caught.value)
    for fragment in fragments:
        assert fragment in message, message
    return caught.value


# ------------------------------------------------------------------ expressions and targets
def test_variables_expressions_and_named_targets_give_the_values_computed():
    program = parse_program("var h = 2 * (3 + 4) / 7 - -1\n"
                            "target P10 = [500, 0, h * 10, 180, 0, 0]\n"
                            "h = h + 0.5\n"
                            "speed 100 / h\n"
                            "movel p=P10 zone=h\n")
    assert values(program) == [(500.0, 0.0, 30.0, 180.0, 0.0, 0.0)]  # h = 3 when P10 is set
    assert values(program, "speed", "")[0] == pytest.approx(100 / 3.5)
    assert values(program, "movel", "zone") == [3.5]
    assert [i.line for i in program] == [4, 5]  # no loop: keyed by their lines
    assert program.structure is None


def test_offs_shifts_along_the_work_objects_axes_whatever_the_orientation():
    # offs adds to x, y, z of the pose as written (the work object's frame): the torch's
    # orientation (turned here) plays no part, the orientation is kept.
    program = parse_program("target P = [100, 200, 5, 180, 30, 45]\n"
                            "wobj table\n"
                            "movel p=offs(P, 1, -2, 10)\n")
    assert values(program) == [(101.0, 198.0, 15.0, 180.0, 30.0, 45.0)]
    move = resolve(program, "p.weld", _er50(), CELL).steps[0]
    # In the world: the table is at (1300, -300, 300) turned 30 deg about z.
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    expected = np.array([1300 + 101 * c - 198 * s, -300 + 101 * s + 198 * c, 315]) / 1000
    assert move.target[:3, 3] == pytest.approx(expected, abs=1e-12)


def test_reltool_moves_along_the_tool_and_turns_about_x_then_new_y_then_new_z():
    # P: torch down (roll 180): tool x = world x, tool y = -y, tool z = -z.
    # reltool(P, 0, 0, 10): 10 mm along tool z = 10 mm down -> z = 40.
    assert reltool((100, 0, 50, 180, 0, 0), 0, 0, 10) == pytest.approx(
        (100, 0, 40, 180, 0, 0), abs=1e-12)
    # From the identity orientation: rx = 90 about x, then ry = 90 about the new y (which
    # is the old z), then nothing: R = Rx(90) Ry(90); its columns (the new axes in the
    # old frame): x' = Rx(90) [0, 0, -1] = (0, 1, 0)... written out:
    # Rx(90) = [[1,0,0],[0,0,-1],[0,1,0]], Ry(90) = [[0,0,1],[0,1,0],[-1,0,0]],
    # R = [[0,0,1],[1,0,0],[0,1,0]]: x' = world y, y' = world z, z' = world x.
    p = reltool((0, 0, 0, 0, 0, 0), 0, 0, 0, 90, 90, 0)
    rotation = pose_from_operator(p[:3], p[3:])[:3, :3]
    assert rotation == pytest.approx(np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]]), abs=1e-12)
    # A translation after the turn is along the tool's axes before the turn (RAPID RelTool
    # offsets in the tool frame of P): dz = 5 from identity is world +z whatever follows.
    assert reltool((0, 0, 0, 0, 0, 0), 0, 0, 5, 90, 0, 0)[:3] == pytest.approx((0, 0, 5))


@pytest.mark.parametrize("pose, offset", [
    ((500, -20, 300, 180, 0, 180), (3, -4, 12, 10, 20, 30)),
    ((10, 20, 30, 15, -40, 70), (0, 7, -1, -90, 45, 180)),
    ((0, 0, 0, 0, 89, 0), (1, 2, 3, 5, 5, 5)),
])
def test_reltool_is_spatialmaths_pose_times_translation_times_rx_ry_rz(pose, offset):
    x, y, z, roll, pitch, yaw = pose
    dx, dy, dz, rx, ry, rz = offset
    expected = (SE3(x, y, z) * SE3.RPY([roll, pitch, yaw], unit="deg", order="zyx")
                * SE3(dx, dy, dz) * SE3.Rx(rx, "deg") * SE3.Ry(ry, "deg") * SE3.Rz(rz, "deg"))
    got = reltool(pose, *offset)
    transform = pose_from_operator(got[:3], got[3:])  # [m]
    transform[:3, 3] *= 1000.0
    assert transform == pytest.approx(expected.A, abs=1e-9)


# ------------------------------------------------------------------ loops, ifs, procedures
def test_a_for_loop_unrolls_with_its_counter_and_step():
    program = parse_program("target P = [100, 0, 5, 180, 0, 0]\n"
                            "for i from 0 to 10 step 2.5\n"
                            "  movel p=offs(P, 0, 0, i)\n"
                            "endfor\n"
                            "for k from 3 to 1 step -1\n"
                            "  wait k / 10\n"
                            "endfor\n")
    assert [p[2] for p in values(program)] == [5, 7.5, 10, 12.5, 15]
    assert values(program, "wait", "") == pytest.approx([0.3, 0.2, 0.1])
    assert [i.line for i in program] == list(range(1, 9))  # keyed by their place
    where = [program.structure.where(k) for k in range(1, 9)]
    assert where[:2] == ["3 (i=0)", "3 (i=2.5)"] and where[5] == "6 (k=3)"
    assert program.structure.listing_line(2) == 3


def test_while_and_if_on_counters_and_on_the_inputs_fixed_at_the_start():
    text = ("var n = 0\n"
            "while n < 3\n"
            "  n = n + 1\n"
            "  if n == 2 or not di(part)\n"
            "    set do=clamp value=1\n"
            "  else\n"
            "    set do=clamp value=0\n"
            "  endif\n"
            "endwhile\n")
    with_part = parse_program(text, "p.weld", {"part": 1})
    assert values(with_part, "set", "value") == [0, 1, 0]
    assert values(parse_program(text, "p.weld", {"part": 0}), "set", "value") == [1, 1, 1]
    assert with_part.inputs_read == {"part"}


def test_procedures_take_arguments_and_calls_name_their_stack():
    program = parse_program("target P = [100, 0, 5, 180, 0, 0]\n"
                            "proc layer(z, v)\n"
                            "  movel p=offs(P, 0, 0, z) speed=v\n"
                            "endproc\n"
                            "proc part(n)\n"
                            "  for i from 1 to n\n"
                            "    layer(i * 2, 10 * i)\n"
                            "  endfor\n"
                            "endproc\n"
                            "call part(2)\n"
                            "layer(0, 5)\n", "p.weld")
    assert [(p[2], v) for p, v in zip(values(program), values(program, "movel", "speed"))] == \
        [(7, 10), (9, 20), (5, 5)]
    assert program.structure.where(2) == (
        "3 (in proc layer(4, 20) called at p.weld:7, i=2, in proc part(2) called at "
        "p.weld:10)")
    assert program.structure.listing_line(2) == 3  # the listing highlights the running line


def test_inline_tool_and_work_object_define_frames_the_moves_use():
    program = parse_program("tool gun xyz=[0, 0, 300] rpy=[0, 15, 0]\n"
                            "wobj jig xyz=[1000, 200, 100] rpy=[0, 0, 90]\n"
                            "movel p=[10, 0, 0, 180, 0, 0]\n"
                            "tool torch\n"
                            "movel p=[10, 0, 0, 180, 0, 0]\n")
    model = _er50()
    first, second = resolve(program, "p.weld", model, CELL).steps
    assert first.tool == "gun" and first.wobj == "jig" and second.tool == "torch"
    # jig turned 90 deg about z: its x is the world's y.
    assert first.target[:3, 3] == pytest.approx([1.0, 0.21, 0.1], abs=1e-12)
    gun = pose_from_operator([0, 0, 300], [0, 15, 0])
    assert first.flange_from_tcp == pytest.approx(np.linalg.inv(gun) @ model.spec.tool)


@pytest.mark.parametrize("text, fragments", [
    ("tool torch xyz=[0, 0, 1]\n", ("p.weld:1:6:", "inline tool 'torch'", "cell")),
    ("wobj world xyz=[0, 0, 1]\n", ("p.weld:1:6:", "the world frame")),
])
def test_an_inline_frame_named_as_the_cells_is_an_error(text, fragments):
    with pytest.raises(ProgramError) as caught:
        resolve(parse_program(text, "p.weld"), "p.weld", _er50(), CELL)
    assert all(f in str(caught.value) for f in fragments), str(caught.value)


def test_a_cell_file_work_object_named_world_is_an_error():
    with pytest.raises(CellFileError, match="wobjs.world: the name world"):
        parse_cell({"wobjs": {"world": {"xyz_mm": [0, 0, 0]}}}, "c.yaml")


# ------------------------------------------------------------------ includes
def test_include_reads_a_file_relative_to_the_including_one(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "beads.weld").write_text(
        "include more.weld\nproc bead(z)\n  movel p=[100, 0, z, 180, 0, 0]\nendproc\n")
    (tmp_path / "lib" / "more.weld").write_text("target HOME = [0, 0, 500, 180, 0, 0]\n")
    main = tmp_path / "p.weld"
    main.write_text("include lib/beads.weld\nmovel p=HOME\nbead(7)\n")
    program = read_program(main)
    assert [p[2] for p in values(program)] == [500, 7]
    assert program.files == (tmp_path / "lib" / "beads.weld", tmp_path / "lib" / "more.weld")
    where = program.structure.where(2)
    assert where.startswith(f"{tmp_path / 'lib' / 'beads.weld'}:3 (in proc bead(7) called at ")
    assert program.structure.listing_line(2) == 3  # the call's line in the main file


def test_include_refuses_cycles_depth_9_fifos_and_missing_files(tmp_path):
    (tmp_path / "a.weld").write_text("include b.weld\n")
    (tmp_path / "b.weld").write_text("wait 1\ninclude a.weld\n")
    with pytest.raises(ProgramError, match=r"b\.weld:2:9: found include 'a.weld', a cycle"):
        read_program(tmp_path / "a.weld")
    for k in range(10):  # d0 includes d1 ... includes d9: 9 levels below the program
        (tmp_path / f"d{k}.weld").write_text(f"include d{k + 1}.weld\n" if k < 9 else "wait 1\n")
    assert len(read_program(tmp_path / "d1.weld")) == 1  # 8 levels
    with pytest.raises(ProgramError, match="d8.weld:1:9: found an include 9 levels deep; "
                       "allowed includes at most 8 levels deep"):
        read_program(tmp_path / "d0.weld")
    os.mkfifo(tmp_path / "fifo.weld")
    started = time.monotonic()
    for name, says in (("fifo.weld", "not a regular file"), ("none.weld", "")):
        (tmp_path / "m.weld").write_text(f"include {name}\n")
        with pytest.raises(ProgramError, match=rf"m\.weld:1:9: found include '{name}'"
                           rf".*{says}.*allowed a regular file"):
            read_program(tmp_path / "m.weld")
    assert time.monotonic() - started < 5  # the FIFO is never opened for reading


def test_run_refuses_an_output_over_an_included_file_and_an_unused_input(tmp_path, capsys):
    from cli_run import run_main

    (tmp_path / "lib.weld").write_text("wait 0.1\n")
    main = tmp_path / "p.weld"
    main.write_text("include lib.weld\nwaitdi di=part value=1 timeout=1\n")
    run = run_main("run", main, "--output", "none", "--export", tmp_path / "lib.weld",
                   "--input", "part=1")
    run.assert_refused("--export", "a file the program includes")
    assert (tmp_path / "lib.weld").read_text() == "wait 0.1\n"
    run_main("run", main, "--output", "none", "--input", "part=1", "--input",
             "bogus=1").assert_refused("--input bogus=1", "allowed the inputs it reads: part")


# ------------------------------------------------------------------ bounds
def test_a_loop_of_a_billion_is_refused_before_anything_is_unrolled():
    started = time.perf_counter()
    refused("for i from 1 to 1e9\n  wait 0\nendfor\n", "p.weld:1:1:",
            "a for of 1,000,000,000 iterations of 1 instructions each",
            "at most 100,000 instructions")
    refused("for i from 1 to 1000\n  for j from 1 to 1000\n    wait 0\n  endfor\nendfor\n",
            "p.weld:1:1:", "1,000 iterations of 1,001 instructions each")
    refused("for i from 1 to 1e308 step 1e-300\n  wait 0\nendfor\n", "p.weld:1:1:",
            "a for of about inf iterations")
    refused("for i from 1 to 2\n  for j from 0 to 1e300\n    wait 0\n  endfor\nendfor\n",
            "p.weld:1:1:", "a for of 2 iterations of 100,002 instructions each")
    assert time.perf_counter() - started < 1.0


def test_a_while_that_stays_true_is_refused_at_its_iteration_cap():
    refused("var n = 0\nwhile n >= 0\n  n = n + 1\nendwhile\n", "p.weld:2:1:",
            "a while still true after 10,000 iterations", "at most 10,000 iterations")


def test_an_unrolled_program_over_the_instruction_cap_is_refused():
    # each call's bound is not known before it runs: the count as it runs stops it
    refused("proc many(n)\n  for i from 1 to n\n    wait 0\n  endfor\nendproc\n"
            "for k from 1 to 3\n  many(40000)\nendfor\n", "p.weld:2:3:",
            "(in proc many(40000) called at p.weld:7, k=3)", "at most 100,000 instructions")


def test_the_program_duration_is_bounded_before_planning(er50):
    from motion.trajectory import TrajectoryTooLongError

    program = resolve(parse_program("speed 1\nfor i from 1 to 4\n"
                                    "  movel p=[1000, -1000, 500, 180, 0, 0]\n"
                                    "  movel p=[1000, 1000, 500, 180, 0, 0]\nendfor\n"),
                      "p.weld", er50, CELL)
    started = time.perf_counter()
    with pytest.raises(TrajectoryTooLongError, match=r"line 3 \(i=2\)"):
        plan_program(er50, program, er50.home)  # 2 m at 1 mm/s: 2000 s a move
    assert time.perf_counter() - started < 1.0  # nothing was planned


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize("text, fragments", [
    ("for i from 1 to 3\n  wait 1\n", ("p.weld:1:1: found the for loop that no endfor closes",)),
    ("endif\n", ("p.weld:1:1: found endif with nothing open",)),
    ("var x = 1\nvar x = 2\n", ("p.weld:2:5: found var 'x', already the name of a var at "
                                "p.weld:1",)),
    ("target P = [0,0,0,0,0,0]\nproc P()\nendproc\n", ("p.weld:2:6:", "already the name",)),
    ("tool a xyz=[0,0,1]\ntool a xyz=[0,0,2]\n", ("p.weld:2:6: found tool 'a' defined again",)),
    ("wait 1 / (2 - 2)\n", ("p.weld:1:8: found a division by zero",)),
    ("movel p=offs(Q, 0, 0, 1)\n", ("p.weld:1:14: found the name 'Q', which nothing defines",
                                    "[x, y, z, roll, pitch, yaw]")),
    ("var x = 1\nmovel p=offs(x, 0, 0, 1)\n", ("p.weld:2:14: found the number 1",
                                               "a pose")),
    ("proc a(z)\n  wait z\nendproc\nfor i from 1 to 2\n  a(i - 2)\nendfor\n",
     ("p.weld:2:8: found 'z = -1'", "a time 0 <= t",
      "(in proc a(-1) called at p.weld:5, i=1)")),
    ("proc a()\n  b()\nendproc\nproc b()\n  a()\nendproc\na()\n",
     ("p.weld:5:3: found a recursive call (a -> b -> a)",)),
    ("nothing(1)\n", ("p.weld:1:1: found a call of 'nothing', which no proc defines",)),
    ("proc a(x)\nendproc\na(1, 2)\n", ("p.weld:3:1: found a with 2 arguments", "a(x)")),
    ("x = 3\n", ("p.weld:1:1: found an assignment to 'x' (nothing defined)",)),
    ("if di(part)\nendif\n", ("p.weld:1:4: found di(part) with no --input part",)),
    ("wait 1 < 2\n", ("p.weld:1:8: found a condition (true)", "a number")),
    ("if 1 + 2\nendif\n", ("p.weld:1:6: found the number 3", "a condition")),
    ("wait 1 +\n", ("p.weld:1:9: found the end of the expression",)),
    ("speed 10 $\n", ("p.weld:1:10: found '$'",)),
    ("for i from 1 to 2\n  for i from 1 to 2\n  endfor\nendfor\n",
     ("p.weld:2:7: found counter 'i' inside the loop of line 1",)),
])
def test_every_bad_input_is_one_error_with_its_line_and_stack(text, fragments):
    refused(text, *fragments)


def test_resolve_errors_inside_loops_name_the_source_line_and_the_stack(er50):
    instructions = parse_program("for i from 1 to 2\n  wait 0\n  tool nothing\nendfor\n",
                                 "p.weld")
    with pytest.raises(ProgramError) as caught:
        resolve(instructions, "p.weld", er50, CELL)
    assert str(caught.value).startswith("p.weld:3:8: found tool 'nothing'")
    assert str(caught.value).endswith("(i=1)")


def test_from_line_means_a_top_level_line_and_refuses_one_inside_a_block():
    program = parse_program("wait 1\nfor i from 1 to 2\n  wait 2\nendfor\nwait 3\n")
    structure = program.structure
    assert structure.key_for_line(2) == 2 and structure.key_for_line(5) == 4
    assert structure.key_for_line(6) is None
    with pytest.raises(InputError, match="inside the for loop of lines 2-4"):
        structure.key_for_line(3)


def test_the_pre_checks_refusal_names_the_line_and_the_stack(er50):
    text = ("proc reach(x)\n  movel p=[x, 0, 500, 180, 0, 0]\nendproc\n"
            "for i from 1 to 2\n  reach(1000 + i * 3000)\nendfor\n")
    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, parse_cell({}, "c"))
    plan = plan_program(er50, program, er50.home)
    assert not plan.ok
    assert plan.message.startswith("Line 2 (in proc reach(4000) called at p.weld:5, i=1): ")
    assert program.structure.listing_line(plan.line) == 2


# ------------------------------------------------------------------ loops plan what is written
LAYERS = """\
tool torch
wobj table
speed 200
zone 5
movej p=[100, 100, 100, 180, 0, 180]
target START = [100, 100, 5, 180, 0, 180]
for layer from 0 to 2
  movel p=offs(START, 0, 0, layer * 3) speed=50
  arc on
  movel p=offs(START, 0, 80, layer * 3) speed=10
  arc off
  movel p=offs(START, 0, 80, 40) speed=100 zone=fine
endfor
"""


def test_a_three_layer_fillet_by_offs_in_a_for_plans_as_written_out_by_hand(er50):
    by_hand = "tool torch\nwobj table\nspeed 200\nzone 5\nmovej p=[100, 100, 100, 180, 0, 180]\n"
    for z in (5, 8, 11):
        by_hand += (f"movel p=[100, 100, {z}, 180, 0, 180] speed=50\narc on\n"
                    f"movel p=[100, 180, {z}, 180, 0, 180] speed=10\narc off\n"
                    "movel p=[100, 180, 45, 180, 0, 180] speed=100 zone=fine\n")
    cell = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}},
                       "wobjs": {"table": {"xyz_mm": [1300, -300, 300]}}}, "c")
    plans = [plan_program(er50, resolve(parse_program(text, "p.weld"), "p.weld", er50, cell),
                          er50.home) for text in (LAYERS, by_hand)]
    assert all(p.ok for p in plans), [p.message for p in plans]
    looped, written = (p.timeline(er50)[0] for p in plans)
    assert looped.q.shape == written.q.shape
    assert np.array_equal(looped.q, written.q) and np.array_equal(looped.times, written.times)
    assert plans[0].cycle_time_s == plans[1].cycle_time_s
    assert [e.event.value for e in plans[0].events] == [e.event.value for e in plans[1].events]


# ------------------------------------------------------------------ expressions: a property
_ATOMS = st.sampled_from(["1", "2", "3.5", "0.25", "10", "7", "0", "1e3", "2.5e-2"])
_PIECES = st.sampled_from(["+", "-", "*", "/", "(", ")", " "])


@st.composite
def _expressions(draw):
    """Well-formed arithmetic most of the time, token soup otherwise."""
    if draw(st.booleans()):
        return "".join(draw(st.lists(st.one_of(_ATOMS, _PIECES), min_size=1, max_size=12)))

    def grow(depth):
        if depth == 0 or draw(st.integers(0, 3)) == 0:
            return draw(_ATOMS)
        kind = draw(st.integers(0, 2))
        if kind == 0:
            return f"-{grow(depth - 1)}"
        if kind == 1:
            return f"({grow(depth - 1)})"
        return f"{grow(depth - 1)} {draw(st.sampled_from('+-*/'))} {grow(depth - 1)}"
    return grow(4)


def _python(text):
    """Python's float evaluation of the same text (its numbers as floats), or None."""
    floats = re.sub(r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?",
                    lambda m: repr(float(m.group(0))), text)
    try:
        value = eval(floats, {"__builtins__": {}})  # noqa: S307 - digits and operators only
    except (SyntaxError, ZeroDivisionError, TypeError):
        return None
    return value if isinstance(value, float) and math.isfinite(value) else None


@seed(22)
@settings(max_examples=300, deadline=None, database=None)
@given(_expressions())
def test_random_expressions_equal_pythons_arithmetic_or_are_one_program_error(text):
    expected = _python(text)
    try:
        got = parse_program(f"var x = {text}\nwait 0 * x\n")
    except ProgramError:
        assert expected is None, (text, expected)
        return
    assert expected is not None, text
    program = parse_program(f"var x = {text}\ntarget P = [x, 0, 0, 0, 0, 0]\nmovel p=P\n") \
        if abs(expected) <= 100_000 else None
    assert got[0].keyword == "wait"
    if program is not None:
        assert values(program)[0][0] == expected  # the same float, bit for bit


_MODEL = []


def _er50():
    if not _MODEL:
        from robot_model import load_robot

        _MODEL.append(load_robot("er50"))
    return _MODEL[0]


def test_run_json_names_source_lines_and_from_line_starts_at_a_top_level_line(tmp_path, capsys):
    import json

    from main import main

    program = tmp_path / "p.weld"
    program.write_text("set do=a value=1\nfor i from 1 to 2\n  set do=b value=1\n"
                       "  wait 0.1\nendfor\nset do=c value=1\n")

    def run(*argv):
        code = main(["run", str(program), "--output", "none", *argv, "--json"])
        out, err = capsys.readouterr()
        return code, (json.loads(out) if out else None), err

    code, summary, _ = run()
    assert code == 0 and summary["status"] == "completed"
    assert [(e["line"], e["name"]) for e in summary["events"]] == [
        (1, "a"), (3, "b"), (4, "wait"), (3, "b"), (4, "wait"), (6, "c")]
    code, summary, _ = run("--from-line", "2")
    assert [e["name"] for e in summary["events"]] == ["b", "wait", "b", "wait", "c"]
    code, _, err = run("--from-line", "3")
    assert code == 2 and "inside the for loop of lines 2-5" in err


def test_a_line_run_in_every_pass_of_a_blended_loop_is_keyed_apart(er50):
    from programs.resume import move_at, paused_in_motion, rest_of_program

    text = ("tool torch\nwobj table\nspeed 100\nzone 5\nmovel p=[100, 0, 100, 180, 0, 180]\n"
            "for i from 1 to 3\n  movel p=offs([100, 0, 100, 180, 0, 180], 0, i * 20, 0)\n"
            "endfor\nmovel p=[100, 60, 150, 180, 0, 180] zone=fine\n")
    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, CELL)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    chain = plan.motions[-1]  # the MoveLs blend into one motion, line 7 three times in it
    keys = list(dict.fromkeys(chain.lines.tolist()))
    assert [program.structure.where(k) for k in keys[1:4]] == ["7 (i=1)", "7 (i=2)", "7 (i=3)"]
    # Paused in the second pass: the rest is planned from that pass, not from the first.
    second = keys[2]
    k = int(np.flatnonzero(chain.lines == second)[len(np.flatnonzero(chain.lines == second)) // 2])
    point = paused_in_motion(er50, program, chain, k, chain.trajectory.q[k])
    assert point.line == second
    assert move_at(program, second).target[:3, 3] == pytest.approx(
        CELL.wobjs["table"][:3, :3] @ np.array([0.1, 0.04, 0.1]) + CELL.wobjs["table"][:3, 3])
    rest = plan_program(er50, rest_of_program(program, point), chain.trajectory.q[k],
                        from_line=point.line)
    assert rest.ok and sum(len(set(m.lines.tolist())) for m in rest.motions) == 3  # i=2, 3, end


def test_a_computed_movej_speed_is_a_joint_share_or_a_tcp_speed_as_written_out(er50):
    """main's MoveJ speed=MM_S (a TCP speed bound) beside speed=PCT%, computed as written."""
    text = ("var v = 50\n"
            "movej p=[1000, 0, 1200, 180, 0, 0] speed=v%\n"
            "movej p=[1100, 0, 1200, 180, 0, 0] speed=v*4\n"
            "movej p=[1000, 0, 1200, 180, 0, 0] speed=2*100\n")
    first, second, third = resolve(parse_program(text, "p.weld"), "p.weld", er50, CELL).steps
    assert (first.joint_share, first.tcp_speed_m_s) == (0.5, None)
    assert (second.joint_share, third.joint_share) == (1.0, 1.0)
    assert second.tcp_speed_m_s == pytest.approx(0.2) and third.tcp_speed_m_s == \
        pytest.approx(0.2)
    refused("var v = 50\nmovej p=[1000, 0, 1200, 180, 0, 0] speed=v*3%\n", "p.weld:2:",
            "0 < v <= 100 %")
