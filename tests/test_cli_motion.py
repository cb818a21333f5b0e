"""``replay``, ``step`` and ``poses`` through main.main, as an operator types them."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from main import main
from programs.weld_path import load_path_csv
from robot_model import load_robot
from trajectory_planner import plan_path

ROOT = Path(__file__).resolve().parent.parent
SEAM = str(ROOT / "config" / "paths" / "er50_weld_seam.csv")
FOOT = str(ROOT / "config" / "paths" / "leg_foot_path.csv")
HEADER = "x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    return code, json.loads(out), err


def test_replay_plans_exports_and_plots(capsys, tmp_path, er50):
    export, plot = tmp_path / "seam.csv", tmp_path / "seam.png"
    code, summary, err = run_json(capsys, "replay", SEAM, "--robot", "er50", "--speed", "20",
                                  "--export", str(export), "--plot", str(plot))
    assert code == 0 and err == ""
    assert summary["status"] == "ok" and summary["fraction"] == 1.0
    assert summary["points"] == 5 and summary["failed_row"] is None
    execution = summary["execution"]
    assert execution["output"] == "none" and execution["executed"] is False
    assert execution["checked"] is True and execution["status"] == "checked"
    # The export is the planner's trajectory: t_s, then every joint in degrees, in order.
    expected = plan_path(er50, er50.home, load_path_csv(SEAM, er50), 0.02).trajectory
    with export.open() as file:
        rows = list(csv.reader(file))
    assert rows[0] == ["t_s"] + [f"{name}_deg" for name in er50.joint_names]
    table = np.array(rows[1:], dtype=float)
    assert len(table) == summary["samples"] == len(expected)
    assert np.allclose(table[:, 0], expected.times, atol=1e-6)
    assert np.allclose(table[:, 1:], np.rad2deg(expected.q), atol=1e-8)
    assert summary["duration_s"] == pytest.approx(expected.duration)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replay_text_output(capsys):
    code, out, _ = run(capsys, "replay", FOOT, "--robot", "leg", "--speed", "100")
    assert code == 0
    assert out.splitlines()[0].startswith("Path of 6 waypoints")
    assert "100.0 % of the path" in out


def test_replay_unreachable_middle_row_exits_1(capsys, tmp_path):
    path = tmp_path / "far.csv"
    path.write_text(f"{HEADER}\n1400,-400,600,180,0,180\n3000,0,600,180,0,180\n"
                    "1400,400,600,180,0,180\n")
    code, summary, _ = run_json(capsys, "replay", str(path), "--speed", "20")
    assert code == 1
    assert summary["status"] == "unreachable" and summary["failed_row"] == 2
    assert summary["samples"] == 0 and summary["execution"]["executed"] is False


def test_replay_with_a_repeated_waypoint(capsys, tmp_path):
    path = tmp_path / "repeat.csv"
    path.write_text("x_mm,y_mm,z_mm\n1400,0,600\n1400,0,600\n1400,100,600\n")
    code, summary, err = run_json(capsys, "replay", str(path), "--speed", "50")
    assert code == 0 and err == ""
    assert summary["status"] == "ok" and summary["fraction"] == 1.0 and summary["points"] == 3


def test_replay_infeasible_path_exits_1_and_exports_the_feasible_part(capsys, tmp_path):
    path = tmp_path / "wrist.csv"
    path.write_text(f"{HEADER}\n1400,-400,600,180,0,0\n1400,0,600,180,10,0\n"
                    "1400,400,600,180,0,0\n")
    export = tmp_path / "part.csv"
    code, summary, _ = run_json(capsys, "replay", str(path), "--speed", "50", "--allow-partial",
                                "--export", str(export))
    assert code == 1
    assert summary["status"] == "joint_limits" and summary["failed_row"] == 3
    assert summary["fraction"] == pytest.approx(0.5)
    lines = export.read_text().splitlines()
    assert lines[0] == "# partial: 50.0 % of the path, status joint_limits"
    assert len(lines) == summary["samples"] + 2
    # Still readable as CSV once '#' lines are skipped, as the project's path files are.
    rows = list(csv.reader(line for line in lines if not line.startswith("#")))
    assert rows[0][0] == "t_s" and len(rows) == summary["samples"] + 1


def test_replay_infeasible_path_export_without_allow_partial_is_marked(capsys, tmp_path):
    path = tmp_path / "wrist.csv"
    path.write_text(f"{HEADER}\n1400,-400,600,180,0,0\n1400,0,600,180,10,0\n"
                    "1400,400,600,180,0,0\n")
    export = tmp_path / "part.csv"
    code, summary, _ = run_json(capsys, "replay", str(path), "--speed", "50",
                                "--export", str(export))
    assert code == 1 and summary["execution"]["executed"] is False
    assert export.read_text().startswith("# partial: 50.0 % of the path, status joint_limits\n")


@pytest.mark.parametrize("argv, message", [
    (["--speed", "0"], "speed 0 mm/s: allowed 0 < speed"),
    (["--speed", "20", "--start-joints", "0", "0"], "--start-joints: expected 6 values"),
    (["--speed", "20", "--start-joints", "0", "0", "40", "0", "0", "0"], "joint_3 = 40.000 deg"),
    (["--speed", "20", "--rate", "0"], "rate 0 Hz"),
    (["--speed", "20", "--override", "150"], "--override 150 %"),
    (["--speed", "20", "--output", "moon"], "invalid choice: 'moon'"),
    (["--speed", "20", "--export", "/nonexistent/dir/x.csv"], "does not exist"),
])
def test_replay_bad_input_exits_2_with_one_line(capsys, argv, message):
    code, out, err = run(capsys, "replay", SEAM, *argv)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and message in err and err.count("\n") == 1


def test_replay_malformed_file_exits_2_naming_row_and_column(capsys, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(f"{HEADER}\n1400,-400,600,180,0,180\n1400,zero,600,180,0,180\n")
    code, _, err = run(capsys, "replay", str(path), "--speed", "20")
    assert code == 2
    assert "row 2 (line 3), column y_mm: 'zero' is not a number" in err


def test_step_for_the_leg(capsys, tmp_path):
    export = tmp_path / "step.csv"
    code, summary, _ = run_json(capsys, "step", "--robot", "leg", "--length", "100", "--height",
                                "40", "--duration", "1", "--steps", "2", "--export", str(export))
    assert code == 0 and summary["status"] == "ok" and summary["steps"] == 2
    # 2 steps of 1 s, plus half a stance (0.25 s) to the rear first and back at the end.
    assert summary["duration_s"] == pytest.approx(2.5)
    header = export.read_text().splitlines()[0]
    assert header == "t_s,hip_roll_deg,hip_pitch_deg,knee_pitch_deg"


def test_step_refuses_an_arm(capsys):
    code, _, err = run(capsys, "step", "--robot", "er50", "--length", "100", "--height", "40",
                       "--duration", "1")
    assert code == 2 and "is an arm" in err


def test_poses_commands_round_trip(capsys, tmp_path):
    store = ["--poses-file", str(tmp_path / "poses.json")]
    code, saved, _ = run_json(capsys, "poses", "save", "seam start", "--pose", "1400", "0", "600",
                              "180", "0", "180", *store)
    assert code == 0 and saved["tcp"]["xyz_mm"] == pytest.approx([1400, 0, 600], abs=1e-6)
    er50 = load_robot("er50")
    assert np.allclose(er50.fk(np.deg2rad(saved["joints_deg"]))[:3, 3], [1.4, 0, 0.6],
                       atol=1e-8)
    assert run(capsys, "poses", "save", "ready", "--joints", "0", "-60", "170", "0", "60", "0",
               *store)[0] == 0
    code, listed, _ = run_json(capsys, "poses", "list", *store)
    assert [p["name"] for p in listed] == ["seam start", "ready"]
    assert run(capsys, "poses", "rename", "ready", "ready 2", *store)[0] == 0
    code, shown, _ = run_json(capsys, "poses", "show", "ready 2", *store)
    assert code == 0 and shown["joints_deg"] == pytest.approx([0, -60, 170, 0, 60, 0])
    assert shown["tcp"]["xyz_mm"] == pytest.approx([1706.290, 0.0, 973.220], abs=1e-3)
    assert set(shown["tcp"]) == {"xyz_mm", "rpy_deg"}
    assert run(capsys, "poses", "delete", "seam start", *store)[0] == 0
    code, listed, _ = run_json(capsys, "poses", "list", *store)
    assert [p["name"] for p in listed] == ["ready 2"]
    code, _, err = run(capsys, "poses", "show", "seam start", *store)
    assert code == 2 and "no pose named 'seam start'" in err


def test_poses_are_per_robot(capsys, tmp_path):
    store = ["--poses-file", str(tmp_path / "poses.json")]
    assert run(capsys, "poses", "save", "stand", "--robot", "leg", "--joints", "0", "30", "-60",
               *store)[0] == 0
    code, listed, _ = run_json(capsys, "poses", "list", *store)
    assert listed == []
    code, listed, _ = run_json(capsys, "poses", "list", "--robot", "leg", *store)
    assert [p["name"] for p in listed] == ["stand"]


@pytest.mark.parametrize("argv, code, message", [
    (["save", "far", "--pose", "5000", "0", "600", "180", "0", "180"], 1, "out of reach"),
    (["save", "x" * 65, "--joints", "0", "-60", "170", "0", "60", "0"], 2, "allowed 1 to 64"),
    (["save", "bad", "--joints", "0", "0", "40", "0", "0", "0"], 2,
     "joint_3 = 40.000 deg (allowed 85 .. 250 deg)"),
    (["save", "both", "--joints", "0", "-60", "170", "0", "60", "0", "--current", "0", "-60",
      "170", "0", "60", "0"], 2, "--current goes with --pose only"),
    (["save", "n", "--joints", "0", "0"], 2, "expected 6 values"),
    (["rename", "nothing", "else"], 2, "no pose named 'nothing'"),
])
def test_poses_refusals(capsys, tmp_path, argv, code, message):
    got, _, err = run(capsys, "poses", *argv, "--poses-file", str(tmp_path / "p.json"))
    assert got == code and message in err


def test_poses_save_twice_needs_overwrite(capsys, tmp_path):
    argv = ["poses", "save", "p", "--joints", "0", "-60", "170", "0", "60", "0",
            "--poses-file", str(tmp_path / "p.json")]
    assert run(capsys, *argv)[0] == 0
    code, _, err = run(capsys, *argv)
    assert code == 2 and "already exists" in err
    assert run(capsys, *argv, "--overwrite")[0] == 0


def test_poses_corrupt_file_warns_and_keeps_a_backup(capsys, tmp_path):
    path = tmp_path / "poses.json"
    path.write_text("{ broken")
    code, out, err = run(capsys, "poses", "list", "--poses-file", str(path))
    assert code == 0 and "no poses saved" in out
    assert err.startswith("warning: pose file") and "left as it is" in err
    assert list(tmp_path.iterdir()) == [path]  # a listing moves nothing
    code, _, err = run(capsys, "poses", "save", "p", "--joints", "0", "-60", "170", "0", "60",
                       "0", "--poses-file", str(path))
    assert code == 0 and err.startswith("warning: pose file") and ".bak-" in err
    backups = list(tmp_path.glob("poses.json.bak-*"))
    assert len(backups) == 1 and backups[0].read_text() == "{ broken"


def test_poses_show_and_list_say_when_the_stored_tcp_no_longer_matches(capsys, tmp_path):
    path = tmp_path / "poses.json"
    store = ["--poses-file", str(path)]
    assert run(capsys, "poses", "save", "ready", "--joints", "0", "-60", "170", "0", "60", "0",
               *store)[0] == 0
    code, shown, err = run_json(capsys, "poses", "show", "ready", *store)
    assert code == 0 and err == "" and shown["tcp_changed"] is False
    # As if the tool had been changed in the robot file since the save: FK(joints) moves away.
    data = json.loads(path.read_text())
    data["robots"]["ER50-C20"]["ready"]["tcp"]["xyz_mm"][2] += 12.0
    path.write_text(json.dumps(data))
    code, shown, err = run_json(capsys, "poses", "show", "ready", *store)
    assert code == 0 and shown["tcp_changed"] is True
    assert err.startswith("warning: pose 'ready': its joints now reach a TCP 12.0 mm")
    code, out, err = run(capsys, "poses", "list", *store)
    assert code == 0 and "(TCP changed)" in out and "tool or base" in err
