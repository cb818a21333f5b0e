"""RAPID's data types as the importer uses them, and the predefined speeddata and zonedata.

Values from the module arrive as nested tuples of floats, strings and booleans
(records); each ``as_*`` function checks the record's shape and returns a small
dataclass in RAPID's units (mm, mm/s, degrees, s). Frames are (4, 4) transforms in
mm, rotations from RAPID's quaternions [q1, q2, q3, q4] = [w, x, y, z]
(:func:`units.quaternion_to_matrix`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from units import quaternion_to_matrix

# RAPID's "not used" value of an external axis.
EXTAX_UNUSED = 9e9
# A quaternion RAPID accepts as normalized: |q| within this of 1 (it is then normalized).
QUATERNION_TOLERANCE = 1e-3

# speeddata [v_tcp mm/s, v_ori deg/s, v_leax mm/s, v_reax deg/s], RAPID reference manual.
PREDEFINED_SPEEDS = {f"v{v}": (float(v), 500.0, 5000.0, 1000.0) for v in (
    5, 10, 20, 30, 40, 50, 60, 80, 100, 150, 200, 300, 400, 500, 600, 800, 1000, 1500,
    2000, 2500, 3000, 4000, 5000, 6000, 7000)}
# zonedata [finep, pzone_tcp mm, pzone_ori mm, pzone_eax mm, zone_ori deg, zone_leax mm,
# zone_reax deg], RAPID reference manual.
_ZONES = {  # name: (pzone_tcp, pzone_ori, zone_ori); pzone_eax = zone_leax = pzone_ori and
    # zone_reax = zone_ori in every predefined zone
    "z0": (0.3, 0.3, 0.03), "z1": (1, 1, 0.1), "z5": (5, 8, 0.8), "z10": (10, 15, 1.5),
    "z15": (15, 23, 2.3), "z20": (20, 30, 3.0), "z30": (30, 45, 4.5), "z40": (40, 60, 6.0),
    "z50": (50, 75, 7.5), "z60": (60, 90, 9.0), "z80": (80, 120, 12.0),
    "z100": (100, 150, 15.0), "z150": (150, 225, 23.0), "z200": (200, 300, 30.0)}
PREDEFINED_ZONES = {"fine": (True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)}
PREDEFINED_ZONES.update({name: (False, float(tcp), float(ori), float(ori), float(deg),
                                float(ori), float(deg))
                         for name, (tcp, ori, deg) in _ZONES.items()})


class Shape(ValueError):
    """A record of the wrong shape: the message says the shape allowed."""


@dataclass(frozen=True)
class RobTarget:
    frame: np.ndarray  # (4, 4) object frame -> TCP [mm]
    conf: tuple  # cf1, cf4, cf6, cfx
    extax: tuple  # six external axes (9E9: not used)


@dataclass(frozen=True)
class JointTarget:
    joints_deg: tuple
    extax: tuple


@dataclass(frozen=True)
class Tool:
    robhold: bool
    frame: np.ndarray  # (4, 4) flange -> TCP [mm]


@dataclass(frozen=True)
class WObj:
    robhold: bool
    ufprog: bool
    ufmec: str
    frame: np.ndarray  # (4, 4) world -> object = uframe @ oframe [mm]


@dataclass(frozen=True)
class Speed:
    v_tcp: float  # mm/s
    v_ori: float  # deg/s


@dataclass(frozen=True)
class Zone:
    fine: bool
    pzone_tcp: float  # mm
    pzone_ori: float  # mm
    zone_ori: float  # deg


@dataclass(frozen=True)
class Weld:
    schedule: float
    speed: float  # mm/s; 0: the instruction's speed


@dataclass(frozen=True)
class WeaveData:
    shape: float  # 0 none, 1 zigzag, 2 V, 3 triangular, 4 circular
    type: float  # 0 geometric (length in mm), 1 and up: other interpolations
    length: float  # mm per cycle along the seam
    width: float  # mm
    height: float
    dwell_left: float  # mm along the seam
    dwell_center: float
    dwell_right: float
    direction: float  # deg
    tilt: float
    ori: float
    bias: float  # mm


def _numbers(value, count: int, what: str) -> tuple:
    if not isinstance(value, tuple) or len(value) != count or not all(
            isinstance(v, float) for v in value):
        raise Shape(f"{what} of {count} numbers")
    return value


def frame(pos, quat, what: str) -> np.ndarray:
    """(4, 4) [mm] from a pos [x, y, z] and an orient [q1, q2, q3, q4] = [w, x, y, z]."""
    x, y, z = _numbers(pos, 3, f"{what}: a pos [x, y, z]")
    q = np.array(_numbers(quat, 4, f"{what}: an orient [q1, q2, q3, q4]"))
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise Shape(f"{what}: a normalized orient (|q| = {norm:.6g}; RAPID accepts "
                    f"|q| within {QUATERNION_TOLERANCE:g} of 1)")
    transform = np.eye(4)
    transform[:3, :3] = quaternion_to_matrix(q / norm)
    transform[:3, 3] = (x, y, z)
    return transform


def as_robtarget(value) -> RobTarget:
    what = "a robtarget [[x, y, z], [q1, q2, q3, q4], [cf1, cf4, cf6, cfx], [eax_a..eax_f]]"
    if not isinstance(value, tuple) or len(value) != 4:
        raise Shape(what)
    return RobTarget(frame(value[0], value[1], "a robtarget"),
                     _numbers(value[2], 4, f"{what}: confdata"),
                     _numbers(value[3], 6, f"{what}: extax"))


def as_jointtarget(value) -> JointTarget:
    what = "a jointtarget [[rax_1..rax_6], [eax_a..eax_f]]"
    if not isinstance(value, tuple) or len(value) != 2:
        raise Shape(what)
    return JointTarget(_numbers(value[0], 6, what), _numbers(value[1], 6, what))


def as_tool(value) -> Tool:
    what = "a tooldata [robhold, [[x, y, z], [q1..q4]], [mass, [cog], [aom], ix, iy, iz]]"
    if not (isinstance(value, tuple) and len(value) == 3 and isinstance(value[0], bool)
            and isinstance(value[1], tuple) and len(value[1]) == 2):
        raise Shape(what)
    return Tool(value[0], frame(value[1][0], value[1][1], "a tooldata's tframe"))


def as_wobj(value) -> WObj:
    what = ("a wobjdata [robhold, ufprog, ufmec, [[x, y, z], [q1..q4]], "
            "[[x, y, z], [q1..q4]]]")
    if not (isinstance(value, tuple) and len(value) == 5 and isinstance(value[0], bool)
            and isinstance(value[1], bool) and isinstance(value[2], str)
            and all(isinstance(v, tuple) and len(v) == 2 for v in value[3:])):
        raise Shape(what)
    uframe = frame(value[3][0], value[3][1], "a wobjdata's uframe")
    oframe = frame(value[4][0], value[4][1], "a wobjdata's oframe")
    return WObj(value[0], value[1], value[2], uframe @ oframe)


def as_speed(value) -> Speed:
    v = _numbers(value, 4, "a speeddata [v_tcp, v_ori, v_leax, v_reax]")
    return Speed(v[0], v[1])


def as_zone(value) -> Zone:
    what = ("a zonedata [finep, pzone_tcp, pzone_ori, pzone_eax, zone_ori, zone_leax, "
            "zone_reax]")
    if not (isinstance(value, tuple) and len(value) == 7 and isinstance(value[0], bool)):
        raise Shape(what)
    v = _numbers(value[1:], 6, what)
    return Zone(value[0], v[0], v[1], v[3])


def as_weld(value) -> Weld:
    what = "a welddata [weld_sched, weld_speed, [main_arc], [org_arc]]"
    if not (isinstance(value, tuple) and len(value) >= 2
            and all(isinstance(v, float) for v in value[:2])):
        raise Shape(what)
    return Weld(value[0], value[1])


def as_weave(value) -> WeaveData:
    return WeaveData(*_numbers(value, 15, "a weavedata [weave_shape, weave_type, "
                               "weave_length, weave_width, weave_height, dwell_left, "
                               "dwell_center, dwell_right, weave_dir, weave_tilt, weave_ori, "
                               "weave_bias, org_weave_width, org_weave_height, "
                               "org_weave_bias]")[:12])


def as_seam(value) -> tuple:
    if not isinstance(value, tuple):
        raise Shape("a seamdata record")
    return value


CONVERTERS = {"robtarget": as_robtarget, "jointtarget": as_jointtarget, "tooldata": as_tool,
              "wobjdata": as_wobj, "speeddata": as_speed, "zonedata": as_zone,
              "welddata": as_weld, "weavedata": as_weave, "seamdata": as_seam}
