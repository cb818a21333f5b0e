"""Files a command is given: written only where a file belongs, read only when it is a file.

The contract is checked through the CLI in real processes (exit 2, exactly one
line on stderr, no traceback), each within a timeout and an address-space
limit, so that a FIFO that blocks or a device read for ever fails the test
instead of hanging it; the rest runs in this process through ``main.main``.
The file system is compared with os.lstat before and after.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from special_files import deadline, snapshot, special_files

from atomic_file import STALE_TEMPORARY_S, writable_target, write_text_atomically
from errors import OutputFileError
from main import main

ROOT = Path(__file__).resolve().parent.parent
SEAM = str(ROOT / "config" / "paths" / "er50_weld_seam.csv")
TIMEOUT_S = 60  # a command that blocks on a FIFO fails here instead of hanging the suite
# A command that reads a copy of /dev/full by mistake reads zeros for ever: it fails at this
# much address space instead of filling the machine's memory.
MEMORY_LIMIT_BYTES = 8 * 2**30


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))


def run(argv) -> tuple[int, str, str]:
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT_S,
                          preexec_fn=_limit_memory)
    return done.returncode, done.stdout, done.stderr


def cli(*args) -> tuple[int, str, str]:
    return run([sys.executable, str(ROOT / "main.py"), *map(str, args)])


def in_process(capsys, *args) -> tuple[int, str, str]:
    with deadline(TIMEOUT_S):
        code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def assert_refused(result, *phrases) -> None:
    code, out, err = result
    assert "Traceback" not in err and "internal error" not in err, err
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, (code, err)
    for phrase in phrases:
        assert phrase in err, err


@pytest.fixture
def specials(tmp_path):
    with special_files(tmp_path) as made:
        yield made


# ------------------------------------------------------------------ writing
def test_urdf_out_onto_a_device_is_refused_and_the_device_left(specials):
    before = snapshot(*specials.values())
    assert_refused(cli("urdf", "--out", specials["device"]), "is a device, not a regular file")
    assert snapshot(*specials.values()) == before


@pytest.mark.parametrize("kind", ["FIFO", "socket", "directory"])
def test_urdf_out_onto_what_else_is_not_a_file_is_refused(capsys, specials, kind):
    before = snapshot(*specials.values())
    assert_refused(in_process(capsys, "urdf", "--out", specials[kind]),
                   f"is a {kind}, not a regular file")
    assert snapshot(*specials.values()) == before


@pytest.mark.parametrize("out, reason", [
    ("dir/", "names a directory, not a file"),
    ("new/", "names a directory, not a file"),
    ("missing/robot.urdf", "the directory"),
    ("plain/robot.urdf", "is a file, not a directory"),  # under a regular file (ENOTDIR)
])
def test_urdf_out_into_no_directory_is_refused(capsys, tmp_path, out, reason):
    (tmp_path / "dir").mkdir()
    (tmp_path / "plain").write_text("a file")
    before = sorted(tmp_path.rglob("*"))
    assert_refused(in_process(capsys, "urdf", "--out", f"{tmp_path}/{out}"), reason)
    assert sorted(tmp_path.rglob("*")) == before


def test_replay_export_onto_a_device_is_refused_before_any_planning(specials):
    before = snapshot(*specials.values())
    assert_refused(cli("replay", SEAM, "--speed", "20", "--export", specials["device"]),
                   "is a device, not a regular file")
    assert snapshot(*specials.values()) == before


@pytest.mark.parametrize("option, name, phrases", [
    ("--export", "dir/", ["names a directory, not a file"]),
    ("--export", "fifo", ["is a FIFO, not a regular file"]),
    ("--plot", "dir", ["is a directory, not a regular file"]),
    ("--plot", "plot.txt", [".txt is not an image format", ".png", ".svg", ".pdf"]),
])
def test_replay_export_and_plot_paths_are_bad_input(capsys, specials, option, name, phrases):
    before = snapshot(*specials.values())
    path = f"{specials['directory'].parent}/{name}"
    assert_refused(in_process(capsys, "replay", SEAM, "--speed", "20", option, path), *phrases)
    assert snapshot(*specials.values()) == before
    assert sorted(os.listdir(specials["directory"].parent)) == ["dir", "fifo", "full", "socket"]


def test_a_plot_is_written_in_the_formats_matplotlib_can_write_here():
    import matplotlib

    from programs.trajectory_plot import plot_format

    assert [plot_format(name) for name in ("a.png", "b.SVG", "c.pdf", "no_suffix")] == [
        "png", "svg", "pdf", "png"]
    with pytest.raises(OutputFileError, match="a.txt: .txt is not an image format .* .png, "):
        plot_format("a.txt")
    if shutil.which(matplotlib.rcParams["pgf.texsystem"]) is None:  # no LaTeX to run
        with pytest.raises(OutputFileError, match="not an image format"):
            plot_format("a.pgf")


def test_export_to_a_system_file_that_cannot_be_replaced_is_bad_input(capsys):
    # /proc accepts no new file, so nothing there can change: the rename never happens.
    assert_refused(in_process(capsys, "replay", SEAM, "--speed", "20", "--export",
                              "/proc/version"), "error: /proc/version: cannot be written")


def test_export_dash_writes_the_csv_to_standard_output(capsys):
    code, out, err = in_process(capsys, "replay", SEAM, "--speed", "20", "--export", "-",
                                "--json")
    assert code == 0 and out.startswith("t_s,joint_1_deg,") and len(out.splitlines()) > 10
    assert json.loads(err)["export"] == "-"  # the summary goes beside it
    assert not Path("-").exists()


def test_urdf_out_dash_writes_the_urdf_to_standard_output(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = in_process(capsys, "urdf", "--robot", "leg", "--out", "-")
    assert (code, err) == (0, "") and out.startswith("<?xml") and "</robot>" in out
    assert os.listdir(tmp_path) == []


def test_a_link_is_written_through_onto_its_target_and_stays_a_link(tmp_path):
    real = tmp_path / "shared" / "robot.urdf"
    real.parent.mkdir()
    real.write_text("old")
    real.chmod(0o640)
    link = tmp_path / "robot.urdf"
    link.symlink_to(real)
    assert write_text_atomically(link, "new") == real
    assert link.is_symlink() and real.read_text() == "new"
    assert stat.S_IMODE(real.stat().st_mode) == 0o640
    dangling = tmp_path / "next.urdf"
    dangling.symlink_to(tmp_path / "shared" / "next-target.urdf")
    write_text_atomically(dangling, "first")
    assert dangling.is_symlink() and dangling.read_text() == "first"
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    with pytest.raises(OutputFileError, match="loop"):
        writable_target(loop)
    assert sorted(p.name for p in tmp_path.rglob("*")) == [
        "loop", "next-target.urdf", "next.urdf", "robot.urdf", "robot.urdf", "shared"]


def test_a_link_to_a_device_is_refused_naming_both(specials, tmp_path):
    link = tmp_path / "out.csv"
    link.symlink_to(specials["device"])
    before = snapshot(link, specials["device"])
    with pytest.raises(OutputFileError, match="out.csv: is a device \\(linked to .*full\\)"):
        write_text_atomically(link, "x")
    assert snapshot(link, specials["device"]) == before


def test_only_our_own_old_temporaries_are_cleared(tmp_path):
    target = tmp_path / "seam.csv"
    old = [tmp_path / ".seam.csv.abcd_123.tmp", tmp_path / ".seam.csv.zz99zz99.tmp"]
    kept = [tmp_path / ".seam.csv.young000.tmp", tmp_path / ".seam.csv.abc.tmp",
            tmp_path / "seam.csv.abcd_123.tmp", tmp_path / ".other.abcd_123.tmp"]
    for path in old + kept:
        path.write_text("partial")
    past = os.stat(old[0]).st_mtime - STALE_TEMPORARY_S - 1
    for path in old + kept[1:]:
        os.utime(path, (past, past))
    write_text_atomically(target, "t_s\n")
    assert not any(p.exists() for p in old) and all(p.exists() for p in kept)


# ------------------------------------------------------------------ reading
def test_a_robot_name_too_long_for_the_file_system_is_bad_input(capsys, tmp_path):
    assert_refused(cli("urdf", "--robot", "a" * 300 + ".yaml", "--out", tmp_path / "x.urdf"),
                   "file name too long")
    assert_refused(in_process(capsys, "urdf", "--robot", "a" * 300, "--out",
                              tmp_path / "x.urdf"), "unknown robot")
    assert os.listdir(tmp_path) == []


def test_a_robot_file_that_is_not_utf8_is_bad_input_naming_it(tmp_path):
    garbage = tmp_path / "garbage.yaml"
    garbage.write_bytes(b"name: \xff\xfe\x00\x9c garbage\n")
    assert_refused(cli("urdf", "--robot", garbage, "--out", tmp_path / "x.urdf"),
                   f"robot file {garbage}: not UTF-8 text")


READ_EACH = textwrap.dedent("""
    import sys
    from errors import ControllerError
    from kinematics.spec import load_spec
    from programs.weld_path import load_path_csv
    from outputs.scene import load_scene
    readers = {"robot": load_spec, "scene": load_scene,
               "path": lambda path: load_path_csv(path, None)}
    for what, reader in readers.items():
        for path in sys.argv[1:]:
            try:
                reader(path)
            except ControllerError as exc:
                print(exc)
""")


def test_robot_scene_and_path_files_that_are_not_files_are_refused_at_once(specials):
    before = snapshot(*specials.values())
    code, out, err = run([sys.executable, "-c", READ_EACH, str(specials["FIFO"]),
                          str(specials["device"])])
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert [line.split()[:2] for line in lines] == [
        ["robot", "file"], ["robot", "file"], ["scene", "file"], ["scene", "file"],
        ["path", "file"], ["path", "file"]]
    assert all(line.endswith(f"is a {kind}, not a regular file")
               for line, kind in zip(lines, ["FIFO", "device"] * 3))
    assert snapshot(*specials.values()) == before


def test_replay_of_a_fifo_is_refused_at_once(specials):
    assert_refused(cli("replay", specials["FIFO"], "--speed", "20"),
                   "path file", "is a FIFO, not a regular file")


# ------------------------------------------------------------------ the pose file
def test_poses_list_of_a_file_that_is_not_a_pose_file_leaves_it(capsys, tmp_path):
    path = tmp_path / "passwd"
    path.write_text("root:x:0:0:root:/root:/bin/bash\n")  # a copy of a system text file
    before = snapshot(path)
    assert_refused(cli("poses", "list", "--poses-file", path), "not a pose file")
    assert_refused(in_process(capsys, "poses", "show", "p", "--poses-file", path),
                   "not a pose file")
    assert snapshot(path) == before and os.listdir(tmp_path) == ["passwd"]


@pytest.mark.parametrize("kind", ["FIFO", "device"])
def test_poses_on_a_fifo_or_device_is_refused_without_blocking(capsys, specials, kind):
    before = snapshot(*specials.values())
    assert_refused(cli("poses", "list", "--poses-file", specials[kind]),
                   f"is a {kind}, not a regular file")
    assert_refused(in_process(capsys, "poses", "delete", "p", "--poses-file", specials[kind]),
                   f"is a {kind}, not a regular file")
    assert snapshot(*specials.values()) == before


def test_poses_list_creates_nothing_for_a_missing_file(capsys, tmp_path):
    code, out, err = in_process(capsys, "poses", "list", "--poses-file",
                                tmp_path / "a" / "b" / "poses.json")
    assert (code, err) == (0, "") and "no poses saved" in out
    assert os.listdir(tmp_path) == []


POSES = {"format": "er50-controller poses", "version": 1, "robots": {"ER50-C20": {"ready": {
    "joints_deg": [0.0, -60.0, 170.0, 0.0, 60.0, 0.0],
    "tcp": {"xyz_mm": [1206.8, 0.0, 1523.7], "rpy_deg": [0.0, 80.0, 0.0]}}}}}


def test_poses_list_and_show_work_on_a_read_only_file_system(tmp_path):
    """The directory is mounted read-only in a mount namespace of the command's own."""
    shelf = tmp_path / "shelf"
    shelf.mkdir()
    (shelf / "poses.json").write_text(json.dumps(POSES))
    before = snapshot(shelf, shelf / "poses.json")

    def read_only(*args):
        script = (f'mount --bind "{shelf}" "{shelf}" && mount -o remount,ro,bind "{shelf}" '
                  f'"{shelf}" && exec "$@"')
        return run(["unshare", "--mount", "sh", "-c", script, "sh", sys.executable,
                    str(ROOT / "main.py"), "poses", *args, "--poses-file",
                    str(shelf / "poses.json")])

    code, out, err = read_only("list")
    assert code == 0 and "ready" in out, err
    code, out, err = read_only("show", "ready", "--json")
    assert code == 0 and json.loads(out)["joints_deg"] == POSES["robots"]["ER50-C20"]["ready"][
        "joints_deg"]
    assert_refused(read_only("delete", "ready"), "Read-only file system")
    assert snapshot(shelf, shelf / "poses.json") == before


def test_inputs_that_broke_the_parsers_are_bad_input(tmp_path):
    """Found in review: deep YAML nesting, an integer beyond a float, valid JSON that Python's
    integer limit refuses, a signature that is not ASCII: one line each, nothing moved."""
    import json as json_module

    from errors import ControllerError
    from kinematics.spec import load_spec
    from lab.cache import DerivationCache
    from programs.pose_store import PoseStore

    deep = tmp_path / "deep.yaml"
    deep.write_text("[" * 20000 + "]" * 20000)
    with pytest.raises(ControllerError, match="nested deeper than 32 levels"):
        load_spec(deep)
    huge = tmp_path / "huge.json"
    huge.write_text(json_module.dumps({"format": "er50-controller poses", "version": 1,
                                       "robots": {"r": {"a": {"joints_deg": [1] * 6,
                                                              "tcp": {"xyz_mm": [0, 0, 0],
                                                                      "rpy_deg": [0, 0, 0]}}}}}
                                      ).replace("[1, 1", "[1" + "0" * 400 + ", 1"))
    assert PoseStore(huge, notify=lambda _text: None).list("r") == []  # skipped, not a crash
    digits = tmp_path / "digits.json"
    digits.write_text('{"format": "er50-controller poses", "n": ' + "9" * 5000 + "}")
    before = digits.stat()
    store = PoseStore(digits, notify=lambda _text: None)
    with pytest.raises(ControllerError, match="left as it is"):
        store.save("r", "a", [0.0] * 6, [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0],
                                         [0, 0, 0, 1.0]])
    assert digits.stat().st_ino == before.st_ino and not list(tmp_path.glob("digits.json.bak*"))
    cache = DerivationCache(tmp_path / "lab")
    cache.directory.mkdir()
    cache.path("k").write_text(json_module.dumps({"format": 2, "key": "k", "payload": "{}",
                                                  "mac": "é"}))
    assert cache.load("k") is None  # refused, derived again: no TypeError
