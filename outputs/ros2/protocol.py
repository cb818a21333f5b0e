"""The pipe between the ROS 2 output (or IK server) and its rclpy node, both ways.

A frame is its kind (one byte), the payload's length (little-endian u32) and
the payload. Numbers are little-endian doubles; texts UTF-8. Frames from the
controller to the node:

* ``P`` deliver a plan (:mod:`outputs.ros2.delivery`): u32 sample count m, u32 knot
  count k, then m times from start [s, uniform], m x n positions [rad], m x n velocities
  [rad/s], k knot indices (u32; none: every sample is sent). Answered by ``A``.
* ``T`` stop (text: ``pause`` or ``stop``): the node brings the trajectory it published
  to rest along its path (:mod:`motion.stopping`, with the joints' deceleration limits it
  was started with) by publishing the stopping segment, which replaces the running one;
  at rest already, a one-point trajectory at the reported joints. Answered by ``D``.
* ``S`` a state sample: deadline [s, time.monotonic], n positions, n
  velocities (NaN when none); published as JointState unless past its deadline.
* ``H`` halt: drop the state samples queued before it.
* ``Q`` a query: answered by ``C``.
* ``K`` an IK answer (text, JSON) to publish (the IK node).

From the node: ``R`` ready (text: the rclpy version), ``X`` an error (text),
``J`` a reported joint state (header stamp [s], receive time [s, monotonic],
n positions, n velocities, NaN when absent, in the controller's joint order),
``A`` a plan's start (its stamp on the monotonic clock [s], the stamp [s, ROS time] or NaN:
started on arrival), ``B`` the same after the plan was sent again with a new stamp (nothing
moved), ``F`` the delivery failed (text: why; the node stopped what it could), ``D`` a stop
published (when its deceleration starts [s, monotonic], its duration [s], the time on the
last ``P`` trajectory it rests at [s], NaN for a hold, its sample count), ``C`` the counts
(little-endian i64: matched subscriptions of the node's publisher, messages
published, samples dropped late, publishers of /joint_states discovered),
``I`` an IK request (its receive time [s, monotonic], text).
"""

from __future__ import annotations

import os
import select
import struct
import threading

HEADER = struct.Struct("<cI")
MAX_PAYLOAD_BYTES = 64 * 1024 * 1024  # a trajectory of ~650,000 ER50 points; never more

TRAJECTORY = b"P"
STOP = b"T"  # payload: StopKind's value ("pause" or "stop")
STOPPED = b"D"
SAMPLE = b"S"
HALT = b"H"
QUERY = b"Q"
IK_ANSWER = b"K"
READY = b"R"
ERROR = b"X"
JOINTS = b"J"
PUBLISHED = b"A"
COUNTS = b"C"
IK_REQUEST = b"I"
RESTAMPED = b"B"
FAULT = b"F"
# A program's I/O (:mod:`outputs.ros2.io_node`): ``O`` publish (a type byte, ``b`` Bool or
# ``i`` Int32, its sequence number and the value as i64, the topic), answered by ``E`` with
# the sequence number once published; ``L`` listen to an input's topic (text); ``V`` a
# value heard (i64, the topic); ``D`` declare a publisher as ``O`` does (its value
# unused), so that a value set on the path later is published at once.
IO_SET = b"O"
IO_DECLARE = b"D"
IO_DONE = b"E"
IO_LISTEN = b"L"
IO_VALUE = b"V"
IO_BOOL = b"b"
IO_INT = b"i"


def frame(kind: bytes, payload: bytes = b"") -> bytes:
    return HEADER.pack(kind, len(payload)) + payload


def doubles(*values) -> bytes:
    return struct.pack(f"<{len(values)}d", *values)


def unpack_doubles(payload: bytes, offset: int = 0) -> tuple[float, ...]:
    return struct.unpack_from(f"<{(len(payload) - offset) // 8}d", payload, offset)


def write_all(fd: int, data: bytes) -> None:
    """Write every byte to a blocking descriptor (a large trajectory takes several writes)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


class FrameReader:
    """Frames from a descriptor, read as they come (``feed`` returns the complete ones)."""

    def __init__(self):
        self._buffer = bytearray()

    def feed(self, data: bytes) -> list[tuple[bytes, bytes]]:
        self._buffer += data
        frames = []
        while len(self._buffer) >= HEADER.size:
            kind, length = HEADER.unpack_from(self._buffer)
            if length > MAX_PAYLOAD_BYTES:
                raise ValueError(f"a frame of {length} bytes (at most {MAX_PAYLOAD_BYTES})")
            end = HEADER.size + length
            if len(self._buffer) < end:
                break
            frames.append((kind, bytes(self._buffer[HEADER.size:end])))
            del self._buffer[:end]
        return frames


class FrameWriter:
    """Frames to a descriptor, whole, from any thread (a child's to its parent on stdout)."""

    def __init__(self, fd: int):
        self._lock = threading.Lock()
        self._fd = fd

    def send(self, kind: bytes, payload: bytes = b"") -> None:
        with self._lock:
            write_all(self._fd, frame(kind, payload))


def frames_in(fd: int):
    """Each frame read from a blocking descriptor, until its end (a child's stdin)."""
    reader = FrameReader()
    while True:
        data = os.read(fd, 1 << 16)
        if not data:
            return
        yield from reader.feed(data)


def frames_from(process, poll_s: float = 0.25):
    """Each frame a child process writes on its stdout, until that ends or the process does
    (looked at every ``poll_s`` [s]: a child that died without closing its output)."""
    reader = FrameReader()
    fd = process.stdout.fileno()
    while True:
        ready, _, _ = select.select([fd], [], [], poll_s)
        if not ready:
            if process.poll() is not None:
                return
            continue
        data = os.read(fd, 1 << 16)
        if not data:
            return
        yield from reader.feed(data)
