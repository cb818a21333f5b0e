"""The named-pose store: round trips, names, recovery from a corrupt file, two writers."""

import json
import os
import stat
import subprocess
import sys
import textwrap
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from special_files import deadline, snapshot, special_files

from errors import DataFileError, InputError
from programs.pose_store import (
    MAX_FILE_BYTES,
    NamedPose,
    PoseStore,
    _no_duplicate_keys,
    check_name,
    drift_text,
    drift_texts,
)
from units import pose_from_operator

ROOT = Path(__file__).resolve().parent.parent
JOINTS = np.deg2rad([10.0, -60.0, 170.0, 5.0, 60.0, -30.0])
TCP = pose_from_operator([1400.0, -12.5, 600.25], [180.0, 1.5, 170.0])


def fixed_clock():
    return datetime(2026, 12, 12, 20, 15, 0, tzinfo=UTC)


@pytest.fixture
def store(tmp_path):
    return PoseStore(tmp_path / "poses.json", notify=pytest.fail)


def test_round_trip_in_operator_units(store):
    saved = store.save("ER50-C20", "above seam", JOINTS, TCP)
    again = store.get("ER50-C20", "above seam")
    for pose in (saved, again):
        assert pose.name == "above seam"
        assert np.allclose(pose.joints, JOINTS, rtol=0, atol=1e-12)
        assert np.allclose(pose.tcp, TCP, rtol=0, atol=1e-12)
    raw = json.loads(store.path.read_text())
    entry = raw["robots"]["ER50-C20"]["above seam"]
    assert entry["joints_deg"] == pytest.approx([10.0, -60.0, 170.0, 5.0, 60.0, -30.0])
    assert entry["tcp"]["xyz_mm"] == pytest.approx([1400.0, -12.5, 600.25])
    assert entry["tcp"]["rpy_deg"] == pytest.approx([180.0, 1.5, 170.0])


def test_file_is_created_only_when_saving(store):
    assert store.list("ER50-C20") == []
    assert not store.path.exists()
    store.save("ER50-C20", "a", JOINTS, TCP)
    assert store.path.exists()
    leftovers = [p.name for p in store.path.parent.iterdir() if p.suffix == ".tmp"]
    assert leftovers == []  # the temporary file was renamed, not left behind


def test_list_keeps_the_saving_order_and_robots_apart(store):
    for name in ("c", "a", "b"):
        store.save("ER50-C20", name, JOINTS, TCP)
    store.save("leg", "a", JOINTS[:3], TCP)
    assert [p.name for p in store.list("ER50-C20")] == ["c", "a", "b"]
    assert [p.name for p in store.list("leg")] == ["a"]
    assert store.list("unknown robot") == []


def test_names_are_unique_per_robot_unless_overwritten(store):
    store.save("ER50-C20", "home2", JOINTS, TCP)
    with pytest.raises(InputError, match="already exists"):
        store.save("ER50-C20", "home2", JOINTS * 0, TCP)
    store.save("ER50-C20", "home2", JOINTS * 0, TCP, overwrite=True)
    assert np.all(store.get("ER50-C20", "home2").joints == 0)


def test_rename_keeps_the_place_and_refuses_clashes(store):
    for name in ("a", "b", "c"):
        store.save("ER50-C20", name, JOINTS, TCP)
    store.rename("ER50-C20", "b", "middle")
    assert [p.name for p in store.list("ER50-C20")] == ["a", "middle", "c"]
    with pytest.raises(InputError, match="already exists"):
        store.rename("ER50-C20", "a", "c")
    with pytest.raises(InputError, match="no pose named 'b'"):
        store.rename("ER50-C20", "b", "x")


def test_delete_and_missing_names(store):
    store.save("ER50-C20", "a", JOINTS, TCP)
    store.delete("ER50-C20", "a")
    assert store.list("ER50-C20") == []
    with pytest.raises(InputError, match="saved: none saved"):
        store.get("ER50-C20", "a")


@pytest.mark.parametrize("name", ["", "x" * 65, "tab\there", "new\nline", " lead", "trail "])
def test_bad_names(name):
    with pytest.raises(InputError):
        check_name(name)


@pytest.mark.parametrize("name", ["x", "x" * 64, "Nahtanfang Süd", "p1 (über Naht)", "#3/4"])
def test_good_names(name):
    assert check_name(name) == name


TRUNCATED_WRITE = b'{\n  "format": "er50-controller poses",\n  "version": 1,\n  "robots": {\n  '


@pytest.mark.parametrize("content", [b"{not json", TRUNCATED_WRITE, b"", b"\n"])
def test_a_damaged_pose_file_is_left_by_a_listing_and_moved_aside_by_a_save(tmp_path, content):
    path = tmp_path / "poses.json"
    path.write_bytes(content)
    told = []
    store = PoseStore(path, notify=told.append, clock=fixed_clock)
    before = sorted(tmp_path.iterdir())
    assert store.list("ER50-C20") == []
    assert len(told) == 1 and "is damaged" in told[0] and "left as it is" in told[0]
    assert sorted(tmp_path.iterdir()) == before and path.read_bytes() == content
    store.save("ER50-C20", "fresh", JOINTS, TCP)
    backup = tmp_path / "poses.json.bak-20261212T201500Z"
    assert backup.read_bytes() == content  # kept byte for byte
    assert len(told) == 2 and str(backup) in told[1] and "was damaged" in told[1]
    assert [p.name for p in store.list("ER50-C20")] == ["fresh"]
    assert len(told) == 2


NOT_POSE_FILES = {
    "binary": b"\xff\xfe{\x00}\x00 latin-1 \xe9",
    "nul bytes": b"{\x00\x00\x00",
    "a system text file": b"root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/usr/sbin:/bin/sh\n",
    "deeply nested": b"[" * 100_000 + b"]" * 100_000,
}


@pytest.mark.parametrize("content", NOT_POSE_FILES.values(), ids=NOT_POSE_FILES)
def test_a_file_that_is_not_a_pose_file_is_refused_and_left_untouched(tmp_path, content):
    path = tmp_path / "poses.json"
    path.write_bytes(content)
    before = os.stat(path)
    store = PoseStore(path, notify=pytest.fail, clock=fixed_clock)
    for call in (lambda: store.list("r"), lambda: store.get("r", "p"),
                 lambda: store.save("r", "new", JOINTS, TCP)):
        with pytest.raises(DataFileError, match="not a pose file"):
            call()
    after = os.stat(path)
    assert (after.st_ino, after.st_mtime_ns, after.st_size) == (
        before.st_ino, before.st_mtime_ns, before.st_size)
    assert path.read_bytes() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["poses.json", "poses.json.lock"]


def pose_file(robots, version=1) -> str:
    return json.dumps({"format": "er50-controller poses", "version": version, "robots": robots})


GOOD_ENTRY = {"joints_deg": [10.0, -60.0, 170.0, 5.0, 60.0, -30.0],
              "tcp": {"xyz_mm": [1400.0, -12.5, 600.25], "rpy_deg": [180.0, 1.5, 170.0]}}


def test_a_byte_order_mark_is_read_not_moved_aside(tmp_path):
    path = tmp_path / "poses.json"
    path.write_bytes(b"\xef\xbb\xbf" + pose_file({"ER50-C20": {"a": GOOD_ENTRY}}).encode())
    store = PoseStore(path, notify=pytest.fail)
    assert [p.name for p in store.list("ER50-C20")] == ["a"]
    store.save("ER50-C20", "b", JOINTS, TCP)
    assert [p.name for p in store.list("ER50-C20")] == ["a", "b"]
    assert list(tmp_path.glob("*.bak-*")) == []


@pytest.mark.parametrize("content, message", [
    (pose_file({}, version=2), "pose file version 2 is newer than this program \\(1\\): "
                               "refusing to modify it"),
    (pose_file({}, version="1"), "version '1' is not one this program reads"),
    ('{"format": "something else"}', "not a pose file"),
    ('{"format": "er50-controller poses", "version": 1, "robots": []}', "'robots' must be"),
    ('{"format": "er50-controller poses", "version": 1, "robots": {"r": {"p": {}, "p": {}}}}',
     "'p' appears more than once"),
])
def test_a_json_file_this_program_cannot_change_is_refused_and_left(tmp_path, content, message):
    path = tmp_path / "poses.json"
    path.write_text(content)
    store = PoseStore(path, notify=pytest.fail, clock=fixed_clock)
    with pytest.raises(DataFileError, match=message):
        store.list("r")
    with pytest.raises(DataFileError, match=message):
        store.save("r", "new", JOINTS, TCP)
    assert path.read_text() == content and list(tmp_path.glob("*.bak-*")) == []


BAD_ENTRIES = {
    "strings": {**GOOD_ENTRY, "joints_deg": ["10", "-60", "170", "5", "60", "-30"]},
    "booleans": {**GOOD_ENTRY, "joints_deg": [True, False, 170.0, 5.0, 60.0, -30.0]},
    "no tcp": {"joints_deg": [0.0] * 6},
    "short xyz": {**GOOD_ENTRY, "tcp": {"xyz_mm": [1.0, 2.0], "rpy_deg": [0.0, 0.0, 0.0]}},
    "infinite": {**GOOD_ENTRY, "joints_deg": [1e400] + [0.0] * 5},
    " spaced": GOOD_ENTRY,
}


def test_bad_entries_are_skipped_with_one_notice_and_kept_verbatim(tmp_path):
    path = tmp_path / "poses.json"
    robots = {"ER50-C20": {"first": GOOD_ENTRY, **BAD_ENTRIES, "last": GOOD_ENTRY}}
    path.write_text(pose_file(robots))
    told = []
    store = PoseStore(path, notify=told.append)
    assert [p.name for p in store.list("ER50-C20")] == ["first", "last"]
    assert len(told) == 1 and "skipped 6 invalid poses of ER50-C20" in told[0]
    assert all(repr(name) in told[0] for name in BAD_ENTRIES)
    with pytest.raises(DataFileError, match="'strings' of ER50-C20 .* is invalid"):
        store.get("ER50-C20", "strings")
    store.save("ER50-C20", "new", JOINTS, TCP)
    kept = json.loads(path.read_text())["robots"]["ER50-C20"]
    assert list(kept) == ["first", *BAD_ENTRIES, "last", "new"]
    assert all(kept[name] == entry for name, entry in BAD_ENTRIES.items())
    store.delete("ER50-C20", "strings")  # an invalid entry can still be removed
    assert "strings" not in json.loads(path.read_text())["robots"]["ER50-C20"]


def test_saving_keeps_the_file_mode(tmp_path):
    path = tmp_path / "poses.json"
    store = PoseStore(path, notify=pytest.fail)
    store.save("ER50-C20", "a", JOINTS, TCP)
    path.chmod(0o640)
    store.save("ER50-C20", "b", JOINTS, TCP)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


def test_drift_text_says_when_the_robot_file_changed(er50):
    pose = NamedPose("here", er50.home, er50.fk(er50.home))
    assert drift_text(er50, pose) is None
    moved = pose.tcp.copy()
    moved[2, 3] += 0.012  # as if the tool had become 12 mm shorter since the save
    text = drift_text(er50, NamedPose("here", er50.home, moved))
    assert "'here'" in text and "12.0 mm" in text and "tool or base" in text
    # Many poses in one batch FK give each its own answer.
    poses = [NamedPose(f"p{i}", er50.home, moved if i % 2 else er50.fk(er50.home))
             for i in range(5)]
    texts = drift_texts(er50, poses)
    assert [t is None for t in texts] == [True, False, True, False, True]
    assert texts[1] == drift_text(er50, poses[1])


def test_a_second_corrupt_file_never_overwrites_the_first_backup(tmp_path):
    path = tmp_path / "poses.json"
    store = PoseStore(path, notify=lambda message: None, clock=fixed_clock)
    path.write_text("{first")
    store.save("r", "a", JOINTS, TCP)
    path.write_text("{second")
    store.save("r", "a", JOINTS, TCP)
    assert (tmp_path / "poses.json.bak-20261212T201500Z").read_text() == "{first"
    assert (tmp_path / "poses.json.bak-20261212T201500Z-1").read_text() == "{second"


WRITER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import numpy as np
    from programs.pose_store import PoseStore
    path, prefix, go = sys.argv[1], sys.argv[2], Path(sys.argv[3])
    store = PoseStore(path)
    Path(f"{go}.{prefix}.ready").touch()
    while not go.exists():
        time.sleep(0.001)
    for i in range(25):
        store.save("ER50-C20", f"{prefix}{i}", np.full(6, float(i)), np.eye(4))
""")


def test_two_processes_saving_at_once_keep_every_entry(tmp_path):
    path = tmp_path / "poses.json"
    go = tmp_path / "go"
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(path), prefix, str(go)],
                                cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": ""})
               for prefix in ("a", "b")]
    try:
        deadline = time.monotonic() + 60
        while not all(Path(f"{go}.{p}.ready").exists() for p in "ab"):
            assert time.monotonic() < deadline and all(w.poll() is None for w in writers)
            time.sleep(0.01)
        go.touch()  # both start saving at the same moment
        for writer in writers:
            assert writer.wait(timeout=60) == 0
    finally:
        for writer in writers:
            if writer.poll() is None:
                writer.kill()
                writer.wait()
    names = {p.name for p in PoseStore(path, notify=pytest.fail).list("ER50-C20")}
    assert names == {f"{prefix}{i}" for prefix in "ab" for i in range(25)}


@pytest.mark.parametrize("via", ["link", "real path"])
def test_two_processes_saving_through_a_link_and_the_real_path_exclude_each_other(tmp_path, via):
    real = tmp_path / "shared" / "poses.json"
    real.parent.mkdir()
    link = tmp_path / "poses.json"
    link.symlink_to(real)
    paths = {"a": link, "b": link if via == "link" else real}
    go = tmp_path / "go"
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(paths[prefix]), prefix,
                                 str(go)], cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": ""})
               for prefix in "ab"]
    try:
        deadline = time.monotonic() + 60
        while not all(Path(f"{go}.{p}.ready").exists() for p in "ab"):
            assert time.monotonic() < deadline and all(w.poll() is None for w in writers)
            time.sleep(0.01)
        go.touch()
        for writer in writers:
            assert writer.wait(timeout=60) == 0
    finally:
        for writer in writers:
            if writer.poll() is None:
                writer.kill()
                writer.wait()
    assert link.is_symlink() and link.resolve() == real  # still shared
    names = {p.name for p in PoseStore(real, notify=pytest.fail).list("ER50-C20")}
    assert names == {f"{prefix}{i}" for prefix in "ab" for i in range(25)}
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("poses")) == [
        "poses.json"]  # the lock is beside the real file, not the link
    assert (real.parent / "poses.json.lock").exists()


def test_a_saved_pose_goes_to_the_file_a_link_points_to(tmp_path):
    real = tmp_path / "real.json"
    link = tmp_path / "poses.json"
    link.symlink_to(real.name)  # relative, as a shared folder is often linked
    store = PoseStore(link, notify=pytest.fail)
    store.save("ER50-C20", "a", JOINTS, TCP)
    store.save("ER50-C20", "b", JOINTS, TCP)
    assert link.is_symlink() and os.readlink(link) == "real.json"
    assert list(json.loads(real.read_text())["robots"]["ER50-C20"]) == ["a", "b"]


def test_reading_creates_nothing_not_even_a_directory(tmp_path):
    store = PoseStore(tmp_path / "not" / "yet" / "poses.json", notify=pytest.fail)
    assert store.list("ER50-C20") == []
    with pytest.raises(InputError, match="no pose named 'p'"):
        store.get("ER50-C20", "p")
    assert list(tmp_path.iterdir()) == []
    path = tmp_path / "poses.json"
    PoseStore(path).save("ER50-C20", "a", JOINTS, TCP)
    (tmp_path / "poses.json.lock").unlink()
    before = {p.name: os.lstat(p) for p in tmp_path.iterdir()}
    assert [p.name for p in PoseStore(path, notify=pytest.fail).list("ER50-C20")] == ["a"]
    assert {p.name: os.lstat(p) for p in tmp_path.iterdir()} == before  # no lock file either


# A device is tested through the CLI (tests/test_file_safety.py), in a process with a memory
# limit: reading a copy of /dev/full by mistake would fill this one's memory with zeros.
@pytest.mark.parametrize("kind", ["FIFO", "directory"])
def test_a_pose_file_that_is_not_a_regular_file_is_refused_at_once(tmp_path, kind):
    with special_files(tmp_path) as made:
        before = snapshot(*made.values())
        store = PoseStore(made[kind], notify=pytest.fail)
        for call in (lambda: store.list("r"), lambda: store.save("r", "new", JOINTS, TCP)):
            with deadline(2.0), pytest.raises(DataFileError,
                                              match=f"is a {kind}, not a regular file"):
                call()
        assert snapshot(*made.values()) == before


def test_a_save_removes_temporary_files_a_killed_save_left(tmp_path):
    path = tmp_path / "poses.json"
    stale, fresh = tmp_path / ".poses.json.k1ll3d_0.tmp", tmp_path / ".poses.json.wr1t1ng0.tmp"
    others = [tmp_path / ".poses.json.notours.tmp", tmp_path / ".other.json.k1ll3d_0.tmp"]
    for leftover in (stale, fresh, *others):
        leftover.write_text("{")
    an_hour_ago = time.time() - 3600
    for old in (stale, *others):
        os.utime(old, (an_hour_ago, an_hour_ago))
    PoseStore(path, notify=pytest.fail).save("ER50-C20", "a", JOINTS, TCP)
    assert not stale.exists()
    assert fresh.exists() and all(p.exists() for p in others)  # in use, or not ours


def test_a_pose_file_larger_than_allowed_is_refused_unread(tmp_path):
    path = tmp_path / "poses.json"
    with path.open("wb") as file:
        file.truncate(MAX_FILE_BYTES + 1)  # sparse: costs no disk
    with pytest.raises(DataFileError, match="MiB, larger than 32 MiB, the most allowed"):
        PoseStore(path, notify=pytest.fail).list("r")


def test_many_poses_parse_in_linear_time(tmp_path):
    path = tmp_path / "poses.json"
    path.write_text(pose_file({"ER50-C20": {f"p{i}": GOOD_ENTRY for i in range(20_000)}}))
    started = time.perf_counter()
    json.loads(path.read_text(), object_pairs_hook=_no_duplicate_keys)
    assert time.perf_counter() - started < 2.0  # 19 s with the quadratic check
    doubled = path.read_text().replace('"p1":', '"p0":', 1)
    with pytest.raises(ValueError, match="'p0' appears more than once"):
        json.loads(doubled, object_pairs_hook=_no_duplicate_keys)
