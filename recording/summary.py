"""Reading a recording back for ``record show``: robot, duration, channels, the run, its events.

Read-only: the file is opened for reading only (a FIFO or a device is
refused unopened) and read front to back record by record
(:class:`recording.reading.Scan`), so a recording cut off by a kill or damaged
at some point is summarised up to its last complete record, and the summary
says where it ends and why. A file that is not MCAP at all, or one that declares
more than a recording may hold (an MCAP bomb, :mod:`recording.bounds`), is an
InputError.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from recording import files
from recording.reading import MAX_FILE_BYTES, RecordingState, Scan, open_recording

MAX_EVENTS = 1000  # events listed; more are counted
__all__ = ["MAX_FILE_BYTES", "RecordingState", "RecordingSummary", "summarise"]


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
    """The summary of the MCAP file at ``path``; InputError if it is not one (or unreadable,
    or over a bound)."""
    from mcap.records import Channel, Message, Metadata, Schema

    text = os.fspath(path)
    schemas, channels, counts = {}, {}, {}
    metadata: dict[str, dict] = {}
    event_records: list[tuple[int, bytes, int]] = []  # (log time, data, channel id)
    commanded: list[int] = []  # first and last log time on /joint_commands
    first_ns = last_ns = None
    ours = None
    with os.fdopen(open_recording(text), "rb") as stream:
        scan = Scan(stream, text)
        for record in scan.records():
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
                first_ns = record.log_time if first_ns is None else min(first_ns,
                                                                        record.log_time)
                last_ns = record.log_time if last_ns is None else max(last_ns, record.log_time)
                channel = channels.get(record.channel_id)
                if channel is not None and channel.topic == "/events":
                    event_records.append((record.log_time, record.data, record.channel_id))
                elif channel is not None and channel.topic == "/joint_commands":
                    commanded[:] = [min(commanded[0], record.log_time), max(
                        commanded[1], record.log_time)] if commanded else [record.log_time] * 2
    motion_s = (commanded[1] - commanded[0]) / 1e9 if commanded else 0.0
    return _summary(text, scan.state, scan.problem, bool(ours), schemas, channels, counts,
                    metadata, event_records, first_ns, last_ns, scan.chunks, motion_s)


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
