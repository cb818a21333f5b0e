"""Reading an input file that must be a regular file: a FIFO never blocks, a device is never read.

Robot, path, scene and pose files are read through here, so that a wrong path
is refused at once with the reason (no such file, a directory, a FIFO, a
device, a name too long) instead of hanging or failing with an internal error.
"""

from __future__ import annotations

import errno
import os
import stat

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"),
          (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"))


class NotReadable(Exception):
    """Why a file cannot be read, as a short phrase (the caller names the file and its role).

    ``missing``: there is no file at the path (a store may take that for an empty one).
    """

    def __init__(self, reason: str, missing: bool = False):
        super().__init__(reason)
        self.missing = missing


def read_regular_bytes(path, max_bytes: int | None = None) -> bytes:
    """The bytes of the regular file at ``path`` (links followed); NotReadable otherwise.

    The type is checked before the file is opened (opening some devices acts on
    them) and again on the open descriptor; O_NONBLOCK keeps a FIFO swapped in
    between from blocking. ``max_bytes``: larger files are refused unread.
    """
    try:
        _check_regular(os.stat(path).st_mode)
        handle = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise NotReadable(_reason(exc), missing=exc.errno == errno.ENOENT) from exc
    try:
        info = os.fstat(handle)
        _check_regular(info.st_mode)
        if max_bytes is not None and info.st_size > max_bytes:
            raise NotReadable(f"is {_size_text(info.st_size)}, larger than "
                              f"{_size_text(max_bytes)}, the most allowed")
        with os.fdopen(handle, "rb", closefd=False) as file:
            data = file.read() if max_bytes is None else file.read(max_bytes + 1)
    except OSError as exc:
        raise NotReadable(_reason(exc)) from exc
    finally:
        os.close(handle)
    if max_bytes is not None and len(data) > max_bytes:
        raise NotReadable(f"grew larger than {_size_text(max_bytes)}, the most allowed, while it "
                          "was read")
    return data


def kind_of(mode: int) -> str:
    """What a file that is not a regular one is: "a directory", "a FIFO", ..."""
    return next((name for test, name in _KINDS if test(mode)), "a special file")


def _check_regular(mode: int) -> None:
    if not stat.S_ISREG(mode):
        raise NotReadable(f"is {kind_of(mode)}, not a regular file")


def _reason(exc: OSError) -> str:
    if exc.errno == errno.ENOENT:
        return "does not exist"
    if exc.errno == errno.ENAMETOOLONG:
        return "file name too long for the file system"
    if exc.errno == errno.ENOTDIR:
        return "a part of the path is a file, not a directory"
    return f"cannot be read ({exc.strerror or exc})"


def _size_text(size: int) -> str:
    """'64 KiB', '16 MiB', '60.1 MiB': a file size as an operator reads it."""
    if size < 2**20:
        return f"{size / 2**10:.3g} KiB"
    return f"{size / 2**20:.3g} MiB"
