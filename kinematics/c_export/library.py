"""A robot's C export as a shared library, loaded with ctypes: the closed form without numba.

``RobotModel(..., ik_in_c=True)`` (the CLI's one-shot ``solve``) calls ``NAME_ik_detailed``
of the robot's generated C (:mod:`kinematics.c_export.generate`, double precision) instead
of the numba kernels: the same solutions, labels, order and counts left out, in a process
that never imports numba or llvmlite (66-127 MB and most of a second of a one-shot solve).

Where the library comes from, named by a hash of every input of its build (the generated
header and source, the compiler and its flags: a changed robot file, fragment or generator
names a new file, so a stale build is never loaded):

* ``make setup`` builds the shipped robots' libraries into the checkout, beside the numba
  kernels (``.numba-cache/c-export/``, removed by ``make clean`` with them);
* any other closed-form robot file is compiled at its first solve into this user's cache
  (``user_cache.cache_dir("c-export")``: a private directory, the file written atomically,
  loaded only while it is a regular file of this user's).

No compiler, or one that fails: the numba kernels serve (the same results) and
:class:`IKCode` says why. A call that holds one branch (a path's tracking) goes to the numba
kernels too: the C's public API lists every branch.
"""

from __future__ import annotations

import ctypes
import enum
import hashlib
import logging
import os
import shutil
import stat
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import user_cache
from atomic_file import write_bytes_atomically
from errors import ControllerError

log = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parent.parent.parent
CHECKOUT_DIR = ROOT / ".numba-cache" / "c-export"  # make setup's builds of the shipped robots
USER_CACHE_PART = "c-export"
COMPILER = "gcc"
FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")
PREFIX = "robot"  # every library's symbols: robot_ik_detailed (each loaded on its own)
MAX_LIBRARY_BYTES = 16 * 2**20  # a closed form's library is tens of kB
BUILD_TIMEOUT_S = 120


class Backend(enum.Enum):
    """What runs a model's closed form. The value is what ``solve --json`` shows."""

    C = "c"  # the robot's C export, through ctypes
    NUMBA = "numba"  # the numba kernels (kinematics/ik_kernels.py)


@dataclass(frozen=True)
class IKCode:
    backend: Backend
    reason: str  # where the library came from, or why the numba kernels serve
    library: ClosedFormLibrary | None = None


class BuildError(ControllerError):
    """The compiler is missing or refused the export (the numba kernels then serve)."""


class ClosedFormLibrary:
    """``NAME_ik_detailed`` of one robot's export, with the numba kernels' results."""

    def __init__(self, cdll: ctypes.CDLL, n: int, path: Path):
        self.path = path
        self.n = n
        self._ik = getattr(cdll, f"{PREFIX}_ik_detailed")
        self._ik.restype = ctypes.c_int
        # Addresses as integers (C-contiguous arrays of the right dtypes, made here):
        # ``ndarray.ctypes.data_as`` costs tens of microseconds a call, more than the IK.
        self._ik.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                             ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]
        self._cdll = cdll  # keeps the library loaded

    def _call(self, target, q_ref, respect_limits: bool, capacity: int, q, labels, within,
              left_out) -> int:
        return self._ik(target.ctypes.data, q_ref.ctypes.data, int(bool(respect_limits)),
                        q.ctypes.data, labels.ctypes.data, within.ctypes.data, int(capacity),
                        left_out.ctypes.data)

    def solve_single(self, target, q_ref, respect_limits: bool, capacity: int):
        """:func:`kinematics.ik_kernels.solve_single` with branch -1, ``q_ref`` the model's
        joints [rad] (not theta): (q (k, n), labels (k,), within (k,), status, left out)."""
        target = np.ascontiguousarray(target, np.float64)
        q_ref = np.ascontiguousarray(q_ref, np.float64)
        rows = max(capacity, 1)
        q, labels, within = np.empty((rows, self.n)), np.empty(rows, np.intc), np.empty(
            rows, np.intc)
        left_out = np.zeros(2, np.intc)
        count = self._call(target, q_ref, respect_limits, capacity, q, labels, within, left_out)
        if count < 0:  # NaN or infinite entries: the kernel's status 1
            return (np.empty((0, self.n)), np.empty(0, np.int64), np.empty(0, np.bool_), 1,
                    np.zeros(2, np.int64))
        return (q[:count], labels[:count].astype(np.int64), within[:count].astype(np.bool_), 0,
                left_out.astype(np.int64))

    def solve_batch(self, targets, q_ref, respect_limits: bool, capacity: int):
        """:func:`kinematics.ik_kernels.solve_batch` with branch -1, one target a call: (q
        (N, capacity, n) NaN-padded, labels (-1 padded), within, counts (N,), left out)."""
        targets = np.ascontiguousarray(targets, np.float64)
        q_ref = np.ascontiguousarray(q_ref, np.float64)
        count = len(targets)
        q = np.full((count, capacity, self.n), np.nan)
        labels = np.full((count, capacity), -1, np.intc)
        within = np.zeros((count, capacity), np.intc)
        counts = np.zeros(count, np.int64)
        left_out = np.zeros((count, 2), np.intc)
        rows = (targets, q, labels, within, left_out)  # row k of each at base + k * stride
        (t0, q0, l0, w0, o0), (ts, qs, ls, ws, os_) = zip(
            *((a.ctypes.data, a.strides[0]) for a in rows), strict=True)
        ref, flag, capacity = q_ref.ctypes.data, int(bool(respect_limits)), int(capacity)
        for k in range(count):
            found = self._ik(t0 + k * ts, ref, flag, q0 + k * qs, l0 + k * ls, w0 + k * ws,
                             capacity, o0 + k * os_)
            counts[k] = max(found, 0)  # the callers checked every target is finite
        return (q, labels.astype(np.int64), within.astype(np.bool_), counts,
                left_out.astype(np.int64))


def for_model(model) -> IKCode:
    """The model's C library (the checkout's build, or this user's cache's, compiled into
    the cache at first use), or why the numba kernels serve instead."""
    try:
        header, source = sources(model)
        name = library_name(header, source)
        path = CHECKOUT_DIR / name
        cdll = _open(path, own=False)
        if cdll is None:
            path = _user_dir() / name
            cdll = _open(path, own=True)
        if cdll is None:
            path = build(header, source, _user_dir(), name)
            cdll = _open(path, own=True)
    except (OSError, ControllerError) as exc:  # BuildError, CacheDirError, an export refused
        reason = f"the C closed form cannot be built ({exc}); the numba kernels serve"
        log.info("%s: %s", model.name, reason)
        return IKCode(Backend.NUMBA, reason)
    if cdll is None:
        reason = f"the C closed form built at {path} does not load; the numba kernels serve"
        log.info("%s: %s", model.name, reason)
        return IKCode(Backend.NUMBA, reason)
    return IKCode(Backend.C, f"the robot's C export, {path}",
                  ClosedFormLibrary(cdll, model.n, path))


def sources(model) -> tuple[str, str]:
    """The model's export in double precision, of the class its axes imply: (header,
    source). Not ``model.ik_method``: its self-check runs through this library."""
    from kinematics.c_export import generate

    return generate.export_sources(model, prefix=PREFIX, implied=True)


def library_name(header: str, source: str) -> str:
    """``robot-<key>.so``, the key a hash of every input of the build."""
    key = hashlib.sha256(repr((header, source, COMPILER, FLAGS)).encode())
    return f"{PREFIX}-{key.hexdigest()[:24]}.so"


def build(header: str, source: str, directory: Path, name: str) -> Path:
    """Compile into ``directory / name``, written atomically (a process loading it meanwhile
    sees the old file or the whole new one); returns its path."""
    compiler = shutil.which(COMPILER)
    if compiler is None:
        raise BuildError(f"no {COMPILER} on PATH")
    with tempfile.TemporaryDirectory(prefix="c-export-") as work:  # 0700, this process's own
        work = Path(work)
        (work / f"{PREFIX}.h").write_text(header)
        (work / f"{PREFIX}.c").write_text(source)
        built = work / name
        try:
            done = subprocess.run([compiler, *FLAGS, "-o", str(built), str(work / f"{PREFIX}.c"),
                                   "-lm"], capture_output=True, text=True,
                                  timeout=BUILD_TIMEOUT_S, cwd=work)
        except subprocess.TimeoutExpired:
            raise BuildError(f"{COMPILER} took over {BUILD_TIMEOUT_S} s") from None
        if done.returncode != 0:
            raise BuildError(f"{COMPILER} exit {done.returncode}: "
                             f"{' '.join(done.stderr.split())[:300]}")
        data = built.read_bytes()
    if directory == CHECKOUT_DIR:
        directory.mkdir(parents=True, exist_ok=True)
        return write_bytes_atomically(directory / name, data)
    return user_cache.write_cache_file(directory, name, data)


def _user_dir() -> Path:
    return user_cache.cache_dir(USER_CACHE_PART)


def _open(path: Path, own: bool) -> ctypes.CDLL | None:
    """The library at ``path`` if it is a regular file (not a link) that others cannot write,
    and, in the user cache (``own``), this user's; None otherwise. Its directory is private
    (the checkout's kernel cache, or :func:`user_cache.cache_dir`'s)."""
    try:
        found = os.lstat(path)
    except OSError:
        return None
    if (not stat.S_ISREG(found.st_mode) or found.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
            or found.st_size > MAX_LIBRARY_BYTES or (own and found.st_uid != os.geteuid())):
        return None
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:  # not a library for this machine
        log.info("%s does not load (%s)", path, exc)
        return None


def build_shipped() -> list[Path]:
    """``make setup``: every shipped closed-form robot's library, into the checkout."""
    from kinematics import ik_method
    from kinematics.model import RobotModel
    from kinematics.spec import load_spec, robot_names

    built = []
    for robot in robot_names():
        model = RobotModel(load_spec(robot), toolbox=False)
        if ik_method.structure_problem(model) is not None:  # numeric or redundant: numba
            continue
        header, source = sources(model)
        name = library_name(header, source)
        if _open(CHECKOUT_DIR / name, own=False) is None:
            built.append(build(header, source, CHECKOUT_DIR, name))
    return built


if __name__ == "__main__":
    for built_path in build_shipped():
        print(f"built {built_path.relative_to(ROOT)}")
