"""CDR (little endian, XCDR1 as ROS 2 uses) for the recording's eight message types.

mcap-ros2-support's dynamic encoder walks each message's definition in
Python: about 150 µs for one sample's JointState and TFMessage on this
project's machine, too much for a recording that may add at most 5 % to a
replay's CPU time. These encoders write the same bytes directly (4-byte
encapsulation header, every primitive aligned to its size from the end of
that header, strings as a uint32 length with the terminating NUL): about 10x
faster. The tests decode every type back with rosbags and mcap-ros2-support,
readers we did not write. The rare messages come as the dictionaries of
:mod:`recording.messages`; joint states, trajectories and TF straight from arrays.
"""

from __future__ import annotations

import struct

import numpy as np

_HEADER = b"\x00\x01\x00\x00"  # CDR_LE, no options
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_ZEROS = bytes(8)


class _Buffer:
    __slots__ = ("data",)

    def __init__(self, data: bytes = _HEADER):
        self.data = bytearray(data)

    def align(self, size: int) -> None:
        pad = -(len(self.data) - 4) % size
        if pad:
            self.data += _ZEROS[:pad]

    def u8(self, value: int) -> None:
        self.data.append(value & 0xFF)

    def u32(self, value: int) -> None:
        self.align(4)
        self.data += _U32.pack(value)

    def time(self, value: dict) -> None:
        self.align(4)
        self.data += _TIME.pack(value["sec"], value["nanosec"])

    def string(self, text: str) -> None:
        raw = text.encode("utf-8")
        self.u32(len(raw) + 1)
        self.data += raw
        self.data.append(0)

    def strings(self, texts) -> None:
        self.u32(len(texts))
        for text in texts:
            self.string(text)

    def doubles(self, values) -> None:
        """A float64[] sequence (its length, then the values aligned to 8)."""
        self.u32(len(values))
        if len(values):
            self.align(8)
            self.data += np.asarray(values, dtype="<f8").tobytes()

    def fixed_doubles(self, values) -> None:
        self.align(8)
        self.data += np.asarray(values, dtype="<f8").tobytes()

    def header(self, header: dict) -> None:
        self.time(header["stamp"])
        self.string(header["frame_id"])


def joint_trajectory(ns: int, names, times, q, qd) -> bytes:
    """trajectory_msgs/msg/JointTrajectory: each sample a point (positions [rad], velocities
    [rad/s], time from the first sample), stamped ``ns``; built from the arrays directly."""
    out = _Buffer(_HEADER + _TIME.pack(*divmod(int(ns), 1_000_000_000)))
    out.string("")
    out.strings(list(names))
    times = np.asarray(times, dtype=float)
    offsets = np.rint((times - (times[0] if len(times) else 0.0)) * 1e9).astype(np.int64)
    durations = [_TIME.pack(*divmod(int(t), 1_000_000_000)) for t in offsets]
    q = np.ascontiguousarray(q, dtype="<f8")
    qd = np.ascontiguousarray(qd, dtype="<f8")
    out.u32(len(times))
    count = q.shape[1] if q.ndim == 2 else 0
    for k in range(len(times)):
        out.u32(count)
        out.align(8)
        out.data += q[k].tobytes()
        out.u32(count)
        out.align(8)
        out.data += qd[k].tobytes()
        out.u32(0)  # accelerations
        out.u32(0)  # effort
        out.data += durations[k]  # Duration: int32 sec, uint32 nanosec (aligned: after a u32)
    return bytes(out.data)


def point_stamped(message: dict) -> bytes:
    """geometry_msgs/msg/PointStamped: the header, then x, y, z as float64 [m]."""
    out = _Buffer()
    out.header(message["header"])
    point = message["point"]
    out.fixed_doubles([point["x"], point["y"], point["z"]])
    return bytes(out.data)


def wrench_stamped(ns: int, frame_id: str, force, torque) -> bytes:
    """geometry_msgs/msg/WrenchStamped: force [N] and torque [N m] (3,) each, in
    ``frame_id``, stamped ``ns``."""
    out = _Buffer(_HEADER + _TIME.pack(*divmod(int(ns), 1_000_000_000)))
    out.string(frame_id)
    out.fixed_doubles(np.concatenate([np.asarray(force, dtype=float).reshape(3),
                                      np.asarray(torque, dtype=float).reshape(3)]))
    return bytes(out.data)


def vector3_stamped(ns: int, frame_id: str, vector) -> bytes:
    """geometry_msgs/msg/Vector3Stamped: ``vector`` (3,) in ``frame_id``, stamped ``ns``."""
    out = _Buffer(_HEADER + _TIME.pack(*divmod(int(ns), 1_000_000_000)))
    out.string(frame_id)
    out.fixed_doubles(np.asarray(vector, dtype=float).reshape(3))
    return bytes(out.data)


_FLOAT32 = 7  # sensor_msgs/PointField.FLOAT32


def point_cloud2_xyz(ns: int, frame_id: str, points) -> bytes:
    """sensor_msgs/msg/PointCloud2 of ``points`` (N, 3) [m] in ``frame_id``, stamped ``ns``:
    one row (height 1, width N, in the given order), fields x, y, z float32 little endian
    (point_step 12), dense (no NaN points: leave them out before)."""
    points = np.asarray(points, dtype="<f4").reshape(-1, 3)
    out = _Buffer(_HEADER + _TIME.pack(*divmod(int(ns), 1_000_000_000)))
    out.string(frame_id)
    out.u32(1)  # height
    out.u32(len(points))  # width
    out.u32(3)  # fields
    for i, name in enumerate("xyz"):
        out.string(name)
        out.u32(4 * i)  # offset
        out.u8(_FLOAT32)
        out.u32(1)  # count
    out.u8(0)  # is_bigendian
    out.u32(12)  # point_step
    out.u32(12 * len(points))  # row_step
    raw = points.tobytes()
    out.u32(len(raw))
    out.data += raw
    out.u8(1)  # is_dense
    return bytes(out.data)


def string(message: dict) -> bytes:
    out = _Buffer()
    out.string(message["data"])
    return bytes(out.data)


def log(message: dict) -> bytes:
    out = _Buffer()
    out.time(message["stamp"])
    out.u8(message["level"])
    for key in ("name", "msg", "file", "function"):
        out.string(message[key])
    out.u32(message["line"])
    return bytes(out.data)


def diagnostic_status(message: dict) -> bytes:
    out = _Buffer()
    _status(out, message)
    return bytes(out.data)


def diagnostic_array(message: dict) -> bytes:
    out = _Buffer()
    out.header(message["header"])
    out.u32(len(message["status"]))
    for status in message["status"]:
        _status(out, status)
    return bytes(out.data)


def _status(out: _Buffer, message: dict) -> None:
    out.u8(message["level"])
    for key in ("name", "message", "hardware_id"):
        out.string(message[key])
    out.u32(len(message["values"]))
    for pair in message["values"]:
        out.string(pair["key"])
        out.string(pair["value"])


class JointStateEncoder:
    """JointState for fixed joint names and an empty frame_id: the part after the stamp up
    to the positions is the same in every message, encoded once; a batch of samples with
    the same fields has one layout, filled with NumPy."""

    def __init__(self, names):
        out = _Buffer()
        out.time({"sec": 0, "nanosec": 0})
        out.string("")
        out.strings(list(names))
        self._prefix = bytes(out.data[12:])
        self._n = len(names)
        self._layouts = {}

    def encode(self, ns: int, q, qd=None, effort=None) -> bytes:
        out = _Buffer(_HEADER + _TIME.pack(*divmod(int(ns), 1_000_000_000)) + self._prefix)
        out.doubles(q)
        out.doubles(() if qd is None else qd)
        out.doubles(() if effort is None else effort)
        return bytes(out.data)

    def encode_batch(self, stamps_ns, q, qd=None) -> list[bytes]:
        """One message per row of q (N, n) [rad] (and qd (N, n) [rad/s], or none)."""
        q = np.asarray(q, dtype="<f8")
        with_qd = qd is not None
        layout = self._layouts.get(with_qd)
        if layout is None:
            out = _Buffer(_HEADER + bytes(8) + self._prefix)
            offsets = []
            for present in (True, with_qd, False):
                out.u32(self._n if present else 0)
                if present:
                    out.align(8)
                    offsets.append(len(out.data))
                    out.data += bytes(8 * self._n)
            layout = self._layouts[with_qd] = (np.frombuffer(bytes(out.data), np.uint8), offsets)
        template, offsets = layout
        rows = np.tile(template, (len(q), 1))
        rows[:, 4:12] = _stamps(stamps_ns)
        width = 8 * self._n
        rows[:, offsets[0]:offsets[0] + width] = q.view(np.uint8).reshape(len(q), width)
        if with_qd:
            rows[:, offsets[1]:offsets[1] + width] = \
                np.asarray(qd, dtype="<f8").view(np.uint8).reshape(len(q), width)
        return [row.tobytes() for row in rows]


def _stamps(stamps_ns) -> np.ndarray:
    """builtin_interfaces/Time of each stamp [ns] as its 8 bytes (int32 sec, uint32 nanosec)."""
    sec, nanosec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), 1_000_000_000)
    pairs = np.empty(len(sec), dtype=[("sec", "<i4"), ("nanosec", "<u4")])
    pairs["sec"], pairs["nanosec"] = sec, nanosec
    return pairs.view(np.uint8).reshape(len(sec), 8)


class TfEncoder:
    """TFMessage of a fixed chain of (parent, child) frames: every message has the same
    layout; only the stamps and the 7 numbers of each transform change."""

    def __init__(self, pairs):
        out = _Buffer()
        out.u32(len(pairs))
        self._stamps, self._values = [], []
        for parent, child in pairs:
            out.align(4)
            self._stamps.append(len(out.data))
            out.data += bytes(8)
            out.string(parent)
            out.string(child)
            out.align(8)
            self._values.append(len(out.data))
            out.data += bytes(56)
        self._template = bytes(out.data)

    def encode_batch(self, stamps_ns, translations, quaternions) -> list[bytes]:
        """One message per sample: stamps (N,) [ns], translations (N, m, 3), quaternions
        (N, m, 4) as (x, y, z, w)."""
        values = np.ascontiguousarray(np.concatenate([translations, quaternions], axis=-1),
                                      dtype="<f8")
        count = len(values)
        rows = np.tile(np.frombuffer(self._template, np.uint8), (count, 1))
        stamps = _stamps(stamps_ns)
        raw = values.view(np.uint8).reshape(count, -1, 56)
        for k, (at_stamp, at_values) in enumerate(zip(self._stamps, self._values)):
            rows[:, at_stamp:at_stamp + 8] = stamps
            rows[:, at_values:at_values + 56] = raw[:, k]
        return [row.tobytes() for row in rows]
