"""The CLI in operator units: real processes, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def run(*args):
    done = subprocess.run([sys.executable, str(ROOT / "main.py"), *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    return done.returncode, done.stdout, done.stderr


def test_robots_lists_the_shipped_ones():
    code, out, _ = run("robots", "--json")
    assert code == 0
    assert {row["name"] for row in json.loads(out)} == {"er50", "leg", "panda"}


def test_fk_in_mm_and_degrees():
    code, out, _ = run("fk", "--robot", "er50", "--joints", 0, -90, 180, 0, 0, 0, "--json")
    assert code == 0
    payload = json.loads(out)
    np.testing.assert_allclose(payload["xyz_mm"], [1443.5, 0, 1663], atol=1e-6)
    np.testing.assert_allclose(payload["rpy_deg"], [0, 90, 0], atol=1e-6)


def test_solve_round_trip_in_operator_units():
    joints = [10, -30, 200, 20, 40, 30]
    _, out, _ = run("fk", "--joints", *joints, "--json")
    pose = json.loads(out)
    code, out, _ = run("solve", "--pose", *pose["xyz_mm"], *pose["rpy_deg"], "--current",
                       *joints, "--json")
    assert code == 0
    payload = json.loads(out)
    assert payload["status"] == "ok"
    best = payload["solutions"][payload["best"]]
    np.testing.assert_allclose(best["joints_deg"], joints, atol=1e-4)  # 6 decimals of input
    assert best["within_limits"] and best["configuration"] == "front / up / noflip"


def test_solve_leg_position_only():
    code, out, _ = run("solve", "--robot", "leg", "--pose", 0, 0, -350, "--json")
    assert code == 0
    payload = json.loads(out)
    assert payload["best"] is not None and len(payload["solutions"]) == 4


def test_unreachable_exits_1():
    code, out, _ = run("solve", "--pose", 5000, 0, 600, 0, 0, 0, "--json")
    assert code == 1
    assert json.loads(out)["status"] == "unreachable"


def test_yaml_path_as_robot(tmp_path):
    source = (ROOT / "config" / "robots" / "er50.yaml").read_text()
    path = tmp_path / "copy.yaml"
    path.write_text(source.replace("name: ER50-C20", "name: copy"))
    code, out, _ = run("fk", "--robot", path, "--joints", 0, -90, 180, 0, 0, 0)
    assert code == 0 and "1443.500" in out


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (("fk", "--joints", 1, 2), "expected 6 values, got 2"),
        (("fk", "--joints", 1, 2, 3, "x", 5, 6), "'x' is not a number"),
        (("solve", "--pose", 1000, 0, 1000, 0, "nan", 0), "'nan' is not a finite number"),
        (("solve", "--pose", 1000, 0, "inf"), "'inf' is not a finite number"),
        (("solve", "--pose", 1000, 0), "takes X Y Z [mm] ROLL PITCH YAW [deg], got 2"),
        (("solve", "--robot", "leg", "--pose", 1, 2, 3, 4, 5, 6), "takes X Y Z [mm], got 6"),
        (("fk", "--robot", "kuka", "--joints", 0), "unknown robot 'kuka'"),
        (("fly",), "invalid choice: 'fly'"),
        ((), None),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, expected):
    if not args:
        args = ("fk",)  # a command without its required arguments
        expected = "--joints"
    code, out, err = run(*args)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0]
    assert "Traceback" not in err


def test_broken_robot_file_exits_2(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: [unclosed\n")
    code, _, err = run("fk", "--robot", path, "--joints", 0)
    assert code == 2 and "not valid YAML" in err and len(err.strip().splitlines()) == 1


def test_an_internal_error_is_one_line_and_exit_3(monkeypatch, capsys):
    import main
    from cli import kinematics_commands

    def broken(args):
        raise RuntimeError("a bug")

    monkeypatch.setattr(kinematics_commands, "run_robots", broken)
    assert main.main(["robots"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: internal error (RuntimeError: a bug)")
