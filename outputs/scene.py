"""Scene files: the floor and the obstacles around a robot, for collision checks.

An operator file, so in millimetres and degrees (``config/scenes/*.yaml``)::

    floor_z_mm: 0            # height of the floor; null for none
    obstacles:
      - {name: table, shape: box, size_mm: [1000, 800, 750], xyz_mm: [1700, 0, 375]}
      - {name: post, shape: cylinder, radius_mm: 60, length_mm: 2000, xyz_mm: [0, 1500, 1000]}
      - {name: lamp, shape: sphere, radius_mm: 100, xyz_mm: [0, -1200, 2200]}

Positions are the shape's centre in the robot's world frame (``base_link``);
``rpy_deg`` (optional) turns it, a cylinder's axis is its local z. A part that is
not where the program was taught carries its true pose as well::

      - {name: plate, shape: box, size_mm: [300, 200, 10], xyz_mm: [1400, 0, 505],
         actual: {xyz_mm: [1403, -4, 507], rpy_deg: [0, 0, 2]}, weldable: true}

``xyz_mm``/``rpy_deg`` stay the nominal pose: the planner's collision model
uses it (and what touch sensing found); the simulation builds the body at
``actual`` (default: the nominal pose). ``weldable: true`` marks a workpiece the
torch's wire tip may touch (touch sensing, the weld itself): that contact is
allowed (outside a search at most WIRE_PENETRATION_M deep,
:mod:`outputs.pybullet.collision`), every other contact with it stays a
collision. A part the tool may press on (``contact force=`` in a weld program) is
compliant in the simulation: ``compliance: {stiffness_n_per_mm: 100,
damping_n_s_per_mm: 2}`` sets PyBullet's contact stiffness and damping on its
body (``changeDynamics``; stiffness within COMPLIANCE_STIFFNESS_N_PER_MM, damping
within COMPLIANCE_DAMPING_N_S_PER_MM, both required). Without it a part is as
stiff as PyBullet makes it. Only the tool link the contact presses with may be in
a compliant part while ``contact`` is on, no deeper than the law's ``max_mm``
(:mod:`outputs.pybullet.contact_watch`). Obstacles and seams each have a
name of their own (a string; default ``obstacle_N``/``seam_N``): parts are keyed by it. Loading
validates every key and raises DataFileError naming the file and the key.
A ``seams:`` section holds curved seams, grooves along polylines
(:mod:`outputs.seams`): built in the simulation for a seam sensor's rays, and
plates to the collision checks (only the wire's tip may be in them).
Without a scene file, and in a scene file without ``floor_z_mm``, an arm
stands on a floor at z = 0 and a leg (whose world frame is its hip) has no
floor; ``floor_z_mm: null`` removes the floor.
"""

from __future__ import annotations

import enum
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bounded_yaml import read_yaml_file
from errors import DataFileError
from kinematics.spec import RobotKind
from outputs.seams import Seam, parse_seams
from quoting import quoted, shortened
from regular_file import NotReadable
from units import deg_to_rad, mm_to_m, transform_from_xyz_rpy

# Bounds of ``compliance`` [N/mm], [N s/mm]: soft enough for a force law to press
# measurably, stiff enough that 50 N does not sink a part by more than 50 mm.
COMPLIANCE_STIFFNESS_N_PER_MM = (1.0, 1e5)
COMPLIANCE_DAMPING_N_S_PER_MM = (0.0, 1e3)
SCENES_DIR = Path(__file__).resolve().parent.parent / "config" / "scenes"
# Larger scene files are refused unread (the YAML loader bounds what a smaller one holds).
MAX_FILE_BYTES = 16 * 2**20


class Shape(enum.Enum):
    BOX = "box"
    CYLINDER = "cylinder"
    SPHERE = "sphere"


@dataclass(frozen=True)
class Compliance:
    """A part's contact stiffness and damping in the simulation (PyBullet's)."""

    stiffness_n_m: float  # [N/m]
    damping_n_s_m: float  # [N s/m]


@dataclass(frozen=True)
class Obstacle:
    name: str
    shape: Shape
    pose: np.ndarray  # (4, 4) world -> shape centre, nominal (the planner's)
    size: np.ndarray  # box: full extents (3,) [m]; cylinder: (radius, length); sphere: (radius,)
    actual: np.ndarray | None = None  # (4, 4) world -> shape centre as it really is; None: pose
    weldable: bool = False  # the wire tip may touch it
    compliance: Compliance | None = None  # a soft contact in the simulation; None: rigid

    @property
    def true_pose(self) -> np.ndarray:
        """Where the simulation builds it: ``actual``, else the nominal pose."""
        return self.pose if self.actual is None else self.actual


@dataclass(frozen=True)
class Scene:
    floor_z: float | None  # [m], None: no floor
    obstacles: tuple[Obstacle, ...]
    source: str  # file it came from, or "default"
    seams: tuple[Seam, ...] = ()  # grooves for a seam sensor (outputs.seams)


_SIZE_KEYS = {Shape.BOX: ("size_mm",), Shape.CYLINDER: ("radius_mm", "length_mm"),
              Shape.SPHERE: ("radius_mm",)}


def default_scene(model) -> Scene:
    return Scene(default_floor_z(model), (), "default")


def default_floor_z(model) -> float | None:
    """The floor without a scene or ``floor_z_mm`` [m]: z = 0 for an arm, none for a leg."""
    return 0.0 if model is None or model.kind is RobotKind.ARM else None


def load_scene(path: str | Path, model=None) -> Scene:
    """A scene file (or a name in config/scenes); ``model`` gives the default floor."""
    path = Path(path)
    if not os.path.exists(path) and os.path.isfile(SCENES_DIR / f"{path}.yaml"):
        path = SCENES_DIR / f"{path}.yaml"
    try:
        raw = read_yaml_file(path, MAX_FILE_BYTES)
    except NotReadable as exc:
        raise DataFileError(f"scene file {path}: {exc}") from None
    return parse_scene(raw, str(path), default_floor_z(model))


def parse_scene(raw, source: str, default_floor: float | None = 0.0) -> Scene:
    """A scene from parsed YAML; ``default_floor`` [m] when ``floor_z_mm`` is not given."""
    def error(key, problem):
        return DataFileError(f"scene file {source}: key '{key}' {problem}")

    if not isinstance(raw, dict):
        raise DataFileError(f"scene file {source}: must be a mapping with floor_z_mm and obstacles")
    unknown = sorted(set(raw) - {"floor_z_mm", "obstacles", "seams"}, key=str)
    if unknown:
        raise error(shortened(unknown[0]),
                    "is unknown; allowed keys: floor_z_mm, obstacles, seams")
    if "floor_z_mm" not in raw:
        floor = default_floor
    elif (floor := raw["floor_z_mm"]) is not None:
        floor = float(mm_to_m(_number(floor, "floor_z_mm", error)))
    items = raw.get("obstacles") or []
    if not isinstance(items, list):
        raise error("obstacles", "must be a list of obstacles")
    obstacles, names = [], {}
    for i, item in enumerate(items):
        key = f"obstacles[{i}]"
        if not isinstance(item, dict):
            raise error(key, "must be a mapping")
        shape_text = item.get("shape")
        allowed_shapes = [s.value for s in Shape]
        if shape_text not in allowed_shapes:
            raise error(f"{key}.shape",
                        f"is {quoted(shape_text)}; allowed: {', '.join(allowed_shapes)}")
        shape = Shape(shape_text)
        allowed = {"name", "shape", "xyz_mm", "rpy_deg", "actual", "weldable",
                   "compliance", *_SIZE_KEYS[shape]}
        unknown = sorted(set(item) - allowed, key=str)
        if unknown:
            raise error(f"{key}.{shortened(unknown[0])}",
                        f"is unknown for a {shape.value}; allowed: {', '.join(sorted(allowed))}")
        name = unique_name(item.get("name", f"obstacle_{i + 1}"), key, names, "obstacle",
                           error)
        xyz = _vector(item.get("xyz_mm"), f"{key}.xyz_mm", 3, error)
        rpy = _vector(item.get("rpy_deg", [0, 0, 0]), f"{key}.rpy_deg", 3, error)
        if shape is Shape.BOX:
            size = _vector(item.get("size_mm"), f"{key}.size_mm", 3, error)
        else:
            size = np.array([_number(item.get(k), f"{key}.{k}", error)
                             for k in _SIZE_KEYS[shape]])
        if (size <= 0).any():
            raise error(f"{key}.{_SIZE_KEYS[shape][0]}", "must be positive")
        pose = transform_from_xyz_rpy(mm_to_m(xyz), deg_to_rad(rpy))
        weldable = item.get("weldable", False)
        if not isinstance(weldable, bool):
            raise error(f"{key}.weldable", f"must be true or false, got {quoted(weldable)}")
        obstacles.append(Obstacle(name, shape, pose, mm_to_m(size),
                                  _actual(item.get("actual"), f"{key}.actual", error), weldable,
                                  _compliance(item.get("compliance"), f"{key}.compliance",
                                              error)))
    return Scene(floor, tuple(obstacles), source, parse_seams(raw.get("seams"), error))


def unique_name(value, key, names: dict, what: str, error) -> str:
    """An obstacle's or a seam's name: a string, not one an earlier entry has (parts are
    keyed by name: the sim's bodies, touch sensing's corrections, contacts). ``names``:
    {name: its key}, this one added."""
    if not isinstance(value, str) or not value.strip():
        raise error(f"{key}.name", f"must be a name (a string), got {quoted(value)}")
    if value in names:
        raise error(f"{key}.name", f"is {quoted(value)}, the name of {names[value]} too; "
                    f"allowed a name of its own for each {what}")
    names[value] = key
    return value


def _actual(raw, key, error) -> np.ndarray | None:
    """The true pose of ``actual: {xyz_mm, rpy_deg}`` (both optional, default 0)."""
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise error(key, "must be a mapping {xyz_mm: [x, y, z], rpy_deg: [r, p, y]}")
    unknown = sorted(set(raw) - {"xyz_mm", "rpy_deg"}, key=str)
    if unknown:
        raise error(f"{key}.{shortened(unknown[0])}", "is unknown; allowed: xyz_mm, rpy_deg")
    xyz = _vector(raw.get("xyz_mm", [0, 0, 0]), f"{key}.xyz_mm", 3, error)
    rpy = _vector(raw.get("rpy_deg", [0, 0, 0]), f"{key}.rpy_deg", 3, error)
    return transform_from_xyz_rpy(mm_to_m(xyz), deg_to_rad(rpy))


def _compliance(raw, key, error) -> Compliance | None:
    """``compliance: {stiffness_n_per_mm, damping_n_s_per_mm}``, both within their bounds."""
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise error(key, "must be a mapping {stiffness_n_per_mm: K, damping_n_s_per_mm: D}")
    allowed = ("stiffness_n_per_mm", "damping_n_s_per_mm")
    unknown = sorted(set(raw) - set(allowed), key=str)
    if unknown:
        raise error(f"{key}.{shortened(unknown[0])}", f"is unknown; allowed: {', '.join(allowed)}")
    values = []
    for name, (low, high) in zip(allowed, (COMPLIANCE_STIFFNESS_N_PER_MM,
                                           COMPLIANCE_DAMPING_N_S_PER_MM)):
        if name not in raw:
            raise error(f"{key}.{name}", "is missing; allowed: a number")
        value = _number(raw[name], f"{key}.{name}", error)
        if not low <= value <= high:
            raise error(f"{key}.{name}", f"is {value:g}; allowed {low:g} <= value <= {high:g}")
        values.append(value * 1000.0)  # per mm -> per m
    return Compliance(*values)


def _number(value, key, error) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise error(key, f"must be a finite number, got {quoted(value)}")
    return float(value)


def _vector(value, key, length, error) -> np.ndarray:
    if not isinstance(value, list) or len(value) != length:
        raise error(key, f"must be a list of {length} numbers")
    return np.array([_number(v, f"{key}[{i}]", error) for i, v in enumerate(value)])
