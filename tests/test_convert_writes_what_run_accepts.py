"""``convert`` writes only what ``run`` accepts (issue 20 item 8).

``convert S.csv --speed 0.00001`` wrote ``speed 1e-05``, a number the program
syntax has no room for, and a speed no trajectory is long enough for. Seeded
property: over speeds across and far beyond the bounds, the shipped seams and
small random ones, and robots by name or by file, whatever convert writes
``run --output none`` completes (exit 0); whatever it refuses is exit 1 or 2
with one line on stderr, and no file is left.
"""

from __future__ import annotations

import itertools
import shutil

import pytest
from cli_run import ROOT, run_main, run_process
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

SEAM = ROOT / "config" / "paths" / "er50_weld_seam.csv"
FOOT_PATH = ROOT / "config" / "paths" / "leg_foot_path.csv"
_names = itertools.count()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("convert")
    shutil.copy(ROOT / "config" / "robots" / "er50.yaml", directory / "cell-3_er50.yaml")
    shutil.copy(ROOT / "config" / "robots" / "er50.yaml", directory / "my er50.yaml")
    return directory


def _random_seam(directory, rows) -> str:
    path = directory / f"seam{next(_names)}.csv"
    lines = ["x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg"]
    lines += [f"{1400 + dx!r},{dy!r},{600 + dz!r},180,{pitch!r},180"
              for dx, dy, dz, pitch in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


# Log-uniform over 13 decades: most speeds are refused from the seam's length at once or
# plan in a moment; the slow ones that plan an hour of motion are a few of the examples.
speeds = st.one_of(
    st.sampled_from([1e-300, 1e-5, 0.26, 0.27, 5000.0, 5000.000001, 1e300]),
    st.floats(-8, 5).map(lambda e: 10.0 ** e), st.floats(-10, 0))
offsets = st.floats(-300, 300, allow_nan=False)
seams = st.one_of(st.just("seam"), st.just("foot"),
                  st.lists(st.tuples(offsets, offsets, offsets, st.floats(-30, 30)),
                           min_size=1, max_size=4))
robots = st.sampled_from(["er50", "panda", "leg", "cell-3_er50.yaml", "my er50.yaml"])


@settings(max_examples=30, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(speed=speeds, seam=seams, robot=robots)
def test_whatever_convert_writes_run_completes(workdir, speed, seam, robot):
    seam_file = {"seam": str(SEAM), "foot": str(FOOT_PATH)}.get(seam) if isinstance(seam, str) \
        else _random_seam(workdir, seam)
    robot_arg = str(workdir / robot) if robot.endswith(".yaml") else robot
    out = workdir / f"out{next(_names)}.weld"
    converted = run_main("convert", seam_file, "--out", out, "--robot", robot_arg,
                         "--speed", repr(speed))
    if converted.code != 0:
        assert converted.code in (1, 2), converted.err
        assert len(converted.err_lines) == 1 and "Traceback" not in converted.err
        assert not out.exists()
        return
    # A robot given by its file: the program's robot line names it, and run is told where.
    robot_option = ("--robot", robot_arg) if robot.endswith(".yaml") else ()
    ran = run_main("run", out, *robot_option, "--output", "none")
    assert ran.code == 0, (out.read_text(), ran.err, ran.out)


def test_the_speed_of_the_issue_is_refused_in_one_line_and_nothing_is_written(tmp_path):
    out = tmp_path / "seam.weld"
    run = run_process("convert", SEAM, "--speed", "0.00001", "--out", out)
    run.assert_refused("--speed 1e-05 mm/s", "allowed a speed of at least 0.264 mm/s")
    assert not out.exists()


@pytest.mark.parametrize("value, text", [(0.00025, "0.00025"), (1e-7, "0.0000001"),
                                         (1400.0, "1400"), (-0.0, "0"), (2.0004, "2")])
def test_numbers_are_written_as_the_program_syntax_reads_them(value, text):
    from programs.convert import decimal

    assert decimal(value, 3 if value in (2.0004,) else None) == text


def test_a_slow_speed_within_the_bound_is_written_without_an_exponent(tmp_path):
    out = tmp_path / "seam.weld"
    run = run_main("convert", SEAM, "--speed", "1e0", "--out", out)
    assert run.code == 0, run.err
    assert "\nspeed 1\n" in out.read_text()


def test_a_leg_gets_no_weld_program(tmp_path):
    out = tmp_path / "foot.weld"
    run_main("convert", FOOT_PATH, "--robot", "leg", "--out", out).assert_refused(
        "position only")
    assert not out.exists()
