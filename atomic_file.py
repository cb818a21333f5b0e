"""Writing a file so that a crash leaves the old or the new one, never half of one.

Every file the project writes for an operator (poses, exported trajectories and
plots, URDFs, caches, the window's state file) goes through here.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path


def write_text_atomically(path, text: str) -> None:
    """UTF-8 text to ``path``, atomically (see :func:`write_bytes_atomically`)."""
    write_bytes_atomically(path, text.encode("utf-8"))


def write_bytes_atomically(path, data: bytes) -> None:
    """Temporary file in the same directory, fsync, rename over ``path``, fsync the directory.

    The new file keeps the permissions of the one it replaces; a new file gets the
    usual ones (0666 less the umask), not mkstemp's private 0600.
    """
    path = Path(path)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
            file.flush()
            os.fchmod(file.fileno(), _mode_for(path))
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)  # the rename itself survives a power loss
    finally:
        os.close(directory)


def _mode_for(path: Path) -> int:
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask
