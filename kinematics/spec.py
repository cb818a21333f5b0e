"""Robot description files: YAML in operator units, validated into SI.

A robot file names its joints in order from the base, each with its DH or MDH
parameters, limits and speeds; every key carries its unit (``d_m``,
``limits_deg``). Loading checks every key and value and raises
:class:`~errors.RobotFileError` naming the file, the key and what is allowed.
The result, :class:`RobotSpec`, is in metres and radians and knows nothing of
the toolbox: it is the one description the model, the URDF exporter and the
symbolic lab all start from.
"""

from __future__ import annotations

import collections
import enum
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bounded_yaml import read_yaml_file
from errors import RobotFileError
from quoting import quoted, shortened
from regular_file import NotReadable
from units import transform_from_xyz_rpy

ROBOTS_DIR = Path(__file__).resolve().parent.parent / "config" / "robots"

# Used when a joint gives no acceleration limit: full speed is reached in this time.
DEFAULT_TIME_TO_FULL_SPEED_S = 0.5


class RobotKind(enum.Enum):
    ARM = "arm"  # targets are XYZ + RPY
    LEG = "leg"  # targets are XYZ (position only)


class Convention(enum.Enum):
    DH = "dh"  # standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha)
    MDH = "mdh"  # modified DH (Craig): Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta) Tz(d)


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint, in SI units. ``theta = q + theta_offset``."""

    name: str
    a: float  # [m]
    alpha: float  # [rad]
    d: float  # [m]
    theta_offset: float  # [rad]
    lower: float  # [rad]
    upper: float  # [rad]
    max_speed: float  # [rad/s]
    max_accel: float  # [rad/s^2]
    max_decel: float  # [rad/s^2] the quickest stop's limit (default: max_accel)


@dataclass(frozen=True)
class RobotSpec:
    name: str
    kind: RobotKind
    convention: Convention
    joints: tuple[JointSpec, ...]
    base: np.ndarray  # (4, 4) world -> robot base
    tool: np.ndarray  # (4, 4) flange -> TCP
    home: np.ndarray  # (n,) [rad]
    source: str  # the file it came from, for messages

    @property
    def n(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def limits(self) -> np.ndarray:
        """(n, 2) [rad]: lower, upper per joint."""
        return np.array([[j.lower, j.upper] for j in self.joints])


_TOP_KEYS = {"name", "kind", "convention", "joints", "base", "tool", "home_deg"}
_TOP_REQUIRED = {"name", "kind", "convention", "joints", "home_deg"}
_JOINT_KEYS = {
    "name", "a_m", "alpha_deg", "d_m", "theta_offset_deg", "limits_deg",
    "max_speed_deg_s", "max_accel_deg_s2", "max_decel_deg_s2",
}
# A joint without ``name`` (robot files from elsewhere) is called joint_<i>, counted from
# 1 at the base; a name that is given is checked as strictly as before.
_JOINT_REQUIRED = {"a_m", "alpha_deg", "d_m", "limits_deg", "max_speed_deg_s"}
_FRAME_KEYS = {"xyz_m", "rpy_deg"}
# A sane bound on link lengths: a robot file with a 100 m link is a typo (mm for m).
_MAX_LENGTH_M = 50.0
# Robot files are a few kB; a cap keeps a huge file from stalling the YAML parser.
MAX_FILE_BYTES = 64 * 1024
# Joints the product serves: a pose target (XYZ + RPY) needs 6, a 7th is redundant
# (numeric IK); a foot target (XYZ) needs 3. More joints than this would make every
# IK and the lab's derivation unbounded in time.
JOINT_COUNTS = {RobotKind.ARM: (6, 7), RobotKind.LEG: (3, 6)}
# Joint limits: at most one and a half turns either way (covers +-450 deg wrists). Their
# 2*pi-equivalents are not bounded here: IK chooses among them by formula and lists at
# most kinematics.joint_ranges.MAX_LISTED_SOLUTIONS.
MAX_LIMIT_DEG = 540.0
# Joint names end up as URDF joint names, ROS JointState entries and CSV columns.
_JOINT_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]{0,63}")
_JOINT_NAME_RULE = ("1 to 64 characters: letters, digits, '_', '.', '/', '-', starting with a "
                    "letter or '_' (it names URDF joints, ROS JointState entries and CSV columns)")


def default_joint_name(index: int) -> str:
    """The name of joint ``index`` (0 at the base) when its file gives none."""
    return f"joint_{index + 1}"


def robot_names() -> list[str]:
    """Names of the robots shipped in ``config/robots``."""
    return sorted(path.stem for path in ROBOTS_DIR.glob("*.yaml"))


def resolve_robot_path(name_or_path: str | Path) -> Path:
    """A robot name in ``config/robots`` or a path to a YAML file."""
    text = str(name_or_path)
    candidate = Path(text)
    # os.path.exists, not Path.exists: a name too long for the file system is no file either.
    if candidate.suffix in (".yaml", ".yml") or os.path.exists(candidate):
        return candidate  # load_spec says why it cannot be read, if it cannot
    shipped = ROBOTS_DIR / f"{text}.yaml"
    if os.path.isfile(shipped):
        return shipped
    allowed = ", ".join(robot_names())
    raise RobotFileError(f"unknown robot {quoted(text)}; allowed: {allowed}, or a path to a "
                         ".yaml file")


def load_spec(name_or_path: str | Path) -> RobotSpec:
    path = resolve_robot_path(name_or_path)
    try:
        raw = read_yaml_file(path, MAX_FILE_BYTES)
    except NotReadable as exc:
        raise RobotFileError(f"robot file {path}: {exc}") from None
    return parse_spec(raw, str(path))


def parse_spec(raw, source: str) -> RobotSpec:
    """Validate a parsed YAML document; ``source`` names it in messages."""
    check = _Checker(source)
    check.mapping(raw, "", _TOP_KEYS, _TOP_REQUIRED)
    name = check.text(raw["name"], "name")
    kind = check.choice(raw["kind"], "kind", RobotKind)
    convention = check.choice(raw["convention"], "convention", Convention)
    joints_raw = raw["joints"]
    if not isinstance(joints_raw, list) or not joints_raw:
        raise check.error("joints", "must be a non-empty list of joints")
    fewest, most = JOINT_COUNTS[kind]
    if not fewest <= len(joints_raw) <= most:
        target = "a pose (XYZ + RPY)" if kind is RobotKind.ARM else "its foot (XYZ)"
        article = "an" if kind is RobotKind.ARM else "a"
        count = f"{len(joints_raw)} joint" + ("" if len(joints_raw) == 1 else "s")
        raise check.error("joints", f"has {count}; {article} {kind.value} needs "
                                    f"{fewest} to {most} to place {target}")
    joints = tuple(check.joint(item, f"joints[{i}]", default_joint_name(i))
                   for i, item in enumerate(joints_raw))
    counts = collections.Counter(joint.name for joint in joints)
    duplicates = sorted(name for name, count in counts.items() if count > 1)
    if duplicates:
        numbered = {default_joint_name(i): i for i, item in enumerate(joints_raw)
                    if isinstance(item, dict) and "name" not in item}
        repeated = ", ".join(
            name if name not in numbered else
            f"{name} (joints[{numbered[name]}] has no name, so it is called {name})"
            for name in duplicates)
        raise check.error("joints", f"joint names must be unique; repeated: {repeated}")
    base = check.frame(raw.get("base"), "base")
    tool = check.frame(raw.get("tool"), "tool")
    home_deg = check.vector(raw["home_deg"], "home_deg", len(joints))
    home = np.deg2rad(home_deg)
    for i, joint in enumerate(joints):
        if not joint.lower <= home[i] <= joint.upper:
            raise check.error(
                "home_deg",
                f"{joint.name} is {home_deg[i]:g} deg; allowed "
                f"{math.degrees(joint.lower):g} <= {joint.name} <= {math.degrees(joint.upper):g}",
            )
    return RobotSpec(name, kind, convention, joints, base, tool, home, source)


class _Checker:
    """Validation helpers that name the file and key in every error."""

    def __init__(self, source: str):
        self.source = source

    def error(self, key: str, problem: str) -> RobotFileError:
        where = f"key '{key}'" if key else "top level"
        return RobotFileError(f"robot file {self.source}: {where} {problem}")

    def mapping(self, raw, key: str, allowed: set[str], required: set[str]) -> None:
        if not isinstance(raw, dict):
            raise self.error(key, "must be a mapping of keys to values")
        prefix = f"{key}." if key else ""
        unknown = sorted(str(k) for k in raw if k not in allowed)
        if unknown:
            raise self.error(
                prefix + shortened(unknown[0]),
                f"is unknown; allowed keys: {', '.join(sorted(allowed))}"
            )
        missing = sorted(required - set(raw))
        if missing:
            raise self.error(prefix + missing[0], "is missing")

    def text(self, value, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, "must be a non-empty string")
        return value.strip()

    def choice(self, value, key: str, enum_type: type[enum.Enum]):
        allowed = [member.value for member in enum_type]
        if value not in allowed:
            raise self.error(key, f"is {quoted(value)}; allowed: {', '.join(allowed)}")
        return enum_type(value)

    def number(self, value, key: str, low: float = -math.inf, high: float = math.inf) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {quoted(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, f"must be a finite number, got {quoted(value)}")
        if not low <= value <= high:
            raise self.error(key, f"is {value:g}; allowed {low:g} <= {key} <= {high:g}")
        return value

    def vector(self, value, key: str, length: int) -> np.ndarray:
        if not isinstance(value, list) or len(value) != length:
            raise self.error(key, f"must be a list of {length} numbers")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])

    def frame(self, raw, key: str) -> np.ndarray:
        if raw is None:
            return np.eye(4)
        self.mapping(raw, key, _FRAME_KEYS, set())
        xyz = self.vector(raw.get("xyz_m", [0, 0, 0]), f"{key}.xyz_m", 3)
        rpy = self.vector(raw.get("rpy_deg", [0, 0, 0]), f"{key}.rpy_deg", 3)
        if np.abs(xyz).max() > _MAX_LENGTH_M:
            raise self.error(f"{key}.xyz_m", f"has a component beyond {_MAX_LENGTH_M:g} m")
        return transform_from_xyz_rpy(xyz, np.deg2rad(rpy))

    def joint(self, raw, key: str, default_name: str) -> JointSpec:
        self.mapping(raw, key, _JOINT_KEYS, _JOINT_REQUIRED)
        name = self.text(raw["name"], f"{key}.name") if "name" in raw else default_name
        if not _JOINT_NAME.fullmatch(name):
            raise self.error(f"{key}.name",
                             f"is {quoted(name)}; a joint name is {_JOINT_NAME_RULE}")
        length = _MAX_LENGTH_M
        a = self.number(raw["a_m"], f"{key}.a_m", -length, length)
        alpha = self.number(raw["alpha_deg"], f"{key}.alpha_deg", -360, 360)
        d = self.number(raw["d_m"], f"{key}.d_m", -length, length)
        offset = self.number(raw.get("theta_offset_deg", 0.0), f"{key}.theta_offset_deg", -360, 360)
        limits = raw["limits_deg"]
        if not isinstance(limits, list) or len(limits) != 2:
            raise self.error(f"{key}.limits_deg", "must be [lower, upper] in degrees")
        bound = MAX_LIMIT_DEG
        lower = self.number(limits[0], f"{key}.limits_deg[0]", -bound, bound)
        upper = self.number(limits[1], f"{key}.limits_deg[1]", -bound, bound)
        if not lower < upper:
            raise self.error(f"{key}.limits_deg",
                             f"is [{lower:g}, {upper:g}]; lower must be < upper")
        speed = self.number(raw["max_speed_deg_s"], f"{key}.max_speed_deg_s", 1e-6, 1e5)
        default_accel = speed / DEFAULT_TIME_TO_FULL_SPEED_S
        accel = self.number(
            raw.get("max_accel_deg_s2", default_accel), f"{key}.max_accel_deg_s2", 1e-6, 1e7
        )
        # A stop may brake harder than a motion accelerates (a drive's quick stop), never
        # softer: a stop must be at least as quick as the motions it ends.
        decel = self.number(raw.get("max_decel_deg_s2", accel), f"{key}.max_decel_deg_s2",
                            accel, 1e7)
        rad = math.radians
        return JointSpec(
            name, a, rad(alpha), d, rad(offset), rad(lower), rad(upper), rad(speed), rad(accel),
            rad(decel)
        )
