"""The MCAP recorder and ``record show``, read back with rosbags and mcap-ros2-support.

Real files in the test's directory; what is compared is what readers we did
not write decode (tests/recording_reader.py).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from cli_run import run_main
from hypothesis import given, settings
from hypothesis import strategies as st
from monitor_fixtures import wait_for
from recording_reader import (
    compose_tf,
    read_mcap_ros2,
    read_rosbags,
    rosbags_types,
    stamp_ns,
)
from special_files import snapshot, special_files

from errors import InputError, OutputFileError
from recording import files, schemas
from recording.recorder import Recorder, RecordingStatus
from recording.summary import RecordingState, summarise
from recording.tf_chain import UrdfChain
from trajectory_planner import plan_movej

T0_NS = 1_765_000_000_000_000_000


def _goal(model, fraction=0.3):
    low, high = model.limits[:, 0], model.limits[:, 1]
    return model.home + fraction * (high - model.home) * 0.5 + 0.01 * (low - low)


def _record(path, model, trajectory, *, reported=True, limit_bytes=None, events=(), **options):
    """A recorder fed as an output feeds it: the plan, every sample sent 10 ms apart."""
    if limit_bytes is not None:
        options["limit_bytes"] = limit_bytes
    end_ns = T0_NS + len(trajectory) * 10_000_000
    clock = iter([T0_NS - 1_000_000])  # the start; then the end of the samples
    recorder = Recorder(path, model.spec, output="test", label="unit",
                        clock_ns=lambda: next(clock, end_ns), **options)
    recorder.on_plan(trajectory)
    for k in range(len(trajectory)):
        stamp = T0_NS + k * 10_000_000
        recorder.on_command(k, trajectory.q[k], trajectory.qd[k], stamp_ns=stamp)
        if reported:
            recorder.on_reported(trajectory.q[k] + 1e-4, stamp_ns=stamp + 2_000_000)
    for level, text, fields, at in events:
        recorder.on_event(level, text, "program", fields, stamp_ns=at)
    return recorder.close("completed", "all sent", {"samples_sent": len(trajectory)})


@pytest.fixture(scope="module")
def er50_plan(er50):
    plan = plan_movej(er50, er50.home, _goal(er50))
    assert plan.ok
    return plan.trajectory


def test_schemas_are_the_jazzy_definitions():
    """Each kept definition, parsed by rosbags, is the type of rosbags' own Jazzy store
    (the same fields, constants and dependencies: the same normalised text and hash)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for name in schemas.TYPES:
        ours = get_typestore(Stores.EMPTY)
        text = schemas.schema_text(name)
        parts = text.split("\n" + "=" * 80 + "\n")
        types = get_types_from_msg(parts[0], name)
        for part in parts[1:]:
            header, body = part.split("\n", 1)
            assert header.startswith("MSG: ")
            dependency = header[5:].replace("/", "/msg/", 1) if "/msg/" not in header \
                else header[5:]
            types.update(get_types_from_msg(body, dependency))
        ours.register(types)
        assert ours.generate_msgdef(name, ros_version=2) == \
            jazzy.generate_msgdef(name, ros_version=2), name


def test_commanded_samples_equal_the_trajectory(tmp_path, er50, er50_plan):
    path = tmp_path / "run.mcap"
    result = _record(path, er50, er50_plan)
    assert result.status is RecordingStatus.COMPLETE
    topics = read_rosbags(path)
    commands = topics["/joint_commands"]
    assert len(commands) == len(er50_plan)
    q = np.array([m.position for _, m in commands])
    qd = np.array([m.velocity for _, m in commands])
    assert np.abs(q - er50_plan.q).max() <= 1e-9
    assert np.abs(qd - er50_plan.qd).max() <= 1e-9
    assert all(list(m.name) == list(er50.joint_names) for _, m in commands)
    log_times = np.array([t for t, _ in commands])
    assert np.all(np.diff(log_times) > 0)
    assert [stamp_ns(m.header.stamp) for _, m in commands] == log_times.tolist()
    assert log_times[0] == T0_NS  # log time = when it was sent
    (_, planned), = topics["/planned_trajectory"]
    assert list(planned.joint_names) == list(er50.joint_names)
    points = np.array([p.positions for p in planned.points])
    assert np.abs(points - er50_plan.q).max() <= 1e-9
    offsets = np.array([stamp_ns(p.time_from_start) for p in planned.points]) / 1e9
    assert np.abs(offsets - er50_plan.times).max() <= 1e-9
    reported = np.array([m.position for _, m in topics["/joint_states"]])
    assert np.abs(reported - (er50_plan.q + 1e-4)).max() <= 1e-9


@pytest.mark.parametrize("robot", ["er50", "leg"])
def test_tcp_transforms_equal_the_model_fk(tmp_path, robot, request):
    model = request.getfixturevalue(robot)
    plan = plan_movej(model, model.home, _goal(model, 0.5))
    path = tmp_path / "tf.mcap"
    _record(path, model, plan.trajectory, reported=False)
    topics = read_rosbags(path)
    tf = topics["/tf"]
    (static_ns, static), = topics["/tf_static"]  # once, at the start
    assert static_ns <= tf[0][0]
    fixed = [(f"link_{model.spec.n}", "flange"), ("flange", "tool0")]
    assert [(t.header.frame_id, t.child_frame_id) for t in static.transforms] == fixed
    assert len(tf) == len(plan.trajectory)
    fk = model.fk(plan.trajectory.q)
    for k, (time_ns, message) in enumerate(tf):
        # The joints' frames only: the fixed ones are on /tf_static, never repeated here.
        assert [t.child_frame_id for t in message.transforms] == \
            [f"link_{i + 1}" for i in range(model.spec.n)]
        assert all(stamp_ns(t.header.stamp) == time_ns for t in message.transforms)
        tcp = compose_tf(message, "base_link", "tool0", static)
        assert np.abs(tcp - fk[k]).max() <= 1e-9


@settings(derandomize=True, max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6))
def test_urdf_chain_composes_to_fk(er50, fractions):
    q = er50.limits[:, 0] + np.array(fractions) * (er50.limits[:, 1] - er50.limits[:, 0])
    chain = UrdfChain(er50.spec)
    translations, quaternions = chain.transforms(q[None])
    fixed_translations, fixed_quaternions = chain.static_transforms()
    transform = np.eye(4)
    from recording_reader import quaternion_matrix

    for p, r in zip([*translations[0], *fixed_translations],
                    [*quaternions[0], *fixed_quaternions]):
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = quaternion_matrix(*r), p
        transform = transform @ step
    assert np.abs(transform - er50.fk(q)).max() <= 1e-9


def test_counts_types_and_events_match_record_show(tmp_path, er50, er50_plan):
    path = tmp_path / "events.mcap"
    events = [("info", "arc on", {"line": 4, "name": "arc", "value": 1}, T0_NS + 5_000_000),
              ("info", "do_1 = 1", {"line": 6, "name": "do_1", "value": 1}, T0_NS + 25_000_000)]
    _record(path, er50, er50_plan, events=events)
    decoded = read_rosbags(path)
    before = snapshot(path)
    shown = run_main("record", "show", path, "--json")
    assert snapshot(path) == before  # read-only
    assert shown.code == 0, shown.err
    summary = json.loads(shown.out)
    assert summary["state"] == "complete" and summary["robot"] == er50.name
    counts = {c["topic"]: c["messages"] for c in summary["channels"] if c["messages"]}
    assert counts == {topic: len(messages) for topic, messages in decoded.items()}
    types = rosbags_types(path)
    assert {c["topic"]: c["type"] for c in summary["channels"]} == types
    assert types["/tf"] == "tf2_msgs/msg/TFMessage"
    assert summary["run"] == {"status": "completed", "message": "all sent"}
    program = [e for e in summary["events"] if e["kind"] == "program"]
    assert [(e["name"], e["fields"]["line"]) for e in program] == [("arc", "4"), ("do_1", "6")]
    assert program[0]["t_s"] == pytest.approx(0.006, abs=1e-9)  # at its time in the run
    rosout = read_mcap_ros2(path)["/rosout"]
    assert [m.msg for _, m in rosout] == ["arc on", "do_1 = 1", "all sent"]
    assert summary["duration_s"] == pytest.approx(len(er50_plan) * 0.01 + 0.001, abs=1e-9)


def test_a_cut_off_recording_is_read_up_to_its_last_complete_chunk(tmp_path, er50, er50_plan):
    path = tmp_path / "whole.mcap"
    _record(path, er50, er50_plan, chunk_bytes=8 * 1024)
    whole = summarise(path)
    assert whole.chunks > 3
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    summary = summarise(cut)
    assert summary.state is RecordingState.TRUNCATED
    assert "truncated" in summary.message and "last complete chunk" in summary.message
    assert summary.run_status is None and "run's end is not in it" in summary.message
    commands = {c.topic: c.messages for c in summary.channels}["/joint_commands"]
    assert 0 < commands < {c.topic: c.messages for c in whole.channels}["/joint_commands"]
    shown = run_main("record", "show", cut)
    assert shown.code == 1 and "truncated" in shown.out


def test_every_chunk_holds_whole_samples_their_joint_state_and_tf_together(tmp_path, er50,
                                                                          er50_plan):
    """Cut anywhere, a file keeps whole chunks, so no chunk may end inside a sample."""
    from mcap.records import Channel, Chunk
    from mcap.stream_reader import StreamReader, breakup_chunk

    path = tmp_path / "chunks.mcap"
    _record(path, er50, er50_plan, chunk_bytes=4 * 1024)  # small: many boundaries
    topics, per_chunk = {}, []
    with open(path, "rb") as stream:
        for record in StreamReader(stream, emit_chunks=True).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Chunk):
                times = {}
                for inner in breakup_chunk(record):
                    if isinstance(inner, Channel):
                        topics[inner.id] = inner.topic
                    elif hasattr(inner, "log_time"):
                        times.setdefault(topics[inner.channel_id], []).append(inner.log_time)
                per_chunk.append(times)
    assert len(per_chunk) > 10
    for times in per_chunk:
        assert times.get("/joint_commands", []) == times.get("/tf", [])  # the same samples
    sent = [t for times in per_chunk for t in times.get("/joint_commands", [])]
    assert sent == [T0_NS + k * 10_000_000 for k in range(len(er50_plan))]


def test_size_cap_ends_the_recording_cleanly(tmp_path, er50):
    plan = plan_movej(er50, er50.home, _goal(er50, 0.9), speed_override=0.2)
    path = tmp_path / "capped.mcap"
    result = _record(path, er50, plan.trajectory, limit_bytes=128 * 1024,
                     chunk_bytes=16 * 1024)
    assert result.status is RecordingStatus.CAPPED
    assert "the most allowed being 128 KiB" in result.message
    assert os.path.getsize(path) <= 128 * 1024
    summary = summarise(path)
    assert summary.state is RecordingState.COMPLETE and summary.run_status == "completed"
    assert 0 < len(read_rosbags(path)["/joint_commands"]) < len(plan.trajectory)


def test_not_mcap_is_refused_in_one_line(tmp_path):
    text = tmp_path / "notes.mcap"
    text.write_text("just text\n")
    run_main("record", "show", text).assert_refused("is not an MCAP file")
    run_main("record", "show", tmp_path / "missing.mcap").assert_refused("does not exist")
    with special_files(tmp_path) as made:
        run_main("record", "show", made["FIFO"]).assert_refused("a FIFO")


def test_bad_targets_are_refused_and_left_alone(tmp_path, er50, er50_plan):
    ours = tmp_path / "ours.mcap"
    _record(ours, er50, er50_plan)
    foreign = tmp_path / "foreign.mcap"
    foreign.write_bytes(b"\x89MCAP0\r\n someone else's data")
    link = tmp_path / "link.mcap"
    link.symlink_to(ours)
    with special_files(tmp_path) as made:
        directory = tmp_path / "folder.mcap"
        directory.mkdir()
        device = tmp_path / "device.mcap"
        os.rename(made["device"], device)
        before = snapshot(ours, foreign, link, directory, device)
        cases = {link: "symbolic link", directory: "a directory", device: "a device",
                 foreign: "not a recording made by this controller",
                 tmp_path / "nowhere" / "x.mcap": "does not exist",
                 tmp_path / "run.bag": "ending in .mcap",
                 "/proc/recording.mcap": "cannot be written"}
        for target, fragment in cases.items():
            with pytest.raises(OutputFileError, match=fragment):
                Recorder(target, er50.spec)
        assert snapshot(ours, foreign, link, directory, device) == before
    assert files.is_our_recording(ours)
    _record(ours, er50, er50_plan)  # a recording of ours is replaced
    assert summarise(ours).state is RecordingState.COMPLETE


def test_default_folder_and_names(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    folder = files.default_folder()
    assert folder == tmp_path / "er50-controller" / "recordings"
    first = files.recording_name(tmp_path, "ER50-C20", when=0.0)
    assert first.name.endswith("_ER50-C20.mcap")
    first.write_bytes(b"")
    assert files.recording_name(tmp_path, "ER50-C20", when=0.0).name.endswith("-2.mcap")
    assert files.recording_name(tmp_path, "../x y", when=0.0).parent == tmp_path


def _chunks(data) -> list[tuple[int, int]]:
    """(offset, length) of each Chunk record's content in MCAP bytes: the records after the
    8-byte magic are an opcode byte and a little-endian u64 length (the MCAP spec)."""
    chunks, at = [], 8
    while at + 9 <= len(data):
        opcode, length = data[at], int.from_bytes(data[at + 1:at + 9], "little")
        if opcode == 0x06:  # Chunk
            chunks.append((at + 9, length))
        at += 9 + length
    return chunks


def test_a_damaged_chunk_is_said_and_the_chunks_before_it_are_read(tmp_path, er50, er50_plan):
    path = tmp_path / "whole.mcap"
    _record(path, er50, er50_plan, chunk_bytes=8 * 1024)
    whole = summarise(path)
    data = bytearray(path.read_bytes())
    start, length = _chunks(data)[len(_chunks(data)) // 2]
    middle = start + length // 2
    data[middle:middle + 64] = bytes(64)  # zeros over part of the middle chunk
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    summary = summarise(damaged)
    assert summary.state is RecordingState.CORRUPT, summary.message
    assert "corrupt" in summary.message and "last complete chunk" in summary.message
    assert 0 < summary.chunks < whole.chunks
    shown = run_main("record", "show", damaged)
    assert shown.code == 1 and "corrupt" in shown.out


def test_a_recording_of_ours_is_replaced_only_at_the_first_sample(tmp_path, er50, er50_plan):
    ours = tmp_path / "ours.mcap"
    _record(ours, er50, er50_plan)
    before = snapshot(ours)
    refused = Recorder(ours, er50.spec)
    temporary = [p for p in tmp_path.iterdir() if p != ours]
    assert [p.name for p in temporary] == [f".ours.mcap.{os.getpid()}.tmp"]
    assert snapshot(ours) == before
    refused.discard()  # a command refused before anything moved
    assert snapshot(ours) == before and list(tmp_path.iterdir()) == [ours]
    recorder = Recorder(ours, er50.spec)
    recorder.on_plan(er50_plan)
    assert snapshot(ours) == before
    recorder.on_command(0, er50_plan.q[0], er50_plan.qd[0])
    wait_for(lambda: snapshot(ours) != before, 10.0, "the target to hold the growing file")
    assert list(tmp_path.iterdir()) == [ours]
    assert recorder.close("completed").path == str(ours)
    summary = summarise(ours)
    assert summary.state is RecordingState.COMPLETE
    assert {c.topic: c.messages for c in summary.channels}["/joint_commands"] == 1


def test_every_cut_of_a_recording_is_read_as_truncated_and_no_magic_is_not_mcap(
        tmp_path, er50, er50_plan):
    whole = tmp_path / "whole.mcap"
    _record(whole, er50, er50_plan, chunk_bytes=8 * 1024)
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    for size in [*range(200), *range(200, len(data) - 1, 499)]:
        cut.write_bytes(data[:size])
        if size < len(files.MCAP_MAGIC):
            with pytest.raises(InputError, match="is not an MCAP file"):
                summarise(cut)
            continue
        summary = summarise(cut)
        assert summary.state is RecordingState.TRUNCATED, (size, summary.message)
    cut.write_bytes(b"")
    run_main("record", "show", cut).assert_refused("is not an MCAP file (it is empty)")
    cut.write_bytes(b"\x89MCAP")
    run_main("record", "show", cut).assert_refused("is not an MCAP file")
    cut.write_bytes(data[:len(files.MCAP_MAGIC) + 3])
    shown = run_main("record", "show", cut)
    assert shown.code == 1 and "truncated" in shown.out


def test_a_stream_that_raises_is_recorded_with_its_error(tmp_path, er50, er50_plan):
    from outputs.none_output import NoneOutput

    path = tmp_path / "raised.mcap"
    output = NoneOutput(er50)
    output.open(start_q=er50_plan.q[0])
    recorder = Recorder(path, er50.spec)
    output.observe(recorder)

    def on_sample(index, t, q):
        if index == 3:
            raise RuntimeError("the caller's callback failed")

    with pytest.raises(RuntimeError):
        output.stream(er50_plan, on_sample=on_sample, sleep=lambda s: None)
    output.close()
    recorder.close("failed", "raised")
    events = [e for e in summarise(path).events if e["kind"] == "stream"]
    assert [e["level"] for e in events] == ["error"]
    assert "the caller's callback failed" in events[0]["text"]
    assert events[0]["fields"]["status"] == "error"


@settings(derandomize=True, max_examples=12, deadline=None)
@given(limit_kib=st.integers(64, 240), chunk_kib=st.sampled_from([1, 2, 4, 16, 64]))
def test_a_capped_recording_never_exceeds_its_cap(tmp_path_factory, er50, limit_kib, chunk_kib):
    plan = plan_movej(er50, er50.home, _goal(er50, 0.9), speed_override=0.2)
    path = tmp_path_factory.mktemp("cap") / "capped.mcap"
    result = _record(path, er50, plan.trajectory, limit_bytes=limit_kib * 1024,
                     chunk_bytes=chunk_kib * 1024)
    capped = result.status is RecordingStatus.CAPPED  # the whole run is about 230 KiB
    assert capped or result.status is RecordingStatus.COMPLETE
    assert os.path.getsize(path) <= limit_kib * 1024, (os.path.getsize(path), limit_kib)
    summary = summarise(path)
    assert summary.state is RecordingState.COMPLETE and summary.run_status == "completed"
    written = {c.topic: c.messages for c in summary.channels}["/joint_commands"]
    assert written == len(plan.trajectory) or capped
    # The header records and the plan take ~88 KiB (the schemas, 22 KiB, twice: in the header
    # and reserved for the summary); an open chunk counts at its uncompressed size (zstd's
    # worst): with room for both and two chunks, samples are in it.
    assert written > 0 or limit_kib < 108 + 2 * chunk_kib
    assert written == len(read_rosbags(path).get("/joint_commands", []))


def test_a_reading_is_logged_at_its_arrival_with_its_source_stamp(tmp_path, er50):
    path = tmp_path / "stamps.mcap"
    recorder = Recorder(path, er50.spec)
    recorder.on_reported(er50.home, stamp_ns=T0_NS + 5_000_000, header_ns=T0_NS)
    recorder.on_reported(er50.home, stamp_ns=T0_NS + 20_000_000)
    recorder.close("completed")
    (first_t, first), (second_t, second) = read_rosbags(path)["/joint_states"]
    assert (first_t, stamp_ns(first.header.stamp)) == (T0_NS + 5_000_000, T0_NS)
    assert second_t == stamp_ns(second.header.stamp) == T0_NS + 20_000_000


# rosbag2's offered_qos_profiles as its storage writes them (rosbag2_storage/src/qos.cpp; the
# integer enums of rmw/types.h, which Humble's reader requires and Jazzy's and Kilted's detect):
# history 1 keep_last; reliability 1 reliable; durability 1 transient_local, 2 volatile;
# liveliness 1 automatic. Per topic: (depth, durability), all reliable, as their usual
# publishers offer them (robot_state_publisher, tf2_ros' static and dynamic broadcasters,
# rcl's /rosout, rclcpp's default depth 10 for the rest).
QOS = {"/robot_description": (1, 1), "/tf_static": (1, 1), "/tf": (100, 2),
       "/joint_commands": (10, 2), "/joint_states": (10, 2), "/planned_trajectory": (10, 2),
       "/rosout": (1000, 1), "/events": (10, 2), "/diagnostics": (10, 2),
       "/touch/found": (10, 2),
       "/flange/wrench": (10, 2), "/laser/points": (10, 2), "/seam/offset": (10, 2)}
INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE, as rmw reports it
LATCHED_QOS_TEXT = """\
- history: 1
  depth: 1
  reliability: 1
  durability: 1
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""


def test_channels_offer_their_qos_as_rosbag2_writes_it(tmp_path, er50, er50_plan):
    import yaml
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability, QosHistory, QosReliability

    path = tmp_path / "qos.mcap"
    _record(path, er50, er50_plan, events=[("info", "arc on", {"line": 4}, T0_NS)])
    with open(path, "rb") as stream:
        channels = {c.topic: c for c in make_reader(stream).get_summary().channels.values()}
    assert set(channels) == set(QOS)
    for topic, (depth, durability) in QOS.items():
        text = channels[topic].metadata["offered_qos_profiles"]
        (profile,) = yaml.safe_load(text)
        assert list(profile) == ["history", "depth", "reliability", "durability", "deadline",
                                 "lifespan", "liveliness", "liveliness_lease_duration",
                                 "avoid_ros_namespace_conventions"], topic
        lifespan = {"sec": 10, "nsec": 0} if topic == "/rosout" else INFINITE  # rcl's rosout
        assert profile == {"history": 1, "depth": depth, "reliability": 1,
                           "durability": durability, "deadline": INFINITE,
                           "lifespan": lifespan, "liveliness": 1,
                           "liveliness_lease_duration": INFINITE,
                           "avoid_ros_namespace_conventions": False}, topic
    assert channels["/robot_description"].metadata["offered_qos_profiles"] == LATCHED_QOS_TEXT
    with AnyReader([path]) as reader:  # rosbags parses them as ros2 bag play would
        offered = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    for topic, (depth, durability) in QOS.items():
        (qos,) = offered[topic]
        assert (qos.history, qos.depth, qos.reliability) == \
            (QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE), topic
        assert qos.durability is (QosDurability.TRANSIENT_LOCAL if durability == 1
                                  else QosDurability.VOLATILE), topic


def test_both_readers_open_a_recording_with_the_same_messages(tmp_path, er50, er50_plan):
    from mcap.reader import make_reader

    path = tmp_path / "both.mcap"
    _record(path, er50, er50_plan)
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        by_topic = {}
        for _, channel, message in reader.iter_messages():
            by_topic.setdefault(channel.topic, []).append(message.log_time)
        statistics = reader.get_summary().statistics
    decoded = read_rosbags(path)
    assert {t: len(m) for t, m in by_topic.items()} == {t: len(m) for t, m in decoded.items()}
    assert statistics.message_count == sum(len(m) for m in decoded.values())
    assert by_topic["/joint_commands"] == [t for t, _ in decoded["/joint_commands"]]


def test_diagnostics_carry_the_events_as_a_diagnostic_array(tmp_path, er50, er50_plan):
    path = tmp_path / "diagnostics.mcap"
    events = [("info", "arc on", {"line": 4, "name": "arc", "value": 1}, T0_NS + 5_000_000),
              ("warning", "slow", {"line": 6}, T0_NS + 25_000_000)]
    _record(path, er50, er50_plan, events=events)
    topics = read_mcap_ros2(path)  # mcap-ros2-support, from the embedded definition
    assert rosbags_types(path)["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    arrays, statuses = topics["/diagnostics"], topics["/events"]
    assert len(arrays) == len(statuses) == 3  # the two events and the run's status
    for (array_ns, array), (status_ns, status) in zip(arrays, statuses):
        assert array_ns == status_ns == stamp_ns(array.header.stamp)
        (inside,) = array.status
        assert (inside.level, inside.name, inside.message, inside.hardware_id) == \
            (status.level, status.name, status.message, status.hardware_id)
        assert [(v.key, v.value) for v in inside.values] == \
            [(v.key, v.value) for v in status.values]
    assert [a.status[0].level for _, a in arrays] == [0, 1, 0]  # OK, WARN, OK
    assert arrays[0][1].status[0].name == "arc" and arrays[2][1].status[0].hardware_id == "run"
