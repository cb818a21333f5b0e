"""This user's cache (user_cache.py): under $XDG_CACHE_HOME, 0700, owner checked, a planted
link replaced and never followed; the generated URDF goes there, not to a shared /tmp name."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest
import yaml

import user_cache
from kinematics.spec import ROBOTS_DIR, load_spec
from kinematics.urdf_export import urdf_text
from user_cache import CacheDirError, cache_dir, private_dir, read_cache_file, write_cache_file


@pytest.fixture
def home(tmp_path, monkeypatch):
    root = tmp_path / "xdg-cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(root))
    return root


def test_the_cache_is_under_xdg_cache_home_and_private(home):
    directory = cache_dir("urdf")
    assert directory == home / "er50-controller" / "urdf"
    for level in (directory, directory.parent):
        info = level.lstat()
        assert stat.S_ISDIR(info.st_mode) and stat.S_IMODE(info.st_mode) == 0o700
        assert info.st_uid == os.geteuid()


@pytest.mark.parametrize("value", ["", "relative/dir"])
def test_an_unset_or_relative_xdg_cache_home_means_the_home_cache(monkeypatch, value):
    monkeypatch.setenv("XDG_CACHE_HOME", value)
    assert user_cache.cache_root() == Path.home() / ".cache" / "er50-controller"


def test_a_planted_link_is_replaced_not_followed(home, tmp_path):
    victim = tmp_path / "operator-file.txt"
    victim.write_text("the operator's own file\n")
    directory = cache_dir("urdf")
    (directory / "entry.urdf").symlink_to(victim)
    assert read_cache_file(directory / "entry.urdf", 1000) is None  # a link is no entry
    written = write_cache_file(directory, "entry.urdf", b"<robot/>")
    assert victim.read_text() == "the operator's own file\n"
    assert not written.is_symlink() and written.read_bytes() == b"<robot/>"
    assert stat.S_IMODE(written.lstat().st_mode) == 0o600
    assert read_cache_file(written, 1000) == b"<robot/>"
    assert sorted(p.name for p in directory.iterdir()) == ["entry.urdf"]  # no temporary left


@pytest.mark.parametrize("mode", [0o777, 0o770, 0o702])
def test_a_directory_others_can_write_into_is_refused(home, mode):
    directory = cache_dir()
    os.chmod(directory, mode)
    try:
        with pytest.raises(CacheDirError, match=f"mode {mode:o}: others can write into it"):
            cache_dir("urdf")
        assert not (directory / "urdf").exists()
    finally:
        os.chmod(directory, 0o700)


def test_a_directory_others_can_only_read_is_tightened(home):
    directory = cache_dir()
    os.chmod(directory, 0o755)  # what earlier versions' mkdir made
    cache_dir()
    assert stat.S_IMODE(directory.stat().st_mode) == 0o700


def test_a_directory_of_another_user_is_refused(home, monkeypatch):
    directory = cache_dir()
    real = os.geteuid()
    monkeypatch.setattr(user_cache.os, "geteuid", lambda: real + 1)  # as that user sees it
    with pytest.raises(CacheDirError, match=f"belongs to user {real}, not to this user"):
        private_dir(directory)


def test_a_link_as_the_cache_directory_is_refused(home, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir(mode=0o700)
    home.mkdir()
    (home / "er50-controller").symlink_to(elsewhere)
    with pytest.raises(CacheDirError, match="is a symbolic link or not a directory"):
        cache_dir("urdf")
    assert list(elsewhere.iterdir()) == []


def test_the_generated_urdf_goes_to_the_cache_and_replaces_a_planted_link(home, tmp_path):
    """A robot file whose URDF is not the committed one: the output's URDF is generated into
    the cache; a link another process planted at its name is replaced, its target kept."""
    from outputs.pybullet.urdf_source import urdf_for

    document = yaml.safe_load((ROBOTS_DIR / "er50.yaml").read_text())
    document["tool"] = {"xyz_m": [0.0, 0.0, 0.1], "rpy_deg": [0.0, 0.0, 0.0]}
    robot_file = tmp_path / "er50.yaml"
    robot_file.write_text(yaml.safe_dump(document))
    spec = load_spec(robot_file)

    class Model:  # what urdf_for reads of a model
        pass

    model = Model()
    model.spec = spec
    first = urdf_for(model)
    assert first.path.parent == home / "er50-controller" / "urdf" and first.note
    expected = urdf_text(spec)
    assert first.path.read_text() == expected
    victim = tmp_path / "operator.weld"
    victim.write_text("movel 1 2 3\n")
    first.path.unlink()
    first.path.symlink_to(victim)
    again = urdf_for(model)
    assert again.path == first.path and not again.path.is_symlink()
    assert again.path.read_text() == expected
    assert victim.read_text() == "movel 1 2 3\n"


@pytest.fixture
def usual_umask():
    previous = os.umask(0o022)  # directories made the usual way would be 0755
    yield
    os.umask(previous)


def test_the_lab_cache_makes_and_checks_every_level_from_the_root(home, usual_umask):
    """The lab's default directory: er50-controller and lab both 0700 and checked, not only
    the innermost."""
    from lab.cache import DerivationCache

    written = DerivationCache().store("k" * 64, {"x": 1})
    assert written.parent == home / "er50-controller" / "lab"
    for level in (written.parent, written.parent.parent):
        info = level.lstat()
        assert stat.S_ISDIR(info.st_mode) and stat.S_IMODE(info.st_mode) == 0o700, level
        assert info.st_uid == os.geteuid()
    assert DerivationCache().load("k" * 64) == {"x": 1}


def test_the_lab_cache_refuses_a_root_others_can_write_into(home, usual_umask):
    from lab.cache import DerivationCache

    root = home / "er50-controller"
    root.mkdir(parents=True)
    root.chmod(0o777)
    with pytest.raises(CacheDirError, match="others can write into it"):
        DerivationCache().store("k" * 64, {"x": 1})
    assert not (root / "lab").exists()
