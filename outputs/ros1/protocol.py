"""The pipe between the ROS 1 output and its node: fixed-size frames, answers as lines.

Every frame is the kind byte and ``2 n + 2`` little-endian doubles (padding for
the kinds that carry nothing), so a frame is always smaller than PIPE_BUF and
written whole or not at all; the node answers queries with one text line.
"""

from __future__ import annotations

import fcntl
import struct

# Frames (little-endian doubles after the kind byte, all the same size):
SAMPLE = b"S"  # kind, time [s], deadline [s, time.monotonic], n joints [rad], n [rad/s]
# (velocities NaN when the sample has none)
COUNT = b"C"  # kind, padding; the node answers "count N"
DROPPED = b"D"  # kind, padding; the node answers "dropped N" (late samples it dropped)
HALT = b"H"  # kind, padding; drop every sample queued before it
PIPE_BYTES = 4096  # the pipe to the node: ~36 ER50 frames, 0.36 s at 100 Hz at most queued
F_SETPIPE_SZ = getattr(fcntl, "F_SETPIPE_SZ", 1031)  # Linux only
LATE_PERIODS = 2.0  # a sample this many periods past its send time is dropped by the node
MIN_LATE_S = 0.05  # ... but never sooner: the node's scheduling jitter on a loaded machine


def frame_values(joint_count: int) -> int:
    """Doubles after the kind byte: time, deadline, positions, velocities."""
    return 2 * joint_count + 2


def frame_layout(joint_count: int) -> struct.Struct:
    return struct.Struct(f"<{frame_values(joint_count)}d")


def padded(kind: bytes, joint_count: int) -> bytes:
    """A frame of a kind that carries no values."""
    return kind + bytes(8 * frame_values(joint_count))
