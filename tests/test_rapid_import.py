"""The RAPID importer per construct (issue 22 item 5): lexer, parser, interpreter, emitter.

Hand-derived values for Offs and RelTool; RAPID's documented speeddata and zonedata
values; every refusal one error naming the RAPID line; warnings once per line however
often a loop runs it. The motion (every robtarget where RAPID puts it, through the
toolbox's fkine) is in ``test_rapid_import_motion.py``.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from cli_run import ROOT
from hypothesis import given, seed, settings
from hypothesis import strategies as st

from programs.rapid.emit import emit, emit_flat, emit_inline
from programs.rapid.errors import RapidError
from programs.rapid.interpret import EventStep, MoveStep, run_module
from programs.rapid.lexer import Kind, tokens
from programs.rapid.parser import MAX_DEPTH, MAX_RECORD, MAX_STATEMENTS, parse_module
from programs.syntax import parse_program

ROOT_MODULES = ROOT / "tests" / "rapid_modules"
P0 = "[[0,0,0],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]]"
TOOL = "PERS tooldata tG:=[TRUE,[[0,0,200],[1,0,0,0]],[1,[0,0,1],[1,0,0,0],0,0,0]];"
WELD = ("PERS seamdata sm:=[0.5,0.5];\nPERS welddata wd:=[3,12,[0],[0]];\n"
        "PERS weavedata wv:=[1,0,4,3,0,0,0,0,0,0,0,0,0,0,0];")


def module(body: str, data: str = "", procs: str = "") -> str:
    return (f"MODULE T\n{TOOL}\nCONST robtarget p0:={P0};\n{data}\n"
            f"PROC main()\n{body}\nENDPROC\n{procs}\nENDMODULE\n")


def run(body: str, data: str = "", procs: str = ""):
    text = module(body, data, procs)
    return run_module(parse_module(text, "t.mod"), "t.mod")


def moves(result) -> list[MoveStep]:
    return [s for s in result.steps if isinstance(s, MoveStep)]


def refused(body: str, data: str = "", procs: str = "") -> RapidError:
    with pytest.raises(RapidError) as caught:
        run(body, data, procs)
    message = str(caught.value)
    assert "\n" not in message and message.startswith("t.mod:")
    return caught.value


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


# -- lexer
def test_tokens_follow_rapids_lexical_rules():
    toks = tokens('MoVeL p1,v100\\V:=2.5E+2, z10 ; ! a comment, ignored\n'
                  'TPWrite "say ""hi"" \\\\";\n', "t.mod")
    texts = [t.text for t in toks if t.kind is not Kind.END]
    assert texts[:11] == ["MoVeL", "p1", ",", "v100", "\\", "V", ":=", "2.5E+2", ",", "z10", ";"]
    assert toks[7].value == 250.0
    string = next(t for t in toks if t.kind is Kind.STRING)
    assert string.value == 'say "hi" \\' and string.line == 2
    assert all(t.text != "!" for t in toks)


def test_a_stray_character_and_a_placeholder_are_errors_at_their_line_and_column():
    with pytest.raises(RapidError, match=r"t\.mod:2:11: found the character '@'"):
        tokens("MODULE T\n    MoveL @p1, v10;", "t.mod")
    with pytest.raises(RapidError, match=r"t\.mod:3:11: found '<'; allowed a value"):
        parse_module("MODULE T\nPROC main()\n    MoveL <EXP>, v10;\nENDPROC\nENDMODULE",
                     "t.mod")


def test_an_old_controllers_header_is_passed_over_and_lines_still_count():
    toks = tokens("%%%\n  VERSION:1\n%%%\nMODULE T\nENDMODULE\n", "t.mod")
    assert toks[0].text == "MODULE" and toks[0].line == 4


# -- parser
def test_statements_run_across_lines_until_their_semicolon_and_keywords_ignore_case():
    result = run("moveL Offs(p0,\n   1, 2,\n   3), v100,\n fine, tG;")
    assert moves(result)[0].target[:3, 3].tolist() == [1.0, 2.0, 3.0]


def test_optional_arguments_with_or_without_a_comma():
    result = run("MoveL \\Conc, p0, v100\\V:=250, z10\\Z:=4, tG\\WObj:=wobj0;")
    move = moves(result)[0]
    assert move.speed_mm_s == 250.0 and move.zone.pzone_tcp == 4.0 and move.wobj == "wobj0"
    assert any("\\Conc" in w for w in result.warnings)


@pytest.mark.parametrize("statement, found", [
    ("IF TRUE THEN\nENDIF", "IF"), ("WHILE TRUE DO\nENDWHILE", "WHILE"),
    ("GOTO lbl;", "GOTO"), ("MoveL p0.trans, v10, fine, tG;", "'.'"),
])
def test_constructs_the_importer_does_not_run_are_one_error_naming_their_line(statement, found):
    error = refused("WaitTime 1;\n" + statement)
    assert error.line == line_of(module("WaitTime 1;\n" + statement), statement.split("\n")[0])
    assert found in str(error)


def test_nesting_is_bounded():
    deep = "[" * (MAX_DEPTH + 1) + "1" + "]" * (MAX_DEPTH + 1)
    error = refused("WaitTime 1;", data=f"CONST num n:={deep};")
    assert f"at most {MAX_DEPTH}" in str(error)


def test_statements_and_records_are_counted_as_they_are_read():
    many = "WaitTime 0;\n" * (MAX_STATEMENTS + 5)
    error = refused(many)
    assert f"at most {MAX_STATEMENTS}" in str(error)
    error = refused("WaitTime 1;", data="CONST num n:=[" + "1," * MAX_RECORD + "1];")
    assert f"at most {MAX_RECORD} values" in str(error)


def test_func_and_trap_routines_are_skipped_with_a_warning():
    result = run("WaitTime 1;", procs="FUNC num Twice(num x)\n RETURN 2*x;\nENDFUNC")
    assert any("FUNC Twice not converted" in w for w in result.warnings)


# -- data
@pytest.mark.parametrize("name, v_tcp", [("v5", 5), ("v80", 80), ("v1000", 1000),
                                         ("v7000", 7000)])
def test_predefined_speeds_are_rapids(name, v_tcp):
    move = moves(run(f"MoveL p0, {name}, fine, tG;"))[0]
    assert move.speed_mm_s == v_tcp and move.ori_deg_s == 500


@pytest.mark.parametrize("name, tcp, ori_mm, ori_deg", [
    ("z0", 0.3, 0.3, 0.03), ("z1", 1, 1, 0.1), ("z5", 5, 8, 0.8), ("z10", 10, 15, 1.5),
    ("z15", 15, 23, 2.3), ("z20", 20, 30, 3), ("z30", 30, 45, 4.5), ("z40", 40, 60, 6),
    ("z50", 50, 75, 7.5), ("z60", 60, 90, 9), ("z80", 80, 120, 12), ("z100", 100, 150, 15),
    ("z150", 150, 225, 23), ("z200", 200, 300, 30)])
def test_predefined_zones_are_rapids(name, tcp, ori_mm, ori_deg):
    zone = moves(run(f"MoveL p0, v100, {name}, tG;"))[0].zone
    assert not zone.fine
    assert (zone.pzone_tcp, zone.pzone_ori, zone.zone_ori) == pytest.approx((tcp, ori_mm,
                                                                              ori_deg))


def test_user_speed_and_zone_data():
    move = moves(run("MoveL p0, vS, zU, tG;", data="CONST speeddata vS:=[33,40,200,15];\n"
                                                "CONST zonedata zU:=[FALSE,7,9,9,1,9,1];"))[0]
    assert (move.speed_mm_s, move.ori_deg_s, move.zone.pzone_tcp) == (33, 40, 7)


def test_a_quaternion_becomes_the_rotation_rpy_reads_back():
    # [q1..q4] = [w, x, y, z] = 90 deg about z: x -> y
    data = "CONST robtarget pz:=[[0,0,0],[0.7071067811865476,0,0,0.7071067811865476]," \
           "[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];"
    frame = moves(run("MoveL pz, v10, fine, tG;", data))[0].target
    assert np.allclose(frame[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_a_quaternion_rapid_would_refuse_is_refused():
    error = refused("MoveL pq, v10, fine, tG;", data="CONST robtarget pq:=[[0,0,0],"
                    "[1,0,0,0.1],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];")
    assert "normalized" in str(error)


# -- Offs and RelTool, hand-derived
ROT_Z90 = "[[100,0,0],[0.7071067811865476,0,0,0.7071067811865476],[0,0,0,0]," \
          "[9E9,9E9,9E9,9E9,9E9,9E9]]"


def test_offs_shifts_in_the_object_frame_whatever_the_targets_orientation():
    target = moves(run(f"MoveL Offs({ROT_Z90}, 1, 2, 3), v10, fine, tG;"))[0].target
    assert target[:3, 3].tolist() == pytest.approx([101, 2, 3], abs=1e-12)


def test_reltool_translates_in_the_tool_frame():
    # the tool's x is the object's y under the 90 deg turn about z
    target = moves(run(f"MoveL RelTool({ROT_Z90}, 10, 0, 0), v10, fine, tG;"))[0].target
    assert target[:3, 3].tolist() == pytest.approx([100, 10, 0], abs=1e-12)


def test_reltool_turns_about_x_then_the_new_y_then_the_new_z():
    # Rx(90) then about the new z by 90: x' = y = (0, 0, 1), y' = -x = (-1, 0, 0),
    # z' = (0, -1, 0) (the z after Rx(90), unchanged by the turn about itself)
    target = moves(run("MoveL RelTool(p0, 0, 0, 0\\Rx:=90\\Rz:=90), v10, fine, tG;"))[0].target
    assert np.allclose(target[:3, :3], [[0, -1, 0], [0, 0, -1], [1, 0, 0]], atol=1e-15)
    # and about y alone by 90: z -> x
    target = moves(run("MoveL RelTool(p0, 0, 0, 0\\Ry:=90), v10, fine, tG;"))[0].target
    assert np.allclose(target[:3, 2], [1, 0, 0], atol=1e-15)


# -- procedures and loops
def test_for_loops_unroll_with_step_and_rapids_default_direction():
    body = ("FOR i FROM 1 TO 7 STEP 3 DO\n MoveL Offs(p0, i, 0, 0), v10, fine, tG;\nENDFOR\n"
            "FOR k FROM 3 TO 1 DO\n MoveL Offs(p0, 0, k, 0), v10, fine, tG;\nENDFOR")
    xs = [m.target[0, 3] for m in moves(run(body))[:3]]
    ys = [m.target[1, 3] for m in moves(run(body))[3:]]
    assert xs == [1, 4, 7] and ys == [3, 2, 1]


def test_procedures_take_their_arguments_and_locals():
    procs = ("PROC Layer(robtarget p, num dz)\n VAR robtarget q;\n q := Offs(p, 0, 0, dz);\n"
             " MoveL q, v10, fine, tG;\nENDPROC")
    result = run("Layer p0, 5;\nLayer Offs(p0, 1, 0, 0), 2 * 3;", procs=procs)
    assert [m.target[:3, 3].tolist() for m in moves(result)] == [[0, 0, 5], [1, 0, 6]]


def test_a_warning_is_said_once_per_line_however_often_a_loop_runs_it():
    result = run("FOR i FROM 1 TO 50 DO\n TPWrite \"x\";\nENDFOR")
    assert sum("TPWrite" in w for w in result.warnings) == 1


@pytest.mark.parametrize("body, procs, fragment", [
    ("FOR i FROM 1 TO 1E9 DO\n WaitTime 0;\nENDFOR", "", "a FOR of 1000000000 turns"),
    ("Again;", "PROC Again()\n Again;\nENDPROC", "nested calls"),
    ("Shape 1;", "PROC Shape()\n WaitTime 1;\nENDPROC", "1 arguments"),
    ("Stop;", "", "the instruction Stop"),
])
def test_bounds_and_unknown_calls_are_one_error(body, procs, fragment):
    assert fragment in str(refused(body, procs=procs))


# -- tools, work objects and welds
@pytest.mark.parametrize("data, fragment", [
    ("PERS tooldata tS:=[FALSE,[[0,0,200],[1,0,0,0]],[1,[0,0,1],[1,0,0,0],0,0,0]];",
     "stationary tool"),
    ("PERS wobjdata wM:=[FALSE,FALSE,\"STN1\",[[0,0,0],[1,0,0,0]],[[0,0,0],[1,0,0,0]]];",
     "mechanical unit"),
])
def test_frames_the_importer_cannot_hold_still_are_refused(data, fragment):
    body = "MoveL p0, v10, fine, tS;" if "tS" in data else "MoveL p0, v10, fine, tG\\WObj:=wM;"
    assert fragment in str(refused(body, data))


def test_a_work_object_is_uframe_times_oframe():
    data = ("PERS wobjdata wJ:=[FALSE,TRUE,\"\",[[100,0,0],[0.7071067811865476,0,0,"
            "0.7071067811865476]],[[10,0,0],[1,0,0,0]]];")
    result = run("MoveL p0, v10, fine, tG\\WObj:=wJ;", data)
    frame = result.wobjs["wJ"].frame
    assert frame[:3, 3].tolist() == pytest.approx([100, 10, 0], abs=1e-12)  # oframe in uframe


def test_a_seam_becomes_moves_arc_and_weave_at_the_weld_speed():
    body = ("ArcLStart p0, v100, sm, wd, fine, tG;\n"
            "ArcL Offs(p0,0,40,0), v100, sm, wd\\Weave:=wv, z1, tG;\n"
            "ArcLEnd Offs(p0,0,80,0), v100, sm, wd, fine, tG;")
    result = run(body, WELD)
    kinds = [s.kind for s in result.steps]
    assert kinds == ["movel", "arc_on", "movel", "movel", "arc_off"]
    approach, weld, end = moves(result)
    assert approach.speed_mm_s == 100 and weld.speed_mm_s == 12 and end.speed_mm_s == 12
    assert weld.weave.length_mm == 4 and weld.weave.width_mm == 3 and end.weave is None
    assert result.steps[1].value == 3  # weld_sched
    text = emit(result, "t.mod", "t.mod", "er50", "t.cell.yaml").text
    assert "weave shape=zigzag width=3 length=4  #" in text  # a 4 mm pitch at any override
    parse_program(text)


@pytest.mark.parametrize("weave, written", [
    # [shape, type, length, width, height, dwell_left, dwell_center, dwell_right, dir, tilt,
    #  ori, bias, ...]: each field as the language's weave by length names it
    ("[1,0,5,6,0,0.5,0.25,1,0,0,0,0,0,0,0]",
     "weave shape=zigzag width=6 length=5 dwell_left=0.5 dwell_centre=0.25 dwell_right=1"),
    ("[3,0,4,3,0,0,0,0,0,0,0,0,0,0,0]", "weave shape=triangle width=3 length=4"),
    ("[1,0,4,3,0,0,0,0,10,-15,0,1.25,0,0,0]",
     "weave shape=zigzag width=3 length=4 angle=10 tilt=-15 bias=1.25"),
])
def test_weavedata_becomes_a_weave_by_length_field_by_field(weave, written):
    body = ("ArcLStart p0, v100, sm, wd, fine, tG;\n"
            "ArcLEnd Offs(p0,0,40,0), v100, sm, wd\\Weave:=wX, fine, tG;")
    result = run(body, WELD + f"\nPERS weavedata wX:={weave};")
    text = emit(result, "t.mod", "t.mod", "er50", "t.cell.yaml").text
    assert f"{written}  # RAPID line" in text
    weave_line = next(i for i in parse_program(text) if i.keyword == "weave")
    assert weave_line.args["length"].value == float(weave.strip("[]").split(",")[2])


@pytest.mark.parametrize("weave, fragment", [
    ("[2,0,4,3,0,0,0,0,0,0,0,0,0,0,0]", "weave_shape 2"),
    ("[1,0,4,3,2,0,0,0,0,0,0,0,0,0,0]", "weave_height 2"),
    ("[1,0,4,3,0,0,0,0,0,0,5,0,0,0,0]", "weave_ori 5"),
    ("[1,1,4,3,0,0,0,0,0,0,0,0,0,0,0]", "weave_type 1"),
])
def test_weaves_the_language_cannot_make_are_refused(weave, fragment):
    body = ("ArcLStart p0, v100, sm, wd, fine, tG;\n"
            "ArcLEnd Offs(p0,0,40,0), v100, sm, wd\\Weave:=wX, fine, tG;")
    error = refused(body, WELD + f"\nPERS weavedata wX:={weave};")
    assert fragment in str(error)


@pytest.mark.parametrize("body, fragment", [
    ("ArcL p0, v100, sm, wd, fine, tG;", "without a seam started"),
    ("ArcLStart p0, v100, sm, wd, fine, tG;\nMoveL p0, v10, fine, tG;", "while welding"),
    ("ArcLStart p0, v100, sm, wd, fine, tG;", "no ArcLEnd"),
])
def test_a_seam_out_of_order_is_refused(body, fragment):
    assert fragment in str(refused(body, WELD))


def test_io_and_waits():
    result = run("SetDO doGas, high;\nWaitDI diOk, 1\\MaxTime:=2.5;\nWaitTime 0.4;\n"
                 "SetDO doGas, 0;\nSet doWire;\nReset doWire;")
    events = [(e.kind, e.name, e.value, e.timeout_s) for e in result.steps
              if isinstance(e, EventStep)]
    assert events == [("set", "doGas", 1, None), ("waitdi", "diOk", 1, 2.5),
                      ("wait", "", 0.4, None), ("set", "doGas", 0, None),
                      ("set", "doWire", 1, None), ("set", "doWire", 0, None)]


def test_moveabsj_and_movec_and_external_axes():
    data = "CONST jointtarget jH:=[[0,-60,170,0,60,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n" \
           "CONST robtarget pE:=[[0,0,0],[1,0,0,0],[0,0,0,0],[120,9E9,9E9,9E9,9E9,9E9]];"
    result = run("MoveAbsJ jH, v100, fine, tool0;\n"
                 "MoveC Offs(p0,10,10,0), Offs(p0,20,0,0), v50, z5, tG;\n"
                 "MoveL pE, v10, fine, tG;", data)
    absj, arc, _ = moves(result)
    assert absj.joints_deg == (0, -60, 170, 0, 60, 0) and absj.tool == "tool0"
    assert arc.via[:3, 3].tolist() == [10, 10, 0] and arc.target[:3, 3].tolist() == [20, 0, 0]
    assert any("external axes [120]" in w for w in result.warnings)


def test_the_emitted_text_parses_and_names_each_rapid_line():
    text = module("MoveJ p0, v1000, z50, tG;\nMoveL Offs(p0, 0, 0, 1.5e1), v6000, fine, tG;")
    result = run_module(parse_module(text, "t.mod"), "t.mod")
    emitted = emit(result, "t.mod", "t.mod", "er50", "t.cell.yaml")
    program = parse_program(emitted.text)
    movel = next(i for i in program if i.keyword == "movel")
    assert movel.args["p"].value[:3] == (0, 0, 15)
    assert movel.args["speed"].value == 5000  # the language's highest, said
    assert emitted.lines[movel.line] == line_of(text, "MoveL")
    movej = next(i for i in program if i.keyword == "movej")  # v1000: its TCP speed bound
    assert movej.args["speed"].value == 1000 and not movej.args["speed"].text.endswith("%")
    assert any("6000 mm/s written as 5000" in w for w in emitted.warnings)
    assert "tool tG xyz=[0, 0, 200] rpy=[0, 0, 0]" in emitted.text and emitted.cell is None
    flat = emit_flat(result, "t.mod", "t.mod", "er50", "t.cell.yaml")
    assert math.isclose(flat.cell["tools"]["tG"]["xyz_mm"][2], 200)
    assert "tool tG  #" in flat.text


def test_the_inline_form_defines_each_frame_once_with_the_cells_numbers():
    data = ("PERS wobjdata wJ:=[FALSE,TRUE,\"\",[[100,0,0],[0.7071067811865476,0,0,"
            "0.7071067811865476]],[[10,0,0],[1,0,0,0]]];")
    result = run("MoveL p0, v10, fine, tG\\WObj:=wJ;\nMoveL p0, v10, fine, tool0;\n"
                 "MoveL p0, v10, fine, tG\\WObj:=wJ;", data)
    flat = emit_flat(result, "t.mod", "t.mod", "er50", "t.cell.yaml")
    inline = emit_inline(result, "t.mod", "t.mod", "er50", "t.cell.yaml")
    assert inline.cell is None
    lines = [line.split("#")[0].strip() for line in inline.text.splitlines()]
    frames = [line for line in lines if line.startswith(("tool ", "wobj "))]
    assert [f.split(" xyz=")[0] for f in frames] == ["tool tG", "wobj wJ", "tool tool0",
                                                      "wobj world", "tool tG", "wobj wJ"]
    numbers = [[float(v) for v in re.findall(r"-?[0-9.]+", f.split(" ", 2)[2])]
               for f in frames if "xyz=" in f]
    assert numbers == [pytest.approx(n, abs=1e-12) for n in (
        [0, 0, 200, 0, 0, 0], [100, 10, 0, 0, 0, 90], [0, 0, 0, 0, 0, 0])]
    assert flat.cell["wobjs"]["wJ"]["xyz_mm"] == pytest.approx([100, 10, 0], abs=1e-12)
    assert "target p0 = [0, 0, 0, 0, 0, 0]" in lines
    assert [line for line in lines if line.startswith("movel")] == [
        "movel p=p0 speed=10 zone=fine"] * 3


def test_named_targets_offs_and_reltool_read_back_as_the_numbers_they_stand_for():
    # the inline form names the module's robtargets; the language computes offs and
    # reltool from them: the same poses as the flat form's numbers
    text = module("MoveL Offs(pR, 1, -2, 30), v10, fine, tG;\n"
                  "MoveL RelTool(pR, 5, 0, -40\\Rx:=10\\Rz:=-20), v10, z5, tG;\n"
                  "MoveC Offs(pR, 10, 10, 0), pR, v10, fine, tG;",
                  "CONST robtarget pR:=[[40,60,10],[0,0.707106781,0.707106781,0],[0,0,0,1],"
                  "[9E9,9E9,9E9,9E9,9E9,9E9]];")
    result = run_module(parse_module(text, "t.mod"), "t.mod")
    inline = emit_inline(result, "t.mod", "t.mod", "er50", "t.cell.yaml")
    assert "movel p=offs(pR, 1, -2, 30) " in inline.text
    assert "movel p=reltool(pR, 5, 0, -40, 10, 0, -20) " in inline.text
    assert "movec via=offs(pR, 10, 10, 0) to=pR " in inline.text
    flat = emit_flat(result, "t.mod", "t.mod", "er50", "t.cell.yaml")
    for key in ("p", "via", "to"):
        named = [i.args[key].value for i in parse_program(inline.text) if key in i.args]
        numbers = [i.args[key].value for i in parse_program(flat.text) if key in i.args]
        assert len(named) == len(numbers) > 0
        for a, b in zip(named, numbers, strict=True):
            assert a == pytest.approx(b, abs=1e-9)


def test_a_frame_changed_under_its_name_is_refused():
    procs = ("PROC Other()\n PERS tooldata tG:=[TRUE,[[0,0,100],[1,0,0,0]],"
             "[1,[0,0,1],[1,0,0,0],0,0,0]];\n MoveL p0, v10, fine, tG;\nENDPROC")
    error = refused("MoveL p0, v10, fine, tG;\nOther;", procs=procs)
    assert "another frame" in str(error)


# -- units and robustness
@settings(max_examples=200, deadline=None, database=None)
@seed(22)
@given(st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1))
def test_quaternion_to_matrix_is_spatialmaths(q):
    from spatialmath import UnitQuaternion

    from units import quaternion_to_matrix

    unit = np.array(q) / np.linalg.norm(q)
    assert np.allclose(quaternion_to_matrix(unit), UnitQuaternion(unit).R, atol=1e-14)


MODULE_TEXT = (ROOT_MODULES / "corner_box.mod").read_text()


@settings(max_examples=150, deadline=None, database=None)
@seed(5)
@given(st.integers(0, len(MODULE_TEXT)), st.integers(0, 40),
       st.text(alphabet="[]();,:=\\\"!%<>{}.+-*/ \nA9eE", max_size=6))
def test_a_damaged_module_is_converted_or_refused_in_one_line(start, length, insert):
    text = MODULE_TEXT[:start] + insert + MODULE_TEXT[start + length:]
    try:
        result = run_module(parse_module(text, "t.mod"), "t.mod")
        emit(result, "t.mod", "t.mod", "er50", "t.cell.yaml")
    except RapidError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("t.mod:")


def test_a_zone_the_language_cannot_take_is_said_at_its_line():
    body = ("MoveJ Offs(p0,0,0,50), v1000, z50, tG;\nMoveL Offs(p0,0,0,20), v100, z10, tG;\n"
            "SetDO doGas, 1;\nMoveL Offs(p0,0,50,20), v100, z10, tG;\n"
            "MoveL Offs(p0,0,90,20), v100, z10, tG;")
    text = module(body)
    emitted = emit(run_module(parse_module(text, "t.mod"), "t.mod"), "t.mod", "t.mod", "er50",
                   "t.cell.yaml")
    said = [w for w in emitted.warnings if "zone is not taken" in w]
    lines = [line_of(text, f) for f in ("MoveJ", "MoveL Offs(p0,0,0,20)", "Offs(p0,0,90,20)")]
    assert [int(w.split(":")[0].split()[1]) for w in said] == lines
    assert "between a joint and a linear move" in said[0] and "'set'" in said[1]
    assert "last move" in said[2]


def test_tracking_and_load_data_are_held_for_the_arguments_that_warn_about_them():
    data = (WELD + "\nPERS trackdata trS:=[0,FALSE,50,[0,0,0,0,0,0,0,0,0],[0,0,0,0,0,0,0]];"
            "\nPERS loaddata ldP:=[5,[0,0,50],[1,0,0,0],0,0,0];")
    body = ("ArcLStart p0, v100, sm, wd, fine, tG\\Track:=trS;\n"
            "ArcLEnd Offs(p0,0,40,0), v100, sm, wd, fine, tG\\Track:=trS;\n"
            "MoveL p0, v100, fine, tG\\TLoad:=ldP;")
    result = run(body, data)
    assert len(moves(result)) == 3
    assert sum("\\Track (no seam tracking)" in w for w in result.warnings) == 2
    assert any("\\TLoad" in w for w in result.warnings)
    error = refused("WaitTime 1;", data="PERS intnum iTimer:=0;")
    assert "data of type intnum" in str(error) and "trackdata" in str(error)
