"""Named poses per robot, kept in a JSON file that is never lost.

File (operator units; ``config/poses.json`` unless another path is given)::

    {"format": "er50-controller poses", "version": 1,
     "robots": {"ER50-C20": {"above seam": {"joints_deg": [...],
                                            "tcp": {"xyz_mm": [...], "rpy_deg": [...]}}}}}

Robots are keyed by the name in their robot file. Reading (list, show) takes
no lock and creates nothing: a missing file is a store without poses, and a
read-only file system still lists. Every change happens under a lock file
beside the real file (``poses.json.lock``; a symbolic link is followed, so two
paths to one file share one lock) as read, modify, write-to-temporary, fsync,
rename onto the real file (the link stays a link): two processes saving at
once both keep their entry, and a crash leaves the old or the new file, never
half of one. The file is UTF-8 (a byte order mark, as some editors write it,
is accepted), a regular file (a FIFO or a device is refused unopened) of at
most MAX_FILE_BYTES.

What an operator saved is never dropped:

* a damaged pose file (text that begins as a JSON object but does not parse,
  as a truncated write leaves it, or an empty file) is left as it is by a
  listing (which says so); a save moves it aside to
  ``poses.json.bak-YYYYMMDDTHHMMSSZ``, tells the caller and begins a new file;
* any other file that is not a pose file of this version (not UTF-8 text,
  JSON of another format, a newer version, duplicate keys, a malformed
  structure, nesting deeper than a pose file has) raises :class:`DataFileError`
  and is left as it is, read or written by nothing;
* a pose entry that is not valid is skipped when listing (the caller is told
  once per listing, naming it) and written back as it was on every change.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections import Counter
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import filelock
import numpy as np

from atomic_file import writable_target, write_text_atomically
from errors import DataFileError, InputError
from regular_file import NotReadable, read_regular_bytes
from units import deg_to_rad, mm_to_m, pose_to_operator, rad_to_deg, transform_from_xyz_rpy

log = logging.getLogger(__name__)

POSES_FILE = Path(__file__).resolve().parent.parent / "config" / "poses.json"
FORMAT_NAME = "er50-controller poses"
FORMAT_VERSION = 1
MAX_NAME_LENGTH = 64
LOCK_TIMEOUT_S = 10.0
# About 230,000 poses of 140 bytes: far more than an operator saves; parsed in about 3 s.
MAX_FILE_BYTES = 32 * 2**20
# FK of a pose's joints further than this from its stored TCP means the robot file changed.
DRIFT_TOLERANCE_MM = 0.1
DRIFT_TOLERANCE_DEG = 0.01


@dataclass(frozen=True)
class NamedPose:
    name: str
    joints: np.ndarray  # (n,) [rad]
    tcp: np.ndarray  # (4, 4) world -> TCP [m]


def check_name(name: str) -> str:
    """A pose name: 1..64 printable characters, no leading or trailing space."""
    if not isinstance(name, str) or not 1 <= len(name) <= MAX_NAME_LENGTH:
        length = len(name) if isinstance(name, str) else 0
        raise InputError(f"pose name of {length} characters: allowed 1 to {MAX_NAME_LENGTH}")
    if not name.isprintable():
        raise InputError(f"pose name {name!r}: only printable characters are allowed")
    if name != name.strip():
        raise InputError(f"pose name {name!r}: no leading or trailing spaces allowed")
    return name


class PoseStore:
    """The named poses in one file.

    notify(message) is told when a damaged file is left by a listing or moved
    aside by a save, and which invalid entries a listing skipped (default: a
    logged warning);
    clock() gives the UTC time for the backup's name.
    """

    def __init__(self, path=POSES_FILE, notify: Callable[[str], None] | None = None,
                 clock: Callable[[], datetime] = lambda: datetime.now(UTC)):
        self.path = Path(path)
        self._notify = notify or log.warning
        self._clock = clock

    # ---------------------------------------------------------------- reading
    def list(self, robot: str) -> list[NamedPose]:
        """The robot's valid poses in the order they were saved (invalid ones: one notice)."""
        poses, skipped = [], []
        for name, entry in self._read()["robots"].get(robot, {}).items():
            try:
                poses.append(_entry_to_pose(name, entry))
            except InputError as exc:
                skipped.append(f"{name!r} ({exc})")
        if skipped:
            self._notify(f"pose file {self.path}: skipped {len(skipped)} invalid pose"
                         f"{'s' if len(skipped) > 1 else ''} of {robot}, kept in the file as "
                         f"they are: {'; '.join(skipped)}")
        return poses

    def get(self, robot: str, name: str) -> NamedPose:
        """The pose ``name``; InputError when there is none, DataFileError when it is invalid."""
        entry = _existing(self._read()["robots"].get(robot, {}), robot, name)
        try:
            return _entry_to_pose(name, entry)
        except InputError as exc:
            raise DataFileError(f"pose {name!r} of {robot} in {self.path} is invalid ({exc}); "
                                "it is kept in the file as it is: correct it there, or "
                                "overwrite or delete it") from None

    # ---------------------------------------------------------------- changes
    def save(self, robot: str, name: str, joints_rad, tcp_pose, overwrite: bool = False
             ) -> NamedPose:
        """Stores joints [rad] and the TCP pose (4, 4) [m] under ``name``."""
        check_name(name)
        joints = np.asarray(joints_rad, dtype=float)
        tcp = np.asarray(tcp_pose, dtype=float)
        if joints.ndim != 1 or not joints.size or not np.all(np.isfinite(joints)):
            raise InputError("a saved pose needs finite joint values")
        if tcp.shape != (4, 4) or not np.all(np.isfinite(tcp)):
            raise InputError(f"a saved pose needs a finite (4, 4) TCP pose, got {tcp.shape}")
        with self._changing() as data:
            poses = data["robots"].setdefault(robot, {})
            if name in poses and not overwrite:
                raise InputError(f"a pose named {name!r} already exists for {robot}; choose "
                                 "another name, or overwrite it")
            poses[name] = _pose_to_entry(joints, tcp)
        return _entry_to_pose(name, poses[name])

    def rename(self, robot: str, old: str, new: str) -> NamedPose:
        check_name(new)
        with self._changing() as data:
            poses = data["robots"].get(robot, {})
            entry = _existing(poses, robot, old)
            if new in poses and new != old:
                raise InputError(f"a pose named {new!r} already exists for {robot}")
            try:
                pose = _entry_to_pose(new, entry)
            except InputError as exc:
                raise DataFileError(f"pose {old!r} of {robot} in {self.path} is invalid ({exc}) "
                                    "and is not renamed: correct it there, or delete it") from None
            # Rebuild to keep the renamed pose in its place in the list.
            data["robots"][robot] = {(new if key == old else key): value
                                     for key, value in poses.items()}
        return pose

    def delete(self, robot: str, name: str) -> None:
        with self._changing() as data:
            poses = data["robots"].get(robot, {})
            _existing(poses, robot, name)
            del poses[name]
            if not poses:
                data["robots"].pop(robot, None)

    # ---------------------------------------------------------------- file
    @contextmanager
    def _changing(self):
        """The file's content under the lock of the real file, written back atomically."""
        try:
            target = writable_target(self.path)
        except DataFileError as exc:
            raise DataFileError(f"pose file {exc}") from None
        try:
            with filelock.FileLock(f"{target}.lock", timeout=LOCK_TIMEOUT_S):
                data = self._read(target)
                yield data
                # Saved poses are always finite; allow_nan only lets an invalid entry kept from
                # the file (a NaN, or 1e400 read as inf) be written back instead of failing.
                write_text_atomically(target, json.dumps(data, indent=2, allow_nan=True) + "\n")
        except filelock.Timeout:
            raise DataFileError(f"pose file {self.path} is locked by another program for more "
                                f"than {LOCK_TIMEOUT_S:g} s") from None
        except OSError as exc:
            raise DataFileError(f"pose file {self.path}: {exc.strerror or exc}") from exc

    def _read(self, saving_to: Path | None = None) -> dict:
        """The parsed file; ``saving_to``: the real file a save replaces (a damaged one moves)."""
        try:
            raw = read_regular_bytes(saving_to or self.path, MAX_FILE_BYTES)
        except NotReadable as exc:
            if exc.missing:
                return _empty()
            raise DataFileError(f"pose file {self.path}: {exc}") from None
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise DataFileError(f"pose file {self.path}: not a pose file (not UTF-8 text); "
                                "it is left as it is: give another --poses-file") from None
        try:
            data = json.loads(text, object_pairs_hook=_no_duplicate_keys)
        except _DuplicateKey as exc:
            raise DataFileError(f"pose file {self.path}: {exc}; it is ambiguous, so nothing "
                                "reads or changes it: remove one of them by hand") from None
        except RecursionError:
            raise DataFileError(f"pose file {self.path}: not a pose file (nested far deeper "
                                "than one); it is left as it is") from None
        except ValueError as exc:
            if not isinstance(exc, json.JSONDecodeError):  # valid JSON Python will not take
                raise DataFileError(f"pose file {self.path}: {exc}; it is left as it is")\
                    from None
            if not _looks_like_a_damaged_pose_file(text):
                raise DataFileError(f"pose file {self.path}: not a pose file (not JSON: "
                                    f"{exc}); it is left as it is") from None
            if saving_to is None:
                self._notify(f"pose file {self.path} is damaged (not valid JSON: {exc}); it is "
                             "left as it is, and the next save moves it aside and begins a "
                             "new file")
                return _empty()
            backup = self._move_aside(saving_to)
            self._notify(f"pose file {self.path} was damaged (not valid JSON: {exc}); it was "
                         f"moved to {backup} and a new pose file begins")
            return _empty()
        problem = _structure_problem(data)
        if problem:
            raise DataFileError(f"pose file {self.path}: {problem}: refusing to modify it")
        return data

    def _move_aside(self, target: Path) -> Path:
        stamp = self._clock().strftime("%Y%m%dT%H%M%SZ")
        backup = target.with_name(f"{target.name}.bak-{stamp}")
        suffix = 1
        while backup.exists():  # never overwrite an earlier backup
            backup = target.with_name(f"{target.name}.bak-{stamp}-{suffix}")
            suffix += 1
        os.replace(target, backup)
        return backup


def _looks_like_a_damaged_pose_file(text: str) -> bool:
    """Text a pose file can become (a truncated or half-edited write): empty, or an object.

    Anything else that fails to parse (a copy of another text file, a log) is not
    ours to move.
    """
    stripped = text.lstrip(" \t\r\n")
    return "\x00" not in text and (not stripped or stripped.startswith("{"))


class _DuplicateKey(ValueError):
    """A JSON object names one key twice (internal: json.loads would keep the last)."""


def _no_duplicate_keys(pairs) -> dict:
    result = dict(pairs)
    if len(result) != len(pairs):  # linear: only a file with a duplicate counts them
        counts = Counter(key for key, _ in pairs)
        repeated = sorted(key for key, count in counts.items() if count > 1)
        raise _DuplicateKey(f"{', '.join(repr(k) for k in repeated)} appears more than once "
                            "in one object")
    return result


def _empty() -> dict:
    return {"format": FORMAT_NAME, "version": FORMAT_VERSION, "robots": {}}


def _structure_problem(data) -> str | None:
    """What makes parsed JSON not a pose file this program may change, or None.

    Only the frame is checked here; single entries are checked when they are used.
    """
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        return f"not a pose file ('format' must be {FORMAT_NAME!r})"
    version = data.get("version")
    if isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION:
        return f"pose file version {version} is newer than this program ({FORMAT_VERSION})"
    if version != FORMAT_VERSION or isinstance(version, bool):
        return f"pose file version {version!r} is not one this program reads ({FORMAT_VERSION})"
    robots = data.get("robots")
    if not isinstance(robots, dict):
        return "'robots' must be an object"
    for robot, poses in robots.items():
        if not isinstance(poses, dict):
            return f"the poses of {robot!r} must be an object of named poses"
    return None


def _pose_to_entry(joints, tcp) -> dict:
    xyz_mm, rpy_deg = pose_to_operator(tcp)
    return {"joints_deg": [float(v) for v in rad_to_deg(joints)],
            "tcp": {"xyz_mm": [float(v) for v in xyz_mm], "rpy_deg": [float(v) for v in rpy_deg]}}


def _entry_to_pose(name, entry) -> NamedPose:
    """The pose of a file entry; InputError saying what is wrong with an invalid one."""
    check_name(name)
    if not isinstance(entry, dict) or not isinstance(entry.get("tcp"), dict):
        raise InputError("needs joints_deg and tcp: {xyz_mm, rpy_deg}")
    joints = _numbers(entry.get("joints_deg"), "joints_deg", None)
    xyz = _numbers(entry["tcp"].get("xyz_mm"), "tcp.xyz_mm", 3)
    rpy = _numbers(entry["tcp"].get("rpy_deg"), "tcp.rpy_deg", 3)
    tcp = transform_from_xyz_rpy(mm_to_m(xyz), deg_to_rad(rpy))
    return NamedPose(name, deg_to_rad(joints), tcp)


def _numbers(values, key: str, count: int | None) -> np.ndarray:
    """A list of finite real numbers (JSON numbers: no strings, no true/false)."""
    if not isinstance(values, list) or not values or (count and len(values) != count):
        wanted = f"{count}" if count else "one or more"
        raise InputError(f"{key} must be a list of {wanted} numbers")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        raise InputError(f"{key} must hold numbers only, got {values!r}")
    try:
        array = np.asarray(values, dtype=float)
    except OverflowError:  # an integer too large for a float
        raise InputError(f"{key} must hold finite numbers, got one too large") from None
    if not np.all(np.isfinite(array)):
        raise InputError(f"{key} must hold finite numbers, got {values!r}")
    return array


def drift_text(model, pose: NamedPose) -> str | None:
    """Why FK of the pose's joints is no longer its stored TCP, or None when it still is.

    The stored TCP was FK(joints) when the pose was saved; more than
    DRIFT_TOLERANCE_MM [mm] or DRIFT_TOLERANCE_DEG [deg] apart, the robot file's
    tool or base has changed since, and going to the joints reaches another TCP.
    """
    return drift_texts(model, [pose])[0]


def drift_texts(model, poses) -> list[str | None]:
    """:func:`drift_text` of many poses (of the model's joint count) with one batch FK."""
    if not poses:
        return []
    reached_all = model.fk(np.array([pose.joints for pose in poses], dtype=float))
    return [_drift(pose, reached) for pose, reached in zip(poses, reached_all, strict=True)]


def _drift(pose: NamedPose, reached) -> str | None:
    offset_mm = float(np.linalg.norm(reached[:3, 3] - pose.tcp[:3, 3])) * 1000.0
    turn = reached[:3, :3].T @ pose.tcp[:3, :3]
    angle_deg = math.degrees(math.acos(min(1.0, max(-1.0, (np.trace(turn) - 1.0) / 2.0))))
    if offset_mm <= DRIFT_TOLERANCE_MM and angle_deg <= DRIFT_TOLERANCE_DEG:
        return None
    return (f"pose {pose.name!r}: its joints now reach a TCP {offset_mm:.1f} mm and "
            f"{angle_deg:.2f} deg from the stored one (the robot file's tool or base changed "
            "since it was saved); the joints are what a move to it uses")


def _existing(poses: dict, robot: str, name: str) -> dict:
    if name not in poses:
        known = ", ".join(repr(n) for n in poses) or "none saved"
        raise InputError(f"no pose named {name!r} for {robot}; saved: {known}")
    return poses[name]
