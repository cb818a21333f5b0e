"""Scripting the CLI: fk and solve without the heavy imports, solve --file, serve --stdio.

Real processes where the contract is about a process (imports, stdin/stdout, exit
codes); the library (the full model, with the toolbox) is the reference the answers
must equal.
"""

from __future__ import annotations

import csv
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_run import run_main

from robot_model import IKStatus, load_robot
from units import pose_from_operator, pose_to_operator

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("roboticstoolbox", "spatialmath", "sympy", "matplotlib")


def modules_after(*argv) -> tuple[int, set[str]]:
    """Exit code of ``main.py ARGV`` run in a fresh interpreter, and the modules it imported."""
    code = ("import json, sys, main\n"
            f"code = main.main({list(map(str, argv))!r})\n"
            "sys.stdout.flush()\n"
            "print('\\nMODULES ' + json.dumps(sorted(sys.modules)), file=sys.stderr)\n"
            "sys.exit(code)\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    line = [x for x in done.stderr.splitlines() if x.startswith("MODULES ")][-1]
    return done.returncode, set(json.loads(line[len("MODULES "):]))


def top_level(modules) -> set[str]:
    return {name.split(".")[0] for name in modules}


def test_fk_imports_neither_the_toolbox_nor_numba():
    code, modules = modules_after("fk", "--joints", 0, -90, 180, 0, 0, 0)
    assert code == 0
    assert not top_level(modules) & {*HEAVY, "numba", "scipy", "aiohttp", "yaml_include"}


def test_solve_imports_no_toolbox():
    code, modules = modules_after("solve", "--pose", 1443.5, 0, 1663, 0, 90, 0)
    assert code == 0
    assert not top_level(modules) & set(HEAVY)
    # Not even scipy.linalg (13 MB): numba's BLAS probe is skipped (kernel_cache) and the
    # ER50's kernels call no LAPACK. numba itself imports scipy's top level.
    assert not {m for m in modules if m.startswith(("scipy.linalg", "scipy.optimize",
                                                    "scipy.stats"))}


def test_a_command_imports_only_its_module():
    import main

    registered = {}
    for module in main.COMMAND_MODULES:
        parser = main.ArgumentParser(prog="x")
        subparsers = parser.add_subparsers()
        __import__(module, fromlist=["register"]).register(subparsers)
        registered.update(dict.fromkeys(subparsers.choices, module))
    assert registered == main.COMMANDS


# ------------------------------------------------------------------ solve --file
def target_rows(model, count, seed=2):
    rng = np.random.default_rng(seed)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], (count, model.n))
    rows = []
    for pose in model.fk(q):
        xyz, rpy = pose_to_operator(pose)
        rows.append([*xyz, *rpy][: 3 if model.position_only else 6])
    return rows


def write_targets(path, rows, header="x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg"):
    lines = [header] if header else []
    lines += [",".join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def read_results(text):
    return list(csv.DictReader(io.StringIO(text)))


@pytest.mark.parametrize("name", ["er50", "leg"])
def test_solve_file_rows_are_the_librarys_and_meet_their_targets(tmp_path, name):
    model = load_robot(name)  # the full model, with the toolbox: the reference
    rows = target_rows(model, 200)
    header = "x_mm,y_mm,z_mm" if model.position_only else None  # a file without a header too
    path = write_targets(tmp_path / "targets.csv", rows, header)
    current = np.rad2deg(model.home) + 1.0
    run = run_main("solve", "--robot", name, "--file", path, "--current", *current)
    assert run.code in (0, 1), run.err
    results = read_results(run.out)
    assert [int(r["line"]) for r in results] == list(range(2 if header else 1, 201 + bool(header)))
    columns = [f"{joint}_deg" for joint in model.joint_names]
    for row, result in zip(rows, results, strict=True):
        target = pose_from_operator(row[:3], None if model.position_only else row[3:])
        reference = model.ik(target, np.deg2rad(current))
        assert result["status"] == reference.status.value
        if reference.status is IKStatus.UNREACHABLE:  # a batch does not measure by how much
            assert result["message"].startswith("The target is out of reach")
        else:
            assert result["message"] == reference.message
        assert int(result["solutions"]) == len(reference.solutions)
        if reference.q is None:
            assert all(result[c] == "" for c in columns)
            continue
        joints = np.deg2rad([float(result[c]) for c in columns])
        np.testing.assert_allclose(joints, reference.q, rtol=0, atol=1e-12)
        err_p, err_r = model.pose_errors(joints, target)  # the round trip, through the text
        assert err_p[0] <= 1e-9 and err_r[0] <= 1e-9
        assert result["configuration"] == reference.solutions[reference.best].configuration
        assert float(result["condition_number"]) == pytest.approx(reference.condition_number,
                                                                  rel=1e-5)


BAD_LINES = [
    ("1,2,3", "3 values; allowed 6: x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg"),
    ("1000,0,1000,0,nan,0", "pitch_deg is 'nan', not a number"),
    ("1000,0,1000,0,1_0,0", "pitch_deg is '1_0', not a number"),
    ("1e999,0,1000,0,0,0", "x inf mm: allowed -100000 <= x <= 100000 mm"),
    ("200000,0,1000,0,0,0", "x 200000 mm: allowed"),
    ("1000,0,1000,0,0,4000", "yaw 4000 deg: allowed -3600 <= yaw <= 3600 deg"),
    ("1000,0,1000,0,0," + "0" * 1200, "longer than 1000 characters"),
    ("1000,0,1000,0,0,\u00e9", "not ASCII text"),
    ("1000;0;1000;0;0;0", "1 values; allowed 6"),
]


def test_bad_lines_get_their_own_rows_and_the_rest_is_solved(tmp_path, er50):
    good = target_rows(er50, 3)
    lines = ["x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg", "# a comment", ""]
    lines += [",".join(repr(float(v)) for v in good[0])] + [text for text, _ in BAD_LINES]
    lines += [",".join(repr(float(v)) for v in good[1]), "5000,0,600,0,0,0"]
    path = tmp_path / "targets.csv"
    path.write_bytes("\n".join(lines).encode("utf-8") + b"\r\n")  # and a CRLF line end
    out = tmp_path / "out.csv"
    run = run_main("solve", "--file", path, "--out", out, "--json")
    assert run.code == 1, run.err  # some rows have no solution: the file is written anyway
    summary = json.loads(run.out)
    assert summary["statuses"] == {"bad_row": len(BAD_LINES), "unreachable": 1,
                                   **_counts(read_results(out.read_text()), "ok", "near_singular")}
    results = read_results(out.read_text())
    assert len(results) == len(BAD_LINES) + 3  # the header, comment and blank line are no rows
    assert [r["status"] for r in results[1:-2]] == ["bad_row"] * len(BAD_LINES)
    for result, (_, expected) in zip(results[1:-2], BAD_LINES, strict=True):
        assert result["message"].startswith(f"line {result['line']}: ") and \
            expected in result["message"], (result["message"], expected)
    assert results[0]["status"] in ("ok", "near_singular") and results[-2]["status"] in (
        "ok", "near_singular")
    assert results[-1]["status"] == "unreachable" and results[-1]["line"] == str(len(lines))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


def _counts(results, *statuses):
    found = {}
    for result in results:
        if result["status"] in statuses:
            found[result["status"]] = found.get(result["status"], 0) + 1
    return found


def test_solve_file_refuses_what_is_not_its_to_write(tmp_path):
    path = write_targets(tmp_path / "targets.csv", [[1443.5, 0, 1663, 0, 90, 0]])
    before = path.read_bytes()
    run_main("solve", "--file", path, "--out", path).assert_refused("is the file it reads")
    assert path.read_bytes() == before
    run_main("solve", "--file", path, "--out", tmp_path).assert_refused("not a regular file")
    run_main("solve", "--file", tmp_path / "none.csv").assert_refused("--file", "none.csv")
    run_main("solve", "--file", tmp_path / "none.csv", "--out", path).assert_refused(
        "--file", "none.csv")  # an --out that exists beside a --file that does not
    assert path.read_bytes() == before
    run_main("solve", "--pose", 1, 2, 3, "--out", tmp_path / "x.csv").assert_refused(
        "--out goes with --file")
    run_main("solve", "--file", path, "--json").assert_refused("--json with --file needs --out")
    run_main("solve", "--file", path, "--pose", 1, 2, 3).assert_refused("not allowed with")


def test_solve_file_rows_are_bounded(tmp_path, monkeypatch):
    from cli import solve_file

    monkeypatch.setattr(solve_file, "MAX_ROWS", 5)
    rows = [[1443.5, 0, 1663, 0, 90, 0]] * 6
    run = run_main("solve", "--file", write_targets(tmp_path / "t.csv", rows))
    run.assert_refused("more than 5 rows, the most allowed")
    assert run_main("solve", "--file", write_targets(tmp_path / "u.csv", rows[:5])).code == 0


def test_solve_file_reads_only_a_regular_file():
    done = subprocess.run([sys.executable, str(ROOT / "main.py"), "solve", "--robot", "leg",
                           "--file", "/dev/stdin"], input="0,0,-350\n", capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    # /dev/stdin is a pipe, not a regular file: refused as every input file is
    assert done.returncode == 2 and "FIFO" in done.stderr


# ------------------------------------------------------------------ serve --stdio
def serve(lines: list[bytes], robot="er50") -> tuple[int, list[dict], str]:
    done = subprocess.run([sys.executable, str(ROOT / "main.py"), "serve", "--stdio", "--robot",
                           robot], input=b"".join(line + b"\n" for line in lines),
                          capture_output=True, cwd=ROOT, timeout=120)
    answers = [json.loads(line) for line in done.stdout.decode().splitlines()]
    return done.returncode, answers, done.stderr.decode()


def request(**fields) -> bytes:
    return json.dumps(fields).encode()


MALFORMED = [
    (b"{not json", None, "not JSON"),
    (b"[1, 2, 3]", None, "a request is a JSON object with 'op' (allowed: fk, solve, plan)"),
    (b'{"id": 7, "op": "fkk"}', 7, 'op "fkk": allowed fk, solve, plan'),
    (b'{"id": 8}', 8, "op missing: allowed fk, solve, plan"),
    (b'{"id": "a", "op": "fk", "joints_deg": [1, 2]}', "a", "joints_deg must be a list of 6"),
    (b'{"id": 9, "op": "fk", "joints_deg": [0, 0, "90", 0, 0, 0]}', 9,
     "joints_deg[2] must be a number"),
    (b'{"id": 10, "op": "fk", "joints_deg": [0, 0, true, 0, 0, 0]}', 10, "must be a number"),
    (b'{"id": 11, "op": "fk", "joints_deg": [0, 0, 1e999, 0, 0, 0]}', 11, "finite number"),
    (b'{"id": NaN, "op": "fk"}', None, "NaN is not a JSON number"),
    (b'{"id": 12, "op": "fk", "joint_deg": []}', 12,
     "fk: unknown key 'joint_deg'; allowed: id, joints_deg, op"),
    (b'{"id": 13, "op": "solve"}', 13, "solve: key 'pose' is missing"),
    (b'{"id": 14, "op": "plan", "move": "movec"}', 14, 'move "movec": allowed movej, movel'),
    (b'{"id": 15, "op": "plan", "move": "movel", "goal_deg": [0, 0, 90, 0, 0, 0]}', 15,
     "movel takes pose [mm, deg] and speed_mm_s"),
    (b'{"id": 16, "op": "plan", "move": "movej", "goal_deg": [0, 0, 90, 0, 0, 0], '
     b'"override": 5}', 16, "override"),
    (b'{"id": 1e999, "op": "fk", "joints_deg": [0, -90, 180, 0, 0, 0]}', None,
     "id must be null, a string or a finite number, got inf"),
    (b'{"id": true, "op": "fk", "joints_deg": [0, -90, 180, 0, 0, 0]}', None,
     "id must be null, a string or a finite number, got true"),
    (b'{"id": [1], "op": "fk"}', None, "id must be null"),
    # the CLI's own bounds (fk --joints, solve --current)
    (b'{"id": 18, "op": "fk", "joints_deg": [1e300, -90, 180, 0, 0, 0]}', 18,
     "joints_deg[0] 1e+300 deg: allowed -3600 <= angle <= 3600 deg"),
    (b'{"id": 19, "op": "solve", "pose": [1443.5, 0, 1663, 0, 90, 0], '
     b'"current_deg": [0, -90, 0, 0, 0, 0]}', 19, "current_deg outside the joint ranges"),
    (b"\xff\xfe{}", None, "not JSON"),
    (b"[" * 100_000, None, "at most 65536 bytes"),
    (b'{"id": 17, "op": "fk", "joints_deg": [' + b"0, " * 30_000 + b"0]}", None,
     "at most 65536 bytes"),
]


def test_serve_answers_every_malformed_line_and_keeps_serving(er50):
    good = request(id="last", op="fk", joints_deg=[0, -90, 180, 0, 0, 0])
    code, answers, err = serve([line for line, _, _ in MALFORMED] + [b"", good])
    assert code == 0, err
    assert len(answers) == len(MALFORMED) + 1  # one answer per request line, blank skipped
    for answer, (line, request_id, expected) in zip(answers, MALFORMED, strict=False):
        assert answer["ok"] is False and answer["id"] == request_id, (line[:60], answer)
        assert expected in answer["error"], (line[:60], answer["error"])
    assert answers[-1]["ok"] is True and answers[-1]["id"] == "last"
    np.testing.assert_allclose(answers[-1]["xyz_mm"], [1443.5, 0, 1663], atol=1e-9)


def test_serve_answers_are_the_librarys(er50):
    rng = np.random.default_rng(8)
    q = rng.uniform(er50.limits[:, 0], er50.limits[:, 1], (20, 6))
    lines, targets = [], []
    for k, row in enumerate(q):
        lines.append(request(id=2 * k, op="fk", joints_deg=np.rad2deg(row).tolist()))
        xyz, rpy = pose_to_operator(er50.fk(row))
        targets.append(pose_from_operator(xyz, rpy))
        lines.append(request(id=2 * k + 1, op="solve", pose=[*xyz, *rpy],
                             current_deg=np.rad2deg(row).tolist()))
    goal = np.rad2deg(q[0]).tolist()
    lines.append(request(id="plan", op="plan", move="movej", goal_deg=goal, samples=True))
    code, answers, err = serve(lines)
    assert code == 0, err
    for k, row in enumerate(q):
        fk, solve = answers[2 * k], answers[2 * k + 1]
        assert fk["id"] == 2 * k and solve["id"] == 2 * k + 1
        xyz, rpy = pose_to_operator(er50.fk(row))
        np.testing.assert_allclose(fk["xyz_mm"], xyz, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fk["rpy_deg"], rpy, rtol=0, atol=1e-9)
        reference = er50.ik(targets[k], row)
        assert solve["status"] == reference.status.value and solve["best"] == reference.best
        assert solve["message"] == reference.message
        best = np.deg2rad(solve["solutions"][solve["best"]]["joints_deg"])
        np.testing.assert_allclose(best, reference.q, rtol=0, atol=1e-12)
        err_p, err_r = er50.pose_errors(best, targets[k])  # FK round trip through the JSON
        assert err_p[0] <= 1e-9 and err_r[0] <= 1e-9
    from trajectory_planner import plan_movej

    planned = plan_movej(er50, er50.home, q[0])
    answer = answers[-1]
    assert answer["status"] == planned.status.value and answer["message"] == planned.message
    assert answer["samples"] == len(planned.trajectory.times) == len(answer["joints_deg"])
    np.testing.assert_allclose(np.deg2rad(answer["joints_deg"]), planned.trajectory.q,
                               rtol=0, atol=1e-12)


def test_an_answer_that_cannot_be_encoded_is_an_error_line_not_the_end():
    from cli.serve_commands import _encoded

    line = json.loads(_encoded({"id": 3, "ok": True, "op": "fk", "xyz_mm": [math.nan]}))
    assert line["ok"] is False and line["id"] == 3 and "cannot be written as JSON" in line["error"]
    assert json.loads(_encoded({"id": math.inf, "ok": True}))["id"] is None


def test_fk_joints_are_bounded_as_pose_angles_are():
    run_main("fk", "--joints", "1e300", -90, 180, 0, 0, 0).assert_refused(
        "--joints[0] 1e+300 deg: allowed -3600 <= angle <= 3600 deg")


def test_serve_needs_stdio():
    run_main("serve").assert_refused("serve needs --stdio")


def test_numeric_rows_beyond_the_files_budget_are_said_not_dropped(tmp_path, monkeypatch):
    from cli import solve_file
    from robot_model import load_robot

    panda = load_robot("panda", toolbox=False)
    assert not panda.ik_method.closed_form
    xyz, rpy = pose_to_operator(panda.fk(panda.home))
    monkeypatch.setattr(solve_file, "NUMERIC_BUDGET_S", 0.0)  # spent after the first chunk
    monkeypatch.setattr(solve_file, "NUMERIC_CHUNK_ROWS", 2)
    out = tmp_path / "out.csv"
    path = write_targets(tmp_path / "t.csv", [[*xyz, *rpy]] * 5)
    run = run_main("solve", "--robot", "panda", "--file", path, "--out", out, "--json")
    assert run.code == 1, run.err  # rows not solved: not a success
    results = read_results(out.read_text())
    statuses = [r["status"] for r in results]
    assert set(statuses[:2]) <= {"ok", "near_singular"} and statuses[2:] == ["out_of_time"] * 3
    assert all("budget of 0 s was spent after 2 of 5 rows" in r["message"] for r in results[2:])
    assert json.loads(run.out)["statuses"]["out_of_time"] == 3
