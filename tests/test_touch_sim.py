"""Touch sensing end to end on ``sim``: a displaced plate found by searches, then welded.

The scenes are built here (tests/touch_scenes.py): the plate's nominal pose is what the
program was taught on, its true pose (``actual``) what the simulation builds. The weld's
error is measured by the toolbox-independent model FK of the joints the sim was sent (the
trace, the export) against the scene's true joint line: it does not use the shift math."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from recording_reader import read_rosbags
from touch_scenes import (
    CELL,
    DOWN,
    joint_line,
    plate_scene,
    program,
    search,
    weld_line,
    write_scene,
)

from main import main

TORCH = CELL.tools["torch"]


def run(capsys, tmp_path, text, scene_path, *extra):
    path = tmp_path / "p.weld"
    path.write_text(text)
    trace, export = tmp_path / "trace.csv", tmp_path / "export.csv"
    code = main(["run", str(path), "--output", "sim", "--scene", scene_path, "--trace",
                 str(trace), "--export", str(export), "--json", *extra])
    out, err = capsys.readouterr()
    return code, json.loads(out), trace, export


def rows(path, skip_columns):
    with open(path) as handle:
        lines = [row for row in csv.reader(handle) if row and not row[0].startswith("#")]
    return np.array([[float(v) for v in row[skip_columns:]] for row in lines[1:]]), lines[1:]


@pytest.mark.parametrize("shift_mm, yaw_deg", [((3, -4, 2), 0.0), ((3, -4, 2), 2.0)])
def test_a_displaced_plate_is_found_and_welded_on_its_real_joint(capsys, er50, tmp_path,
                                                                 shift_mm, yaw_deg):
    text = program(with_yaw=yaw_deg != 0.0)
    scene_path = write_scene(tmp_path / "scene.json", shift_mm, yaw_deg)
    recording = tmp_path / "run.mcap"
    code, summary, trace, export = run(capsys, tmp_path, text, scene_path, "--record",
                                       str(recording))
    assert code == 0 and summary["status"] == "completed", summary
    found = [e for e in summary["events"] if e["kind"] == "search"]
    assert [e["name"] for e in found] == (["sz", "sx", "sx2", "sy"] if yaw_deg else
                                          ["sz", "sx", "sy"])
    if not yaw_deg:  # each search measures the shift along its direction (mm)
        assert [round(e["value"], 1) for e in found] == [-2.0, 3.0, -4.0]
    joints, traced = rows(trace, 2)
    lines = np.array([int(row[1]) for row in traced])
    tcp = np.array([(er50.fk(q) @ TORCH)[:3, 3] for q in np.radians(joints)])
    start, end = joint_line(plate_scene(shift_mm, yaw_deg))
    along = (end - start) / np.linalg.norm(end - start)
    weld = tcp[lines == weld_line(text)]
    assert len(weld) > 100
    offset = weld - start
    across = offset - np.outer(offset @ along, along)
    assert np.linalg.norm(across, axis=1).max() < 0.2e-3  # on the real joint line
    assert np.linalg.norm(weld[-1] - end) < 0.2e-3  # and ends where the real joint does
    # The export holds the samples as executed: the trace's joints, row for row.
    exported, _ = rows(export, 1)
    np.testing.assert_allclose(exported, joints, atol=1e-6)
    # The recording has each touch on /touch/found (read by rosbags), at its event's time.
    topics = read_rosbags(recording)
    touched = topics["/touch/found"]
    assert [m.name for _, m in topics["/events"] if m.hardware_id == "program"
            and any(v.key == "found_m" for v in m.values)] == [e["name"] for e in found]
    events = [t for t, m in topics["/events"] if any(v.key == "found_m" for v in m.values)]
    assert [t for t, _ in touched] == events
    assert all(m.header.frame_id == "base_link" for _, m in touched)


def test_no_contact_within_dist_is_an_error_at_the_search_line(capsys, er50, tmp_path):
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\nset do=gas value=1\n"
            f"movej p=[200, 100, 60, {DOWN}] speed=100%\n"
            + search("sz", "200, 100, 30", "0, 0, -1", 23) + "set do=gas value=0\n")
    # The nominal top (10 mm) is within the search, the true one (5 mm lower) is not.
    scene_path = write_scene(tmp_path / "scene.json", (0, 0, -5))
    code, summary, trace, _ = run(capsys, tmp_path, text, scene_path)
    assert code == 1 and summary["status"] == "not_found" and summary["line"] == 7
    assert summary["message"] == ("Line 7: search sz touched nothing within 23 mm; holding "
                                  "there with the arc off.")
    assert [e["kind"] for e in summary["events"]] == ["set"]  # the gas off never came
    joints, traced = rows(trace, 2)
    assert {int(row[1]) for row in traced} == {6, 7}
    # Held at the search's end: p 23 mm down, (1300 + 200, -300 + 100, 300 + 30 - 23) mm.
    held = (er50.fk(np.radians(joints[-1])) @ TORCH)[:3, 3]
    np.testing.assert_allclose(held, [1.5, -0.2, 0.307], atol=1e-5)


def test_after_a_shift_the_collision_model_has_the_part_where_it_was_found(capsys, er50,
                                                                         tmp_path):
    """The plate 20 mm further along x than taught; after the shift the torch goes down
    beside its -x face, 20 mm in front of it: where the nominal plate is. Checked against the
    nominal part the rest would collide (the nozzle inside it); the collision model moved by
    the shift lets it run, and the sim's real plate is not touched."""
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[80, 100, 60, {DOWN}] speed=100%\n"
            + search("sx", "80, 100, 5", "1, 0, 0", 50)
            + f"movel p=[80, 100, 5, {DOWN}]\nwobj table shift sx\n"
            + f"movel p=[80, 100, -8, {DOWN}]  # the nozzle 20 mm in front of the real face\n"
            + f"movel p=[80, 100, 60, {DOWN}]\n")
    scene_path = write_scene(tmp_path / "scene.json", (20, 0, 0))
    code, summary, trace, _ = run(capsys, tmp_path, text, scene_path)
    assert code == 0 and summary["status"] == "completed", summary
    assert [round(e["value"], 2) for e in summary["events"]] == [20.0]
    joints, traced = rows(trace, 2)
    lines = np.array([int(row[1]) for row in traced])
    low = (er50.fk(np.radians(joints[lines == 9][-1])) @ TORCH)[:3, 3]  # where it went down
    # By hand: the shifted table's (80, 100, -8) is the world's (1300 + 80 + 20, -200, 292).
    np.testing.assert_allclose(low, [1.4, -0.2, 0.292], atol=1e-4)
    from outputs.pybullet.collision import CollisionChecker
    from outputs.pybullet.urdf_source import urdf_for

    down = np.radians(joints[lines == 9][-1])
    with CollisionChecker(er50, urdf_for(er50, None, TORCH).path,
                          plate_scene((20, 0, 0))) as nominal:  # the taught pose collides
        assert "torch" in {link for link, _, _ in nominal.contacts_at(down)}


def test_a_search_that_meets_no_weldable_part_is_refused_before_anything_moves(
        capsys, tmp_path):
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[200, 100, 60, {DOWN}] speed=100%\n"
            + search("sz", "200, 100, 30", "0, 0, -1", 12))  # stops 8 mm above the top
    scene_path = write_scene(tmp_path / "scene.json")
    code, summary, trace, _ = run(capsys, tmp_path, text, scene_path)
    assert code == 1 and summary["status"] == "infeasible" and summary["line"] == 6
    assert summary["message"] == (
        f"Line 6: search sz meets no weldable part of the scene {scene_path} within 12 mm "
        "(the planner's model, which its touch is measured from); allowed a search toward a "
        "part marked weldable: true; nothing was executed.")
    assert not trace.exists()


@pytest.mark.parametrize("tilted, status, message", [
    ("nominal", "infeasible", "Line 6: search sz meets the taught plate 8.0 deg from square "
     "(the face's normal against the search's direction); allowed a search within 5 deg of "
     "square to the face it touches (the shift takes it square); nothing was executed."),
    ("actual", "failed", "Line 6: search sz meets the part 8.0 deg from square (the face's "
     "normal against the search's direction); allowed a search within 5 deg of square to the "
     "face it touches (the shift takes it square); holding there with the arc off."),
])
def test_a_search_not_square_to_its_face_is_refused(capsys, tmp_path, tilted, status,
                                                    message):
    """The plate's top turned 8 deg about x (the taught one, or the real one): the search
    straight down meets it 8 deg from square, so its shift would be wrong."""
    from touch_scenes import plate_file

    scene = plate_file()
    plate = scene["obstacles"][0]
    if tilted == "nominal":
        plate["rpy_deg"] = [8.0, 0, 0]
        plate["actual"]["rpy_deg"] = [8.0, 0, 0]
    else:
        plate["actual"]["rpy_deg"] = [8.0, 0, 0]
    scene_path = tmp_path / "scene.json"
    scene_path.write_text(json.dumps(scene))
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[200, 100, 60, {DOWN}] speed=100%\n"
            + search("sz", "200, 100, 30", "0, 0, -1", 30) + "wobj table shift sz\n"
            + f"movel p=[200, 100, 60, {DOWN}]\n")
    code, summary, trace, _ = run(capsys, tmp_path, text, str(scene_path))
    assert code == 1 and summary["status"] == status and summary["line"] == 6, summary
    assert summary["message"] == message
    assert [e["kind"] for e in summary["events"] if e["kind"] == "search"] == []


def test_a_move_that_drives_the_wire_into_the_part_is_refused_before_anything_moves(
        capsys, tmp_path):
    """The review's crash.weld: after the search, the torch goes down to 5 mm inside the
    taught plate's top (z 10 mm) and along it. Before, the whole wire link was exempt."""
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[200, 100, 60, {DOWN}] speed=100%\n"
            + search("sz", "200, 100, 40", "0, 0, -1", 35, 20)
            + f"movel p=[200, 100, 60, {DOWN}]\nmovel p=[150, 100, 5, {DOWN}] speed=50\n"
            + f"movel p=[250, 100, 5, {DOWN}] speed=50\nmovel p=[200, 100, 60, {DOWN}]\n")
    scene_path = write_scene(tmp_path / "scene.json", (0, 0, 20))
    code, summary, trace, _ = run(capsys, tmp_path, text, scene_path)
    assert code == 1 and summary["status"] == "infeasible" and summary["line"] == 8, summary
    assert "collides: wire_tip touches plate" in summary["message"]
    assert summary["message"].endswith("nothing was executed.")
    assert not trace.exists()


def test_six_searches_find_a_plate_moved_and_turned_about_three_axes(capsys, er50, tmp_path):
    """The 3-2-1 pattern on sim: the plate moved by (2, -3, 1.5) mm and turned (1, -1.5, 2)
    deg (roll, pitch, yaw about its centre) is found by six searches, and the weld lies on
    its real joint: FK of the joints traced against the scene's true joint line. Its faces
    lean toward the wire, which the side searches meet at the plate's top edge, 5 mm above
    the wire's tip: taken at the TCP that put 5 mm x tan(1.5 deg) = 0.13 mm into the shift
    (0.16 mm at the weld's end, measured), inside the goal's 0.2 mm; the point of the wire
    that touched (programs.touch) leaves under a micrometre, so the bound here is 20 um."""
    from touch_scenes import six_search_program

    shift_mm, rpy_deg = (2.0, -3.0, 1.5), (1.0, -1.5, 2.0)
    text = six_search_program()
    scene_path = write_scene(tmp_path / "scene.json", shift_mm, rpy_deg=rpy_deg)
    code, summary, trace, export = run(capsys, tmp_path, text, scene_path)
    assert code == 0 and summary["status"] == "completed", summary
    found = [e["name"] for e in summary["events"] if e["kind"] == "search"]
    assert found == ["z1", "z2", "z3", "x2", "x1", "y1"]
    joints, traced = rows(trace, 2)
    lines = np.array([int(row[1]) for row in traced])
    tcp = np.array([(er50.fk(q) @ TORCH)[:3, 3] for q in np.radians(joints)])
    start, end = joint_line(plate_scene(shift_mm, rpy_deg=rpy_deg))
    along = (end - start) / np.linalg.norm(end - start)
    weld = tcp[lines == weld_line(text)]
    assert len(weld) > 100
    offset = weld - start
    across = offset - np.outer(offset @ along, along)
    assert np.linalg.norm(across, axis=1).max() < 0.02e-3  # on the real joint line
    assert np.linalg.norm(weld[0] - start) < 0.02e-3  # from where the real joint starts
    assert np.linalg.norm(weld[-1] - end) < 0.02e-3  # to where it ends
