"""The named-pose store: round trips, names, recovery from a corrupt file, two writers."""

import json
import subprocess
import sys
import textwrap
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest

from errors import InputError
from motion.pose_store import PoseStore, check_name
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


@pytest.mark.parametrize("content", ["{not json", '{"format": "something else"}',
                                     '{"format": "er50-controller poses", "version": 1, '
                                     '"robots": {"r": {"p": {"joints_deg": "x"}}}}'])
def test_corrupt_file_is_moved_aside_and_the_user_told(tmp_path, content):
    path = tmp_path / "poses.json"
    path.write_text(content)
    told = []
    store = PoseStore(path, notify=told.append, clock=fixed_clock)
    assert store.list("ER50-C20") == []
    backup = tmp_path / "poses.json.bak-20261212T201500Z"
    assert backup.read_text() == content  # kept byte for byte
    assert len(told) == 1 and str(backup) in told[0] and "could not be read" in told[0]
    store.save("ER50-C20", "fresh", JOINTS, TCP)
    assert [p.name for p in store.list("ER50-C20")] == ["fresh"]
    assert len(told) == 1


def test_a_second_corrupt_file_never_overwrites_the_first_backup(tmp_path):
    path = tmp_path / "poses.json"
    store = PoseStore(path, notify=lambda message: None, clock=fixed_clock)
    path.write_text("first")
    store.list("r")
    path.write_text("second")
    store.list("r")
    assert (tmp_path / "poses.json.bak-20261212T201500Z").read_text() == "first"
    assert (tmp_path / "poses.json.bak-20261212T201500Z-1").read_text() == "second"


WRITER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import numpy as np
    from motion.pose_store import PoseStore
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
