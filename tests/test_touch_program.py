"""``search`` and ``wobj W shift`` in the weld language: parsed, resolved, refused."""

from __future__ import annotations

import re

import numpy as np
import pytest
from cli_run import run_main

from programs.cell import load_cell
from programs.resolve import Found, Move, resolve
from programs.syntax import ProgramError, parse_program

CELL = load_cell()  # config/cell.yaml: tool torch, wobj table at (1300, -300, 300) mm
TABLE = CELL.wobjs["table"]
HEAD = "tool torch\nwobj table\n"
SEARCH_Z = "search sz p=[200, 100, 30, 180, 0, 180] dir=[0, 0, -1] dist=25 speed=20\n"
SEARCH_X = "search sx p=[80, 100, 5, 180, 0, 180] dir=[1, 0, 0] dist=25 speed=20\n"
SEARCH_Y = "search sy p=[200, -20, 5, 180, 0, 180] dir=[0, 1, 0] dist=25 speed=20\n"


def resolved(er50, text, touches=None):
    return resolve(parse_program(text, "p.weld"), "p.weld", er50, CELL, touches=touches)


def test_a_search_is_a_move_to_p_and_a_fine_move_along_dir(er50):
    program = resolved(er50, HEAD + "zone 10\nweave shape=zigzag width=2 freq=2\n" + SEARCH_X)
    approach, probe = program.steps
    # By hand: the table's frame is a translation, so p is (1300 + 80, -300 + 100, 300 + 5).
    np.testing.assert_allclose(approach.target[:3, 3], [1.38, -0.2, 0.305], atol=1e-12)
    np.testing.assert_allclose(probe.target[:3, 3], [1.405, -0.2, 0.305], atol=1e-12)
    np.testing.assert_allclose(probe.target[:3, :3], approach.target[:3, :3], atol=0)
    assert approach.search is None and probe.search.name == "sx"
    np.testing.assert_allclose(probe.search.direction, [1, 0, 0])
    assert probe.search.distance_m == pytest.approx(0.025) and probe.search.signal is None
    assert probe.speed_m_s == pytest.approx(0.020) and approach.speed_m_s == pytest.approx(0.1)
    for move in (approach, probe):  # fine, unwoven: a search stops and never weaves
        assert move.zone_m == 0.0 and move.weave is None and move.line == 5
    assert program.again is not None


def test_a_turned_work_object_turns_the_direction_and_di_is_kept(er50):
    text = ("wobj turned xyz=[1300, 0, 300] rpy=[0, 0, 90]\n"
            "search s p=[0, 0, 30, 180, 0, 180] dir=[2, 0, 0] dist=10 speed=5 di=touch\n")
    _, probe = resolved(er50, text).steps
    np.testing.assert_allclose(probe.search.direction, [0, 1, 0], atol=1e-15)  # x turned to y
    np.testing.assert_allclose(probe.target[:3, 3], [1.3, 0.01, 0.33], atol=1e-12)
    assert probe.search.signal == "touch"


WELD = "wobj table shift sz sx sy\nmovel p=[100, 20, 10, 180, 0, 180]\n"


def test_shift_is_nominal_until_the_searches_ran_then_corrected(er50):
    text = HEAD + SEARCH_Z + SEARCH_X + SEARCH_Y + WELD
    nominal = resolved(er50, text)
    weld = nominal.steps[-1]
    np.testing.assert_allclose(weld.target[:3, 3], [1.4, -0.28, 0.31], atol=1e-12)
    # Each touched 3 mm, -4 mm, 2 mm further along x, y and z than the nominal part: by hand
    # the part moved by (3, -4, 2) mm ... along each search's own direction.
    starts = {s.search.name: s for s in nominal.steps if isinstance(s, Move) and s.search}
    moved = {"sz": [0, 0, 0.002], "sx": [0.003, 0, 0], "sy": [0, -0.004, 0]}
    touches = {}
    for name, offset in moved.items():
        nominal_touch = starts[name].target[:3, 3] - 0.01 * starts[name].search.direction
        touches[name] = Found(nominal_touch + offset, nominal_touch)
    weld = nominal.again(touches).steps[-1]
    np.testing.assert_allclose(weld.target[:3, 3], [1.403, -0.284, 0.312], atol=1e-12)
    partly = nominal.again({"sz": touches["sz"]}).steps[-1]  # not all made: still nominal
    np.testing.assert_allclose(partly.target[:3, 3], [1.4, -0.28, 0.31], atol=1e-12)


@pytest.mark.parametrize("body, where, fragment", [
    (SEARCH_Z.replace(" speed=20", ""), "p.weld:3:", "search needs p=, dir=, dist=, speed="),
    (SEARCH_Z.replace("[0, 0, -1]", "[0, 0, 0]"), "p.weld:3:45", "a zero direction"),
    (SEARCH_Z.replace("dist=25", "dist=600"), "p.weld:3:", "0 < d <= 500 mm"),
    (SEARCH_Z.replace("speed=20", "speed=150"), "p.weld:3:", "0 < v <= 100 mm/s"),
    (SEARCH_Z + "wobj table shift\n", "p.weld:4:12", "wobj W shift NAME [NAME2 ...]"),
    (SEARCH_Z + "wobj table shift sq\n", "p.weld:4:12", "searches made before this line: sz"),
    (SEARCH_Z + "wobj table shift sz sz\n", "p.weld:4:12", "named twice"),
    (SEARCH_Z + SEARCH_Z.replace("sz", "sw") + "wobj table shift sz sw\n", "p.weld:5:12",
     "their directions are parallel"),
    (SEARCH_Z + SEARCH_X + SEARCH_Y + SEARCH_X.replace("sx", "sv") + WELD.replace(
        "sy", "sy sv"), "p.weld:7:12", "no two searches go along one horizontal"),
    (SEARCH_Z + "wobj table shift sz xyz=[1, 2, 3]\n", "p.weld:4:21",
     "the names of the searches after 'shift'"),
    ("arc on\n" + SEARCH_Z + "arc off\n", "p.weld:4:1", "a search with the arc off"),
])
def test_bad_search_and_shift_lines_are_one_line_each(er50, tmp_path, body, where, fragment):
    with pytest.raises(ProgramError, match=re.escape(fragment)) as error:
        resolved(er50, HEAD + body)
    assert str(error.value).startswith(where)
    path = tmp_path / "p.weld"
    path.write_text(HEAD + body)
    run_main("run", str(path), "--output", "none").assert_refused(fragment)


def test_a_search_on_none_is_refused(tmp_path):
    path = tmp_path / "p.weld"
    path.write_text(HEAD + SEARCH_Z)
    run_main("run", str(path)).assert_refused(
        "line 3: search sz needs an output that senses the touch")


def test_the_engine_never_runs_a_search_without_a_sensor(er50):
    from programs.plan import plan_program
    from programs.runner import run_program

    program = resolved(er50, HEAD + "movej p=[200, 100, 60, 180, 0, 180] speed=100%\n"
                       + SEARCH_Z)
    result = run_program(plan_program(er50, program, er50.home), er50, program=program)
    assert result.status.value == "rejected" and result.line == 4
    assert result.message == ("Line 4: search sz needs an output that senses the touch; this "
                              "run has none (programs.touch).")


@pytest.mark.parametrize("output", ["ros", "ros2"])
@pytest.mark.parametrize("di, fragments", [
    ("", ("line 3: search sz on --output {output} senses the touch by a digital input",
          "allowed a search with di=NAME")),
    (" di=wire-touch", ("p.weld:3:", "no ROS topic name", "allowed")),
])
def test_a_search_on_ros_needs_a_di_that_makes_a_topic(tmp_path, output, di, fragments):
    path = tmp_path / "p.weld"
    path.write_text(HEAD + SEARCH_Z.replace("speed=20", "speed=20" + di))
    run_main("run", str(path), "--output", output).assert_refused(
        *(f.format(output=output) for f in fragments))
