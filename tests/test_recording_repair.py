"""``record repair``: a recording cut short rewritten as a complete MCAP file every reader opens.

The readers are ones we did not write: mcap's ``make_reader`` (which needs the
footer and summary a killed recording lacks) and rosbags' ``AnyReader``. The
cut files are made by cutting a finished recording at chosen bytes, and once
by a real ``run --record`` process killed with SIGKILL mid-motion.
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
from recording_reader import read_rosbags
from special_files import snapshot, special_files
from test_cli_program import near_home
from test_recording import T0_NS, _goal, _record

from errors import InputError, OutputFileError
from recording import files
from recording.repair import RepairStatus, repair
from recording.summary import RecordingState, summarise
from trajectory_planner import plan_movej

PROJECT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def whole(er50, tmp_path_factory):
    """A finished recording of small chunks (many boundaries), with events."""
    plan = plan_movej(er50, er50.home, _goal(er50, 0.5)).trajectory
    path = tmp_path_factory.mktemp("whole") / "whole.mcap"
    _record(path, er50, plan, chunk_bytes=8 * 1024,
            events=[("info", "arc on", {"line": 4, "name": "arc", "value": 1}, T0_NS)])
    return path


def _mcap_messages(path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, data) of every message, in file order, by mcap's make_reader."""
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        return [(channel.topic, message.log_time, message.data) for _, channel, message
                in make_reader(stream).iter_messages(log_time_order=False)]


def _make_reader_refuses(path) -> bool:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as stream:
            list(make_reader(stream).iter_messages())
    except Exception:  # noqa: BLE001 - whatever it raises, it does not read the file
        return True
    return False


def _rosbags_refuses(path) -> bool:
    try:
        read_rosbags(path)
    except Exception:  # noqa: BLE001
        return True
    return False


@pytest.mark.parametrize("fraction", [0.3, 0.62, 0.97])
def test_a_cut_recording_is_repaired_with_every_complete_message(tmp_path, whole, fraction):
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:int(len(data) * fraction)])
    assert _make_reader_refuses(cut) and _rosbags_refuses(cut)  # what repair is for
    readable = summarise(cut)
    assert readable.state is RecordingState.TRUNCATED
    result = repair(cut)
    fixed = tmp_path / "cut.repaired.mcap"
    assert result.status is RepairStatus.REPAIRED and result.path == str(fixed)
    kept = _mcap_messages(fixed)
    # Every message of the complete chunks, in the order written: a prefix of the original's.
    assert kept == _mcap_messages(whole)[:len(kept)]
    assert len(kept) == result.kept == sum(c.messages for c in readable.channels)
    assert f"kept {len(kept)} messages" in result.message
    assert "dropped" in result.message and "no summary" in result.message
    topics = read_rosbags(fixed)
    assert sum(len(m) for m in topics.values()) == len(kept)
    assert len(topics["/joint_commands"]) == len(topics["/tf"]) > 0  # whole samples only
    assert summarise(fixed).state is RecordingState.COMPLETE
    assert files.is_our_recording(fixed)  # our metadata record still comes first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.mcap", "cut.repaired.mcap"]


def test_repair_keeps_channels_metadata_and_reports_what_it_dropped(tmp_path, whole):
    from mcap.reader import make_reader

    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:len(data) // 2 + 5])
    out = tmp_path / "fixed.mcap"
    shown = run_main("record", "repair", cut, "--out", out, "--json")
    assert shown.code == 0, shown.err
    report = json.loads(shown.out)
    assert report["status"] == "repaired" and report["path"] == str(out)
    assert report["dropped_bytes"] > 0 and report["kept"] == len(_mcap_messages(out))
    with open(whole, "rb") as a, open(out, "rb") as b:
        original = make_reader(a).get_summary()
        repaired = make_reader(b).get_summary()
        metadata = {m.name: m.metadata for m in make_reader(b).iter_metadata()}
    assert {c.topic: c.metadata for c in repaired.channels.values()} == \
        {c.topic: c.metadata for c in original.channels.values()}  # the QoS profiles
    assert {s.name: s.data for s in repaired.schemas.values()} == \
        {s.name: s.data for s in original.schemas.values()}
    assert metadata[files.METADATA_NAME]["robot"] == "ER50-C20"
    assert metadata["er50_repaired"]["source"] == str(cut)
    assert files.RESULT_NAME not in metadata  # the run's end was cut off: not invented
    text = run_main("record", "repair", cut, "--out", tmp_path / "again.mcap")
    assert text.code == 0 and text.out.count("\n") == 1 and "kept" in text.out


def test_a_complete_recording_is_copied_with_its_summary(tmp_path, whole):
    out = tmp_path / "copy.mcap"
    before = snapshot(whole)
    result = repair(whole, out)
    assert snapshot(whole) == before  # the input is only read
    assert result.status is RepairStatus.COPIED and result.dropped_bytes == 0
    assert _mcap_messages(out) == _mcap_messages(whole)
    assert summarise(out).run_status == "completed"


def test_outputs_that_exist_or_are_the_input_are_refused_and_left_alone(tmp_path, whole):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[:20_000])
    taken = tmp_path / "cut.repaired.mcap"
    taken.write_text("someone's file\n")
    link = tmp_path / "link.mcap"
    link.symlink_to(tmp_path / "nowhere.mcap")
    with special_files(tmp_path) as made:
        device = tmp_path / "device.mcap"
        os.rename(made["device"], device)
        before, listed = snapshot(cut, taken, link, device), sorted(tmp_path.iterdir())
        run_main("record", "repair", cut).assert_refused("exists", "--out")  # the default
        # The CLI refuses an output that is an input before the command runs (cli.common).
        run_main("record", "repair", cut, "--out", cut).assert_refused("is the file it reads")
        for out, says in ((cut, "is the recording being repaired"), (taken, "exists"),
                          (link, "symbolic link"), (device, "a device"),
                          (made["directory"], "a directory"),
                          (tmp_path / "fixed.txt", "ending in .mcap"),
                          (tmp_path / "missing" / "x.mcap", "does not exist")):
            if out != cut:
                run_main("record", "repair", cut, "--out", out).assert_refused(says)
            with pytest.raises(OutputFileError, match=says):
                repair(cut, out)
        assert snapshot(cut, taken, link, device) == before
        assert sorted(tmp_path.iterdir()) == listed  # nothing made, no temporary file left


@pytest.mark.parametrize("kind, says", [("file", "exists"), ("link", "symbolic link"),
                                        ("directory", "a directory")])
def test_a_refused_default_output_is_named_as_the_default_not_as_out(tmp_path, whole, kind,
                                                                      says):
    """No --out given: the refusal names the default output, not an option never typed."""
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[:20_000])
    default = tmp_path / "cut.repaired.mcap"
    {"file": lambda: default.write_text("someone's file\n"),
     "link": lambda: default.symlink_to(tmp_path / "nowhere.mcap"),
     "directory": default.mkdir}[kind]()
    refused = run_main("record", "repair", cut)
    refused.assert_refused(f"the default output {default}: ", says)
    assert "--out " + str(default) not in refused.err
    with pytest.raises(OutputFileError, match=f"^the default output {default}: "):
        repair(cut)


def test_what_is_not_a_recording_is_refused_in_one_line(tmp_path):
    text = tmp_path / "notes.mcap"
    text.write_text("just text\n")
    run_main("record", "repair", text).assert_refused("is not an MCAP file")
    run_main("record", "repair", tmp_path / "missing.mcap").assert_refused("does not exist")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    run_main("record", "repair", empty).assert_refused("is not an MCAP file")
    with special_files(tmp_path) as made:
        run_main("record", "repair", made["FIFO"]).assert_refused("a FIFO")
    with pytest.raises(InputError, match="is not an MCAP file"):
        repair(text)
    assert not [p for p in tmp_path.iterdir() if "repaired" in p.name or p.suffix == ".tmp"]


def test_a_damaged_chunk_is_dropped_and_the_chunks_after_it_kept(tmp_path, whole):
    data = bytearray(whole.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes(64)  # zeros inside a chunk's compressed bytes
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    shown = summarise(damaged)  # record show stops at the damaged chunk
    assert shown.state is RecordingState.CORRUPT
    result = repair(damaged)
    assert "chunk" in result.message and "damaged" in result.message
    kept, original = _mcap_messages(result.path), _mcap_messages(whole)
    before = sum(c.messages for c in shown.channels)
    assert kept[:before] == original[:before]  # the chunks before it
    lost = len(original) - len(kept)
    assert 0 < lost < 200 and kept[before:] == original[before + lost:]  # one chunk, no more
    assert len(read_rosbags(result.path)["/joint_commands"]) == \
        len(read_rosbags(result.path)["/tf"])


def test_a_recording_killed_mid_motion_is_repaired_and_read_by_both_readers(tmp_path, er50):
    program = near_home(er50, tmp_path, "set do=gas value=1\nmovel p={wide} speed=10\n")
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen([sys.executable, "main.py", "run", program, "--output", "none",
                              "--realtime", "--record", str(path)], cwd=PROJECT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and child.poll() is None:
            if path.exists() and _chunks(path) >= 2:  # ~3.5 s of samples each
                break
            time.sleep(0.2)
        assert child.poll() is None, child.stderr.read()
        os.kill(child.pid, signal.SIGKILL)
        child.wait(10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert _make_reader_refuses(path) and _rosbags_refuses(path)
    shown = run_main("record", "repair", path)
    assert shown.code == 0, shown.err
    fixed = tmp_path / "killed.repaired.mcap"
    kept = _mcap_messages(fixed)
    topics = read_rosbags(fixed)
    assert sum(len(m) for m in topics.values()) == len(kept)
    assert f"kept {len(kept)} messages" in shown.out
    commands = np.array([m.position for _, m in topics["/joint_commands"]])
    assert len(commands) == len(topics["/tf"]) > 100
    (_, plan), *_ = topics["/planned_trajectory"]
    planned = np.array([p.positions for p in plan.points])
    assert np.abs(commands - planned[:len(commands)]).max() <= 1e-9  # a prefix of the plan
    assert len(topics["/tf_static"]) == len(topics["/robot_description"]) == 1
    assert [m.status[0].name for _, m in topics["/diagnostics"]][:1] == ["gas"]
    assert summarise(fixed).state is RecordingState.COMPLETE


def _chunks(path) -> int:
    try:
        return summarise(path).chunks
    except Exception:  # noqa: BLE001 - the file is being written
        return 0
