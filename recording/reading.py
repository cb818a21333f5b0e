"""Reading an MCAP file front to back, record by record, as far as it is whole.

For ``record show`` and ``record repair``: a recording cut off by a kill has no
summary and no footer, and maybe half a record at its end; mcap's readers refuse
it or stop with an error. :class:`Scan` reads each top-level record whole
(its length checked against the bytes left and :data:`bounds.MAX_RECORD_BYTES`
before it is read) and parses it from its own bytes only, so a damaged field
never reads past its record. Chunks go through :mod:`recording.bounds` (caps
checked before decompressing) and their schemas, channels and messages are
yielded in file order, then :data:`CHUNK_END`. At the end :attr:`Scan.state`
says whether the file was complete, cut off (and where) or damaged.
"""

from __future__ import annotations

import enum
import io
import os
import stat

from errors import InputError
from recording import bounds, files

MAX_FILE_BYTES = 2 * 2**30  # a recording is capped well below this (recorder.DEFAULT_LIMIT_BYTES)
CHUNK_END = object()  # yielded after each chunk's records
OPCODES = {0x01: "Header", 0x02: "Footer", 0x03: "Schema", 0x04: "Channel", 0x05: "Message",
           0x06: "Chunk", 0x09: "Attachment", 0x0C: "Metadata"}  # the ones read; others skipped


class RecordingState(enum.Enum):
    COMPLETE = "complete"  # finished: footer and summary present
    TRUNCATED = "truncated"  # ends mid-record, without its end (a kill, a full disk)
    CORRUPT = "corrupt"  # a record could not be read (damaged bytes)


class Scan:
    """The records of the open MCAP file ``stream`` (``text``: its name for sentences).

    ``skip_damaged``: a damaged chunk is noted in :attr:`damaged` and skipped (repair);
    otherwise reading ends there, CORRUPT (show). InputError for a file that is not
    MCAP, or over a bound (:mod:`recording.bounds`).
    """

    def __init__(self, stream, text: str, *, skip_damaged: bool = False):
        self._stream, self.text, self._skip = stream, text, skip_damaged
        self.size = os.fstat(stream.fileno()).st_size
        self.state = RecordingState.TRUNCATED
        self.problem: str | None = None
        self.chunks = 0  # chunks read whole
        self.damaged: list[str] = []  # sentences, one per damaged chunk skipped
        self.end = 0  # where the last record read whole ends
        self.cut_record: str | None = None  # the record the file ends in, when cut off
        self._budget = bounds.RecordBudget(text, self.size)
        head = stream.read(len(files.MCAP_MAGIC))
        if head != files.MCAP_MAGIC:
            raise InputError(f"{text}: is not an MCAP file ("
                             + ("it is empty)" if self.size == 0 else
                                "no MCAP magic at its start)"))
        self.end = len(files.MCAP_MAGIC)

    def records(self):
        from mcap.data_stream import ReadDataStream
        from mcap.records import (
            Attachment,
            Channel,
            Chunk,
            Footer,
            Header,
            Message,
            Metadata,
            Schema,
        )

        kinds = {0x01: Header, 0x02: Footer, 0x03: Schema, 0x04: Channel, 0x06: Chunk,
                 0x09: Attachment, 0x0C: Metadata}
        offset = self.end
        while True:
            left = self.size - offset
            if left == 0:
                self.state, self.problem = RecordingState.TRUNCATED, "it ends without its summary"
                return
            header = self._stream.read(9) if left >= 9 else b""
            opcode, length = bounds.RECORD_HEADER.unpack(header) if header else (None, 0)
            if not header or length > left - 9:
                if opcode is not None:
                    self.cut_record = OPCODES.get(opcode, f"record (opcode {opcode:#04x})")
                self.state, self.problem = RecordingState.TRUNCATED, (
                    f"it ends in the middle of a record ({left} bytes after the last "
                    "complete one)")
                return
            if length > bounds.MAX_RECORD_BYTES:
                raise InputError(f"{self.text}: a record at byte {offset} declares "
                                 f"{bounds.size_text(length)}, more than the "
                                 f"{bounds.size_text(bounds.MAX_RECORD_BYTES)} a record may "
                                 "hold; refused before reading it")
            self._budget.take(1)
            kind = Message if opcode == bounds.OPCODE_MESSAGE else kinds.get(opcode)
            if kind is None:  # indexes, statistics, data end, unknown: not needed
                self._stream.seek(length, io.SEEK_CUR)
                offset = self.end = offset + 9 + length
                continue
            body = self._stream.read(length)
            try:
                stream = ReadDataStream(io.BytesIO(body))
                record = kind.read(stream, length) if kind is Message else kind.read(stream)
            except Exception as exc:  # noqa: BLE001 - EndOfFile, struct, UnicodeDecodeError
                self.state, self.problem = RecordingState.CORRUPT, (
                    f"a record at byte {offset} could not be read ({OPCODES[opcode]}: "
                    f"{exc.__class__.__name__})")
                return
            offset = offset + 9 + length
            if isinstance(record, Chunk):
                number = self.chunks + len(self.damaged) + 1
                try:
                    data = bounds.chunk_data(record, number, self.text, self._budget)
                    inner = bounds.chunk_records(data, number, self.text, self._budget)
                except bounds.ChunkDamaged as exc:
                    sentence = f"chunk {number} is damaged ({exc})"
                    if not self._skip:
                        self.state, self.problem = RecordingState.CORRUPT, sentence
                        return
                    self.damaged.append(sentence)
                    self.end = offset
                    continue
                self.chunks += 1
                self.end = offset
                yield from inner
                yield CHUNK_END
                continue
            self.end = offset
            yield record
            if isinstance(record, Footer):
                closing = self._stream.read(len(files.MCAP_MAGIC))
                if closing == files.MCAP_MAGIC and offset + len(closing) == self.size:
                    self.state, self.problem, self.end = RecordingState.COMPLETE, None, self.size
                elif files.MCAP_MAGIC.startswith(closing) and offset + len(closing) == self.size:
                    self.state, self.problem = RecordingState.TRUNCATED, (
                        "it ends before its closing magic")
                else:
                    self.state, self.problem = RecordingState.CORRUPT, (
                        "its end is not an MCAP file's end")
                return


def open_recording(text: str) -> int:
    """A read-only descriptor of the regular file ``text``; InputError (one line) for one
    that does not exist, is not a regular file (a FIFO is never opened) or is too large."""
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
