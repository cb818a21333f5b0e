"""Nothing an operator types may hang the program, exhaust memory or pass unchecked (issue 10).

Each test feeds the CLI (in process, :mod:`cli_run`) what was seen to hang or
pass silently, and checks the contract: an answer within a bound in time, exit
2 with one line saying what is allowed, or a result that holds what it reports.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_run import run_main
from robot_files import joint, write_robot

from robot_model import IKMethod, load_robot

ROOT = Path(__file__).resolve().parent.parent
SEAM = ROOT / "config" / "paths" / "er50_weld_seam.csv"
ER50 = yaml.safe_load((ROOT / "config" / "robots" / "er50.yaml").read_text())


def er50_variant(directory: Path, name: str, limits=None, joints=None, **top) -> Path:
    """The ER50's file with some joint ranges (index -> [lo, hi]), joints or keys replaced."""
    document = copy.deepcopy(ER50)
    for index, range_deg in (limits or {}).items():
        document["joints"][index]["limits_deg"] = list(range_deg)
    if joints is not None:
        document["joints"] = joints
    document.update(top)
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


# ------------------------------------------------------------------ 6. joint ranges
def test_ranges_that_multiply_the_solutions_are_listed_up_to_the_cap(tmp_path):
    """Issue 20: real robots' ranges load; the 4096 equivalents of +-540 deg on every joint
    are counted, at most 512 a pose listed (tests/test_ik_wide_ranges.py checks them)."""
    wide = er50_variant(tmp_path, "wide", {j: (-540, 540) for j in range(6)},
                        home_deg=[0, 0, 170, 0, 0, 0])
    run = run_main("solve", "--robot", wide, "--pose", 1443.5, 0, 1663, 0, 90, 0, "--json")
    assert run.code == 0, run.err
    assert '"not_listed": ' in run.out and '"not_listed": 0' not in run.out
    assert run.seconds < 1.0
    beyond = er50_variant(tmp_path, "beyond", {0: (-1080, 1080)})
    run_main("fk", "--robot", beyond, "--joints", 0, 0, 170, 0, 0, 0).assert_refused(
        "allowed -540 <= joints[0].limits_deg[0] <= 540")


def test_the_widest_accepted_ranges_solve_in_under_a_second(tmp_path, er50):
    run_main("solve", "--pose", 1443.5, 0, 1663, 0, 90, 0)  # the kernels loaded, as in a run
    # 4 x 4 x 4 equivalents: the most the loader accepts (64), on three joints of 3 turns.
    widest = er50_variant(tmp_path, "widest", {0: (-540, 540), 3: (-540, 540), 5: (-540, 540)})
    run = run_main("solve", "--robot", widest, "--pose", 1443.5, 0, 1663, 0, 90, 0, "--json")
    assert run.code == 0, run.err
    assert run.seconds < 1.0, run.seconds  # load, the IK self-check and 294 solutions


def test_fk_leaves_the_ik_self_check_to_the_first_ik_call(tmp_path):
    model = load_robot(er50_variant(tmp_path, "lazy", {0: (-540, 540)}))
    model.fk(model.home)
    assert not {"ik_method", "_ik_choice"} & set(vars(model))  # no IK check was made for FK
    assert model.ik(model.fk(model.home)).q is not None
    assert model.ik_method is IKMethod.SPHERICAL_WRIST and "verified" in model.ik_reason


# ------------------------------------------------------------------ 7. tiny speeds
@pytest.mark.parametrize("options", [
    ("--speed", "0.001"), ("--speed", "1e-300"), ("--speed", "0.1"),
    ("--speed", "20", "--override", "1"),
])
def test_a_crawl_is_refused_before_it_is_sampled(options):
    run = run_main("replay", SEAM, *options)
    run.assert_refused("allowed at most 3600 s and 360000 samples per trajectory")
    assert run.seconds < 2.0, run.seconds


def test_a_long_cartesian_motion_of_a_numeric_ik_robot_is_refused(tmp_path):
    # A Panda-like 7-joint arm whose J2 is offset by 2 cm: no three axes meet, numeric IK
    # (0.05 ms per sample typically, up to 20 ms): 10,000 samples could take minutes.
    joints = [joint("j1", 0, 0, 0.333), joint("j2", 0.02, -90, 0), joint("j3", 0, 90, 0.316),
              joint("j4", 0.0825, 90, 0), joint("j5", -0.0825, -90, 0.384), joint("j6", 0, 90, 0),
              joint("j7", 0.088, 90, 0.107)]
    seven = write_robot(tmp_path, "seven", joints, home_deg=[0] * 7)
    path = tmp_path / "short.csv"
    path.write_text("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n108,0,926,180,0,0\n"
                    "108,100,926,180,0,0\n")
    run = run_main("replay", path, "--robot", seven, "--speed", 1)
    run.assert_refused("10026 samples", "numeric IK, which follows at most 1000 samples")
    assert run.seconds < 2.0, run.seconds


def test_a_bad_speed_is_bad_input_even_on_an_unreachable_path(tmp_path):
    path = tmp_path / "far.csv"
    path.write_text("x_mm,y_mm,z_mm\n9000,0,0\n9100,0,0\n")
    run_main("replay", path, "--speed", 0).assert_refused("allowed 0 < speed")


# ------------------------------------------------------------------ 8. huge inputs
@pytest.mark.parametrize("columns", [8_000, 100_000])
def test_a_header_of_thousands_of_columns_is_refused_at_once(tmp_path, columns):
    path = tmp_path / "wide.csv"
    path.write_text(",".join(f"c{i}" for i in range(columns)) + "\n1,2,3\n")
    run = run_main("replay", path, "--speed", 20)
    run.assert_refused(f"the header has {columns} columns; allowed at most 6")
    assert run.seconds < 1.0, run.seconds


def test_a_path_file_beyond_the_size_cap_is_refused(tmp_path):
    path = tmp_path / "huge.csv"
    row = b"1400,0,600,180,0,180\n"
    header = b"x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n"
    path.write_bytes(header + row * (17 * 2**20 // len(row)))
    run = run_main("replay", path, "--speed", 20)
    run.assert_refused("larger than 16 MiB")
    assert run.seconds < 1.0, run.seconds


def test_a_60_mb_robot_file_is_refused_before_it_is_parsed(tmp_path):
    path = tmp_path / "huge.yaml"
    with path.open("w") as handle:
        handle.write((ROOT / "config" / "robots" / "er50.yaml").read_text())
        handle.write(("# " + "x" * 1022 + "\n") * (60 * 1024))
    run = run_main("fk", "--robot", path, "--joints", 0, 0, 170, 0, 0, 0)
    run.assert_refused("larger than 64 KiB")
    assert run.seconds < 1.0, run.seconds


# ------------------------------------------------------------------ 9. joint counts
def test_a_robot_the_product_cannot_serve_is_refused_on_load(tmp_path):
    one = er50_variant(tmp_path, "one", joints=ER50["joints"][:1], home_deg=[0])
    for argv in (("fk", "--joints", 0), ("solve", "--pose", 1000, 0, 1000),
                 ("replay", SEAM, "--speed", 20), ("derive",)):
        run_main(*argv, "--robot", one).assert_refused("has 1 joint; an arm needs 6 to 7")


def test_a_20_joint_derive_ends_at_once_with_the_reason(tmp_path):
    joints = [dict(ER50["joints"][i % 6], name=f"j{i}") for i in range(20)]
    many = er50_variant(tmp_path, "many", joints=joints,
                        home_deg=[ER50["home_deg"][i % 6] for i in range(20)])
    run = run_main("derive", "--robot", many)
    run.assert_refused("has 20 joints; an arm needs 6 to 7")
    assert run.seconds < 1.0, run.seconds


def test_a_derivation_sympy_cannot_finish_is_stopped_at_its_timeout(tmp_path, monkeypatch):
    # Seven joints with arbitrary twists and offsets: cold, SymPy took 510 s and 740 MB.
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    joints = [joint(f"j{i}", 0.1234 * i, 37.3 * i - 90, 0.0567 * i, offset_deg=11.1 * i)
              for i in range(1, 8)]
    odd = write_robot(tmp_path, "odd7", joints, base=((0.1, 0.2, 0.3), (1.1, 2.2, 3.3)),
                      tool=((0.01, 0.02, 0.1), (5.5, 6.6, 7.7)))
    run = run_main("derive", "--robot", odd, "--timeout", 2)
    run.assert_refused("did not finish within 2 s and was stopped")
    assert run.seconds < 5.0, run.seconds


# ------------------------------------------------------------------ 10. numbers
def test_negative_numbers_in_every_form_are_values():
    run = run_main("fk", "--joints", "-1e1", "-.5", "170", "-0", "-1.5E+1", "0", "--json")
    assert run.code == 0 and run.err == "", run.err
    run = run_main("solve", "--pose", 1443.5, "-1e-1", 1663, "-1e-3", 90, 0, "--current",
                   "-1e-3", "-60", 170, 0, 60, 0)
    assert run.code == 0, run.err


@pytest.mark.parametrize("text", ["\u0661", "1_000", "nan", "-inf", "1e999", "0x10", "\uff11"])
def test_only_ascii_decimal_numbers_are_numbers(text):
    run_main("fk", "--joints", text, 0, 170, 0, 0, 0).assert_refused("--joints", repr(text))


@pytest.mark.parametrize("text", ["\u0661", "1_0", "1.0"])
def test_only_ascii_digits_are_whole_numbers(text):
    run_main("step", "--robot", "leg", "--length", 100, "--height", 40, "--duration", 1,
             "--steps", text).assert_refused("--steps", repr(text), "whole number")


def test_fk_outside_the_ranges_answers_and_says_so():
    run = run_main("fk", "--joints", 999, -90, 180, 0, 0, 0)
    assert run.code == 0 and run.out.startswith("xyz_mm")
    assert run.err_lines == ["warning: joints outside the joint ranges: joint_1 = 999.000 deg "
                             "(allowed -170 .. 170 deg)"]


def test_absurd_coordinates_are_refused_with_the_range():
    run_main("solve", "--pose", "1e308", 0, 0, 0, 0, 0).assert_refused(
        "x 1e+308 mm: allowed -100000 <= x <= 100000 mm")  # and no numpy warning (exit 3)


@pytest.mark.parametrize("current, fragment", [
    ((999, -60, 170, 0, 60, 0), "joint_1 = 999.000 deg"),
    (("1e308", -60, 170, 0, 60, 0), "1e+308 deg: allowed -3600 <= angle <= 3600 deg"),
    ((0, -60, 170), "expected 6 values, got 3"),
])
def test_current_joints_are_checked_like_start_joints(current, fragment):
    run_main("solve", "--pose", 1443.5, 0, 1663, 0, 90, 0, "--current", *current).assert_refused(
        "--current", fragment)


# ------------------------------------------------------------------ 11. steps
@pytest.mark.parametrize("duration, rate", [(0.005, 100), (0.5, 1), (0.008, 100), (0.01, 100),
                                            (0.012, 100)])
def test_a_step_holds_the_motion_it_reports(tmp_path, leg, duration, rate):
    out = tmp_path / "step.csv"
    run = run_main("step", "--robot", "leg", "--length", 100, "--height", 40, "--duration",
                   duration, "--rate", rate, "--export", out)
    assert run.code == 0, run.err
    assert "times slower than asked" in run.out
    q = np.radians(np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:])
    foot = leg.fk(q)[:, :3, 3]
    lift = foot[:, 2] - foot[0, 2]
    assert lift.max() == pytest.approx(0.040, abs=0.004)  # the swing, sampled
    assert np.ptp(foot[:, 0]) == pytest.approx(0.100, abs=0.01)  # the stride


# ------------------------------------------------------------------ 12. --sim-gui
@pytest.mark.parametrize("display", [None, ":77"])
def test_sim_gui_without_a_display_says_so(monkeypatch, display):
    if display is None:
        monkeypatch.delenv("DISPLAY", raising=False)
    else:
        monkeypatch.setenv("DISPLAY", display)  # no X server there
    run = run_main("replay", SEAM, "--speed", 20, "--output", "sim", "--sim-gui")
    run.assert_refused("--sim-gui: PyBullet's window needs a display")


# ------------------------------------------------------------------ 13. joint names
@pytest.mark.parametrize("name", ["joint,1", "joint 1", "", "j\u00e9"])
def test_joint_names_every_output_can_carry(tmp_path, name):
    joints = copy.deepcopy(ER50["joints"])
    joints[0]["name"] = name
    path = er50_variant(tmp_path, "names", joints=joints)
    run = run_main("replay", SEAM, "--robot", path, "--speed", 20, "--output", "ros")
    run.assert_refused("joints[0].name")
