"""Writing a file so that a crash leaves the old or the new one, never half of one.

Every file the project writes for an operator (poses, exported trajectories and
plots, URDFs, caches, the window's state file) goes through here. Only a
regular file or a new path is written: a symbolic link is followed and its
target replaced (the link stays a link), while a directory, a device, a FIFO or
a socket is refused with :class:`OutputFileError`, as is a path whose directory
does not exist. Temporary files a killed write left beside the target
(``.NAME.XXXXXXXX.tmp``) are removed by the next write of that target.
"""

from __future__ import annotations

import errno
import logging
import os
import re
import stat
import tempfile
import time
from pathlib import Path

from errors import OutputFileError
from regular_file import kind_of

log = logging.getLogger(__name__)

# A temporary file this old is left over from a killed write: a live one lasts milliseconds.
STALE_TEMPORARY_S = 60.0


def write_text_atomically(path, text: str) -> Path:
    """UTF-8 text to ``path``, atomically (see :func:`write_bytes_atomically`)."""
    return write_bytes_atomically(path, text.encode("utf-8"))


def write_bytes_atomically(path, data: bytes) -> Path:
    """Temporary file beside the target, fsync, rename over it, fsync the directory.

    Returns the file written: ``path``, or the target of the link ``path`` is.
    The new file keeps the permissions of the one it replaces; a new file gets the
    usual ones (0666 less the umask), not mkstemp's private 0600.
    """
    target = writable_target(path)
    try:
        _remove_stale_temporaries(target)
        handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                             suffix=".tmp")
    except OSError as exc:
        raise OutputFileError(f"{os.fspath(path)}: cannot be written (no new file can be made "
                              f"in {target.parent}: {exc.strerror or exc})") from exc
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
            file.flush()
            os.fchmod(file.fileno(), _mode_for(target))
            os.fsync(file.fileno())
        os.replace(temporary, target)
    except OSError as exc:
        Path(temporary).unlink(missing_ok=True)
        raise _refusal(path, exc) from exc
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    try:  # written and renamed: the rest only makes the rename survive a power loss
        directory = os.open(target.parent, os.O_RDONLY)
        try:
            os.fsync(directory)
        finally:
            os.close(directory)
    except OSError as exc:
        log.warning("%s: written, but its directory could not be synced (%s)", target, exc)
    return target


def writable_target(path) -> Path:
    """The regular file (or new path) a write to ``path`` replaces; OutputFileError if none.

    Checks what can be checked before any work is done, so a command can refuse a
    bad output path before it plans; the write checks again.
    """
    text = os.fspath(path)
    if not text or text.endswith(os.sep):
        raise OutputFileError(f"{text or 'an empty path'}: names a directory, not a file")
    target = Path(os.path.realpath(text))
    try:
        mode = target.lstat().st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise _refusal(text, exc) from exc
    if mode is not None and stat.S_ISLNK(mode):
        raise OutputFileError(f"{text}: a symbolic link that leads nowhere (a loop)")
    if mode is not None and not stat.S_ISREG(mode):
        kind = kind_of(mode)
        via = f" (linked to {target})" if os.path.islink(text) else ""
        raise OutputFileError(f"{text}: is {kind}{via}, not a regular file; give a file name")
    if not target.parent.is_dir():
        raise OutputFileError(f"{text}: the directory {target.parent} does not exist")
    return target


def _refusal(path, exc: OSError) -> OutputFileError:
    reason = exc.strerror or str(exc)
    if exc.errno == errno.ENOTDIR:
        reason = "a part of the path is a file, not a directory"
    return OutputFileError(f"{os.fspath(path)}: cannot be written ({reason})")


def _remove_stale_temporaries(target: Path) -> None:
    """Our own temporary files of ``target`` older than STALE_TEMPORARY_S, left by a kill."""
    pattern = re.compile(re.escape(f".{target.name}.") + r"[a-z0-9_]{8}\.tmp")
    now = time.time()
    for entry in os.scandir(target.parent):
        if not pattern.fullmatch(entry.name):
            continue
        try:
            info = entry.stat(follow_symlinks=False)
            if (stat.S_ISREG(info.st_mode) and info.st_uid == os.geteuid()
                    and now - info.st_mtime > STALE_TEMPORARY_S):
                os.unlink(entry.path)
        except FileNotFoundError:
            continue  # another writer removed it first


def _mode_for(path: Path) -> int:
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask
