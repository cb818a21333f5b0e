"""The recorder: an output's observer that writes every executed motion to an MCAP file.

It implements the observer an :class:`~outputs.base.Output` calls (the contract is in
:meth:`outputs.base.Output.observe` and docs/recording.md):
``on_plan(trajectory)``, ``on_command(index, q, qd, stamp_ns)``,
``on_reported(q, qd, effort, stamp_ns, header_ns)``, ``on_event(level, text, kind, fields)``,
``on_wrench(force_n, torque_nm, stamp_ns)`` (an output with a force/torque sensor),
``on_seam(reading, stamp_ns)`` (an output with a seam sensor, per reading).
The file goes to a temporary name beside the target until the first sample
(:mod:`recording.files`).
Each call only appends to a bounded list (a few hundred nanoseconds, never a
wait, never a raise); a writer thread takes the list every :data:`FLUSH_S`,
computes the URDF frames of the commanded joints in one batch, encodes the
messages (CDR, the schemas of :mod:`recording.schemas`) and writes them in
zstd-compressed chunks of about :data:`CHUNK_BYTES`, flushed to the file as each
chunk completes: a recording cut off by a kill keeps every complete chunk. The
recorder, not mcap's writer, ends the chunks, and only between samples: a sent
sample's JointState and its TF are always in the same chunk, so a cut-off file
never holds half a sample.

Topics (ROS 2 types; log time = when it happened on the wall clock):
``/planned_trajectory`` JointTrajectory per stream, ``/joint_commands``
JointState per sample sent, ``/joint_states`` JointState per reading of the
output, ``/tf`` TFMessage of the joints' URDF frames per sample sent,
``/tf_static`` TFMessage of the fixed frames once, ``/flange/wrench``
WrenchStamped per reading of the flange's force/torque sensor (the sim, after
each sample: frame ``flange``, the force on the tool [N] and the torque about
the flange's origin [N m]), ``/robot_description``
String once, ``/rosout`` Log for every message, ``/events`` DiagnosticStatus
for program events, stream results and the run's status (``record show`` reads
these), ``/diagnostics`` the same as DiagnosticArray (Foxglove's Diagnostics
panel), ``/touch/found`` PointStamped for each touch a search found (the TCP where the
wire touched, in the URDF's ``base_link``, the model's world frame [m]; the same
event's ``/events`` status names the search and its offset), ``/laser/points``
PointCloud2 of each seam-sensor reading's hits and ``/seam/offset`` Vector3Stamped of
its root's offset (both in the sensor's frame ``laser``: x the travel, y across the
seam, z along the parallel rays, origin the nominal line point; NaN when LOST; see
docs/recording.md for why a cloud and not a LaserScan). Each channel carries its
``offered_qos_profiles`` (:mod:`recording.qos`), so ``ros2 bag play`` latches
``/robot_description`` and ``/tf_static``.

Bounded: at most ``limit_bytes`` in the file, at least :data:`MIN_LIMIT_BYTES` (each
message is written only if the file, finished, would still fit: the open chunk at
zstd's worst, its message index, a chunk index per chunk, the end records and the
summary; then nothing more is written but the end records, and the result says
so) and :data:`MAX_PENDING` items waiting for the writer (more are dropped and
counted: a writer that cannot keep up never slows the motion). A failing disk ends
the recording, never the motion.
"""

from __future__ import annotations

import enum
import json
import logging
import os
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from errors import OutputFileError
from recording import cdr, files, messages, qos, schemas
from recording.tf_chain import UrdfChain

log = logging.getLogger(__name__)

FLUSH_S = 0.25  # how often the writer thread takes what was recorded (batches amortise its cost)
CHUNK_BYTES = 256 * 1024  # uncompressed chunk size: about 1.5 s of a 6-joint arm at 100 Hz
DEFAULT_LIMIT_BYTES = 512 * 2**20
MAX_PENDING = 200_000  # items waiting for the writer thread
NEVER = 2**62  # mcap's own chunk size: larger than any file
BATCH = 256  # items written between two flushes of the file
CLOSE_WAIT_S = 30.0  # close() waits this long for the writer thread
# Kept below the cap, besides the summary's schemas and channels and a chunk index per chunk:
WARNING_BYTES = 1024  # the "capped" /rosout message
RESULT_BYTES = 2048  # the er50_result metadata (its values are shortened to fit)
SUMMARY_BYTES = 1024  # statistics, metadata index, summary offsets, footer, data end, magic
MIN_LIMIT_BYTES = 64 * 1024  # a smaller cap is raised to this (the header records need ~12 KiB)
# Bytes the MCAP format adds (mcap 1.x records: opcode and length, then the fields):
_MESSAGE_RECORD = 9 + 2 + 4 + 8 + 8  # per message in a chunk, besides its data
_MESSAGE_INDEX_ENTRY = 16  # per message, in the message index written after its chunk
_MESSAGE_INDEX_RECORD = 9 + 2 + 4  # per channel in a chunk
_CHUNK_RECORD = 9 + 8 + 8 + 8 + 4 + 4 + 4 + 8  # besides the compressed records

LIBRARY = "er50-controller recording 1"
TOPICS = {
    "/planned_trajectory": schemas.JOINT_TRAJECTORY,
    "/joint_commands": schemas.JOINT_STATE,
    "/joint_states": schemas.JOINT_STATE,
    "/tf": schemas.TF_MESSAGE,
    "/tf_static": schemas.TF_MESSAGE,
    "/robot_description": schemas.STRING,
    "/rosout": schemas.LOG,
    "/events": schemas.DIAGNOSTIC_STATUS,
    "/diagnostics": schemas.DIAGNOSTIC_ARRAY,
    "/touch/found": schemas.POINT_STAMPED,
    "/flange/wrench": schemas.WRENCH_STAMPED,
    "/laser/points": schemas.POINT_CLOUD2,
    "/seam/offset": schemas.VECTOR3_STAMPED,
}
TOUCH_FRAME = "base_link"  # the URDF's root: the model's world frame (recording.tf_chain)
WRENCH_FRAME = "flange"  # the sensor's frame (outputs/pybullet/wrench_sensor.py)
LASER_FRAME = "laser"  # the seam sensor's line frame (outputs/seam_sensor.py, SensorFrame)


class RecordingStatus(enum.Enum):
    COMPLETE = "complete"  # everything observed is in the file
    CAPPED = "capped"  # the size cap was reached: the rest of the run is not in it
    DROPPED = "dropped"  # the writer could not keep up: some items were left out
    FAILED = "failed"  # the file could not be written (disk full, ...): it ends early


@dataclass(frozen=True)
class RecordingResult:
    status: RecordingStatus
    message: str
    path: str
    bytes_written: int
    counts: dict  # topic -> messages written

    def as_dict(self) -> dict:
        return {"status": self.status.value, "message": self.message, "path": self.path,
                "bytes": self.bytes_written, "messages": dict(self.counts)}


class Recorder:
    """Records to ``path`` (see :mod:`recording.files` for which paths are accepted).

    ``spec``: the robot's spec (joint names, URDF frames); ``output``, ``label``:
    what ran where, kept in the file's metadata; ``urdf``: the URDF text for
    ``/robot_description`` (default: the one generated from the spec).
    """

    def __init__(self, path, spec, *, output: str = "", label: str = "", urdf: str | None = None,
                 limit_bytes: int = DEFAULT_LIMIT_BYTES, chunk_bytes: int = CHUNK_BYTES,
                 clock_ns=time.time_ns):
        self._file, target, self._temporary = files.create(path)
        self.path = str(target)  # where the recording is (the temporary file until placed)
        self._placed = False  # renamed to the target (at the first sample, or at close)
        self._keep = True  # False once discarded: never placed
        self.commanded = False  # a sample was observed: the file holds motion
        self._place_problem = ""
        self._clock_ns = clock_ns
        self._names = tuple(j.name for j in spec.joints)
        self._chain = UrdfChain(spec)
        self._pairs = self._chain.pairs
        self._joint_states = cdr.JointStateEncoder(self._names)
        self._tf = cdr.TfEncoder(self._pairs)
        self._tf_static = cdr.TfEncoder(self._chain.static_pairs)
        self._limit = max(int(limit_bytes), MIN_LIMIT_BYTES)
        self._pending: deque = deque()
        self._dropped = 0
        self._counts = dict.fromkeys(TOPICS, 0)
        self._status = RecordingStatus.COMPLETE
        self._problem = ""
        self._trajectory = None  # the last planned trajectory (for commands by index)
        self._started_ns = clock_ns()
        self._closed = False
        try:
            # The writer never ends a chunk by itself (its size test runs after every
            # message, which could split a sample); _sample_written ends them.
            self._writer = Writer(self._file, chunk_size=NEVER,
                                  compression=CompressionType.ZSTD)
            self._chunk_limit = int(chunk_bytes)
            self._chunk_fill = 0  # bytes of message data in the chunk in progress
            self._writer.start(profile="ros2", library=LIBRARY)
            self._writer.add_metadata(files.METADATA_NAME, {
                "robot": spec.name, "robot_file": str(spec.source), "output": output,
                "label": label, "joints": json.dumps(list(self._names)),
                "started_ns": str(self._started_ns), "format": "1"})
            schema_ids = {name: self._writer.register_schema(
                name, SchemaEncoding.ROS2, schemas.schema_text(name).encode("utf-8"))
                for name in schemas.TYPES}
            self._channels = {topic: self._writer.register_channel(
                topic, MessageEncoding.CDR, schema_ids[name], qos.channel_metadata(topic))
                for topic, name in TOPICS.items()}
            # What the file will need at its end besides what is in it: the summary repeats
            # the schemas and channels; each chunk gets a chunk index (_reserve()).
            header = sum(9 + 2 + 4 + len(name) + 4 + len(SchemaEncoding.ROS2) + 4
                         + len(schemas.schema_text(name).encode("utf-8")) for name in schemas.TYPES)
            header += sum(9 + 2 + 2 + 4 + len(topic) + 4 + len(MessageEncoding.CDR) + 4
                          + sum(8 + len(k.encode()) + len(v.encode())
                                for k, v in qos.channel_metadata(topic).items())
                          for topic in TOPICS)
            self._end_bytes = header + WARNING_BYTES + RESULT_BYTES + SUMMARY_BYTES
            self._chunk_index_bytes = 9 + 8 * 4 + 4 + 10 * len(TOPICS) + 8 + 4 + 4 + 8 + 8
            self._chunks = 0  # chunks in the file
            self._tell = self._file.tell()
            self._open = [header, 0, set()]  # the chunk being built: bytes, messages, channels
            if urdf is None:
                from kinematics.urdf_export import urdf_text

                urdf = urdf_text(spec)
            self._write_raw("/robot_description", cdr.string(messages.string(urdf)),
                            self._started_ns, capped=False)
            translations, quaternions = self._chain.static_transforms()
            (fixed,) = self._tf_static.encode_batch([self._started_ns], translations[None],
                                                    quaternions[None])
            self._write_raw("/tf_static", fixed, self._started_ns, capped=False)
            self._file.flush()
        except BaseException:
            self._file.close()
            _remove(self._temporary)
            raise
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._run, name="er50-recorder", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------ the observer
    def on_plan(self, trajectory) -> None:
        self._put(("plan", trajectory, self._clock_ns()))

    def on_command(self, index, q, qd=None, stamp_ns=None) -> None:
        self.commanded = True
        self._put(("command", index, q, qd, self._clock_ns() if stamp_ns is None else stamp_ns))

    def on_reported(self, q, qd=None, effort=None, stamp_ns=None, header_ns=None) -> None:
        """A reading: logged at ``stamp_ns`` (its arrival), its header stamped ``header_ns``
        (the time its source gave it; None = ``stamp_ns``)."""
        log_ns = self._clock_ns() if stamp_ns is None else stamp_ns
        self._put(("reported", q, qd, effort, log_ns, log_ns if header_ns is None else header_ns))

    def on_wrench(self, force_n, torque_nm, stamp_ns=None) -> None:
        """A force/torque reading [N, N m] in the flange frame, at ``stamp_ns`` (None: now)."""
        self._put(("wrench", force_n, torque_nm,
                   self._clock_ns() if stamp_ns is None else stamp_ns))

    def on_seam(self, reading, stamp_ns=None) -> None:
        """A seam sensor's reading (:class:`outputs.seam_sensor.SeamReading`), taken at
        ``stamp_ns`` (None: now)."""
        self._put(("seam", reading, self._clock_ns() if stamp_ns is None else stamp_ns))

    def on_event(self, level: str, text: str, kind: str = "message", fields: dict | None = None,
                 stamp_ns=None) -> None:
        self._put(("event", level, text, kind, dict(fields or {}),
                   self._clock_ns() if stamp_ns is None else stamp_ns))

    # ------------------------------------------------------------ ending
    def close(self, status: str | None = None, message: str = "",
              fields: dict | None = None) -> RecordingResult:
        """The run's outcome recorded (``status``: completed, stopped, ...), the file finished.

        Waits for the writer thread (bounded); idempotent."""
        if not self._closed:
            if status is not None:
                level = "info" if status in ("completed", "checked") else "error"
                self.on_event(level, message or status, "run",
                              {"status": status, **(fields or {})})
                self._result_fields = {"status": status, "message": message,
                                       **{k: str(v) for k, v in (fields or {}).items()}}
            self._closed = True
            self._wake.set()
            self._thread.join(CLOSE_WAIT_S)
        return self.result()

    def discard(self) -> None:
        """Close and remove the temporary file, leaving the target as it was (a command
        refused before anything ran). A recording already placed (it holds motion) is kept."""
        self._keep = False
        self.close()
        if not self._placed:
            _remove(self._temporary)

    def result(self) -> RecordingResult:
        status, problem = self._status, self._problem
        if status is RecordingStatus.COMPLETE and self._dropped:
            status = RecordingStatus.DROPPED
            problem = (f"{self._dropped} items were left out: the recorder could not keep up "
                       f"(at most {MAX_PENDING} waiting)")
        total = sum(self._counts.values())
        message = f"Recorded {total} messages to {self.path}."
        if self._place_problem:
            message += f" {self._place_problem}."
        if problem:
            message += f" {problem[0].upper()}{problem[1:]}."
        return RecordingResult(status, message, self.path, self._bytes(), dict(self._counts))

    # ------------------------------------------------------------ internals
    def _put(self, item) -> None:
        if self._closed or len(self._pending) >= MAX_PENDING:
            if not self._closed:
                self._dropped += 1
            return
        self._pending.append(item)

    def _run(self) -> None:
        try:
            while True:
                closing = self._closed
                self._wake.wait(FLUSH_S)
                self._drain()
                if closing and not self._pending:
                    break
            self._finish()
        except Exception as exc:  # noqa: BLE001 - the recording ends, never the motion
            log.warning("recording to %s failed", self.path, exc_info=True)
            self._fail(f"the file could not be written ({exc.__class__.__name__}: {exc}); "
                       "the recording ends there")

    def _drain(self) -> None:
        items = []
        while self._pending:
            items.append(self._pending.popleft())
        for start in range(0, len(items), BATCH):
            if self._status in (RecordingStatus.FAILED, RecordingStatus.CAPPED):
                return
            try:
                self._write_batch(items[start:start + BATCH])
            except _CapReached:
                self._status = RecordingStatus.CAPPED
                self._problem = (f"the recording reached {_size(self._projected(0, 0))}, the "
                                 f"most allowed being {_size(self._limit)}: the rest of the "
                                 "run is not in it")
                now = self._clock_ns()
                self._write_raw("/rosout", cdr.log(messages.log(now, "warning",
                                                                self._problem[:400])),
                                now, capped=False)
            self._file.flush()

    def _write_batch(self, items) -> None:
        """In order, except that the samples between two other items (commands and readings,
        interleaved) go in one batch each: within a channel the order is kept."""
        commands, readings = [], []
        for item in [*items, None]:
            kind = None if item is None else item[0]
            if kind == "command":
                commands.append(item)
                continue
            if kind == "reported":
                readings.append(item)
                continue
            if commands:
                self._write_commands(commands)
                commands = []
            if readings:
                self._write_readings(readings)
                readings = []
            if item is not None:
                self._write_item(item)
                self._sample_written()

    def _write_item(self, item) -> None:
        kind = item[0]
        if kind == "plan":
            _, trajectory, ns = item
            self._trajectory = trajectory
            self._write_raw("/planned_trajectory", cdr.joint_trajectory(
                ns, trajectory.joint_names, trajectory.times, trajectory.q, trajectory.qd), ns)
        elif kind == "wrench":
            _, force, torque, ns = item
            self._write_raw("/flange/wrench", cdr.wrench_stamped(ns, WRENCH_FRAME, force, torque),
                            ns)
        elif kind == "seam":
            _, reading, ns = item
            encoded = {"/laser/points": cdr.point_cloud2_xyz(ns, LASER_FRAME,
                                                             laser_points(reading)),
                       "/seam/offset": cdr.vector3_stamped(ns, LASER_FRAME,
                                                           seam_offset(reading))}
            self._check(sum(_MESSAGE_RECORD + len(data) for data in encoded.values()), encoded)
            for topic, data in encoded.items():
                self._write_raw(topic, data, ns, capped=False)
        elif kind == "event":
            _, level, text, event_kind, fields, ns = item
            name = str(fields.get("name") or event_kind) if event_kind == "program" \
                else event_kind
            status = messages.diagnostic_status(level, name, text, fields, event_kind)
            encoded = {"/rosout": cdr.log(messages.log(ns, level, text, event_kind)),
                       "/events": cdr.diagnostic_status(status),
                       "/diagnostics": cdr.diagnostic_array(messages.diagnostic_array(ns, status))}
            if fields.get("found_m") is not None:  # a search's touch: where it was found
                encoded["/touch/found"] = cdr.point_stamped(messages.point_stamped(
                    ns, TOUCH_FRAME, fields["found_m"]))
            # On all its topics or on none: the cap never splits an event.
            self._check(sum(_MESSAGE_RECORD + len(data) for data in encoded.values()), encoded)
            for topic, data in encoded.items():
                self._write_raw(topic, data, ns, capped=False)

    def _write_commands(self, items) -> None:
        """Commanded samples: JointState and the URDF chain's TF, the frames in one batch."""
        q = np.array([np.asarray(item[2], dtype=float) for item in items])
        stamps = [item[4] for item in items]
        tf = self._tf.encode_batch(stamps, *self._chain.transforms(q))
        if all(item[3] is not None for item in items):
            states = self._joint_states.encode_batch(stamps, q, np.array([i[3] for i in items]))
        else:
            states = [self._joint_states.encode(ns, q[k], qd)
                      for k, (_, _, _, qd, ns) in enumerate(items)]
        for k, ns in enumerate(stamps):
            self._check(2 * _MESSAGE_RECORD + len(states[k]) + len(tf[k]),
                        ("/joint_commands", "/tf"))  # the whole sample or none of it
            self._write_raw("/joint_commands", states[k], ns, capped=False)
            self._write_raw("/tf", tf[k], ns, capped=False)
            self._sample_written()  # a chunk may end here, never between the two
        if not self._placed:  # the first motion: from now on the target holds the file
            self._file.flush()
            self._place()

    def _write_readings(self, items) -> None:
        headers = [item[5] for item in items]  # in the message; the log time is the arrival
        if all(item[2] is None and item[3] is None for item in items):  # positions only
            encoded = self._joint_states.encode_batch(headers, np.array([i[1] for i in items]))
        else:
            encoded = [self._joint_states.encode(ns, q, qd, effort)
                       for _, q, qd, effort, _, ns in items]
        stamps = [item[4] for item in items]
        for data, ns in zip(encoded, stamps):
            self._write_raw("/joint_states", data, ns)
            self._sample_written()

    def _write_raw(self, topic: str, data: bytes, ns: int, capped: bool = True) -> None:
        """One message into the chunk being built; _CapReached (nothing written) when the
        file could then exceed the cap with its end (``capped``: the end records are not)."""
        size = _MESSAGE_RECORD + len(data)
        if capped:
            self._check(size, (topic,))
        self._writer.add_message(self._channels[topic], log_time=int(ns), data=data,
                                 publish_time=int(ns), sequence=self._counts[topic])
        self._counts[topic] += 1
        self._chunk_fill += len(data)
        self._open[0] += size
        self._open[1] += 1
        self._open[2].add(topic)

    def _check(self, size: int, topics) -> None:
        """_CapReached when ``size`` more bytes on ``topics`` in the open chunk could take the
        finished file past the cap."""
        new = sum(topic not in self._open[2] for topic in topics)
        if self._projected(size, new) > self._limit:
            raise _CapReached

    def _sample_written(self) -> None:
        """A whole sample (or item) is in the chunk: end the chunk here if it is full."""
        if self._chunk_fill >= self._chunk_limit:
            self._writer.flush()  # mcap: ends the chunk in progress and writes it out
            self._chunk_fill = 0
            self._tell, self._chunks, self._open = self._file.tell(), self._chunks + 1, \
                [0, 0, set()]

    def _projected(self, more_bytes: int, more_channels: int) -> int:
        """The most the file can be once finished, with ``more_bytes`` in the open chunk: the
        file so far, the open chunk compressed at worst (zstd's bound) with its message index,
        a chunk index per chunk, the end records and the summary."""
        raw = self._open[0] + more_bytes
        chunk = _CHUNK_RECORD + raw + raw // 128 + 64
        index = (_MESSAGE_INDEX_RECORD * (len(self._open[2]) + more_channels)
                 + _MESSAGE_INDEX_ENTRY * (self._open[1] + 1))
        return (self._tell + chunk + index + self._chunk_index_bytes * (self._chunks + 1)
                + self._end_bytes)

    def _finish(self) -> None:
        fields = getattr(self, "_result_fields", None)
        if fields is not None:
            end = {**fields, "recording": self.result().status.value,
                   "ended_ns": str(self._clock_ns())}
            self._writer.add_metadata(files.RESULT_NAME,
                                      _shortened(end, RESULT_BYTES - 64 - len(files.RESULT_NAME)))
        self._writer.finish()
        self._file.close()
        if self._keep and not self._placed:
            self._place()

    def _fail(self, problem: str) -> None:
        self._status, self._problem = RecordingStatus.FAILED, problem
        try:
            self._file.close()
        except OSError:
            pass
        if not self._placed:  # no motion in it: the target stays as it was
            _remove(self._temporary)

    def _place(self) -> None:
        """The temporary file renamed to the target; when that is refused (something not
        ours appeared there), the recording stays in the temporary file and says so."""
        self._placed = True
        try:
            files.promote(self._temporary, Path(self.path))
        except OutputFileError as exc:
            self._place_problem = str(exc)
            self.path = str(self._temporary)

    def _bytes(self) -> int:
        try:
            return self._file.tell()
        except (OSError, ValueError):
            try:
                return os.path.getsize(self.path if self._placed else self._temporary)
            except OSError:
                return 0


def _remove(path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


class _CapReached(Exception):
    """The next message would take the file past its cap."""


def _shortened(values: dict, budget: int) -> dict:
    """``values`` (str to str) whose metadata encoding fits ``budget`` bytes: the longest
    value halved until it does (an operator's message can be long; the cap is kept)."""
    values = dict(values)

    def size():
        return sum(8 + len(k.encode("utf-8")) + len(v.encode("utf-8")) for k, v in values.items())

    while size() > budget:
        key = max(values, key=lambda k: len(values[k]))
        if not values[key]:
            values.popitem()
            continue
        values[key] = values[key][:len(values[key]) // 2]
    return values


def _size(count: int) -> str:
    if count < 2**20:
        return f"{count / 2**10:.3g} KiB"
    return f"{count / 2**20:.3g} MiB"


def laser_points(reading) -> np.ndarray:
    """A seam reading's hits (N, 3) in the sensor's frame ``laser`` [m]: (0, across, along
    the ray from the nominal line point), the rays that hit nothing left out."""
    profile = getattr(reading, "profile_m", None)
    if profile is None:
        return np.zeros((0, 3))
    profile = np.asarray(profile, dtype=float)
    hit = ~np.isnan(profile[:, 1])
    return np.column_stack([np.zeros(int(hit.sum())), profile[hit]])


def seam_offset(reading) -> np.ndarray:
    """A seam reading's root from the nominal line point in the frame ``laser`` [m]:
    (0, lateral, -height) (the height is towards the sensor, z along the rays); NaN
    when the reading is LOST."""
    if not reading.found:
        return np.full(3, np.nan)
    return np.array([0.0, reading.lateral_m, -reading.height_m])
