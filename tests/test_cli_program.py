"""``run`` and ``convert``: weld programs from the command line, as an operator types them."""

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from main import main
from units import pose_to_operator

ROOT = Path(__file__).resolve().parent.parent
FILLET = str(ROOT / "config" / "programs" / "fillet.weld")
SEAM = str(ROOT / "config" / "paths" / "er50_weld_seam.csv")


def run_json(capsys, *argv):
    code = main([*argv, "--json"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if out else None), err


def near_home(er50, tmp_path, body: str) -> str:
    xyz, rpy = pose_to_operator(er50.fk(er50.home))

    def pose(dx=0.0, dy=0.0, dz=0.0):
        return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz,
                                                      *rpy)) + "]"

    path = tmp_path / "p.weld"
    path.write_text(body.format(a=pose(0, 40), b=pose(0, 0), wide=pose(0, 300),
                                far=pose(5000)))
    return str(path)


def test_the_fillet_example_runs_with_its_events_and_the_issue_fields(capsys, tmp_path):
    export = tmp_path / "fillet.csv"
    code, summary, err = run_json(capsys, "run", FILLET, "--export", str(export))
    assert code == 0 and err == ""
    assert set(summary) == {"status", "message", "line", "fraction", "duration_s", "events",
                            "cycle_time_s", "warnings", "pauses", "mode"}
    assert summary["warnings"] == []  # no zone of the example below half speed
    assert summary["status"] == "completed" and summary["line"] is None
    assert summary["fraction"] == 1.0
    assert summary["duration_s"] == pytest.approx(summary["cycle_time_s"])
    kinds = [(e["kind"], e["name"], e["value"]) for e in summary["events"]]
    assert kinds == [("set", "gas", 1), ("wait", "wait", 0.3), ("arc", "arc", 1),
                     ("arc", "arc", 0), ("set", "gas", 0)]
    times = [e["t_s"] for e in summary["events"]]
    assert times == sorted(times) and times[2] == pytest.approx(times[0] + 0.3)
    assert set(summary["events"][0]) == {"t_s", "line", "kind", "name", "value"}
    rows = np.loadtxt(export, delimiter=",", skiprows=1)
    assert rows[-1, 0] == pytest.approx(summary["cycle_time_s"], abs=0.011)


def test_convert_turns_the_seam_into_a_program_that_runs_like_replay(capsys, tmp_path):
    out = tmp_path / "seam.weld"
    assert main(["convert", SEAM, "--out", str(out), "--speed", "20"]) == 0
    capsys.readouterr()
    text = out.read_text()
    assert text.count("movel") == 4 and text.count("movej") == 1 and "speed 20" in text
    code, summary, _ = run_json(capsys, "run", str(out))
    assert code == 0 and summary["status"] == "completed"
    main(["replay", SEAM, "--speed", "20", "--json"])
    replay = json.loads(capsys.readouterr().out)
    # The program's MoveJ runs at 50 %; its linear part is replay's path, stop for stop.
    assert summary["cycle_time_s"] > replay["duration_s"] - 1.0


def test_an_infeasible_line_is_named_and_nothing_runs(capsys, er50, tmp_path):
    program = near_home(er50, tmp_path, "set do=clamp value=1\nmovel p={a}\nmovel p={far}\n")
    code, summary, _ = run_json(capsys, "run", program)
    assert code == 1 and summary["status"] == "infeasible" and summary["line"] == 3
    assert summary["events"] == [] and summary["duration_s"] == 0.0
    code, summary, _ = run_json(capsys, "run", program, "--allow-partial")
    assert code == 1 and summary["status"] == "infeasible"
    assert [e["line"] for e in summary["events"]] == [1]
    assert summary["line"] == 3 and summary["duration_s"] > 0


def test_a_waitdi_that_times_out_stops_at_its_line(capsys, er50, tmp_path):
    program = near_home(er50, tmp_path, "movel p={a}\nwaitdi di=part value=1 timeout=1.5\n"
                                        "movel p={b}\n")
    code, summary, _ = run_json(capsys, "run", program)
    assert code == 1 and summary["status"] == "timed_out" and summary["line"] == 2
    assert "timed out after 1.5 s" in summary["message"]
    code, summary, _ = run_json(capsys, "run", program, "--input", "part=1")
    assert code == 0 and summary["status"] == "completed"


def test_from_line_and_step(capsys, er50, tmp_path, monkeypatch):
    program = near_home(er50, tmp_path, "movel p={a}\nset do=a value=1\nmovel p={b}\n"
                                        "set do=b value=1\n")
    code, summary, _ = run_json(capsys, "run", program, "--from-line", "3")
    assert code == 0 and [e["line"] for e in summary["events"]] == [4]
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n\nq\n"))
    code, summary, err = run_json(capsys, "run", program, "--step")
    assert code == 1 and summary["status"] == "stopped" and summary["line"] == 3
    assert [e["line"] for e in summary["events"]] == [2]
    assert err.count("Enter runs it") == 3


def test_step_asks_before_every_instruction_of_a_blended_group(capsys, er50, tmp_path,
                                                              monkeypatch):
    """Three moves blended by zones are one motion when run, three steps when stepped."""
    program = near_home(er50, tmp_path, "zone 20\nmovel p={a}\nmovel p={b}\nmovel p={wide}\n")
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n\n\n"))
    code, summary, err = run_json(capsys, "run", program, "--step")
    assert code == 0 and summary["status"] == "completed", err
    assert [line.split(":")[0] for line in err.splitlines() if "Enter runs it" in line] == [
        "line 2", "line 3", "line 4"]


@pytest.mark.parametrize(("argv", "says"), [
    (["--input", "part=2"], "allowed NAME=0 or NAME=1"),
    (["--from-line", "99"], "--from-line 99"),
    (["--robot", "leg"], "allowed an arm with a full TCP pose"),
])
def test_bad_arguments_are_one_line_and_exit_2(capsys, argv, says):
    code = main(["run", FILLET, *argv])
    _, err = capsys.readouterr()
    assert code == 2 and says in err and err.count("\n") == 1


def test_the_contract_in_a_real_process(tmp_path):
    """Exit 2, one line on stderr naming file, line and column, no traceback."""
    bad = tmp_path / "bad.weld"
    bad.write_text("speed 100\nmovel p=[1, 2, 3] zone=5\n")
    done = subprocess.run([sys.executable, "main.py", "run", str(bad)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert f"{bad}:2:9: found 3 values [1, 2, 3]; allowed [x, y, z," in done.stderr


def test_sim_runs_a_short_program_in_real_time_with_its_events(capsys, er50, tmp_path):
    program = near_home(er50, tmp_path, "movel p={a} speed=200\narc on schedule=2\n"
                                        "wait 0.2\narc off\nmovel p={b} speed=200\n")
    code, summary, err = run_json(capsys, "run", program, "--output", "sim")
    assert code == 0, err
    assert summary["status"] == "completed"
    events = summary["events"]
    assert [(e["kind"], e["value"]) for e in events] == [("arc", 2), ("wait", 0.2), ("arc", 0)]
    # Real time: the events happen when the motions before them have been played.
    assert events[2]["t_s"] - events[0]["t_s"] == pytest.approx(0.2, abs=0.05)
    assert summary["duration_s"] >= summary["cycle_time_s"] - 0.05


def test_the_pre_check_finds_a_collision_anywhere_before_anything_moves(capsys, er50, tmp_path):
    xyz, _ = pose_to_operator(er50.fk(er50.home))
    scene = tmp_path / "block.yaml"
    scene.write_text("floor_z_mm: 0\nobstacles:\n  - {name: block, shape: box, "
                     f"size_mm: [80, 80, 80], xyz_mm: [{xyz[0]:.1f}, {xyz[1] + 150:.1f}, "
                     f"{xyz[2]:.1f}]}}\n")
    program = near_home(er50, tmp_path, "movel p={a}\nset do=x value=1\nmovel p={wide}\n")
    code, summary, _ = run_json(capsys, "run", program, "--output", "sim", "--scene", str(scene))
    assert code == 1 and summary["status"] == "infeasible" and summary["line"] == 3
    assert "collides" in summary["message"] and "block" in summary["message"]
    assert summary["events"] == []  # nothing ran, not even the first move's event


def test_plot_and_export_of_a_program(capsys, tmp_path):
    plot = tmp_path / "fillet.png"
    code, summary, _ = run_json(capsys, "run", FILLET, "--plot", str(plot))
    assert code == 0 and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_program_of_events_only_runs_on_an_output(capsys, tmp_path):
    program = tmp_path / "events.weld"
    program.write_text("set do=x value=1\nwait 0.1\narc on\narc off\n")
    code, summary, err = run_json(capsys, "run", str(program), "--output", "sim")
    assert code == 0, err
    assert [(e["kind"], e["value"]) for e in summary["events"]] == [
        ("set", 1), ("wait", 0.1), ("arc", 1), ("arc", 0)]


@pytest.mark.parametrize("body, line, found", [
    ("movel p={a}\narc on\nmovel p={b}\n", 2, "an 'arc on' that no 'arc off' follows"),
    ("arc on schedule=2\nmovel p={a}\narc on schedule=3\nmovel p={b}\n", 1,
     "an 'arc on' that no 'arc off' follows"),
    ("arc on\nmovel p={a}\nmovej p={b}\narc off\n", 3,
     "movej while the arc is on (struck at line 1)"),
])
def test_the_arc_is_checked_before_anything_moves(capsys, tmp_path, er50, body, line, found):
    """A program that would end with the torch burning, or leave the seam with a joint move
    under the arc, is refused at its line: one line, exit 2, nothing planned or moved."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    a = "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + 100, xyz[2], *rpy)) + "]"
    b = "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + 100, xyz[2] - 50, *rpy)) + "]"
    program = tmp_path / "arc.weld"
    program.write_text(body.format(a=a, b=b))
    code = main(["run", str(program), "--output", "sim"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert f"arc.weld:{line}:1: found {found}" in err


def measured_corner(er50, tmp_path, zone_mm=5) -> str:
    """A 90 degree corner at 250 mm/s whose 5 mm zone the ER50 takes at 46 % of the speed."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    corner, end = xyz + [0, 200, 0], xyz + [-200, 200, 0]
    path = tmp_path / "corner.weld"
    path.write_text("".join(f"movel p=[{', '.join(f'{v:.4f}' for v in (*p, *rpy))}] speed=250"
                            f"{f' zone={zone_mm}' if p is corner else ''}\n"
                            for p in (corner, end)))
    return str(path)


def test_a_zone_below_half_speed_is_a_warning_before_the_run_and_in_the_summary(
        capsys, er50, tmp_path):
    program = measured_corner(er50, tmp_path)
    code, summary, err = run_json(capsys, "run", program)
    assert code == 0 and summary["status"] == "completed"  # a warning, not a refusal
    (warning,) = summary["warnings"]
    assert warning["kind"] == "slow_zone" and warning["line"] == 1
    assert warning["zone_mm"] == pytest.approx(5) and 0.40 < warning["share"] < 0.50
    assert warning["programmed_mm_s"] == pytest.approx(250)
    assert warning["lowest_mm_s"] == pytest.approx(warning["share"] * 250, rel=1e-3)
    assert warning["zone_for_half_mm"] > 5 and warning["speed_for_zone_mm_s"] < 250
    assert err == f"warning: {warning['message']}\n"
    assert "1 zone(s) below half the programmed speed (line(s) 1)" in summary["message"]
    code = main(["run", program])
    out, err = capsys.readouterr()
    assert code == 0 and err.startswith("warning: Line 1: the 5 mm zone is taken at ")
    assert "warnings: 1 zone(s) below half the programmed speed, at line(s) 1" in out
    code, summary, err = run_json(capsys, "run", measured_corner(er50, tmp_path, 20))
    assert code == 0 and summary["warnings"] == [] and err == ""


@pytest.mark.parametrize("middle, warned", [
    ("movel p={a} zone=10\narc on schedule=2\n", False),  # blends: an event at the corner
    # the robot stops with the arc on (the set runs between motions)
    ("movel p={a} zone=10\narc on schedule=2\nset do=x value=1\n", True),
    ("movel p={a}\narc on schedule=2\n", False),  # fine: it stops there anyway
    ("movel p={a} zone=10\narc off\narc on schedule=2\n", False),  # out, then struck anew
])
def test_a_schedule_change_that_cannot_blend_is_a_warning(capsys, er50, tmp_path, middle,
                                                          warned):
    program = near_home(er50, tmp_path, "speed 100\narc on schedule=1\n" + middle
                        + "movel p={b}\narc off\n")
    code, summary, err = run_json(capsys, "run", program)
    assert code == 0 and summary["status"] == "completed", err
    stops = [w for w in summary["warnings"] if w["kind"] == "schedule_stop"]
    assert bool(stops) is warned and ("the schedule change stops the robot" in err) is warned
    if warned:
        assert stops[0]["move_line"] == 3 and stops[0]["zone_mm"] == 10.0
