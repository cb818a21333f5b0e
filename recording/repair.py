"""``record repair``: a recording cut short rewritten as a complete MCAP file.

A recording cut off by a kill (no summary, no footer, maybe half a chunk at its
end) is read as far as it is whole (:class:`recording.reading.Scan`, every cap
of :mod:`recording.bounds` checked before anything is expanded) and every
complete message is written, with its schemas, channels (their QoS metadata
included) and metadata records, into a NEW file with a summary and a footer,
which mcap's ``make_reader`` and rosbags open. The chunks keep their
boundaries, so a sample's JointState and its TF stay together. Dropped, and
said: the cut-off record at the end, chunks whose bytes are damaged (the ones
after them are kept), messages of channels never declared. A complete file is
copied (with a summary written anew).

The output is never an existing path: a new ``.mcap`` name in an existing
directory, written to a temporary file beside it and linked into place only
when finished (a refused or failed repair leaves nothing).
"""

from __future__ import annotations

import enum
import itertools
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from errors import OutputFileError
from recording import bounds, files
from recording.reading import CHUNK_END, RecordingState, Scan, open_recording

REPAIRED_NAME = "er50_repaired"  # the metadata record saying what was repaired
SUFFIX = ".repaired" + files.SUFFIX
_NEVER = 2**62  # mcap's own chunk size: the source's boundaries are kept instead
_FLUSH_BYTES = bounds.MAX_CHUNK_BYTES // 4  # a chunk is ended here at the latest (foreign files)


class RepairStatus(enum.Enum):
    REPAIRED = "repaired"  # the input was cut off or damaged: what was whole is in the output
    COPIED = "copied"  # the input was complete: the output holds all of it


@dataclass(frozen=True)
class RepairResult:
    status: RepairStatus
    message: str
    source: str
    path: str  # the file written
    kept: int  # messages written
    counts: dict  # topic -> messages written
    dropped_bytes: int  # bytes of the input not read (after the last complete record)
    dropped: tuple[str, ...]  # what was left out, one sentence each

    def as_dict(self) -> dict:
        return {"status": self.status.value, "message": self.message, "source": self.source,
                "path": self.path, "kept": self.kept, "messages": dict(self.counts),
                "dropped_bytes": self.dropped_bytes, "dropped": list(self.dropped)}


def default_output(source) -> Path:
    """``FILE.repaired.mcap`` beside ``FILE.mcap`` (``FILE.x`` -> ``FILE.x.repaired.mcap``)."""
    source = Path(source)
    stem = source.stem if source.suffix == files.SUFFIX else source.name
    return source.with_name(stem + SUFFIX)


def output_name(source, out=None) -> str:
    """The output as sentences name it: ``--out FILE`` as given, else the default output."""
    if out is None:
        return f"the default output {os.fspath(default_output(source))}"
    return f"--out {os.fspath(out)}"


def check_output(source, out=None) -> Path:
    """The path the repaired file may be written to (``out`` None: :func:`default_output`);
    OutputFileError (one line, naming it as :func:`output_name` does) when it exists
    (whatever it is: a file, the input, a link, a device), does not end in ``.mcap`` or its
    directory does not exist. Writes nothing."""
    target = default_output(source) if out is None else Path(out)
    name = output_name(source, out)
    try:
        info = os.lstat(target)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise OutputFileError(f"{name}: cannot be written ({exc.strerror or exc})") from None
    if info is not None:
        if stat.S_ISLNK(info.st_mode):
            raise OutputFileError(f"{name}: is a symbolic link; the repaired recording goes "
                                  "only to a new file: give a new name with --out")
        if not stat.S_ISREG(info.st_mode):
            from regular_file import kind_of

            raise OutputFileError(f"{name}: is {kind_of(info.st_mode)}, not a new file; give "
                                  "a new name with --out")
        try:
            same = os.path.samefile(source, target)
        except OSError:
            same = False
        if same:
            raise OutputFileError(f"{name}: is the recording being repaired; it is only read: "
                                  "give a new name with --out")
        raise OutputFileError(f"{name}: exists; it is left alone: give a new name with --out")
    if target.suffix != files.SUFFIX:
        raise OutputFileError(f"{name}: a recording is an MCAP file; give a name ending in "
                              f"{files.SUFFIX}")
    if not target.parent.is_dir():
        raise OutputFileError(f"{name}: the directory {target.parent} does not exist")
    return target


def repair(path, out=None) -> RepairResult:
    """Rewrite the recording at ``path`` into ``out`` (default :func:`default_output`).

    InputError for an input that is not MCAP or is over a bound; OutputFileError for an
    output refused by :func:`check_output` (checked before the input is read)."""
    source = os.fspath(path)
    target, name = check_output(source, out), output_name(source, out)
    with os.fdopen(open_recording(source), "rb") as stream:
        scan = Scan(stream, source, skip_damaged=True)
        handle, temporary = _create_temporary(target, name)
        try:
            with os.fdopen(handle, "wb") as output:
                kept, counts, unknown = _copy(scan, output, source)
                output.flush()
                os.fsync(output.fileno())
            _link(temporary, target, name)
        finally:
            _remove(temporary)
    return _result(scan, source, target, kept, counts, unknown)


def _copy(scan: Scan, output, source: str) -> tuple[int, dict, int]:
    """Every whole record of ``scan`` into an mcap writer on ``output``; the messages kept,
    per topic, and those of channels never declared (dropped)."""
    from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    writer = Writer(output, chunk_size=_NEVER, compression=CompressionType.ZSTD)
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, tuple[int, str]] = {}
    counts: dict[str, int] = {}
    kept = unknown = pending = 0
    records = scan.records()
    first = next(records, None)
    writer.start(profile=first.profile if isinstance(first, Header) else "",
                 library="er50-controller record repair")
    rest = [] if first is None or isinstance(first, Header) else [first]
    for record in itertools.chain(rest, records):
        if record is CHUNK_END:
            if pending:
                writer.flush()  # the source's chunk ends here: so does ours
                pending = 0
        elif isinstance(record, Message):
            channel = channel_ids.get(record.channel_id)
            if channel is None:
                unknown += 1
                continue
            writer.add_message(channel[0], log_time=record.log_time, data=record.data,
                               publish_time=record.publish_time, sequence=record.sequence)
            kept += 1
            counts[channel[1]] = counts.get(channel[1], 0) + 1
            pending += 31 + len(record.data)
            if pending >= _FLUSH_BYTES:
                writer.flush()
                pending = 0
        elif isinstance(record, Schema):
            if record.id and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                               record.data)
        elif isinstance(record, Channel):
            if record.id not in channel_ids and (record.schema_id == 0
                                                 or record.schema_id in schema_ids):
                channel_ids[record.id] = (writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                    dict(record.metadata)), record.topic)
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))
        elif isinstance(record, Attachment):
            writer.add_attachment(record.create_time, record.log_time, record.name,
                                  record.media_type, record.data)
    writer.add_metadata(REPAIRED_NAME, {"source": source, "kept_messages": str(kept),
                                        "state": scan.state.value,
                                        "dropped": "; ".join(_dropped(scan, unknown))
                                        or "nothing"})
    writer.finish()
    return kept, counts, unknown


def _dropped(scan: Scan, unknown: int) -> list[str]:
    dropped = list(scan.damaged)
    left = scan.size - scan.end
    if scan.state is RecordingState.TRUNCATED and left:
        what = f"a {scan.cut_record} cut off" if scan.cut_record else "half a record header"
        dropped.append(f"the last {left} bytes ({what})")
    elif scan.state is RecordingState.CORRUPT:
        dropped.append(f"the last {left} bytes: {scan.problem}")
    if unknown:
        dropped.append(f"{unknown} messages of channels never declared")
    if scan.state is not RecordingState.COMPLETE:
        dropped.append("it had no summary and no footer (written anew)")
    return dropped


def _result(scan, source, target, kept, counts, unknown) -> RepairResult:
    dropped = tuple(_dropped(scan, unknown))
    whole = scan.state is RecordingState.COMPLETE and not dropped
    status = RepairStatus.COPIED if whole else RepairStatus.REPAIRED
    if whole:
        message = (f"Copied {source} to {target} with a summary: kept {kept} messages; "
                   "nothing dropped.")
    else:
        message = (f"Wrote {target}: kept {kept} messages of {source}; dropped "
                   f"{'; '.join(dropped)}.")
    return RepairResult(status, message, source, str(target), kept, counts,
                        scan.size - scan.end, dropped)


def _create_temporary(target: Path, name: str) -> tuple[int, Path]:
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
    for attempt in range(1, 101):
        temporary = target.with_name(f".{target.name}.{os.getpid()}-{attempt}.tmp")
        try:
            return os.open(temporary, flags, 0o666), temporary
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputFileError(f"{name}: cannot be written "
                                  f"({exc.strerror or exc})") from None
    raise OutputFileError(f"{name}: 100 temporary files of it exist already; give a "
                          "new name with --out")


def _link(temporary: Path, target: Path, name: str) -> None:
    """The finished file linked to its name: fails, never replaces, if anything appeared."""
    try:
        os.link(temporary, target, follow_symlinks=False)
    except FileExistsError:
        raise OutputFileError(f"{name}: appeared while the repair was written; it is "
                              "left alone: give a new name with --out") from None
    except OSError as exc:
        raise OutputFileError(f"{name}: cannot be written ({exc.strerror or exc})") from None
    try:
        directory = os.open(target.parent, os.O_RDONLY)
        try:
            os.fsync(directory)
        finally:
            os.close(directory)
    except OSError:
        pass  # linked: the sync only makes it survive a power loss


def _remove(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass
