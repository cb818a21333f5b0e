"""The cell: tools (flange -> TCP) and work objects (world -> fixture), ``config/cell.yaml``.

File, in mm and degrees (RPY as everywhere, R = Rz(yaw) Ry(pitch) Rx(roll))::

    tools: {torch: {xyz_mm: [0, 0, 300], rpy_deg: [0, 0, 0]}}
    wobjs: {table: {xyz_mm: [1300, 0, 500], rpy_deg: [0, 0, 0]}}

A ``sensors`` section names seam sensors for ``track on sensor=NAME`` (keys in
mm and ms: :func:`outputs.seam_sensor.parse_sensor`), e.g.
``sensors: {laser: {lookahead_mm: 30, noise_mm: 0.1, latency_ms: 30}}``; without
one, ``laser`` is the default sensor.

Every section is optional; every key and value is checked on load and an
error names the file, the entry and what is allowed. The file is read as a
regular file of at most :data:`MAX_FILE_BYTES` through the bounded YAML loader
(:mod:`bounded_yaml`: aliases, depth, integers and duplicate keys).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bounded_yaml import read_yaml_file
from errors import InputError
from quoting import quoted, shortened
from regular_file import NotReadable
from units import deg_to_rad, mm_to_m, transform_from_xyz_rpy

CELL_FILE = Path(__file__).resolve().parent.parent / "config" / "cell.yaml"
MAX_FILE_BYTES = 16 * 2**20  # larger cell files are refused unread
MAX_OFFSET_MM = 20_000.0
MAX_ANGLE_DEG = 360.0
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")


class CellFileError(InputError):
    """A cell file that is missing, unreadable or invalid."""


@dataclass(frozen=True)
class Cell:
    tools: dict[str, np.ndarray]  # name -> (4, 4) flange -> TCP [m]
    wobjs: dict[str, np.ndarray]  # name -> (4, 4) world -> work object [m]
    source: str
    sensors: dict = field(default_factory=dict)  # name -> outputs.seam_sensor.SensorConfig


def load_cell(path=None) -> Cell:
    """The cell file (default ``config/cell.yaml``; an absent default file is an empty cell)."""
    given = path is not None
    path = Path(CELL_FILE if path is None else path)
    try:
        raw = read_yaml_file(path, MAX_FILE_BYTES)
    except NotReadable as exc:
        if exc.missing and not given:
            return Cell({}, {}, str(path), _sensors(None, str(path)))
        raise CellFileError(f"cell file {path}: {exc}") from None
    return parse_cell(raw, str(path))


def parse_cell(raw, source: str) -> Cell:
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise CellFileError(f"{source}: found a {type(raw).__name__}; allowed a mapping with "
                            "tools: and wobjs:")
    unknown = sorted(set(raw) - {"tools", "wobjs", "sensors"}, key=str)
    if unknown:
        raise CellFileError(f"{source}: unknown key {quoted(unknown[0])}; allowed tools, wobjs, "
                            "sensors")
    return Cell(_frames(raw.get("tools"), "tools", source),
                _frames(raw.get("wobjs"), "wobjs", source), source,
                _sensors(raw.get("sensors"), source))


def _sensors(raw, source: str) -> dict:
    """The ``sensors`` section: name -> SensorConfig (the default ``laser`` when absent)."""
    from outputs.seam_sensor import SensorConfig, parse_sensor

    if raw is None:
        return {"laser": SensorConfig()}
    if not isinstance(raw, dict):
        raise CellFileError(f"{source}: sensors is a {type(raw).__name__}; allowed a mapping "
                            "of names to sensor settings")

    def error(key, problem):
        return CellFileError(f"{source}: sensors.{key} {problem}")

    sensors = {}
    for name, entry in raw.items():
        if not isinstance(name, str) or not _NAME.match(name):
            raise CellFileError(f"{source}: sensors: the name {quoted(name)} is not allowed; "
                                "allowed letters, digits, '_', '.', '-' starting with a letter "
                                "or '_'")
        sensors[name] = parse_sensor(name, entry, error)
    return sensors


def _frames(raw, section: str, source: str) -> dict[str, np.ndarray]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise CellFileError(f"{source}: {section} is a {type(raw).__name__}; allowed a mapping "
                            "of names to {xyz_mm: [x, y, z], rpy_deg: [r, p, y]}")
    frames = {}
    for name, entry in raw.items():
        where = f"{source}: {section}.{shortened(name)}"
        if not isinstance(name, str) or not _NAME.match(name):
            raise CellFileError(f"{where}: the name {quoted(name)} is not allowed; allowed "
                                "letters, digits, '_', '.', '-' starting with a letter or '_'")
        if section == "wobjs" and name == "world":  # a program's `wobj world` is the world
            raise CellFileError(f"{where}: the name world is the world frame itself; allowed "
                                "another name")
        if not isinstance(entry, dict) or set(entry) - {"xyz_mm", "rpy_deg"}:
            raise CellFileError(f"{where}: found {quoted(entry)}; allowed "
                                "{xyz_mm: [x, y, z], rpy_deg: [roll, pitch, yaw]}")
        xyz = _vector(entry.get("xyz_mm", [0, 0, 0]), f"{where}.xyz_mm", MAX_OFFSET_MM, "mm")
        rpy = _vector(entry.get("rpy_deg", [0, 0, 0]), f"{where}.rpy_deg", MAX_ANGLE_DEG, "deg")
        frames[name] = transform_from_xyz_rpy(mm_to_m(xyz), deg_to_rad(rpy))
    return frames


def _vector(raw, where: str, limit: float, unit: str) -> np.ndarray:
    allowed = f"3 finite numbers, each |v| <= {limit:g} {unit}"
    if not isinstance(raw, list) or len(raw) != 3:
        raise CellFileError(f"{where}: found {quoted(raw)}; allowed {allowed}")
    for value in raw:
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value) or abs(value) > limit:
            raise CellFileError(f"{where}: found {quoted(value)}; allowed {allowed}")
    return np.array(raw, dtype=float)
