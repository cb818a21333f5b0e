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


@pytest.mark.parametrize("text, message", [
    (HEAD + SEARCH_Z, "p.weld:3:41: found search sz on --output none, which senses no touch; "
     "allowed --output sim (the wire tip's contact) or ros/ros2 with di=NAME (the touch as a "
     "digital input); nothing was executed"),
    ("wobj table\n" + SEARCH_Z, "p.weld:2:41: found search sz without a cell tool; allowed a "
     "search after 'tool NAME' (the wire's tip is its TCP); nothing was executed"),
])
def test_a_search_that_cannot_sense_is_refused_at_its_file_line_and_column(tmp_path, text,
                                                                          message):
    path = tmp_path / "p.weld"
    path.write_text(text)
    output = "none" if text.startswith("tool") else "sim"
    run_main("run", str(path), "--output", output).assert_refused(f"{tmp_path}/{message}")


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
    ("", ("p.weld:3:41: found search sz without di= on --output {output}, which senses the "
          "touch by a digital input", "allowed a search with di=NAME; nothing was executed")),
    (" di=wire-touch", ("p.weld:3:", "no ROS topic name", "allowed")),
])
def test_a_search_on_ros_needs_a_di_that_makes_a_topic(tmp_path, output, di, fragments):
    path = tmp_path / "p.weld"
    path.write_text(HEAD + SEARCH_Z.replace("speed=20", "speed=20" + di))
    run_main("run", str(path), "--output", output).assert_refused(
        *(f.format(output=output) for f in fragments))


# A plate turned 2 deg about its centre's vertical and moved (3, -4, 2) mm, in the table's
# frame (a translation of the world's): its true pose against the taught one.
def true_correction():
    from scipy.spatial.transform import Rotation

    centre = np.array([0.2, 0.1, 0.005])
    turn = np.eye(4)
    turn[:3, :3] = Rotation.from_euler("z", 2, degrees=True).as_matrix()
    about = np.eye(4)
    about[:3, 3] = centre
    moved = np.eye(4)
    moved[:3, 3] = [0.003, -0.004, 0.002]
    return moved @ about @ turn @ np.linalg.inv(about)


# The plate's taught faces in the table's frame: (a point, the outward normal) [m]; each
# search below is aimed at one of them.
FACES = {"z": ([0, 0, 0.010], [0, 0, 1]), "x": ([0.100, 0, 0], [-1, 0, 0]),
         "y": ([0, 0, 0], [0, -1, 0])}
ROUND = ("search s{n}z p=[200, 100, 30, 180, 0, 180] dir=[0, 0, -1] dist=25 speed=20\n"
         "search s{n}x p=[80, 20, 5, 180, 0, 180] dir=[1, 0, 0] dist=25 speed=20\n"
         "search s{n}w p=[80, 180, 5, 180, 0, 180] dir=[1, 0, 0] dist=25 speed=20\n"
         "search s{n}y p=[200, -20, 5, 180, 0, 180] dir=[0, 1, 0] dist=25 speed=20\n"
         "wobj table shift s{n}z s{n}x s{n}w s{n}y\n"
         "movel p=[100, 20, 10, 180, 0, 180]\n")


def touches_of(program, correction, names):
    """Each search's touch, made by hand: its line (start, world direction) met with its
    face of the taught plate (nominal) and of the true one (found), planes in the world."""
    out = {}
    steps = list(program.steps)
    for i, step in enumerate(steps):
        if not isinstance(step, Move) or step.search is None or step.search.name not in names:
            continue
        start, d = steps[i - 1].target[:3, 3], step.search.direction
        face = step.search.name.rstrip("0123456789")[-1].replace("w", "x")
        point, normal = (np.array(v, float) for v in FACES[face])
        met = []
        for pose in (TABLE, TABLE @ correction):
            on, n = (pose @ [*point, 1])[:3], pose[:3, :3] @ normal
            met.append(start + d * (n @ (on - start)) / (n @ d))
        out[step.search.name] = Found(met[1], met[0], "plate", TABLE[:3, :3] @ normal)
    return out


def test_a_second_shift_replaces_the_first_and_both_weld_the_true_part(er50):
    """Shift, four searches again in the shifted frame, shift again: each shift is the whole
    correction from the taught table (the reviewer's double shift gave 2 x the offset)."""
    text = HEAD + ROUND.format(n=1) + ROUND.format(n=2)
    program = resolved(er50, text)
    correction = true_correction()
    first = touches_of(program, correction, {"s1z", "s1x", "s1w", "s1y"})
    after_first = resolved(er50, text, first)
    welds = [s for s in after_first.steps if s.line in (8, 14)]  # the movels after each
    taught_weld = np.eye(4)
    taught_weld[:3, 3] = [0.100, 0.020, 0.010]
    taught_weld[:3, :3] = program.steps[-1].target[:3, :3]  # the table is a translation
    truth = TABLE @ correction @ taught_weld
    np.testing.assert_allclose(welds[0].target, truth, atol=1e-9)
    # Before the second round has run, W stays as the first shift left it.
    np.testing.assert_allclose(welds[1].target, truth, atol=1e-9)
    # The second round starts in the shifted frame (its searches turned 2 deg with it).
    second = touches_of(after_first, correction, {"s2z", "s2x", "s2w", "s2y"})
    both = resolved(er50, text, {**first, **second})
    weld = both.steps[-1]
    np.testing.assert_allclose(weld.target, truth, atol=1e-9)
    np.testing.assert_allclose(both.moved["plate"], TABLE @ correction @ np.linalg.inv(TABLE),
                               atol=1e-9)


def test_the_reviewers_double_shift_is_one_shift(er50):
    text = HEAD + SEARCH_Z + "wobj table shift sz\n" + SEARCH_Z.replace("sz", "sz2") + \
        "wobj table shift sz2\nmovel p=[100, 20, 10, 180, 0, 180]\n"
    program = resolved(er50, text)
    high = true_correction()
    high[:3, :3], high[:3, 3] = np.eye(3), [0, 0, 0.002]  # the part 2 mm high, measured twice
    first = touches_of(program, high, {"sz"})
    second = touches_of(resolved(er50, text, first), high, {"sz2"})
    both = resolved(er50, text, {**first, **second})
    assert both.steps[-1].target[2, 3] == pytest.approx(0.312, abs=1e-12)
    np.testing.assert_allclose(both.moved["plate"][:3, 3], [0, 0, 0.002], atol=1e-12)


def test_touches_no_rigid_shift_explains_are_refused_at_the_shift(er50):
    text = HEAD + ROUND.format(n=1)
    program = resolved(er50, text)
    touches = touches_of(program, true_correction(), {"s1z", "s1x", "s1w", "s1y"})
    # The -x face found at one point by both its searches (160 mm apart on the taught
    # face): its turn is not determined by them, and no step of Newton's method is made.
    far = touches["s1w"]
    touches["s1w"] = Found(touches["s1x"].found, far.nominal, far.part, far.normal)
    with pytest.raises(ProgramError, match=r"^p\.weld:7:12: found searches s1z, s1x, s1w, "
                       r"s1y whose touches no rigid motion of the part explains"):
        resolved(er50, text, touches)


@pytest.mark.parametrize("body, where, fragment", [
    (SEARCH_Z + SEARCH_X.replace("sx", "sz"), "p.weld:4:8",
     "found search 'sz' already made at line 3; allowed a name of its own for each search"),
    (SEARCH_Z + "wobj world shift sz\n", "p.weld:4:12",
     "found wobj world shift; allowed a shift of a work object"),
])
def test_a_search_name_twice_and_shifting_world_are_refused(er50, tmp_path, body, where,
                                                            fragment):
    with pytest.raises(ProgramError, match=re.escape(fragment)) as error:
        resolved(er50, HEAD + body)
    assert str(error.value).startswith(where)
    path = tmp_path / "p.weld"
    path.write_text(HEAD + body)
    run_main("run", str(path), "--output", "none").assert_refused(fragment)


def test_on_ros_the_touch_is_backed_off_by_the_last_sample_s_travel(er50):
    """The input reads 1 at sample k: it read 0 at k - 1, so the wire touched after the TCP
    left sample k - 1; the found point is that sample's TCP (FK of the planned joints), not
    the TCP of the joints last sent (one sample's travel late, at 20 mm/s and 100 Hz 0.2 mm)."""
    from programs.execution import RecordingIO
    from programs.plan import plan_program
    from programs.touch import InputTouch

    text = HEAD + "movej p=[200, 100, 60, 180, 0, 180] speed=100%\n" + \
        SEARCH_Z.replace("speed=20", "speed=20 di=touch")
    program = resolved(er50, text)
    item = next(i for i in plan_program(er50, program, er50.home).items
                if getattr(i, "search", None) is not None)
    k = len(item.trajectory.q) // 2  # in the search's cruise
    sent = item.trajectory.q[k]

    class Sent:  # the ros output's measured joints: the joints last sent
        def measured_q(self):
            return sent

    sensor = InputTouch(er50, Sent(), RecordingIO(inputs={"touch": 1}), nominal=None)
    found, normal, on_wire = sensor.touched(item, k)
    torch = CELL.tools["torch"]
    before = (er50.fk(item.trajectory.q[k - 1]) @ torch)[:3, 3]
    np.testing.assert_allclose(found, before, atol=1e-9)
    assert normal is None and on_wire is None  # a digital input says where the TCP was only
    late = (er50.fk(sent) @ torch)[:3, 3] - before
    assert 0.15e-3 < -late[2] < 0.25e-3  # what it was off by before
    assert sensor.touched(item, k) is not None
    sensor.io.inputs["touch"] = 0
    assert sensor.touched(item, k) is None
