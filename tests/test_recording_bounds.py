"""MCAP bombs and mutated headers: ``record show`` and ``record repair`` bound before they expand.

A chunk declares its uncompressed size before its bytes: a file of a few KiB
can declare a GiB, or pack millions of tiny records. Both commands check the
declared size against a cap before decompressing, decompress no more than was
declared, and count records against caps as they go (:mod:`recording.bounds`).
Time and memory are measured in a fresh interpreter (its VmHWM: the peak of
its own image, imports included). The fuzz mutates the header
fields of a small valid recording (seeded hypothesis): exit 0, 1 or 2, never 3.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from cli_run import run_main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_recording import _goal, _record

from recording import bounds, files
from trajectory_planner import plan_movej

PROJECT = Path(__file__).resolve().parent.parent
REFUSE_S = 2.0  # issue 20: refused within 2 s and 300 MB
REFUSE_BYTES = 300 * 10**6
GIB = 2**30

# Measured in a fresh interpreter: the refusal's time (after the imports, which every
# command pays) and the process's peak resident memory, imports included.
MEASURE = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
import main, mcap.records, zstandard, lz4.frame  # noqa: F401 (imports are not the check)
from errors import InputError
from recording.repair import repair
from recording.summary import summarise
outcome = {}
for name, call in (("show", lambda: summarise(sys.argv[2])),
                   ("repair", lambda: repair(sys.argv[2], sys.argv[3]))):
    started = time.perf_counter()
    try:
        call()
        outcome[name] = ["read", time.perf_counter() - started]
    except InputError as exc:
        outcome[name] = [str(exc), time.perf_counter() - started]
started = time.perf_counter()
code = main.main(["record", "show", sys.argv[2]])
outcome["cli"] = [code, time.perf_counter() - started]
# The peak of this process image (VmHWM): getrusage's ru_maxrss is kept across fork and exec,
# so it reports the parent's size (pytest's, hundreds of MB) whenever that is larger.
with open("/proc/self/status") as status:
    outcome["peak_bytes"] = 1024 * next(int(line.split()[1]) for line in status
                                        if line.startswith("VmHWM:"))
print(json.dumps(outcome))
"""


def _record_bytes(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _string(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw)) + raw


def _chunk(records: bytes | None, compression: str, compressed: bytes,
           uncompressed_size: int) -> bytes:
    crc = zlib.crc32(records) if records is not None else 0
    body = (struct.pack("<QQQI", 0, 0, uncompressed_size, crc) + _string(compression)
            + struct.pack("<Q", len(compressed)) + compressed)
    return _record_bytes(0x06, body)


def _mcap(*records: bytes) -> bytes:
    header = _record_bytes(0x01, _string("ros2") + _string("bomb"))
    footer = _record_bytes(0x02, struct.pack("<QQI", 0, 0, 0))
    data_end = _record_bytes(0x0F, struct.pack("<I", 0))
    return files.MCAP_MAGIC + header + b"".join(records) + data_end + footer + files.MCAP_MAGIC


def _padded(compressed: bytes, size: int) -> bytes:
    """``compressed`` followed by a zstd skippable frame (ignored by any decoder), ``size``
    bytes in all: a chunk made as large as the caps want it."""
    pad = size - len(compressed) - 8
    return compressed + struct.pack("<II", 0x184D2A50, pad) + bytes(pad)


def _zstd_stream(piece: bytes, count: int) -> bytes:
    """``piece`` repeated ``count`` times, zstd-compressed without holding the whole."""
    import zstandard

    compressor = zstandard.ZstdCompressor(level=19).compressobj()
    out = [compressor.compress(piece) for _ in range(count)]
    return b"".join(out) + compressor.flush()


@pytest.fixture(scope="module")
def bombs(tmp_path_factory):
    directory = tmp_path_factory.mktemp("bombs")
    made = {}
    zeros = _zstd_stream(bytes(2**20), 1024)  # a GiB of zeros
    made["gib_declared"] = _mcap(_chunk(None, "zstd", zeros, GIB))
    made["gib_undeclared"] = _mcap(_chunk(None, "zstd", zeros, 2**20))  # lies: says 1 MiB
    import lz4.frame

    compressor = lz4.frame.LZ4FrameCompressor()
    lz4_zeros = compressor.begin() + b"".join(compressor.compress(bytes(2**20))
                                              for _ in range(256)) + compressor.flush()
    made["lz4_undeclared"] = _mcap(_chunk(None, "lz4", lz4_zeros, 2**20))
    # 6.8 million records of 9 bytes (an unknown opcode, empty): 61 MB, within the size cap.
    tiny = bytes([0x80]) + bytes(8)
    made["tiny_records"] = _mcap(_chunk(None, "zstd", _zstd_stream(tiny * 100_000, 68),
                                        len(tiny) * 6_800_000))
    # 250,000 records of 13 bytes, 4 of them random: compressible only ~3 times, so within
    # the expansion cap; over the record count.
    # Padded to 17 bytes a record: within the file's record cap, over the chunk's.
    bodies = np.random.default_rng(20).integers(0, 256, (250_000, 4), dtype=np.uint8)
    heads = np.frombuffer(bytes([0x80]) + struct.pack("<Q", 4), np.uint8)
    many = np.concatenate([np.tile(heads, (len(bodies), 1)), bodies], axis=1).tobytes()
    made["many_records"] = _mcap(_chunk(many, "zstd", _padded(_zstd_stream(many, 1),
                                                              17 * len(bodies)), len(many)))
    # 6.8 million empty messages: 211 MB declared, over the size cap.
    empty = _record_bytes(0x05, struct.pack("<HIQQ", 1, 0, 0, 0))
    made["tiny_messages"] = _mcap(_chunk(None, "zstd", _zstd_stream(empty * 100_000, 68),
                                         len(empty) * 6_800_000))
    # Fifty chunks of 200,000 empty messages (10 million records), each padded to expand 915
    # times (331 KiB, once within every per-chunk cap: ~80 s read), or 250 times (1.2 MiB).
    records = empty * 200_000
    for ratio in (915, 250):
        one = _chunk(records, "zstd", _padded(_zstd_stream(records, 1), len(records) // ratio),
                     len(records))
        made[f"chunks_{ratio}"] = _mcap(*[one] * 50)
    paths = {}
    for name, data in made.items():
        paths[name] = directory / f"{name}.mcap"
        paths[name].write_bytes(data)
    return paths


def _measure(path, tmp_path) -> dict:
    done = subprocess.run([sys.executable, "-c", MEASURE, str(PROJECT), str(path),
                           str(tmp_path / "out.mcap")], capture_output=True, text=True,
                          timeout=120, cwd=PROJECT)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name, says", [
    ("gib_declared", f"declares 1 GiB uncompressed, more than the "
                     f"{bounds.MAX_CHUNK_BYTES // 2**20} MiB a chunk may hold"),
    ("tiny_records", f"more than the {bounds.MAX_EXPANSION} times a chunk may expand"),
    ("tiny_messages", f"more than the {bounds.MAX_CHUNK_BYTES // 2**20} MiB a chunk may hold"),
    ("many_records", f"more than the {bounds.MAX_CHUNK_RECORDS:,} records a chunk may hold"),
    ("chunks_915", f"more than the {bounds.MAX_EXPANSION} times a chunk may expand"),
    ("chunks_250", "records a file of its size may hold"),
])
def test_a_bomb_is_refused_before_it_expands(bombs, tmp_path, name, says):
    small = {"many_records": 5_000_000, "chunks_915": 400_000,
             "chunks_250": 1_300_000}.get(name, 40_000)
    assert bombs[name].stat().st_size < small
    outcome = _measure(bombs[name], tmp_path)
    for command in ("show", "repair"):
        message, seconds = outcome[command]
        assert says in message and "refused before" in message, message
        assert seconds <= REFUSE_S, (command, seconds)
    assert outcome["cli"][0] == 2
    assert outcome["peak_bytes"] <= REFUSE_BYTES, outcome
    assert not (tmp_path / "out.mcap").exists()


@pytest.mark.parametrize("name", ["gib_undeclared", "lz4_undeclared"])
def test_a_chunk_that_expands_past_its_declared_size_is_damaged_not_expanded(bombs, tmp_path,
                                                                            name):
    outcome = _measure(bombs[name], tmp_path)
    assert outcome["show"][0] == "read"  # summarised: the chunk said damaged, exit 1
    assert outcome["cli"][0] == 1
    assert outcome["show"][1] <= REFUSE_S and outcome["repair"][1] <= REFUSE_S
    assert outcome["peak_bytes"] <= REFUSE_BYTES, outcome
    shown = run_main("record", "show", bombs[name])
    assert shown.code == 1 and "more than the 1 MiB it declares" in shown.out, shown.out


def test_the_caps_hold_what_this_project_records():
    """The largest chunk the recorder writes: a chunk's worth of samples, then one plan of
    the most samples a trajectory may have for the most joints a robot may have."""
    from motion.trajectory import MAX_SAMPLES
    from programs.syntax import MAX_JOINTS
    from recording import cdr
    from recording.recorder import CHUNK_BYTES
    from recording.summary import MAX_FILE_BYTES

    times = np.arange(MAX_SAMPLES) * 0.01
    q = np.zeros((MAX_SAMPLES, MAX_JOINTS))
    plan = cdr.joint_trajectory(0, [f"joint_{i}" for i in range(MAX_JOINTS)], times, q, q)
    assert CHUNK_BYTES + len(plan) + 31 <= bounds.MAX_CHUNK_BYTES
    assert bounds.MAX_RECORD_BYTES >= bounds.MAX_CHUNK_BYTES
    # A chunk of the smallest messages recorded (a JointState of one joint, ~100 bytes).
    assert CHUNK_BYTES // 100 <= bounds.MAX_CHUNK_RECORDS
    # A 512 MiB recording at ~94 bytes a message (bench/recording_cap_bench.py's run).
    assert 512 * 2**20 // 94 <= bounds.MAX_FILE_RECORDS
    assert MAX_FILE_BYTES >= 512 * 2**20
    # The same 512 MiB of a robot holding still, its chunks expanding ~25 times (below).
    assert 512 * 2**20 * 25 <= bounds.MAX_FILE_UNCOMPRESSED
    # That plan holding still (all joints at zero), compressed as mcap's writer does: ~185x.
    import zstandard

    assert len(plan) / len(zstandard.compress(plan)) <= bounds.MAX_EXPANSION


def _chunks_and_records(path) -> tuple[list[float], int]:
    """Each chunk's expansion, and the records as the caps count them (top-level and in
    chunks)."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    with open(path, "rb") as stream:
        ratios = [r.uncompressed_size / len(r.data) for r in
                  StreamReader(stream, emit_chunks=True).records if isinstance(r, Chunk)]
    with open(path, "rb") as stream:
        records = sum(1 for _ in StreamReader(stream).records)
    return ratios, records + len(ratios)


def test_a_recording_of_a_robot_holding_still_is_within_the_caps(tmp_path, er50):
    """The caps against what the recorder writes at its most compressible: a robot holding
    still (the same joints at every sample, only the stamps change)."""
    from recording.recorder import Recorder

    path = tmp_path / "still.mcap"
    clock = iter([0])
    recorder = Recorder(path, er50.spec, clock_ns=lambda: next(clock, 10**9))
    for k in range(3000):
        stamp = 1_765_000_000_000_000_000 + k * 10_000_000
        recorder.on_command(k, er50.home, np.zeros(6), stamp_ns=stamp)
        recorder.on_reported(er50.home, stamp_ns=stamp + 2_000_000)
    recorder.close("completed")
    ratios, records = _chunks_and_records(path)
    assert len(ratios) > 5 and max(ratios) < bounds.MAX_EXPANSION / 4, max(ratios)
    # ~30 bytes a record: the file's record cap (one per 16 bytes) leaves room.
    assert path.stat().st_size / records >= 1.5 * bounds.BYTES_PER_RECORD, records
    shown = run_main("record", "show", path, "--json")
    assert shown.code == 0 and json.loads(shown.out)["state"] == "complete", shown.out


def test_a_recorded_program_holding_still_for_an_hour_is_read(tmp_path):
    """``run --output none --record`` records the program's plan with its waits held in place:
    its chunk expands over 100 times (why the cap is not 100), within the cap; show and
    repair read it whole."""
    program = tmp_path / "hold.weld"
    program.write_text("robot er50\ntool torch\nwobj table\n"
                       "movej p=[50, 0, 250, 180, 0, 180]\nwait 3500\n"
                       "movel p=[50, 100, 250, 180, 0, 180]\n")
    path = tmp_path / "hold.mcap"
    ran = run_main("run", program, "--output", "none", "--record", path)
    assert ran.code == 0, ran.err
    ratios, _ = _chunks_and_records(path)
    assert 100 < max(ratios) <= bounds.MAX_EXPANSION, ratios
    shown = run_main("record", "show", path, "--json")
    assert shown.code == 0, shown.out
    summary = json.loads(shown.out)
    assert summary["state"] == "complete"
    assert {c["topic"]: c["messages"] for c in summary["channels"]}["/planned_trajectory"] == 1
    repaired = run_main("record", "repair", path, "--out", tmp_path / "again.mcap")
    assert repaired.code == 0, repaired.err


def test_a_file_at_the_caps_is_read_within_the_bound(tmp_path):
    """The most work a file of ~650 KiB may ask for, read (not refused) within the 2 s and
    300 MB a refusal has: ten chunks of an 8 MiB message expanding 255 times (80 MiB), and
    20,000 empty messages at 16 bytes of file each (the record cap)."""
    big = _record_bytes(0x05, struct.pack("<HIQQ", 1, 0, 0, 0) + bytes(8 * 2**20))
    expanding = _chunk(big, "zstd", _padded(_zstd_stream(big, 1), len(big) // 255 + 1),
                       len(big))
    empty = _record_bytes(0x05, struct.pack("<HIQQ", 1, 0, 0, 0)) * 20_000
    dense = _chunk(empty, "zstd", _padded(_zstd_stream(empty, 1), 16 * 20_000), len(empty))
    path = tmp_path / "at_caps.mcap"
    path.write_bytes(_mcap(*[expanding] * 10, dense))
    assert path.stat().st_size < 700_000
    outcome = _measure(path, tmp_path)
    for command in ("show", "repair"):
        assert outcome[command][0] == "read", outcome
        assert outcome[command][1] <= REFUSE_S, outcome
    assert outcome["cli"][0] in (0, 1)
    assert outcome["peak_bytes"] <= REFUSE_BYTES, outcome


@pytest.fixture(scope="module")
def small(er50, tmp_path_factory):
    """A small valid recording (two chunks) and the offsets of its records' header fields."""
    plan = plan_movej(er50, er50.home, _goal(er50, 0.1)).trajectory
    path = tmp_path_factory.mktemp("small") / "small.mcap"
    _record(path, er50, plan, chunk_bytes=4 * 1024)
    data = path.read_bytes()
    fields, offset = [], len(files.MCAP_MAGIC)
    while offset + 9 <= len(data):  # each record's opcode and length, a chunk's sizes
        opcode, length = struct.unpack_from("<BQ", data, offset)
        fields += [offset, *range(offset + 1, offset + 9)]
        if opcode == 0x06:
            fields += list(range(offset + 9 + 16, offset + 9 + 32))  # uncompressed size, crc
        offset += 9 + length
    return data, sorted(set(fields))


FUZZ_S = 5.0  # generous: a valid small file is read in milliseconds


@settings(derandomize=True, max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.data())
def test_mutated_headers_are_read_refused_or_said_damaged_never_a_crash(small, tmp_path, data):
    original, fields = small
    mutated = bytearray(original)
    for _ in range(data.draw(st.integers(1, 6))):
        where = data.draw(st.one_of(st.sampled_from(fields),
                                    st.integers(0, len(original) - 1)))
        mutated[where] = data.draw(st.one_of(st.sampled_from([0x00, 0xFF, 0x7F, 0x80]),
                                             st.integers(0, 255)))
    if data.draw(st.booleans()):
        mutated = mutated[:data.draw(st.integers(0, len(mutated)))]
    path = tmp_path / "mutated.mcap"
    path.write_bytes(bytes(mutated))
    started = time.perf_counter()
    shown = run_main("record", "show", path)
    assert shown.code in (0, 1, 2), shown.err
    assert "Traceback" not in shown.err and "internal error" not in shown.err
    out = tmp_path / "fixed.mcap"
    out.unlink(missing_ok=True)
    fixed = run_main("record", "repair", path, "--out", out)
    assert fixed.code in (0, 2), fixed.err
    assert "Traceback" not in fixed.err
    assert time.perf_counter() - started <= FUZZ_S
    if fixed.code == 0:  # what it wrote, mcap's own reader opens
        from mcap.reader import make_reader

        with open(out, "rb") as stream:
            reader = make_reader(stream)
            count = sum(1 for _ in reader.iter_messages(log_time_order=False))
        again = run_main("record", "show", out, "--json")
        assert again.code == 0, again.out  # complete
        assert count == sum(c["messages"] for c in json.loads(again.out)["channels"])
