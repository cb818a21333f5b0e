"""A one-shot ``main.py solve`` of a closed-form robot runs its IK in the robot's compiled C
export: no numba or llvmlite module in the process, under 80 MB resident (issue 21 item 6),
and the numba kernels' answer, to the digit; without a compiler the numba kernels serve."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from cli_run import ROOT
from robot_files import offset_wrist_joints, ur5_joints, write_robot

from cli import kinematics_commands
from cli.kinematics_commands import current_joints, parse_target, solve_payload
from kinematics.c_export import library
from robot_model import load_robot

LEAN_BYTES = 80 * 2**20
NUMBA = ("numba", "llvmlite")

# The CLI in a child: its exit code, output, peak resident memory (VmHWM: its own, not the
# forking parent's, see tests/measured_run.py) and every module it imported.
_CHILD = r"""
import contextlib, io, json, sys
sys.path.insert(0, sys.argv[1])
import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = main.main(json.loads(sys.argv[2]))
status = open("/proc/self/status").read()
peak = int(status.split("VmHWM:")[1].split()[0]) * 1024
print(json.dumps({"code": code, "out": out.getvalue(), "peak_bytes": peak,
                  "modules": sorted(sys.modules)}))
"""

# robot: (--pose, --current or None)
SHIPPED = {
    "er50": ([1443.5, 0, 1663, 0, 90, 0], [0, -60, 170, 0, 60, 0]),
    "leg": ([0, 0, -350], None),
}
UR5_POSE = [400, 100, 300, 180, 0, 0]


def solve_argv(robot, pose, current, json_out=True) -> list[str]:
    argv = ["solve", "--robot", str(robot), "--pose", *map(str, pose)]
    argv += ["--current", *map(str, current)] if current else []
    return argv + (["--json"] if json_out else [])


def solve_in_child(argv, cache, path=None) -> dict:
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    if path is not None:
        env["PATH"] = path
    done = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT), json.dumps(argv)],
                          capture_output=True, text=True, cwd=ROOT, timeout=180, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    report["top"] = {name.split(".")[0] for name in report["modules"]}
    return report


def numba_json(robot, pose, current) -> dict:
    """``solve --json`` of the numba kernels (a model without ik_in_c), ``ik_code`` aside."""
    model = load_robot(robot, toolbox=False)
    result = model.ik(parse_target(model, pose), current_joints(model, current))
    return json.loads(json.dumps(solve_payload(result)))


def numba_text(robot, pose, current, monkeypatch, capsys) -> str:
    """``solve``'s text as the numba kernels give it: the command itself, its model loaded
    without ik_in_c."""
    loader = kinematics_commands.load_robot_arg
    monkeypatch.setattr(kinematics_commands, "load_robot_arg",
                        lambda args, toolbox=True, ik_in_c=False: loader(args, toolbox))
    import main

    capsys.readouterr()
    main.main(solve_argv(robot, pose, current, json_out=False))
    return capsys.readouterr().out


def without_code(answer: dict) -> dict:
    return {key: value for key, value in answer.items() if key != "ik_code"}


@pytest.fixture(scope="module")
def ur5_file(tmp_path_factory):
    return write_robot(tmp_path_factory.mktemp("robots"), "ur5", ur5_joints(), convention="dh",
                       home_deg=[0, -90, 90, 0, 90, 0])


def cases(ur5_file):
    return {**SHIPPED, ur5_file: (UR5_POSE, None)}


@pytest.mark.parametrize("robot", [*SHIPPED, "ur5 file"])
def test_a_closed_form_solve_loads_no_numba_and_stays_lean(robot, ur5_file, tmp_path,
                                                           monkeypatch, capsys):
    robot = ur5_file if robot == "ur5 file" else robot
    pose, current = cases(ur5_file)[robot]
    report = solve_in_child(solve_argv(robot, pose, current), tmp_path)
    assert report["code"] == 0, report["out"]
    assert not report["top"] & set(NUMBA), sorted(report["top"] & set(NUMBA))
    assert report["peak_bytes"] <= LEAN_BYTES, f"{report['peak_bytes'] / 2**20:.1f} MB"
    answer = json.loads(report["out"])
    assert answer["ik_code"]["backend"] == "c", answer["ik_code"]
    assert without_code(answer) == numba_json(robot, pose, current)
    text = solve_in_child(solve_argv(robot, pose, current, json_out=False), tmp_path)
    assert text["out"] == numba_text(robot, pose, current, monkeypatch, capsys)


def test_another_robot_file_is_compiled_once_into_the_users_cache(ur5_file, tmp_path):
    first = solve_in_child(solve_argv(ur5_file, UR5_POSE, None), tmp_path)
    built = sorted((tmp_path / "er50-controller" / library.USER_CACHE_PART).iterdir())
    assert len(built) == 1 and built[0].suffix == ".so", built
    assert (built[0].stat().st_mode & 0o777) == 0o600
    assert str(built[0]) in json.loads(first["out"])["ik_code"]["reason"]
    stamp = built[0].stat().st_mtime_ns
    second = solve_in_child(solve_argv(ur5_file, UR5_POSE, None), tmp_path)
    assert built[0].stat().st_mtime_ns == stamp  # loaded, not built again
    assert first["out"] == second["out"]


def test_a_planted_link_in_the_cache_is_not_loaded_but_replaced(ur5_file, tmp_path):
    model = load_robot(ur5_file, toolbox=False)
    name = library.library_name(*library.sources(model))
    directory = tmp_path / "er50-controller" / library.USER_CACHE_PART
    directory.mkdir(parents=True, mode=0o700)
    (tmp_path / "er50-controller").chmod(0o700)
    elsewhere = tmp_path / "elsewhere.so"
    elsewhere.write_bytes(b"not a library")
    (directory / name).symlink_to(elsewhere)
    report = solve_in_child(solve_argv(ur5_file, UR5_POSE, None), tmp_path)
    assert json.loads(report["out"])["ik_code"]["backend"] == "c"
    assert not (directory / name).is_symlink()
    assert elsewhere.read_bytes() == b"not a library"


def test_without_a_compiler_the_numba_kernels_serve_and_say_why(ur5_file, tmp_path):
    report = solve_in_child(solve_argv(ur5_file, UR5_POSE, None), tmp_path,
                            path=str(tmp_path / "no-bin"))
    assert report["code"] == 0, report["out"]
    answer = json.loads(report["out"])
    assert answer["ik_code"]["backend"] == "numba"
    assert "no gcc on PATH" in answer["ik_code"]["reason"]
    assert "numba" in report["top"]
    assert without_code(answer) == numba_json(ur5_file, UR5_POSE, None)


def test_a_redundant_robot_keeps_numba(tmp_path):
    report = solve_in_child(solve_argv("panda", [400, 0, 500, 180, 0, 0], None), tmp_path)
    assert "numba" in report["top"]
    assert json.loads(report["out"])["ik_code"]["backend"] == "numba"


@pytest.mark.parametrize("robot", ["er50", "leg", "ur5 file", "offset wrist file"])
def test_the_c_library_gives_the_numba_kernels_solutions(robot, ur5_file, tmp_path,
                                                         monkeypatch):
    """Every solution, label, in-limit flag and count left out, on seeded poses inside and
    beyond the ranges, each listed from a seeded reference; and a batch's choice."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    if robot == "ur5 file":
        robot = ur5_file
    elif robot == "offset wrist file":
        robot = write_robot(tmp_path, "offset_wrist", offset_wrist_joints(), convention="dh")
    c_model = load_robot(robot, toolbox=False, ik_in_c=True)
    numba_model = load_robot(robot, toolbox=False)
    assert c_model._c_library is not None and numba_model._c_library is None
    rng = np.random.default_rng(2107)
    lower, upper = c_model.limits[:, 0], c_model.limits[:, 1]
    q = rng.uniform(lower - 0.5, upper + 0.5, size=(300, c_model.n))
    refs = rng.uniform(lower, upper, size=(300, c_model.n))
    poses = c_model.fk(q)
    targets = poses[:, :3, 3] if c_model.position_only else poses
    for target, ref in zip(targets, refs, strict=True):
        for respect_limits in (False, True):
            ours = c_model.ik_all_detailed(target, respect_limits=respect_limits, q_ref=ref)
            theirs = numba_model.ik_all_detailed(target, respect_limits=respect_limits,
                                                 q_ref=ref)
            np.testing.assert_array_equal(ours.q, theirs.q)
            np.testing.assert_array_equal(ours.labels, theirs.labels)
            np.testing.assert_array_equal(ours.within, theirs.within)
            np.testing.assert_array_equal(ours.left_out, theirs.left_out)
    batch_c = c_model.ik_batch(targets[:60], refs[0])
    batch_numba = numba_model.ik_batch(targets[:60], refs[0])
    assert batch_c.status == batch_numba.status and batch_c.message == batch_numba.message
    np.testing.assert_array_equal(batch_c.q, batch_numba.q)
    assert c_model.ik_method is numba_model.ik_method
