"""Every robtarget of three RAPID weld modules reached where RAPID's semantics put it.

The expected poses are computed here, independently of the importer, from the
modules' numbers with spatialmath: world TCP = uframe . oframe . target (SE3 from
RAPID's quaternions [q1..q4] = [w, x, y, z]), ``Offs`` a shift of the target's
position in the object frame, ``RelTool`` a shift in the tool frame then turns about
x, the new y and the new z. They are compared with the converted program's moves as
``run`` resolves them and with the planned joints at every stop through the toolbox's
fkine and the module's tframe: within 1e-6 mm and 1e-6 deg. A zone's sample nearest
its robtarget is within the zone. Then the CLI: convert, and run the program alone (its
tools and work objects defined inline), and bad inputs.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from cli_run import ROOT, run_main
from spatialmath import SE3, UnitQuaternion
from special_files import deadline, special_files

from programs.rapid.importer import convert_module
from programs.resolve import MoveKind

MODULES = ROOT / "tests" / "rapid_modules"
DOWN = (0, 0, 1, 0)  # the torch pointing down: 180 deg about y
MM = 1e-3


def frame(xyz_mm, wxyz) -> SE3:
    return SE3.Trans(np.array(xyz_mm, dtype=float) * MM) * UnitQuaternion(
        np.array(wxyz, dtype=float)).SE3()


def reltool(pose: SE3, d_mm, rx=0.0, ry=0.0, rz=0.0) -> SE3:
    return pose * SE3.Trans(np.array(d_mm) * MM) * SE3.Rx(math.radians(rx)) * \
        SE3.Ry(math.radians(ry)) * SE3.Rz(math.radians(rz))


def bracket_fillet():
    tool = frame((10, 0, 200), (0.991444861, 0, 0.130526192, 0))
    wobj = frame((1300, -300, 300), (0.996194698, 0, 0, 0.087155743)) * frame((100, 50, 20),
                                                           (0.965925826, 0, 0, 0.258819045))

    def at(xyz):
        return wobj * frame(xyz, DOWN)
    moves = [at((50, 0, 250)), at((50, 100, 250)), at((100, 200, 35)), at((100, 200, 5)),
             at((100, 260, 5)), (at((114.6447, 295.3553, 5)), at((150, 310, 5))),
             at((150, 310, 45)), at((50, 0, 250))]
    return tool, moves


def multilayer_fillet():
    tool = frame((0, -5, 380), (0.965925826, 0, -0.258819045, 0))
    wobj = frame((1250, -200, 250), (0.999048222, 0, 0, 0.043619387))
    seam = (0, 0.707106781, 0.707106781, 0)
    home = ("joints", (0, -60, 170, 0, 60, 0))
    moves = [home]
    for layer in (1, 2, 3):
        dz, dy = 2.5 * (layer - 1), -1.5 * (layer - 1)
        start, end = frame((40, 60 + dy, 10 + dz), seam), frame((240, 60 + dy, 10 + dz), seam)
        moves += [wobj * reltool(start, (0, 0, -50)), wobj * start, wobj * end,
                  wobj * reltool(end, (0, 0, -40), rx=10, rz=-20)]
    return tool, moves + [home]


def corner_box():
    tool = frame((0, 0, 300), (1, 0, 0, 0))

    def at(xyz):
        return frame(xyz, DOWN)
    moves = [at((1500, -100, 700)), at((1450, -150, 510)),
             (at((1440, -145, 450)), at((1450, -150, 450))), at((1450, -50, 450)),
             (at((1464.6447, -14.6447, 450)), at((1500, 0, 450))), at((1520, 0, 450)),
             at((1500, 0, 530)), at((1600, 0, 450)),
             (at((1580, 20, 500)), at((1560, 0, 550))), at((1500, -100, 700))]
    return tool, moves


EXPECTED = {"bracket_fillet": bracket_fillet, "multilayer_fillet": multilayer_fillet,
            "corner_box": corner_box}


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between two rotations, accurate near zero (from |R - I| = 2 sqrt2 sin(a/2))."""
    r = a[:3, :3].T @ b[:3, :3]
    return math.degrees(2 * math.asin(min(1.0, np.linalg.norm(r - np.eye(3)) / (2 * 2**0.5))))


def assert_same_pose(got: np.ndarray, want: np.ndarray, what: str) -> None:
    error_mm = np.linalg.norm(got[:3, 3] - want[:3, 3]) / MM
    assert error_mm < 1e-6, f"{what}: {error_mm:.3g} mm off"
    assert angle_deg(got, want) < 1e-6, f"{what}: {angle_deg(got, want):.3g} deg off"


@pytest.fixture(scope="module")
def converted(er50):
    return {name: convert_module(MODULES / f"{name}.mod", er50, "er50")
            for name in EXPECTED}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_robtarget_is_where_rapid_puts_it(name, converted, er50):
    conversion = converted[name]
    assert conversion.ok, conversion.message
    tool, expected = EXPECTED[name]()
    moves = [s for s in conversion.program.steps if hasattr(s, "kind") and
             isinstance(s.kind, MoveKind)]
    assert len(moves) == len(expected)
    for move, want in zip(moves, expected, strict=True):
        where = f"{name} program line {move.line}"
        if isinstance(want, tuple) and want[0] == "joints":
            assert np.allclose(move.joints, np.radians(want[1]), atol=1e-12), where
            continue
        if isinstance(want, tuple):  # a circle: (CirPoint, ToPoint)
            assert move.kind is MoveKind.MOVEC, where
            assert np.linalg.norm(move.via - want[0].t) / MM < 1e-6, where
            want = want[1]
        assert_same_pose(move.target, want.A, where)
    # Every motion ends at a fine point: the planned joints put the TCP on its robtarget.
    by_line = dict(zip((m.line for m in moves), expected, strict=True))
    for motion in conversion.plan.motions:
        want = by_line[int(motion.lines[-1])]
        q_end = motion.trajectory.q[-1]
        if isinstance(want, tuple) and want[0] == "joints":
            assert np.allclose(q_end, np.radians(want[1]), atol=1e-9)
            continue
        want = want[1] if isinstance(want, tuple) else want
        got = (er50.robot.fkine(q_end) * tool).A
        assert_same_pose(got, want.A, f"{name} stop at line {int(motion.lines[-1])}")


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_a_zones_path_passes_within_the_zone_of_its_robtarget(name, converted, er50):
    conversion = converted[name]
    tool, _ = EXPECTED[name]()
    checked = 0
    for motion in conversion.plan.motions:
        zoned = [m for m in conversion.program.steps if isinstance(getattr(m, "kind", None),
                                                                  MoveKind)
                 and m.zone_m > 0 and m.line in set(motion.lines[:-1].tolist())]
        if not zoned:
            continue
        tcp = np.array([(er50.robot.fkine(q) * tool).t for q in motion.trajectory.q])
        for move in zoned:
            if move.target is None:
                continue
            # a weave moves the TCP off the rounded path by at most its reach
            reach = 0.0 if move.weave is None else abs(move.weave.bias_m) + \
                move.weave.width_m / 2
            nearest = np.min(np.linalg.norm(tcp - move.target[:3, 3], axis=1))
            assert nearest <= move.zone_m + reach + 1e-9, (name, move.line, nearest)
            if motion.centre is not None:  # the programmed path, the weave left out
                nearest = np.min(np.linalg.norm(motion.centre - move.target[:3, 3], axis=1))
                assert nearest <= move.zone_m + 1e-9, (name, move.line, nearest)
            checked += 1
    assert checked > 0 or name == "multilayer_fillet"


# The MoveJ/MoveAbsJ lines of the modules: RAPID line -> (v_tcp [mm/s] of its speeddata,
# whether its tool is the module's tooldata (else tool0, the flange)), read off the files.
MOVEJ_BOUNDS = {"bracket_fillet": {24: (1000, True), 29: (1000, True)},
                "corner_box": {22: (2000, True), 28: (2000, True)},
                "multilayer_fillet": {26: (1000, False), 30: (1000, False), 38: (800, True)}}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_a_movej_keeps_its_tcp_within_its_speeddata(name, converted, er50):
    """RAPID's v_tcp bounds a MoveJ's TCP (and a MoveAbsJ's): measured between the planned
    samples of each such line by the toolbox's fkine through its tool."""
    conversion = converted[name]
    tool, _ = EXPECTED[name]()
    bounds, peaks = MOVEJ_BOUNDS[name], {}
    for motion in conversion.plan.motions:
        rapid = [conversion.lines.get(int(line)) for line in motion.lines]
        for with_tool in (True, False):
            poses = er50.robot.fkine(motion.trajectory.q)
            tcp = np.asarray((poses * tool if with_tool else poses).t).reshape(-1, 3) / MM
            step = np.linalg.norm(np.diff(tcp, axis=0), axis=1) * motion.trajectory.rate_hz
            for k, line in enumerate(rapid[1:]):
                if line in bounds and bounds[line][1] == with_tool and rapid[k] == line:
                    peaks[line] = max(peaks.get(line, 0.0), float(step[k]))
    # every MoveJ that moves measured (multilayer's first MoveAbsJ goes from home to home)
    assert set(peaks) == set(bounds) - ({26} if name == "multilayer_fillet" else set())
    for line, peak in peaks.items():
        assert peak <= bounds[line][0] * (1 + 1e-9), (name, line, peak)


def test_a_converted_module_runs_alone(tmp_path):
    out = tmp_path / "corner.weld"
    converted = run_main("convert", MODULES / "corner_box.mod", "--out", out)
    assert converted.code == 0, converted.err
    assert "line 20: TPWrite left out" in converted.err  # warnings name the RAPID line
    assert "tool tCorner xyz=[0, 0, 300] rpy=[0, 0, 0]" in out.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["corner.weld"]  # no cell file
    ran = run_main("run", out, "--json")
    assert ran.code == 0, ran.err
    assert '"status": "completed"' in ran.out


def test_a_module_name_the_cell_file_also_defines_is_refused(tmp_path):
    module = tmp_path / "m.mod"  # config/cell.yaml, which run reads, defines 'torch'
    module.write_text((MODULES / "corner_box.mod").read_text().replace("tCorner", "torch"))
    run_main("convert", module, "--out", tmp_path / "m.weld").assert_refused(
        "tools.torch is also data of the module")


@pytest.mark.parametrize("weave, fragment", [
    ("[2,0,3,4,0,0.2,0,0.2,0,0,0,0", "weave_shape 2"),  # the importer's own refusal
    ("[1,0,3,4,0,0.2,0,0.2,0,0,0,2.5", "bias=2.5"),  # the language's: |bias| <= width/2
    ("[1,0,3,4,0,2,0,2,0,0,0,0", "dwells of 4 mm a cycle"),  # the language's: < length
])
def test_a_refusal_names_the_rapid_line_and_nothing_is_written(tmp_path, weave, fragment):
    module = tmp_path / "m.mod"
    module.write_text((MODULES / "corner_box.mod").read_text().replace(
        "wvZig:=[1,0,3,4,0,0.2,0,0.2,0,0,0,0", "wvZig:=" + weave))
    out = tmp_path / "m.weld"
    # said where the weavedata is used
    run_main("convert", module, "--out", out).assert_refused("m.mod:36:", fragment)
    assert not out.exists()


def test_outputs_never_replace_an_input_or_a_file_convert_did_not_write(tmp_path):
    module = tmp_path / "m.mod"
    module.write_text((MODULES / "corner_box.mod").read_text())
    run_main("convert", module, "--out", module).assert_refused("the seam or module")
    run_main("convert", module, "--out", tmp_path / "x.weld", "--cell-out",
             module).assert_refused("the seam or module")
    cell = tmp_path / "c.yaml"
    cell.write_text("tools: {}\n")
    run_main("convert", module, "--out", cell, "--cell", cell).assert_refused(
        "reads as the cell file")
    assert cell.read_text() == "tools: {}\n"
    notes = tmp_path / "notes.weld"
    notes.write_text("my own notes\n")
    run_main("convert", module, "--out", notes).assert_refused("not written by convert")
    assert notes.read_text() == "my own notes\n"
    run_main("convert", module, "--out", tmp_path / "a.weld", "--cell-out",
             tmp_path / "a.yaml").assert_refused("no cell file is written")


@pytest.mark.parametrize("kind", ["FIFO", "device", "directory"])
def test_a_module_that_is_not_a_regular_file_is_refused_at_once(tmp_path, kind):
    with special_files(tmp_path) as made:
        link = tmp_path / f"{kind}.mod"
        os.symlink(made[kind], link)
        with deadline(5):
            run_main("convert", link, "--out", tmp_path / "o.weld").assert_refused(str(link))


def test_a_module_too_large_or_too_deep_is_one_line(tmp_path):
    big = tmp_path / "big.mod"
    with open(big, "wb") as file:
        file.truncate(2**20 + 1)  # refused unread
    run_main("convert", big, "--out", tmp_path / "o.weld").assert_refused("big.mod")
    deep = tmp_path / "deep.mod"
    deep.write_text("MODULE D\nCONST num n:=" + "(" * 100_000 + "1" + ")" * 100_000 +
                    ";\nENDMODULE\n")
    with deadline(10):
        run_main("convert", deep, "--out", tmp_path / "o.weld").assert_refused(
            "deep.mod:2:", "nested")


def test_a_module_the_robot_cannot_run_is_exit_1_at_its_rapid_line(tmp_path):
    module = tmp_path / "far.mod"
    module.write_text((MODULES / "corner_box.mod").read_text().replace(
        "pTrackEnd:=[[1600,0,450]", "pTrackEnd:=[[4600,0,450]"))
    out = tmp_path / "far.weld"
    run = run_main("convert", module, "--out", out)
    assert run.code == 1 and "RAPID line 26" in run.err, run.err
    assert not out.exists()
