"""Reading a recording back for ``record show``: robot, duration, channels, the run, its events.

Read-only: the file is opened for reading only (a FIFO or a device is
refused unopened) and read front to back record by record (mcap's stream
reader), so a recording cut off by a kill or damaged at some point is
summarised up to its last complete record, and the summary says where it
ends and why. A file that is not MCAP at all is an InputError.
"""

from __future__ import annotations

import enum
import os
import stat
from dataclasses import dataclass, field

from errors import InputError
from recording import files

MAX_FILE_BYTES = 2 * 2**30  # a recording is capped well below this (recorder.DEFAULT_LIMIT_BYTES)
MAX_RECORD_BYTES = 1 * 2**30
MAX_EVENTS = 1000  # events listed; more are counted


class RecordingState(enum.Enum):
    COMPLETE = "complete"  # finished: footer and summary present
    TRUNCATED = "truncated"  # ends mid-record, without its end (a kill, a full disk)
    CORRUPT = "corrupt"  # a record could not be read (damaged bytes)


@dataclass(frozen=True)
class ChannelCount:
    topic: str
    type: str
    messages: int


@dataclass(frozen=True)
class RecordingSummary:
    state: RecordingState
    message: str  # what the file holds, in a sentence (and where it ends, when cut off)
    path: str
    ours: bool  # made by this controller (our metadata record)
    robot: str | None
    output: str | None
    label: str | None
    start_ns: int | None  # the first message's log time
    duration_s: float  # first to last message
    motion_s: float  # first to last sample sent (/joint_commands)
    channels: tuple[ChannelCount, ...]
    run_status: str | None  # the run's status (completed, stopped, ...), None if not in it
    run_message: str | None
    events: tuple[dict, ...] = field(default_factory=tuple)  # t_s, level, kind, name, text
    events_not_listed: int = 0
    chunks: int = 0

    def as_dict(self) -> dict:
        return {"state": self.state.value, "message": self.message, "path": self.path,
                "ours": self.ours, "robot": self.robot, "output": self.output,
                "label": self.label, "start_ns": self.start_ns,
                "duration_s": round(self.duration_s, 6), "motion_s": round(self.motion_s, 6),
                "chunks": self.chunks,
                "channels": [{"topic": c.topic, "type": c.type, "messages": c.messages}
                             for c in self.channels],
                "run": {"status": self.run_status, "message": self.run_message},
                "events": list(self.events), "events_not_listed": self.events_not_listed}


def summarise(path) -> RecordingSummary:
    """The summary of the MCAP file at ``path``; InputError if it is not one (or unreadable)."""
    from mcap.exceptions import InvalidMagic
    from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    text = os.fspath(path)
    handle = _open_for_reading(text)
    schemas, channels, counts = {}, {}, {}
    metadata: dict[str, dict] = {}
    event_records: list[tuple[int, bytes, int]] = []  # (log time, data, channel id)
    commanded: list[int] = []  # first and last log time on /joint_commands
    first_ns = last_ns = None
    chunks = 0
    state, problem = RecordingState.TRUNCATED, None
    ours = None

    def take(record):
        nonlocal first_ns, last_ns, ours
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Metadata):
            metadata.setdefault(record.name, dict(record.metadata))
            if ours is None:
                ours = record.name == files.METADATA_NAME
        elif isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            first_ns = record.log_time if first_ns is None else min(first_ns, record.log_time)
            last_ns = record.log_time if last_ns is None else max(last_ns, record.log_time)
            channel = channels.get(record.channel_id)
            if channel is not None and channel.topic == "/events":
                event_records.append((record.log_time, record.data, record.channel_id))
            elif channel is not None and channel.topic == "/joint_commands":
                commanded[:] = [min(commanded[0], record.log_time), max(commanded[1],
                                record.log_time)] if commanded else [record.log_time] * 2

    with os.fdopen(handle, "rb") as stream:
        if stream.read(len(files.MCAP_MAGIC)) != files.MCAP_MAGIC:
            size = os.fstat(stream.fileno()).st_size
            raise InputError(f"{text}: is not an MCAP file ("
                             + ("it is empty)" if size == 0 else "no MCAP magic at its start)"))
        boundary, size = _complete_end(stream), os.fstat(stream.fileno()).st_size
        stream.seek(0)
        reader = StreamReader(_Upto(stream, boundary), emit_chunks=True,
                              record_size_limit=MAX_RECORD_BYTES)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    try:  # a chunk is taken whole or not at all
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception as exc:  # noqa: BLE001 - damaged bytes of any kind
                        state, problem = RecordingState.CORRUPT, (
                            f"chunk {chunks + 1} is damaged ({exc.__class__.__name__})")
                        break
                    chunks += 1
                    for item in inner:
                        take(item)
                    continue
                take(record)
                if isinstance(record, Footer):
                    state = RecordingState.COMPLETE
        except InvalidMagic:
            if chunks == 0 and not channels and not metadata:
                raise InputError(f"{text}: is not an MCAP file (no MCAP magic at its start)") \
                    from None
            state, problem = RecordingState.CORRUPT, "its end is not an MCAP file's end"
        except Exception as exc:  # noqa: BLE001 - EndOfFile, a bad length, bad bytes
            from mcap.exceptions import EndOfFile

            if isinstance(exc, EndOfFile) and boundary < size:
                state, problem = RecordingState.TRUNCATED, (
                    f"it ends in the middle of a record ({size - boundary} bytes after the last "
                    "complete one)")
            elif isinstance(exc, EndOfFile):
                state, problem = RecordingState.TRUNCATED, "it ends without its summary"
            else:
                state, problem = RecordingState.CORRUPT, (f"a record could not be read "
                                                         f"({exc.__class__.__name__}: {exc})")
    motion_s = (commanded[1] - commanded[0]) / 1e9 if commanded else 0.0
    return _summary(text, state, problem, bool(ours), schemas, channels, counts, metadata,
                    event_records, first_ns, last_ns, chunks, motion_s)


def _summary(text, state, problem, ours, schemas, channels, counts, metadata, event_records,
             first_ns, last_ns, chunks, motion_s) -> RecordingSummary:
    about = metadata.get(files.METADATA_NAME, {})
    result = metadata.get(files.RESULT_NAME)
    events, run = _events(schemas, channels, event_records, first_ns)
    run_status = result.get("status") if result else (run or {}).get("status")
    run_message = result.get("message") if result else (run or {}).get("text")
    listed = tuple(events[:MAX_EVENTS])
    channel_counts = tuple(
        ChannelCount(c.topic, schemas[c.schema_id].name if c.schema_id in schemas else "",
                     counts.get(c.id, 0)) for c in channels.values())
    duration = 0.0 if first_ns is None else (last_ns - first_ns) / 1e9
    total = sum(counts.values())
    message = (f"{total} messages on {len(channels)} channels over {duration:.2f} s "
               f"(samples sent over {motion_s:.2f} s)")
    if state is RecordingState.COMPLETE:
        message = f"A complete recording: {message}."
    else:
        message = (f"The recording is {state.value}: {problem}; read up to its last complete "
                   f"chunk ({chunks} chunks): {message}.")
        if result is None:
            message += " The run's end is not in it."
    return RecordingSummary(state, message, text, ours, about.get("robot"), about.get("output"),
                            about.get("label"), first_ns, duration, motion_s, channel_counts,
                            run_status,
                            run_message, listed, len(events) - len(listed), chunks)


def _events(schemas, channels, records, first_ns):
    """/events as dicts (time from the first message), and the last run event's fields."""
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    events, run = [], None
    for log_time, data, channel_id in records:
        channel = channels[channel_id]
        decoder = factory.decoder_for(channel.message_encoding, schemas.get(channel.schema_id))
        if decoder is None:
            continue
        try:
            status = decoder(data)
        except Exception:  # noqa: BLE001 - one undecodable event is skipped, not fatal
            continue
        fields = {pair.key: pair.value for pair in status.values}
        level = {0: "info", 1: "warning", 2: "error"}.get(status.level, "info")
        event = {"t_s": round((log_time - first_ns) / 1e9, 6), "level": level,
                 "kind": status.hardware_id, "name": status.name, "text": status.message,
                 "fields": fields}
        events.append(event)
        if status.hardware_id == "run":
            run = {"status": fields.get("status"), "text": status.message}
    events.sort(key=lambda e: e["t_s"])
    return events, run


def _complete_end(stream) -> int:
    """The offset where the file's last complete top-level record ends (only record headers
    are read: opcode and length, then a seek over the body)."""
    size = os.fstat(stream.fileno()).st_size
    offset = len(files.MCAP_MAGIC)
    while offset + 9 <= size:
        stream.seek(offset)
        header = stream.read(9)
        length = int.from_bytes(header[1:9], "little")
        if offset + 9 + length > size:
            break
        offset += 9 + length
    if offset + len(files.MCAP_MAGIC) == size:  # the closing magic after the footer?
        stream.seek(offset)
        if stream.read(len(files.MCAP_MAGIC)) == files.MCAP_MAGIC:
            offset = size
    return min(offset, size)


class _Upto:
    """A file read up to ``end`` only: the reader sees the complete records and then an end."""

    def __init__(self, stream, end: int):
        self._stream, self._end = stream, end

    def read(self, count: int = -1) -> bytes:
        left = self._end - self._stream.tell()
        if left <= 0:
            return b""
        return self._stream.read(left if count is None or count < 0 else min(count, left))


def _open_for_reading(text: str) -> int:
    try:
        info = os.stat(text)
    except FileNotFoundError:
        raise InputError(f"{text}: does not exist") from None
    except OSError as exc:
        raise InputError(f"{text}: cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(info.st_mode):
        from regular_file import kind_of

        raise InputError(f"{text}: is {kind_of(info.st_mode)}, not a recording file")
    if info.st_size > MAX_FILE_BYTES:
        raise InputError(f"{text}: is {info.st_size / 2**30:.3g} GiB, larger than "
                         f"{MAX_FILE_BYTES / 2**30:g} GiB, the most a recording may be")
    try:
        return os.open(text, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise InputError(f"{text}: cannot be read ({exc.strerror or exc})") from None
