"""What an MCAP file may declare, checked before anything is expanded (MCAP bombs refused).

A chunk states its uncompressed size ahead of its compressed bytes: a 33 KB
file can declare a GiB of zeros, or pack millions of tiny records into a few
KB. Every chunk is checked here before it is decompressed: its declared size
against :data:`MAX_CHUNK_BYTES` and against :data:`MAX_EXPANSION` times its
compressed size; it is then decompressed into at most the size it declared
(a frame that expands further is damaged, never expanded), and its records are
counted and checked, header by header, against :data:`MAX_CHUNK_RECORDS` and
the file's record cap before any is parsed; they are then parsed one at a time
as they are read. The chunks of a file together may expand to
:data:`MAX_FILE_UNCOMPRESSED`.

The work is bounded by the file's size, so a small file is answered at once:
its records (top-level and in chunks) are at most one per
:data:`BYTES_PER_RECORD` bytes of the file plus :data:`RECORDS_ANY_FILE` (and
:data:`MAX_FILE_RECORDS`), and its chunks expand at most :data:`MAX_EXPANSION`
times, so a file of S bytes costs at most S / 16 + 4,096 records parsed and
256 S bytes decompressed (a 650 KiB file at both caps: 0.27 s;
docs/recording.md).

The caps follow from what :mod:`recording.recorder` writes: chunks of
``CHUNK_BYTES`` (256 KiB) of samples, ended only between samples, so a chunk
holds at most 256 KiB and one more item, the largest being a plan's
JointTrajectory: 360,000 samples (motion.trajectory.MAX_SAMPLES) of 12 joints
(programs.syntax.MAX_JOINTS), 81 MB. Its chunks of samples compress 5-30 times
(30 for a robot holding still), a plan that holds still (a program's long
``wait`` recorded by ``run --output none --record``) 85-190 times. Every message
it writes has a 16-byte entry in its chunk's message index: its files hold
one record per ~30 bytes holding still, ~94 moving. Over a cap is an
InputError naming the cap (exit 2); a chunk that does not decompress to what
it declares is :class:`ChunkDamaged`.
"""

from __future__ import annotations

import io
import struct
import zlib

from errors import InputError

MAX_CHUNK_BYTES = 128 * 2**20  # uncompressed: 256 KiB of samples and an 81 MB plan fit
MAX_EXPANSION = 256  # uncompressed / compressed; samples: 5-30, a 12-joint plan holding: 190
MAX_CHUNK_RECORDS = 200_000  # a 256 KiB chunk of the smallest JointStates holds ~2,600
MAX_FILE_RECORDS = 10_000_000  # a 512 MiB recording holds ~5.7 million (~94 bytes each)
BYTES_PER_RECORD = 16  # a file's records: one per 16 bytes (a message's index entry is 16)
RECORDS_ANY_FILE = 4096  # ... and this many more, whatever the file's size
MAX_FILE_UNCOMPRESSED = 16 * 2**30  # a 512 MiB recording of a robot holding still: ~12 GiB
MAX_RECORD_BYTES = MAX_CHUNK_BYTES + 2**20  # a top-level record: a chunk at zstd's worst
COMPRESSIONS = {"": "none", "zstd": "zstd", "lz4": "lz4"}
RECORD_HEADER = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
OPCODE_SCHEMA, OPCODE_CHANNEL, OPCODE_MESSAGE = 0x03, 0x04, 0x05


class ChunkDamaged(Exception):
    """A chunk whose bytes are not what it declares (its sentence says how)."""


class RecordBudget:
    """The records read and the bytes decompressed so far in a file of ``size`` bytes,
    against its record cap (one per :data:`BYTES_PER_RECORD` bytes and
    :data:`RECORDS_ANY_FILE`, at most :data:`MAX_FILE_RECORDS`) and
    :data:`MAX_FILE_UNCOMPRESSED`."""

    def __init__(self, text: str, size: int):
        self.text, self.count, self.expanded = text, 0, 0
        self.allowed = min(MAX_FILE_RECORDS, size // BYTES_PER_RECORD + RECORDS_ANY_FILE)

    @property
    def left(self) -> int:
        return self.allowed - self.count

    def expand(self, size: int) -> None:
        self.expanded += size
        if self.expanded > MAX_FILE_UNCOMPRESSED:
            raise InputError(f"{self.text}: its chunks declare more than the "
                             f"{size_text(MAX_FILE_UNCOMPRESSED)} uncompressed a recording's "
                             "may; refused before decompressing the rest")

    def take(self, count: int) -> None:
        self.count += count
        if self.count > self.allowed:
            raise InputError(
                f"{self.text}: holds more than the {self.allowed:,} records a file of its size "
                f"may hold (one per {BYTES_PER_RECORD} bytes and {RECORDS_ANY_FILE:,}, at most "
                f"{MAX_FILE_RECORDS:,}; a recording's: one per 30-100 bytes); refused before "
                "reading the rest")


def chunk_data(chunk, number: int, text: str, budget: RecordBudget) -> bytes:
    """The uncompressed records of ``chunk`` (mcap.records.Chunk, the ``number``-th of the
    file), its declared size checked first; InputError over a cap, ChunkDamaged else."""
    declared, compressed = chunk.uncompressed_size, len(chunk.data)
    refused = f"{text}: chunk {number} declares {size_text(declared)} uncompressed"
    if declared > MAX_CHUNK_BYTES:
        raise InputError(f"{refused}, more than the {size_text(MAX_CHUNK_BYTES)} a chunk may "
                         "hold (a recording's chunks: 256 KiB of samples and at most one plan); "
                         "refused before decompressing")
    if chunk.compression not in COMPRESSIONS:
        raise ChunkDamaged(f"its compression {chunk.compression[:20]!r} is none of "
                           f"{', '.join(COMPRESSIONS.values())}")
    if chunk.compression and declared > MAX_EXPANSION * max(compressed, 1):
        raise InputError(f"{refused} from {size_text(compressed)}, more than the "
                         f"{MAX_EXPANSION} times a chunk may expand (a recording's chunks: "
                         "5-190 times); refused before decompressing")
    budget.expand(declared)
    data = _decompress(chunk.compression, chunk.data, declared)
    if len(data) > declared:
        raise ChunkDamaged(f"it decompresses to more than the {size_text(declared)} it "
                           "declares")
    if len(data) < declared:
        raise ChunkDamaged(f"it decompresses to {size_text(len(data))}, less than the "
                           f"{size_text(declared)} it declares")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ChunkDamaged("its CRC does not match its records")
    return data


def chunk_records(data: bytes, number: int, text: str, budget: RecordBudget):
    """The schemas, channels and messages in a chunk's records (mcap.records types), an
    iterator that parses each as it is asked for. Every record is counted against the caps
    and checked readable first (InputError, ChunkDamaged), so a chunk is refused or damaged
    before any of it is yielded. Other records in a chunk are skipped."""
    count, offset, size = 0, 0, len(data)
    while offset < size:
        if offset + 9 > size:
            raise ChunkDamaged("its last record is cut off")
        opcode, length = RECORD_HEADER.unpack_from(data, offset)
        if length > size - offset - 9:
            raise ChunkDamaged("a record in it runs past its end")
        if count >= MAX_CHUNK_RECORDS:
            raise InputError(f"{text}: chunk {number} holds more than the "
                             f"{MAX_CHUNK_RECORDS:,} records a chunk may hold (a recording's: "
                             "a few thousand); refused before reading them")
        if count >= budget.left:
            budget.take(count + 1)  # refused: over the file's cap
        if opcode == OPCODE_MESSAGE and length < _MESSAGE.size:
            raise ChunkDamaged("a message in it is shorter than a message's fields")
        if opcode in (OPCODE_SCHEMA, OPCODE_CHANNEL):
            _parse(data, opcode, offset + 9, length)  # readable, or the chunk is damaged
        count += 1
        offset += 9 + length
    budget.take(count)
    return _records(data)


def _records(data: bytes):
    """Each record of ``data`` (checked by :func:`chunk_records`) parsed as it is asked for."""
    offset, size = 0, len(data)
    while offset < size:
        opcode, length = RECORD_HEADER.unpack_from(data, offset)
        record = _parse(data, opcode, offset + 9, length)
        if record is not None:
            yield record
        offset += 9 + length


def _parse(data: bytes, opcode: int, start: int, length: int):
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Message, Schema

    try:
        if opcode == OPCODE_MESSAGE:
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(data, start)
            return Message(channel_id=channel_id, sequence=sequence, log_time=log_time,
                           publish_time=publish_time,
                           data=data[start + _MESSAGE.size:start + length])
        if opcode in (OPCODE_SCHEMA, OPCODE_CHANNEL):
            stream = ReadDataStream(io.BytesIO(data[start:start + length]))
            return (Schema if opcode == OPCODE_SCHEMA else Channel).read(stream)
    except Exception as exc:  # noqa: BLE001 - struct, EndOfFile, UnicodeDecodeError...
        raise ChunkDamaged(f"a record in it cannot be read ({exc.__class__.__name__})") \
            from None
    return None


def _decompress(compression: str, data: bytes, declared: int) -> bytes:
    """At most ``declared`` + 1 bytes of the decompressed ``data``: a frame that expands
    further is cut there (and then found longer than declared), never held whole."""
    try:
        if compression == "zstd":
            import zstandard

            reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data),
                                                                read_across_frames=True)
            pieces, held = [], 0
            while held <= declared:
                piece = reader.read(declared + 1 - held)
                if not piece:
                    break
                pieces.append(piece)
                held += len(piece)
            return b"".join(pieces)
        if compression == "lz4":
            import lz4.frame

            return lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=declared + 1)
    except Exception as exc:  # noqa: BLE001 - zstd and lz4 errors have no common base
        raise ChunkDamaged(f"it does not decompress ({exc.__class__.__name__})") from None
    return data


def size_text(count: int) -> str:
    """Bytes for a sentence: ``512 B``, ``33 KiB``, ``1 GiB``."""
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if count >= scale:
            return f"{count / scale:.3g} {unit}"
    return f"{count} B"
