"""This user's cache directory, ``$XDG_CACHE_HOME/er50-controller`` (``~/.cache/...``).

Every cache the project keeps outside the checkout (generated URDFs, the kinematics
lab's derivations, the window's logs) lives under it, never under a shared ``/tmp``
name that another local user could create first or fill with links. Each directory
from ``er50-controller`` down is made 0700 and used only while it is a real directory
(not a symbolic link) owned by this user that nobody else can write into; one that
others can read is tightened to 0700 (the project's own older versions made them 0755),
anything else is a :class:`CacheDirError` naming it. Files are written to a new
temporary name (``O_CREAT | O_EXCL | O_NOFOLLOW``) and renamed over the entry, so a
link planted at the entry's name is replaced, never followed.
"""

from __future__ import annotations

import contextlib
import os
import stat
from pathlib import Path

from errors import DataFileError

APP_DIR_NAME = "er50-controller"
_OTHERS_WRITE = stat.S_IWGRP | stat.S_IWOTH
_DIRECTORY_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_NEW_FILE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC


class CacheDirError(DataFileError):
    """A cache directory is not this user's private directory (or cannot be made)."""


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/er50-controller``, or ``~/.cache/er50-controller`` when it is unset
    or relative (the XDG specification ignores a relative one). Not created here."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):
        base = os.path.join(Path.home(), ".cache")
    return Path(base) / APP_DIR_NAME


def cache_dir(*parts: str) -> Path:
    """``cache_root() / parts...``, every level from the root down made and checked
    (see the module docstring); returns the innermost."""
    directory = cache_root()
    private_dir(directory)
    for part in parts:
        directory = directory / part
        private_dir(directory)
    return directory


def private_dir(directory: Path) -> Path:
    """``directory`` as this user's 0700 directory: made if missing (its parents the usual
    way), refused with CacheDirError if it is a link, not a directory, someone else's, or
    writable by others; a mode with read bits for others is tightened to 0700."""
    directory = Path(directory)
    must = ("must be a directory of this user's that nobody else can write into (remove it, "
            "or set XDG_CACHE_HOME to another place)")
    try:
        directory.parent.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(FileExistsError):
            directory.mkdir(mode=0o700)
        handle = os.open(directory, _DIRECTORY_FLAGS)
    except OSError as exc:
        what = "is a symbolic link or not a directory" if os.path.islink(directory) \
            else (exc.strerror or str(exc))
        raise CacheDirError(f"the cache directory {directory} {what}; it {must}") from None
    try:
        found = os.fstat(handle)
        if found.st_uid != os.geteuid():
            raise CacheDirError(f"the cache directory {directory} belongs to user "
                                f"{found.st_uid}, not to this user ({os.geteuid()}); it {must}")
        mode = stat.S_IMODE(found.st_mode)
        if mode & _OTHERS_WRITE:
            raise CacheDirError(f"the cache directory {directory} has mode {mode:o}: others "
                                f"can write into it; it {must}")
        if mode & 0o077:
            os.fchmod(handle, mode & 0o700)
    finally:
        os.close(handle)
    return directory


def write_cache_file(directory: Path, name: str, data: bytes) -> Path:
    """``data`` as ``directory / name`` (0600), atomically: written to a new temporary name
    in the checked directory, synced, renamed over whatever had the name (a planted link
    is replaced, its target untouched). Returns the path written."""
    directory = private_dir(directory)
    if not name or os.sep in name or name in (".", ".."):
        raise ValueError(f"a cache entry's name is a plain file name, got {name!r}")
    folder = os.open(directory, _DIRECTORY_FLAGS)
    try:
        temporary = f".{name}.{os.getpid()}.{os.urandom(4).hex()}.tmp"
        handle = os.open(temporary, _NEW_FILE_FLAGS, 0o600, dir_fd=folder)
        try:
            with os.fdopen(handle, "wb") as file:
                file.write(data)
                file.flush()
                os.fsync(file.fileno())
            os.rename(temporary, name, src_dir_fd=folder, dst_dir_fd=folder)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temporary, dir_fd=folder)
            raise
        os.fsync(folder)
    except OSError as exc:
        raise CacheDirError(f"{directory / name}: cannot be written "
                            f"({exc.strerror or exc})") from None
    finally:
        os.close(folder)
    return directory / name


def read_cache_file(path: Path, max_bytes: int) -> bytes | None:
    """The bytes of the cache entry at ``path`` if it is a regular file of this user's (a
    link is not followed) of at most ``max_bytes``; None otherwise (a miss: write it)."""
    try:
        handle = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return None
    with os.fdopen(handle, "rb") as file:
        found = os.fstat(file.fileno())
        if not stat.S_ISREG(found.st_mode) or found.st_uid != os.geteuid() \
                or found.st_size > max_bytes:
            return None
        return file.read(max_bytes + 1)
