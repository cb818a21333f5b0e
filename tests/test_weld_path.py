"""Path files and the check before a replay."""

from pathlib import Path

import numpy as np
import pytest

from errors import DataFileError, InputError
from programs.weld_path import check_path, load_path_csv, parse_path_csv
from trajectory_planner import PlanStatus
from units import pose_from_operator

ROOT = Path(__file__).resolve().parent.parent
HEADER = "x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg"


def test_rows_comments_blank_lines_and_units(er50):
    text = f"""# a seam
{HEADER}

1400, -400, 600, 180, 0, 180   # first
# a comment between rows
1400, 400, 650, 180, 20, 170
"""
    waypoints = parse_path_csv(text, er50)
    assert len(waypoints) == 2
    assert np.allclose(waypoints[0], pose_from_operator([1400, -400, 600], [180, 0, 180]))
    assert np.allclose(waypoints[1], pose_from_operator([1400, 400, 650], [180, 20, 170]))


def test_missing_orientation_takes_the_first_waypoints(er50):
    text = f"{HEADER}\n1400,-400,600,180,10,180\n1400,0,600\n1400,400,600,,,\n"
    waypoints = parse_path_csv(text, er50)
    for waypoint in waypoints[1:]:
        assert np.allclose(waypoint[:3, :3], waypoints[0][:3, :3])
    assert np.allclose(waypoints[2][:3, 3], [1.4, 0.4, 0.6])


def test_position_only_file_takes_the_current_orientation(er50):
    current = er50.fk(er50.home)
    waypoints = parse_path_csv("x_mm,y_mm,z_mm\n1400,0,600\n", er50, reference_pose=current)
    assert np.allclose(waypoints[0][:3, :3], current[:3, :3])
    assert np.allclose(waypoints[0][:3, 3], [1.4, 0.0, 0.6])


def test_leg_paths_are_positions(leg):
    waypoints = parse_path_csv("x_mm,y_mm,z_mm\n0,0,-330\n60,0,-300\n", leg)
    assert [w.shape for w in waypoints] == [(3,), (3,)]
    assert np.allclose(waypoints[1], [0.06, 0.0, -0.3])


@pytest.mark.parametrize("body, expected", [
    (f"{HEADER}\n1400,0,600,180,0,180\n1400,abc,600,180,0,180\n",
     "row 2 (line 3), column y_mm: 'abc' is not a number"),
    (f"{HEADER}\n# comment\n\n1400,0,600,180,0\n",
     "row 1 (line 4): 5 values, expected 3 or 6"),
    (f"{HEADER}\n1400,0,600,180,0,180\n1400,0,600,nan,0,180\n",
     "row 2 (line 3), column roll_deg: 'nan' is not a finite number"),
    ("x_mm,y_mm,z_mm\n1400,0,600,180,0,180\n", "row 1 (line 2): 6 values, expected 3"),
    ("x,y,z\n1,2,3\n", "line 1: header 'x,y,z': unknown column 'x', 'y', 'z'; allowed: "
                        "x_mm, y_mm, z_mm and optionally all of roll_deg, pitch_deg, yaw_deg"),
    ("x_mm,y_mm,z_mm,X_MM\n1,2,3,4\n", "names x_mm more than once"),
    ("x_mm,y_mm,z_mm,speed\n1,2,3,4\n", "unknown column 'speed'"),
    ("x_mm,z_mm\n1,2\n", "lacks y_mm"),
    ("x_mm,y_mm,z_mm,yaw_deg\n1,2,3,4\n",
     "has yaw_deg without roll_deg, pitch_deg: give all three orientation columns or none"),
    (f"{HEADER}\n1400,0,600,180,,180\n", "row 1 (line 2): pitch_deg empty"),
    ("roll_deg,pitch_deg,yaw_deg,x_mm,y_mm,z_mm\n180,0,180\n",
     "row 1 (line 2): 3 values, expected 6"),
    (f"{HEADER}\r1400,0,600,180,0,180\r1400,abc,600,180,0,180\r",
     "row 2 (line 3), column y_mm"),  # old Mac line ends: lines counted as the editor does
    (f"{HEADER}\n1400,0,600,180,0,180\x0c# form feed is no line end\n1400,abc,600,180,0,180\n",
     "row 2 (line 3), column y_mm"),
    (f"{HEADER}\n", "no waypoints after the header"),
    ("# only a comment\n\n", "no header"),
])
def test_malformed_files_name_row_line_and_column(er50, body, expected):
    with pytest.raises(InputError) as error:
        parse_path_csv(body, er50, source="seam.csv")
    assert expected in str(error.value)
    assert str(error.value).startswith("seam.csv")


def test_columns_by_name_in_any_order_and_case(er50):
    text = "Yaw_Deg, z_mm, ROLL_DEG, x_mm, pitch_deg, y_mm\n180, 600, 170, 1400, 5, -400\n"
    (waypoint,) = parse_path_csv(text, er50)
    assert np.allclose(waypoint, pose_from_operator([1400, -400, 600], [170, 5, 180]))
    (position,) = parse_path_csv("z_mm,y_mm,x_mm\n600,-400,1400\n", er50)
    assert np.allclose(position[:3, 3], [1.4, -0.4, 0.6])


def test_a_byte_order_mark_is_dropped(er50, tmp_path):
    # Excel's "CSV UTF-8" starts the file with EF BB BF, and ends lines with CRLF.
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbf" + f"{HEADER}\r\n1400,-400,600,180,0,180\r\n".encode())
    (waypoint,) = load_path_csv(path, er50)
    assert np.allclose(waypoint, pose_from_operator([1400, -400, 600], [180, 0, 180]))
    (again,) = parse_path_csv("\ufeff" + f"{HEADER}\n1400,-400,600,180,0,180\n", er50)
    assert np.allclose(again, waypoint)


def test_invalid_start_joints_name_no_row(er50):
    waypoints = parse_path_csv(f"{HEADER}\n1400,-400,600,180,0,180\n1400,0,600,180,0,180\n",
                               er50)
    check = check_path(er50, waypoints, np.deg2rad([0, 0, 60, 0, 0, 0]), 0.05)
    assert check.status is PlanStatus.INVALID and check.failed_row is None


def test_leg_file_with_orientation_is_refused(leg):
    with pytest.raises(InputError, match="positions only"):
        parse_path_csv(f"{HEADER}\n0,0,-330,0,0,0\n", leg)


def test_unreadable_file_is_a_data_file_error(er50, tmp_path):
    with pytest.raises(DataFileError, match="missing.csv: does not exist"):
        load_path_csv(tmp_path / "missing.csv", er50)


def test_unreachable_middle_waypoint_reports_its_row(er50):
    text = f"{HEADER}\n1400,-400,600,180,0,180\n3000,0,600,180,0,180\n1400,400,600,180,0,180\n"
    waypoints = parse_path_csv(text, er50)
    check = check_path(er50, waypoints, er50.home, 0.05)
    assert check.status is PlanStatus.UNREACHABLE
    assert check.failed_row == 2 and check.plan is None
    assert check.message.startswith("Row 2: The target is out of reach")


def test_waypoint_outside_the_joint_ranges_reports_its_row(er50):
    # Torch down close above the base: reachable in space, but only with joints out of range.
    text = f"{HEADER}\n1400,-400,600,180,0,180\n1400,0,600,180,0,180\n1000,0,1200,180,0,180\n"
    check = check_path(er50, parse_path_csv(text, er50), er50.home, 0.05)
    assert check.status is PlanStatus.JOINT_LIMITS and check.failed_row == 3
    assert "outside its range" in check.message


def test_infeasible_path_reports_the_row_it_cannot_reach(er50):
    text = f"{HEADER}\n1400,-400,600,180,0,0\n1400,0,600,180,10,0\n1400,400,600,180,0,0\n"
    check = check_path(er50, parse_path_csv(text, er50), er50.home, 0.05)
    assert check.status is PlanStatus.JOINT_LIMITS and check.failed_row == 3
    assert check.plan is not None and check.plan.fraction == pytest.approx(0.5)


@pytest.mark.parametrize("robot, name, speed", [("er50", "er50_weld_seam.csv", 0.02),
                                                ("leg", "leg_foot_path.csv", 0.1)])
def test_shipped_example_paths_are_feasible(request, robot, name, speed):
    model = request.getfixturevalue(robot)
    waypoints = load_path_csv(ROOT / "config" / "paths" / name, model)
    check = check_path(model, waypoints, model.home, speed)
    assert check.ok, check.message
    assert check.failed_row is None and check.plan.fraction == 1.0
