"""Derivations on disk, keyed by the robot file's content, so SymPy runs once per robot.

The key is a SHA-256 of what the robot file says once parsed (every joint
parameter, limit and speed, base, tool, home, name and kind) together with
:data:`CACHE_FORMAT`, the SymPy version and the source of the modules that
derive: changing a number in the YAML, or the code, makes a new entry;
reformatting the file or editing its comments does not. Entries are JSON
files written atomically. An entry that cannot be read (truncated, edited,
from another format) is a cache miss: it is logged, derived again and
overwritten; a cache holds nothing the user made, so nothing is moved aside.

Default location: ``$XDG_CACHE_HOME/er50-controller/lab`` (``~/.cache/...``),
outside the checkout.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
from pathlib import Path

import numpy as np
import sympy as sp

from atomic_file import write_text_atomically
from kinematics.spec import RobotSpec

log = logging.getLogger(__name__)

CACHE_FORMAT = 1  # bump when the stored form changes
APP_DIR_NAME = "er50-controller"
# The modules whose output is stored; their source is part of the key.
DERIVING_MODULES = ("symbolic.py", "singularities.py", "codegen.py", "derivation.py", "cache.py")


@functools.cache
def code_digest() -> str:
    digest = hashlib.sha256()
    for name in DERIVING_MODULES:
        digest.update((Path(__file__).parent / name).read_bytes())
    return digest.hexdigest()


def default_cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / APP_DIR_NAME / "lab"


def content_key(spec: RobotSpec) -> str:
    """Hex digest identifying the derivation of ``spec``."""
    content = {
        "format": CACHE_FORMAT,
        "sympy": sp.__version__,
        "code": code_digest(),
        "name": spec.name,
        "kind": spec.kind.value,
        "convention": spec.convention.value,
        "joints": [[j.name, repr(j.a), repr(j.alpha), repr(j.d), repr(j.theta_offset),
                    repr(j.lower), repr(j.upper), repr(j.max_speed), repr(j.max_accel)]
                   for j in spec.joints],
        "base": [repr(float(v)) for v in np.ravel(spec.base)],
        "tool": [repr(float(v)) for v in np.ravel(spec.tool)],
        "home": [repr(float(v)) for v in spec.home],
    }
    text = json.dumps(content, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class DerivationCache:
    """JSON payloads by key in ``directory``, with an in-memory layer for this process."""

    def __init__(self, directory: Path | None = None):
        self.directory = Path(directory) if directory is not None else default_cache_dir()
        self._memory: dict[str, object] = {}

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.json"

    def remembered(self, key: str):
        """What :meth:`remember` kept for ``key`` in this process, or None."""
        return self._memory.get(key)

    def remember(self, key: str, value) -> None:
        self._memory[key] = value

    def load(self, key: str) -> dict | None:
        """The stored payload, or None when absent or unreadable (then it is rewritten later)."""
        path = self.path(key)
        try:
            payload = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            log.warning("ignoring unreadable lab cache entry %s (%s); deriving again", path, exc)
            return None
        if not isinstance(payload, dict) or payload.get("format") != CACHE_FORMAT \
                or payload.get("key") != key:
            log.warning("ignoring lab cache entry %s of another format; deriving again", path)
            return None
        return payload

    def store(self, key: str, payload: dict) -> Path:
        self.directory.mkdir(parents=True, exist_ok=True)
        stored = {**payload, "format": CACHE_FORMAT, "key": key}
        path = self.path(key)
        write_text_atomically(path, json.dumps(stored, indent=1, allow_nan=False))
        return path
