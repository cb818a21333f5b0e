"""A plate on the welding table for touch sensing: its program and its true joint line."""

from __future__ import annotations

import numpy as np

from outputs.scene import parse_scene
from programs.cell import load_cell

CELL = load_cell()  # config/cell.yaml: tool torch, wobj table at (1300, -300, 300) mm
TABLE = CELL.wobjs["table"]
# The plate in the table's frame [mm]: x 100..300, y 0..200, z 0..10; the joint to weld is
# its top edge along y at x = 100.
PLATE_CENTRE_MM = np.array([200.0, 100.0, 5.0])
PLATE_SIZE_MM = [200.0, 200.0, 10.0]
DOWN = "180, 0, 180"  # the torch straight down


def plate_file(shift_mm=(0, 0, 0), yaw_deg=0.0, rpy_deg=None) -> dict:
    """The scene file's content: the plate's nominal pose, and its true one moved by
    ``shift_mm`` and turned by ``yaw_deg`` about its centre's vertical (table axes = world),
    or by ``rpy_deg`` (roll, pitch, yaw) about its centre when given."""
    centre = (TABLE[:3, 3] * 1000 + PLATE_CENTRE_MM).tolist()
    actual = (np.array(centre) + shift_mm).tolist()
    turn = [0, 0, float(yaw_deg)] if rpy_deg is None else [float(a) for a in rpy_deg]
    return {"floor_z_mm": 0, "obstacles": [
        {"name": "plate", "shape": "box", "size_mm": PLATE_SIZE_MM, "xyz_mm": centre,
         "actual": {"xyz_mm": actual, "rpy_deg": turn}, "weldable": True}]}


def plate_scene(shift_mm=(0, 0, 0), yaw_deg=0.0, rpy_deg=None):
    return parse_scene(plate_file(shift_mm, yaw_deg, rpy_deg), "touch test")


def write_scene(path, shift_mm=(0, 0, 0), yaw_deg=0.0, rpy_deg=None) -> str:
    """The scene as a file (JSON is YAML)."""
    import json

    path.write_text(json.dumps(plate_file(shift_mm, yaw_deg, rpy_deg)))
    return str(path)


def joint_line(scene):
    """The true joint: two points [m] (world) of the plate's top edge at its -x face, at
    the weld's y = 20 and 180 mm of the table's frame (local y -80 and +80)."""
    plate = scene.obstacles[0]
    half = np.array(PLATE_SIZE_MM) / 2000
    return [(plate.true_pose @ [-half[0], y, half[2], 1.0])[:3] for y in (-0.08, 0.08)]


def search(name, at, direction, dist=30, speed=50):
    return (f"search {name} p=[{at}, {DOWN}] dir=[{direction}] dist={dist} speed={speed}\n")


def program(with_yaw: bool) -> str:
    """Three searches (top, -x face, -y face), a fourth on the -x face with the yaw, the
    shift, and the weld along the joint, in the shifted table frame."""
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[200, 100, 60, {DOWN}] speed=100%\n"
            + search("sz", "200, 100, 30", "0, 0, -1", 25)
            + f"movel p=[200, 100, 60, {DOWN}]\nmovel p=[80, 20, 60, {DOWN}]\n"
            + search("sx", "80, 20, 5", "1, 0, 0")
            + f"movel p=[80, 20, 5, {DOWN}]\n")
    names = "sz sx sy"
    if with_yaw:
        text += (f"movel p=[80, 180, 5, {DOWN}]\n" + search("sx2", "80, 180, 5", "1, 0, 0")
                 + f"movel p=[80, 180, 5, {DOWN}]\n")
        names += " sx2"
    text += (f"movel p=[80, -20, 60, {DOWN}]\nmovel p=[200, -20, 60, {DOWN}]\n"
             + search("sy", "200, -20, 5", "0, 1, 0")
             + f"movel p=[200, -20, 5, {DOWN}]\nmovel p=[200, -20, 60, {DOWN}]\n"
             + f"wobj table shift {names}\n"
             + f"movel p=[100, 20, 30, {DOWN}]\nmovel p=[100, 20, 10, {DOWN}] speed=50\n"
             + f"movel p=[100, 180, 10, {DOWN}] speed=50  # the weld\n"
             + f"movel p=[100, 180, 60, {DOWN}]\n")
    return text


def weld_line(text: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if "# the weld" in line)


def six_search_program() -> str:
    """The 3-2-1 pattern (docs/weld-programs.md, "Touch sensing"): three searches down onto
    the top (not on a line), two along +x onto the -x face (160 mm apart along it), one
    along +y onto the -y face; the shift with the six, and the weld along the joint. Each
    search's approach starts where the one before touched, moving away from that face."""
    def at(x, y, z):
        return f"movel p=[{x}, {y}, {z}, {DOWN}]\n"

    return (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[150, 40, 22, {DOWN}] speed=100%\n"
            + search("z1", "150, 40, 22", "0, 0, -1", 25, 100)
            + search("z2", "260, 60, 22", "0, 0, -1", 25, 100)
            + search("z3", "200, 160, 22", "0, 0, -1", 25, 100)
            + at(85, 160, 25)
            + search("x2", "85, 160, 5", "1, 0, 0", 25, 100)
            + search("x1", "85, 40, 5", "1, 0, 0", 25, 100)
            + at(85, -15, 5)
            + search("y1", "200, -15, 5", "0, 1, 0", 25, 100)
            + at(200, -20, 30)
            + "wobj table shift z1 z2 z3 x2 x1 y1\n"
            + at(100, 20, 25) + f"movel p=[100, 20, 10, {DOWN}] speed=100\n"
            + f"movel p=[100, 180, 10, {DOWN}] speed=100  # the weld\n"
            + at(100, 180, 40))
