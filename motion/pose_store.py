"""Named poses per robot, kept in a JSON file that is never lost.

File (operator units; ``config/poses.json`` unless another path is given)::

    {"format": "er50-controller poses", "version": 1,
     "robots": {"ER50-C20": {"above seam": {"joints_deg": [...],
                                            "tcp": {"xyz_mm": [...], "rpy_deg": [...]}}}}}

Robots are keyed by the name in their robot file. Every change happens under
a lock file (``poses.json.lock``) as read, modify, write-to-temporary, fsync,
rename: two processes saving at once both keep their entry, and a crash leaves
the old or the new file, never half of one. A file that cannot be parsed is
moved aside to ``poses.json.bak-YYYYMMDDTHHMMSSZ`` and the caller is told.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import filelock
import numpy as np

from atomic_file import write_text_atomically
from errors import DataFileError, InputError
from units import deg_to_rad, mm_to_m, pose_to_operator, rad_to_deg, transform_from_xyz_rpy

log = logging.getLogger(__name__)

POSES_FILE = Path(__file__).resolve().parent.parent / "config" / "poses.json"
FORMAT_NAME = "er50-controller poses"
FORMAT_VERSION = 1
MAX_NAME_LENGTH = 64
LOCK_TIMEOUT_S = 10.0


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

    notify(message) is told when a corrupt file had to be moved aside (default:
    a logged warning); clock() gives the UTC time for the backup's name.
    """

    def __init__(self, path=POSES_FILE, notify: Callable[[str], None] | None = None,
                 clock: Callable[[], datetime] = lambda: datetime.now(UTC)):
        self.path = Path(path)
        self._notify = notify or log.warning
        self._clock = clock
        self._lock = filelock.FileLock(str(self.path) + ".lock", timeout=LOCK_TIMEOUT_S)

    # ---------------------------------------------------------------- reading
    def list(self, robot: str) -> list[NamedPose]:
        """The robot's poses in the order they were saved."""
        with self._locked() as data:
            return [_entry_to_pose(name, entry)
                    for name, entry in data["robots"].get(robot, {}).items()]

    def get(self, robot: str, name: str) -> NamedPose:
        with self._locked() as data:
            poses = data["robots"].get(robot, {})
            return _entry_to_pose(name, _existing(poses, robot, name))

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
        with self._locked(write=True) as data:
            poses = data["robots"].setdefault(robot, {})
            if name in poses and not overwrite:
                raise InputError(f"a pose named {name!r} already exists for {robot}; choose "
                                 "another name, or overwrite it")
            poses[name] = _pose_to_entry(joints, tcp)
        return _entry_to_pose(name, poses[name])

    def rename(self, robot: str, old: str, new: str) -> NamedPose:
        check_name(new)
        with self._locked(write=True) as data:
            poses = data["robots"].get(robot, {})
            entry = _existing(poses, robot, old)
            if new in poses and new != old:
                raise InputError(f"a pose named {new!r} already exists for {robot}")
            # Rebuild to keep the renamed pose in its place in the list.
            data["robots"][robot] = {(new if key == old else key): value
                                     for key, value in poses.items()}
        return _entry_to_pose(new, entry)

    def delete(self, robot: str, name: str) -> None:
        with self._locked(write=True) as data:
            poses = data["robots"].get(robot, {})
            _existing(poses, robot, name)
            del poses[name]
            if not poses:
                data["robots"].pop(robot, None)

    # ---------------------------------------------------------------- file
    @contextmanager
    def _locked(self, write: bool = False):
        """The file's content under the lock; written back atomically if ``write``."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self._lock:
                data = self._read()
                yield data
                if write:
                    self._write(data)
        except filelock.Timeout:
            raise DataFileError(f"pose file {self.path} is locked by another program for more "
                                f"than {LOCK_TIMEOUT_S:g} s") from None
        except OSError as exc:
            raise DataFileError(f"pose file {self.path}: {exc.strerror or exc}") from exc

    def _read(self) -> dict:
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return _empty()
        try:
            data = json.loads(text)
            _validate(data)
            return data
        except (ValueError, _Corrupt) as exc:
            backup = self._move_aside()
            self._notify(f"pose file {self.path} could not be read ({exc}); it was moved to "
                         f"{backup} and a new, empty pose file begins")
            return _empty()

    def _move_aside(self) -> Path:
        stamp = self._clock().strftime("%Y%m%dT%H%M%SZ")
        backup = self.path.with_name(f"{self.path.name}.bak-{stamp}")
        suffix = 1
        while backup.exists():  # never overwrite an earlier backup
            backup = self.path.with_name(f"{self.path.name}.bak-{stamp}-{suffix}")
            suffix += 1
        os.replace(self.path, backup)
        return backup

    def _write(self, data: dict) -> None:
        write_text_atomically(self.path, json.dumps(data, indent=2, allow_nan=False) + "\n")


class _Corrupt(Exception):
    """The file parses as JSON but is not a pose file (internal)."""


def _empty() -> dict:
    return {"format": FORMAT_NAME, "version": FORMAT_VERSION, "robots": {}}


def _validate(data) -> None:
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        raise _Corrupt(f"not a pose file: 'format' must be {FORMAT_NAME!r}")
    if data.get("version") != FORMAT_VERSION:
        raise _Corrupt(f"version {data.get('version')!r}, this program reads {FORMAT_VERSION}")
    robots = data.get("robots")
    if not isinstance(robots, dict):
        raise _Corrupt("'robots' must be an object")
    for robot, poses in robots.items():
        if not isinstance(poses, dict):
            raise _Corrupt(f"the poses of {robot!r} must be an object")
        for name, entry in poses.items():
            try:
                check_name(name)
                _entry_to_pose(name, entry)
            except (InputError, KeyError, TypeError, ValueError) as exc:
                raise _Corrupt(f"pose {name!r} of {robot!r}: {exc}") from None


def _pose_to_entry(joints, tcp) -> dict:
    xyz_mm, rpy_deg = pose_to_operator(tcp)
    return {"joints_deg": [float(v) for v in rad_to_deg(joints)],
            "tcp": {"xyz_mm": [float(v) for v in xyz_mm], "rpy_deg": [float(v) for v in rpy_deg]}}


def _entry_to_pose(name, entry) -> NamedPose:
    joints = np.asarray(entry["joints_deg"], dtype=float)
    xyz = np.asarray(entry["tcp"]["xyz_mm"], dtype=float)
    rpy = np.asarray(entry["tcp"]["rpy_deg"], dtype=float)
    if joints.ndim != 1 or not joints.size or xyz.shape != (3,) or rpy.shape != (3,):
        raise ValueError("needs joints_deg and tcp.xyz_mm, tcp.rpy_deg of 3 values")
    if not (np.all(np.isfinite(joints)) and np.all(np.isfinite(xyz)) and np.all(np.isfinite(rpy))):
        raise ValueError("values must be finite numbers")
    tcp = transform_from_xyz_rpy(mm_to_m(xyz), deg_to_rad(rpy))
    return NamedPose(name, deg_to_rad(joints), tcp)


def _existing(poses: dict, robot: str, name: str) -> dict:
    if name not in poses:
        known = ", ".join(repr(n) for n in poses) or "none saved"
        raise InputError(f"no pose named {name!r} for {robot}; saved: {known}")
    return poses[name]
