"""``--record`` on the motion commands, end to end on real outputs, read back by rosbags.

replay on sim (in process and, killed mid-replay, as a real process), a weld
program with arc on/off on sim, ros on a real master, none; bad paths refused
before anything moves.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cli_run import run_main
from recording_reader import compose_tf, read_mcap_ros2, read_rosbags, stamp_ns
from special_files import snapshot
from test_cli_program import near_home

from programs.weld_path import check_path, load_path_csv
from recording.summary import RecordingState, summarise
from units import mm_to_m

PROJECT = Path(__file__).resolve().parent.parent
SEAM = PROJECT / "config" / "paths" / "er50_weld_seam.csv"


def _planned(model, speed_mm_s):
    waypoints = load_path_csv(SEAM, model, reference_pose=model.fk(model.home))
    return check_path(model, waypoints, model.home, float(mm_to_m(speed_mm_s)), 100.0).plan


def _json(run):
    assert run.code == 0, run.err
    return json.loads(run.out)


def test_replay_on_sim_records_plan_commands_readings_and_tf(tmp_path, er50):
    path = tmp_path / "replay.mcap"
    summary = _json(run_main("replay", SEAM, "--speed", "250", "--output", "sim", "--record",
                             path, "--json"))
    assert summary["recording"]["status"] == "complete"
    planned = _planned(er50, 250).trajectory
    topics = read_rosbags(path)
    commands = topics["/joint_commands"]
    assert len(commands) == len(planned) == summary["execution"]["samples_sent"]
    q = np.array([m.position for _, m in commands])
    assert np.abs(q - planned.q).max() <= 1e-9  # the samples sent are the plan
    times = np.array([t for t, _ in commands])
    assert np.all(np.diff(times) > 0)
    # Sent in real time: the spacing of the log times is the trajectory's (100 Hz).
    assert np.median(np.diff(times)) / 1e9 == pytest.approx(0.01, abs=0.002)
    (_, plan), = topics["/planned_trajectory"]
    assert np.abs(np.array([p.positions for p in plan.points]) - planned.q).max() <= 1e-9
    readings = topics["/joint_states"]  # the simulation's joints, read back
    assert len(readings) == len(commands)
    assert np.abs(np.array([m.position for _, m in readings]) - q).max() < np.radians(2.0)
    fk = er50.fk(q)
    (_, static), = topics["/tf_static"]
    for k, (_, message) in enumerate(topics["/tf"]):
        assert np.abs(compose_tf(message, "base_link", "tool0", static) - fk[k]).max() <= 1e-9
    (_, urdf), = topics["/robot_description"]
    assert "<robot" in urdf.data and 'link name="tool0"' in urdf.data
    shown = _json(run_main("record", "show", path, "--json"))
    assert {c["topic"]: c["messages"] for c in shown["channels"] if c["messages"]} == \
        {topic: len(messages) for topic, messages in topics.items()}  # (no search: no touch)
    assert shown["run"]["status"] == "completed" and shown["output"] == "sim"
    assert shown["motion_s"] == pytest.approx((times[-1] - times[0]) / 1e9, abs=1e-6)
    assert shown["motion_s"] >= planned.duration - 0.02  # real time (later when stalled)


def test_a_weld_program_records_its_events_at_their_times(tmp_path, er50):
    program = near_home(er50, tmp_path, "movel p={a} speed=200\nset do=gas value=1\n"
                                        "arc on schedule=2\nwait 0.2\narc off\n"
                                        "movel p={b} speed=200\n")
    path = tmp_path / "weld.mcap"
    summary = _json(run_main("run", program, "--output", "sim", "--record", path, "--json"))
    topics = read_mcap_ros2(path)
    events = [(t, m) for t, m in topics["/events"] if m.hardware_id == "program"]
    fields = [{v.key: v.value for v in m.values} for _, m in events]
    assert [(f["name"], f["value"]) for f in fields] == [("gas", "1"), ("arc", "2"),
                                                          ("wait", "0.2"), ("arc", "0")]
    assert [float(f["t_s"]) for f in fields] == [e["t_s"] for e in summary["events"]]
    commands = np.array([t for t, _ in topics["/joint_commands"]])
    first_motion = len(_motion_times(topics, 0))
    arc_on, arc_off = events[1][0], events[3][0]
    # Between the motions: after the first one's last sample, before the second one's first.
    assert commands[first_motion - 1] <= arc_on < arc_off <= commands[first_motion]
    assert (arc_off - arc_on) / 1e9 == pytest.approx(0.2, abs=0.05)  # the wait, in real time
    rosout = [m.msg for _, m in topics["/rosout"]]
    assert "line 3: arc arc 2" in rosout and "line 5: arc arc 0" in rosout
    shown = _json(run_main("record", "show", path, "--json"))
    assert [e["name"] for e in shown["events"] if e["kind"] == "program"] == \
        ["gas", "arc", "wait", "arc"]
    assert shown["run"]["status"] == "completed"


def _motion_times(topics, index):
    _, plan = topics["/planned_trajectory"][index]
    return plan.points


def test_a_leg_step_on_sim_is_recorded(tmp_path, leg):
    # pace fast: the claims are the samples recorded and their TF, not their times
    path = tmp_path / "step.mcap"
    summary = _json(run_main("step", "--robot", "leg", "--length", "60", "--height", "30",
                             "--duration", "1", "--output", "sim", "--sim-pace", "fast",
                             "--record", path, "--json"))
    topics = read_rosbags(path)
    commands = np.array([m.position for _, m in topics["/joint_commands"]])
    (_, plan), = topics["/planned_trajectory"]
    assert len(commands) == summary["execution"]["samples_sent"] == len(plan.points)
    assert np.abs(commands - np.array([p.positions for p in plan.points])).max() <= 1e-9
    fk = leg.fk(commands)
    (_, static), = topics["/tf_static"]
    assert all(np.abs(compose_tf(m, "base_link", "tool0", static) - fk[k]).max() <= 1e-9
               for k, (_, m) in enumerate(topics["/tf"]))


def test_output_none_records_the_plan_and_the_verdict(tmp_path, er50):
    path = tmp_path / "none.mcap"
    _json(run_main("replay", SEAM, "--speed", "250", "--record", path, "--json"))
    topics = read_rosbags(path)
    assert "/joint_commands" not in topics  # nothing was sent
    assert len(topics["/planned_trajectory"]) == 1
    assert summarise(path).run_status == "checked"


def test_a_real_time_run_on_none_records_each_plan_once(tmp_path, er50):
    """On ``none --realtime`` the run streams on the output, which records what it streams;
    the plan of a checked-only run is recorded by the command instead, not as well."""
    program = near_home(er50, tmp_path, "movel p={a} speed=200\n")
    path = tmp_path / "realtime.mcap"
    summary = _json(run_main("run", program, "--output", "none", "--realtime", "--record",
                             path, "--json"))
    assert summary["status"] == "completed"
    assert len(read_rosbags(path)["/planned_trajectory"]) == 1


@pytest.mark.ros
def test_replay_on_ros_is_recorded(ros_master, tmp_path):
    path = tmp_path / "ros.mcap"
    done = subprocess.run([sys.executable, "main.py", "replay", str(SEAM), "--speed", "250",
                           "--output", "ros", "--record", str(path), "--json"], cwd=PROJECT,
                          capture_output=True, text=True, timeout=180, env=ros_master.env)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    commands = read_rosbags(path)["/joint_commands"]
    assert len(commands) == summary["execution"]["samples_sent"] > 0
    assert all(stamp_ns(m.header.stamp) == t for t, m in commands)


def test_a_recording_cut_off_by_kill_9_is_readable_to_its_last_complete_chunk(tmp_path, er50):
    path = tmp_path / "killed.mcap"
    # pace fast: the claim is what survives a kill, not when the samples were written; the
    # 60 s replay's 20 chunks still take several seconds to compute, the kill comes at 3
    child = subprocess.Popen([sys.executable, "main.py", "replay", str(SEAM), "--speed", "20",
                              "--output", "sim", "--sim-pace", "fast", "--record", str(path)],
                             cwd=PROJECT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        # A few chunks on disk (256 KiB each before compression: ~1.5 s of samples each).
        while time.monotonic() < deadline and child.poll() is None:
            if path.exists() and summarise_quietly(path) >= 3:
                break
            time.sleep(0.2)
        assert child.poll() is None, child.stderr.read()
        os.kill(child.pid, signal.SIGKILL)
        child.wait(10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    before = snapshot(path)
    summary = summarise(path)
    assert snapshot(path) == before
    assert summary.state is RecordingState.TRUNCATED and summary.run_status is None
    assert "run's end is not in it" in summary.message
    counts = {c.topic: c.messages for c in summary.channels}
    # A chunk never ends between a sample's JointState and its TF: no half sample survives.
    assert counts["/joint_commands"] == counts["/tf"] > 0
    # Independently: mcap's own stream reader and mcap-ros2-support's decoder, chunk by chunk.
    decoded = _complete_chunks(path)
    assert len(decoded["/joint_commands"]) == counts["/joint_commands"]
    planned = _planned(er50, 20).trajectory
    q = np.array([m.position for m in decoded["/joint_commands"]])
    assert np.abs(q - planned.q[:len(q)]).max() <= 1e-9  # a prefix of the plan
    shown = run_main("record", "show", path)
    assert shown.code == 1 and "truncated" in shown.out


def summarise_quietly(path) -> int:
    try:
        return summarise(path).chunks
    except Exception:  # noqa: BLE001 - the file is being written
        return 0


def _complete_chunks(path) -> dict[str, list]:
    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    factory, schemas, channels, topics = DecoderFactory(), {}, {}, {}
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    decode = factory.decoder_for(channel.message_encoding,
                                                 schemas[channel.schema_id])
                    topics.setdefault(channel.topic, []).append(decode(record.data))
        except (EndOfFile, ValueError, OSError):
            pass
    return topics


def test_bad_record_paths_are_refused_before_anything_moves(tmp_path):
    foreign = tmp_path / "notes.mcap"
    foreign.write_text("not ours\n")
    link = tmp_path / "link.mcap"
    link.symlink_to(tmp_path / "target.mcap")
    folder = tmp_path / "folder.mcap"
    folder.mkdir()
    before = snapshot(foreign, link, folder)
    for target, says in ((link, "symbolic link"), (folder, "a directory"),
                         (foreign, "not a recording made by this controller"),
                         ("/proc/er50.mcap", "cannot be written"),
                         (tmp_path / "missing" / "r.mcap", "does not exist")):
        for command in (["replay", SEAM, "--speed", "250"], ["run", PROJECT / "config" /
                                                             "programs" / "fillet.weld"]):
            run = run_main(*command, "--output", "sim", "--record", target)
            run.assert_refused(says)
    assert snapshot(foreign, link, folder) == before
    assert not (tmp_path / "target.mcap").exists()


def test_bad_input_after_the_file_was_made_leaves_no_file(tmp_path):
    path = tmp_path / "bad.mcap"
    run_main("replay", SEAM, "--speed", "250", "--start-joints", "0", "0", "0", "0", "0", "0",
             "0", "--record", path).assert_refused("--start-joints")
    assert not path.exists()


def test_replacing_a_recording_then_refused_input_leaves_the_old_recording(tmp_path):
    path = tmp_path / "a.mcap"
    assert run_main("replay", SEAM, "--speed", "250", "--record", path).code == 0
    before = snapshot(path)
    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm\n1,2,3,oops\n")
    run_main("replay", bad, "--speed", "250", "--record", path).assert_refused()
    assert snapshot(path) == before and summarise(path).state is RecordingState.COMPLETE
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mcap", "bad.csv"]  # no temporary


def test_an_error_after_motion_keeps_the_recording_with_the_error(tmp_path, er50):
    from types import SimpleNamespace

    from cli.recording_option import recording
    from errors import ControllerError

    path = tmp_path / "kept.mcap"
    args = SimpleNamespace(record=path, output="sim")
    with pytest.raises(ControllerError), recording(args, er50, "unit") as recorder:
        recorder.on_command(0, er50.home, None)
        raise ControllerError("the trace could not be written")
    summary = summarise(path)
    assert summary.state is RecordingState.COMPLETE and summary.run_status == "failed"
    assert summary.run_message == "the trace could not be written"
    assert {c.topic: c.messages for c in summary.channels}["/joint_commands"] == 1
