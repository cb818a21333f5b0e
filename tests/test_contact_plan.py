"""The pre-check knows pressing: a ``contact force=`` segment's contact is planned.

The scene (built here): a weldable plate, its top at z = 500 mm, and a fixture that is not
weldable, a 20 mm block on the plate beside the pressed path. The robot carries the cell's
torch (``tool torch``, TCP 250 mm along the flange's z): its nozzle (radius 15 mm) ends
15 mm short of the wire's tip (outputs/pybullet/torch.py's STICKOUT_M). The programs press
straight down (dir [0, 0, -1]) along a 24 mm MoveL with the wire's tip on the surface.

Hand-derived expectations: pressed ``max_mm`` down, the nozzle's end is at
515 - max_mm mm. On the plate alone with max_mm = 10 it is at 505 mm, 5 mm clear of the
plate: accepted. With the default 20 mm it is at 495 mm, 5 mm into the plate: refused (the
torch, not the pressing wire). With the fixture's top at 508 mm and its near face 5 mm from
the wire's axis (under the nozzle's rim), the nominal path clears it (nozzle at 515 mm, the
wire 4.4 mm from its face) and the pressed one does not (nozzle at 505 mm, 3 mm into it).
"""

from __future__ import annotations

import numpy as np
from cli_run import run_main

from outputs.pybullet.urdf_source import urdf_for
from outputs.scene import parse_scene
from programs.cell import parse_cell
from programs.plan import plan_program, with_collision_check
from programs.resolve import resolve
from programs.syntax import parse_program

CELL = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}}}, "cell")
TORCH = CELL.tools["torch"]
PLATE = {"name": "plate", "shape": "box", "size_mm": [400, 450, 40],
         "xyz_mm": [1500, -25, 480], "weldable": True}
BESIDE = {"name": "fixture", "shape": "box", "size_mm": [100, 100, 8],
          "xyz_mm": [1555, -40, 504]}  # x 1505..1605, z 500..508: beside the path
APART = {"name": "fixture", "shape": "box", "size_mm": [100, 100, 40],
         "xyz_mm": [1500, -400, 480]}  # its top at z = 500, 400 mm from the plate's path


def press(y_mm=-50.0, z_mm=500.0, max_mm=10.0, length_mm=24.0):
    bound = "" if max_mm is None else f" max_mm={max_mm:g}"
    return (f"tool torch\nmovel p=[1500, {y_mm:g}, {z_mm:g}, 180, 0, 180] speed=50\n"
            f"contact force=50 dir=[0, 0, -1]{bound}\n"
            f"movel p=[1500, {y_mm + length_mm:g}, {z_mm:g}, 180, 0, 180] speed=30\n"
            "contact off\n")


def start(er50, y_mm, z_mm):
    pose = np.eye(4)
    pose[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    pose[:3, 3] = [1.5, y_mm / 1000, z_mm / 1000 + 0.02]
    return er50.ik(pose @ np.linalg.inv(TORCH), er50.home).q


def checked(er50, text, *obstacles, y_mm=-50.0, z_mm=500.0):
    program = resolve(parse_program(text, "press.weld"), "press.weld", er50, CELL)
    plan = plan_program(er50, program, start(er50, y_mm, z_mm))
    assert plan.ok, plan.message
    scene = parse_scene({"floor_z_mm": 0, "obstacles": list(obstacles)}, "test scene")
    return with_collision_check(er50, plan, scene, urdf_for(er50, None, TORCH).path)


def test_pressing_the_weldable_plate_is_planned_contact(er50):
    plan = checked(er50, press(), PLATE, APART)
    assert plan.ok, plan.message


def test_pressing_a_part_that_is_not_weldable_is_refused_naming_the_line_and_the_part(er50):
    plan = checked(er50, press(y_mm=-420), PLATE, APART, y_mm=-420)
    assert not plan.ok and plan.line == 3
    assert plan.message.startswith("Line 3: contact presses fixture"), plan.message
    assert "not marked weldable" in plan.message and "weldable: true" in plan.message
    assert "nothing was executed" in plan.message


def test_pressing_toward_nothing_within_max_mm_is_refused(er50):
    # 30 mm above the plate, 10 mm of reach: nothing to press
    plan = checked(er50, press(z_mm=530), PLATE, z_mm=530)
    assert not plan.ok and plan.line == 3
    assert "meets no part within 10 mm" in plan.message, plan.message


def test_the_arm_hitting_a_fixture_while_pressing_the_plate_is_refused(er50):
    plan = checked(er50, press(), PLATE, BESIDE)
    assert not plan.ok and plan.line == 4, plan.message  # the pressed move
    assert "pressed 10 mm along dir" in plan.message and "torch touches fixture" in \
        plan.message, plan.message
    # the nominal path alone clears it: the same program unpressed is accepted
    plain = press().replace("contact force=50 dir=[0, 0, -1] max_mm=10\n", "").replace(
        "contact off\n", "")
    assert checked(er50, plain, PLATE, BESIDE).ok


def test_the_torch_pressed_into_the_plate_itself_is_refused(er50):
    # the default max_mm 20 takes the nozzle (15 mm short of the tip) 5 mm into the plate
    plan = checked(er50, press(max_mm=None), PLATE, APART)
    assert not plan.ok and plan.line == 4
    assert "pressed 20 mm along dir" in plan.message and "torch touches plate" in \
        plan.message, plan.message


def test_the_cli_refuses_pressing_the_fixture_before_anything_moves(tmp_path, er50):
    import json

    (tmp_path / "s.json").write_text(json.dumps({"floor_z_mm": 0,
                                                 "obstacles": [PLATE, APART]}))
    (tmp_path / "p.weld").write_text("robot er50\n" + press(y_mm=-420))
    (tmp_path / "cell.json").write_text(json.dumps({"tools": {"torch": {"xyz_mm":
                                                                         [0, 0, 250]}}}))
    run = run_main("run", tmp_path / "p.weld", "--output", "sim", "--scene", tmp_path / "s.json",
                   "--cell", tmp_path / "cell.json", "--json",
                   "--start-joints", *np.degrees(start(er50, -420, 500)).round(6))
    summary = json.loads(run.out)
    assert run.code != 0 and summary["status"] == "infeasible", run.out + run.err
    assert summary["line"] == 4 and "contact presses fixture" in summary["message"]


def test_the_pressing_contact_is_allowed_along_the_pressed_segment_only(er50):
    # after contact off the wire 5 mm into the plate is a collision again (2 mm allowed)
    text = press() + "movel p=[1500, -26, 495, 180, 0, 180] speed=30\n"
    plan = checked(er50, text, PLATE)
    assert not plan.ok and plan.line == 6, plan.message
    assert "wire_tip touches plate" in plan.message


def test_a_pressed_path_programmed_into_the_part_is_refused(er50):
    # the pressed move's programmed end 5 mm inside the plate: the output's own check before
    # it streams would refuse it (2 mm allowed), so the pre-check does
    text = press().replace("[1500, -26, 500,", "[1500, -26, 495,")
    plan = checked(er50, text, PLATE)
    assert not plan.ok and plan.line == 4, plan.message
    assert "wire_tip touches plate" in plan.message
