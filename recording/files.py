"""Where a recording goes: a new ``.mcap`` file, or one of our own recordings replaced.

House rule: never write over what is not ours. A recording is written into
a temporary file beside the target (``.NAME.<pid>.tmp``, :func:`create`) and
renamed to the target (:func:`promote`) when it first holds motion (the first
sample sent) or, for a run that sent none, when it is closed: from the first
sample on, the target name holds the growing file, so a run cut off by a kill
leaves every complete chunk readable under the name the operator gave, while a
command refused or failed before any motion leaves the target as it was (a
kill before the first sample leaves only the hidden temporary file). The
target must be a new path in an existing, writable directory, or a regular
file that is a recording made by this controller (its first record after the
MCAP header is our metadata record, :data:`METADATA_NAME`), which is
replaced. Refused, in one line, before anything moves: a symbolic link (even to a recording), a
directory, a device, a FIFO, a socket, any other existing file, a name not
ending in ``.mcap``, a directory that does not exist or cannot be written.

The window's recordings go to :func:`default_folder`, named by
:func:`recording_name` (the local time, then the robot).
"""

from __future__ import annotations

import errno
import os
import re
import stat
import struct
import time
from pathlib import Path

from errors import OutputFileError
from regular_file import kind_of

SUFFIX = ".mcap"
METADATA_NAME = "er50_recording"  # the metadata record that marks a recording as ours
RESULT_NAME = "er50_result"  # the metadata record with the run's status, written at the end
MCAP_MAGIC = b"\x89MCAP0\r\n"
_OPCODE_HEADER, _OPCODE_METADATA = 0x01, 0x0C
TEMPORARY_SUFFIX = ".tmp"  # never .mcap: a --record target cannot name a temporary file
_TEMPORARY_ATTEMPTS = 100
_PROBE_BYTES = 4096  # a header and our metadata record fit in this
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def check_target(path) -> tuple[Path, bool]:
    """The path a recording may be written to, and whether it replaces a recording of ours.

    OutputFileError (one line) for every refusal in the module docstring. Writes nothing.
    """
    text = os.fspath(path)
    if not text or text.endswith(os.sep):
        raise OutputFileError(f"--record {text or '(empty)'}: names a directory; give a "
                              f"file name ending in {SUFFIX}")
    target = Path(text)
    if target.suffix != SUFFIX:
        raise OutputFileError(f"--record {text}: a recording is an MCAP file; give a name "
                              f"ending in {SUFFIX}")
    try:
        info = os.lstat(target)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise OutputFileError(f"--record {text}: cannot be written ({_reason(exc)})") from exc
    ours = False
    if info is not None:
        if stat.S_ISLNK(info.st_mode):
            raise OutputFileError(f"--record {text}: is a symbolic link; a recording is written "
                                  "only to a new file or over a recording of ours, never "
                                  "through a link")
        if not stat.S_ISREG(info.st_mode):
            raise OutputFileError(f"--record {text}: is {kind_of(info.st_mode)}, not a file; "
                                  f"give a file name ending in {SUFFIX}")
        if not is_our_recording(target):
            raise OutputFileError(f"--record {text}: exists and is not a recording made by "
                                  "this controller; it is left alone: give a new file name")
        ours = True
    directory = target.parent
    if not directory.is_dir():
        raise OutputFileError(f"--record {text}: the directory {directory} does not exist")
    return target, ours


def create(path) -> tuple[object, Path, Path]:
    """A temporary file beside the target, opened for writing, the target and the temporary path.

    The temporary file (``.NAME.<pid>.tmp``, created ``O_EXCL``, links never
    followed) takes the recording until :func:`promote` renames it over the
    target; nothing at the target is touched here, so a command refused now
    leaves a recording of ours that it would have replaced as it was.
    OutputFileError when the directory cannot be written (checked by creating
    the file, which also works as root).
    """
    target, _ours = check_target(path)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
    for attempt in range(1, _TEMPORARY_ATTEMPTS + 1):
        tag = f"{os.getpid()}" if attempt == 1 else f"{os.getpid()}-{attempt}"
        temporary = target.with_name(f".{target.name}.{tag}{TEMPORARY_SUFFIX}")
        try:
            handle = os.open(temporary, flags, 0o666)
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputFileError(f"--record {target}: cannot be written ({_reason(exc)})") \
                from exc
        return os.fdopen(handle, "wb"), target, temporary
    raise OutputFileError(f"--record {target}: {_TEMPORARY_ATTEMPTS} temporary files of it "
                          "exist already; give a new file name")


def promote(temporary: Path, target: Path) -> None:
    """The temporary file renamed to ``target``, checked again as :func:`check_target` does
    (what appeared there since is never replaced unless it is a recording of ours).

    A new path is taken with a hard link (fails if anything appeared: never clobbers);
    a recording of ours is replaced with a rename. OutputFileError when refused.
    """
    _, ours = check_target(target)
    try:
        if ours:
            os.replace(temporary, target)
        else:
            os.link(temporary, target, follow_symlinks=False)
            os.unlink(temporary)
    except FileExistsError:
        raise OutputFileError(f"--record {target}: appeared while it was being recorded; "
                              f"it is left alone: the recording is {temporary}") from None
    except OSError as exc:
        raise OutputFileError(f"--record {target}: cannot be written ({_reason(exc)}); the "
                              f"recording is {temporary}") from exc


def is_our_recording(path) -> bool:
    """Whether the regular file at ``path`` starts as our recordings do (magic, header,
    our metadata record). Reads at most a few KiB; never follows a FIFO into a wait."""
    try:
        handle = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(handle).st_mode):
            return False
        data = os.read(handle, _PROBE_BYTES)
    except OSError:
        return False
    finally:
        os.close(handle)
    return first_metadata_name(data) == METADATA_NAME


def first_metadata_name(data: bytes) -> str | None:
    """The name of the metadata record right after an MCAP file's header, or None."""
    if not data.startswith(MCAP_MAGIC):
        return None
    offset = len(MCAP_MAGIC)
    try:
        opcode, length = struct.unpack_from("<BQ", data, offset)
        if opcode != _OPCODE_HEADER:
            return None
        offset += 9 + length
        opcode, length = struct.unpack_from("<BQ", data, offset)
        if opcode != _OPCODE_METADATA:
            return None
        (size,) = struct.unpack_from("<I", data, offset + 9)
        name = data[offset + 13:offset + 13 + size]
        return name.decode("utf-8") if len(name) == size else None
    except (struct.error, UnicodeDecodeError):
        return None


def default_folder() -> Path:
    """Where the window's recordings go: ``$XDG_DATA_HOME/er50-controller/recordings``
    (``~/.local/share/...`` when XDG_DATA_HOME is unset)."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(Path.home(), ".local", "share")
    return Path(base) / "er50-controller" / "recordings"


def recording_name(folder, robot: str, when: float | None = None) -> Path:
    """A new path in ``folder``: ``YYYY-MM-DD_HH-MM-SS_ROBOT.mcap`` (local time), with
    ``-2``, ``-3``... when that name is taken."""
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S", time.localtime(when))
    robot = _UNSAFE.sub("_", robot).strip("_.") or "robot"
    folder = Path(folder)
    candidate = folder / f"{stamp}_{robot}{SUFFIX}"
    count = 1
    while os.path.lexists(candidate):
        count += 1
        candidate = folder / f"{stamp}_{robot}-{count}{SUFFIX}"
    return candidate


def _reason(exc: OSError) -> str:
    if exc.errno == errno.ENOTDIR:
        return "a part of the path is a file, not a directory"
    if exc.errno == errno.ELOOP:
        return "a symbolic link"
    return exc.strerror or str(exc)
