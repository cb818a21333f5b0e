"""Derivations on disk, keyed by the robot file's content, so SymPy runs once per robot.

The key is a SHA-256 of what the robot file says once parsed (every joint
parameter, limit and speed, base, tool, home, name and kind) together with
:data:`CACHE_FORMAT`, the SymPy version and the source of the modules that
derive: changing a number in the YAML, or the code, makes a new entry;
reformatting the file or editing its comments does not. Entries are JSON
files written atomically. An entry that cannot be read (truncated, from
another format) is a cache miss: it is logged, derived again and overwritten;
a cache holds nothing the user made, so nothing is moved aside.

An entry holds generated source that is executed and expressions that SymPy
parses by evaluating them, so it is used only when it is provably ours: each
entry carries an HMAC-SHA256 of its key (which covers the robot file and the
deriving code) and its payload, keyed by a secret of 32 random bytes in
``SECRET_NAME`` beside the entries, a file created 0600 and used only while it
is a regular file owned by this user that nobody else can read or write. An
entry edited by hand or written by anyone without the secret fails the check
before any of it is parsed, and is derived again. (A plain hash stored beside
the payload would prove nothing: whoever edits the file can recompute it.)

Default location: ``$XDG_CACHE_HOME/er50-controller/lab`` (``~/.cache/...``),
outside the checkout, each level made and checked by :func:`user_cache.cache_dir`.
"""

from __future__ import annotations

import functools
import hashlib
import hmac
import json
import logging
import os
import stat
import tempfile
from pathlib import Path

import numpy as np
import sympy as sp

import user_cache
from atomic_file import write_text_atomically
from kinematics.spec import RobotSpec
from regular_file import NotReadable, read_regular_bytes
from user_cache import APP_DIR_NAME  # noqa: F401  (the tests build paths with it)

log = logging.getLogger(__name__)

CACHE_FORMAT = 2  # bump when the stored form changes
SECRET_NAME = "signing.key"
SECRET_BYTES = 32
MAX_ENTRY_BYTES = 64 * 2**20  # the ER50's entry is about 100 kB
# The modules whose output is stored; their source is part of the key.
DERIVING_MODULES = ("symbolic.py", "singularities.py", "codegen.py", "derivation.py", "cache.py")


@functools.cache
def code_digest() -> str:
    digest = hashlib.sha256()
    for name in DERIVING_MODULES:
        digest.update((Path(__file__).parent / name).read_bytes())
    return digest.hexdigest()


def default_cache_dir() -> Path:
    return user_cache.cache_root() / "lab"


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
        """The stored payload, or None when absent, unreadable or not signed by this user."""
        path = self.path(key)
        try:
            stored = json.loads(read_regular_bytes(path, MAX_ENTRY_BYTES).decode("utf-8"))
        except NotReadable as exc:
            if not exc.missing:
                log.warning("ignoring lab cache entry %s (%s); deriving again", path, exc)
            return None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            log.warning("ignoring unreadable lab cache entry %s (%s); deriving again", path, exc)
            return None
        if not isinstance(stored, dict) or stored.get("format") != CACHE_FORMAT \
                or stored.get("key") != key or not isinstance(stored.get("payload"), str) \
                or not isinstance(stored.get("mac"), str):
            log.warning("ignoring lab cache entry %s of another format; deriving again", path)
            return None
        secret = self._secret(create=False)
        if secret is None or not hmac.compare_digest(  # as bytes: any text compares, none raises
                stored["mac"].encode("utf-8", "replace"),
                _mac(secret, key, stored["payload"]).encode()):
            log.warning("ignoring lab cache entry %s: it is not signed with this user's key "
                        "(edited, or written by someone else); deriving again", path)
            return None
        try:
            payload = json.loads(stored["payload"])
        except json.JSONDecodeError as exc:
            log.warning("ignoring unreadable lab cache entry %s (%s); deriving again", path, exc)
            return None
        return payload if isinstance(payload, dict) else None

    def store(self, key: str, payload: dict) -> Path:
        if self.directory == default_cache_dir():  # every level from er50-controller down
            user_cache.cache_dir("lab")  # 0700, this user's: refused otherwise
        else:
            user_cache.private_dir(self.directory)
        secret = self._secret(create=True)
        if secret is None:
            raise PermissionError(f"the signing key {self.directory / SECRET_NAME} is not "
                                  "this user's private file; nothing is cached")
        text = json.dumps(payload, indent=1, allow_nan=False)
        stored = {"format": CACHE_FORMAT, "key": key, "mac": _mac(secret, key, text),
                  "payload": text}
        path = self.path(key)
        write_text_atomically(path, json.dumps(stored))
        return path

    def _secret(self, create: bool) -> bytes | None:
        path = self.directory / SECRET_NAME
        secret = _read_secret(path)
        if secret is None and create and not os.path.lexists(path):
            _create_secret(path)
            secret = _read_secret(path)
        return secret


def _read_secret(path: Path) -> bytes | None:
    """This user's signing key; None when there is none (or one not to be trusted).

    A key made by another user, or readable or writable by one, signs nothing:
    that user could forge entries with it.
    """
    try:
        handle = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        return None
    except OSError as exc:  # a link (O_NOFOLLOW), or unreadable
        log.warning("not using the lab cache: its signing key %s cannot be opened (%s)",
                    path, exc.strerror or exc)
        return None
    with os.fdopen(handle, "rb") as file:
        info = os.fstat(file.fileno())
        if not stat.S_ISREG(info.st_mode) or info.st_uid != os.geteuid() \
                or info.st_mode & 0o077 or info.st_size != SECRET_BYTES:
            log.warning("not using the lab cache: its signing key %s is not a private file "
                        "of this user (mode %o, owner %d)", path, stat.S_IMODE(info.st_mode),
                        info.st_uid)
            return None
        return file.read()


def _mac(secret: bytes, key: str, payload_text: str) -> str:
    message = f"{CACHE_FORMAT}\n{key}\n{payload_text}".encode()
    return hmac.new(secret, message, hashlib.sha256).hexdigest()


def _create_secret(path: Path) -> None:
    """A new random key at ``path``, made whole (0600) before it appears; the first one wins."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")  # 0600
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(os.urandom(SECRET_BYTES))
            file.flush()
            os.fsync(file.fileno())
        try:
            os.link(temporary, path)
        except FileExistsError:
            pass  # another process made one first: both use that one
    finally:
        os.unlink(temporary)
