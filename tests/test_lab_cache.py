"""The derivation cache: keyed by the robot file's content, atomic, robust to damage."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
import yaml
from special_files import deadline

from kinematics.spec import ROBOTS_DIR, load_spec
from lab.cache import SECRET_NAME, DerivationCache, content_key
from lab.derivation import derive
from robot_model import load_robot


@pytest.fixture(scope="module")
def leg_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("robots") / "leg.yaml"
    path.write_text((ROBOTS_DIR / "leg.yaml").read_text())
    return path


@pytest.fixture(scope="module")
def warm_dir(tmp_path_factory, leg_file):
    directory = tmp_path_factory.mktemp("cache")
    derive(load_spec(leg_file), DerivationCache(directory))
    return directory


def test_a_new_process_reads_the_derivation_from_disk(warm_dir, leg_file):
    spec = load_spec(leg_file)
    cold = derive(spec, DerivationCache(warm_dir))  # a fresh cache object: no memory layer
    assert cold.from_cache
    assert cold.fk == derive(spec, DerivationCache(warm_dir)).fk
    again = DerivationCache(warm_dir)
    assert derive(spec, again) is derive(spec, again)  # then from memory


def test_cached_and_fresh_derivations_agree(warm_dir, leg_file, tmp_path):
    spec = load_spec(leg_file)
    cached = derive(spec, DerivationCache(warm_dir))
    fresh = derive(spec, DerivationCache(tmp_path))
    assert not fresh.from_cache
    assert cached.jacobian == fresh.jacobian
    assert cached.analysis == fresh.analysis
    assert cached.batch_source == fresh.batch_source


@pytest.mark.parametrize("damage", [
    "{not json", "", json.dumps({"format": 0}), json.dumps([1, 2]),
])
def test_an_unreadable_entry_is_derived_again_and_rewritten(tmp_path, leg_file, damage, caplog):
    spec = load_spec(leg_file)
    cache = DerivationCache(tmp_path)
    cache.path(content_key(spec)).write_text(damage)
    result = derive(spec, cache)
    assert not result.from_cache
    assert "deriving again" in caplog.text
    assert DerivationCache(tmp_path).load(content_key(spec)) is not None


def test_an_entry_with_damaged_contents_is_derived_again(tmp_path, warm_dir, leg_file):
    spec = load_spec(leg_file)
    key = content_key(spec)
    payload = DerivationCache(warm_dir).load(key)
    payload["jacobian"] = [["Symbol("]]
    DerivationCache(tmp_path).store(key, payload)
    result = derive(spec, DerivationCache(tmp_path))
    assert not result.from_cache and result.jacobian.shape == (6, 3)


def test_the_key_follows_the_numbers_not_the_formatting(tmp_path, leg_file):
    raw = yaml.safe_load(leg_file.read_text())
    same = tmp_path / "same.yaml"
    same.write_text("# a comment the derivation does not read\n" + yaml.safe_dump(raw))
    assert content_key(load_spec(same)) == content_key(load_spec(leg_file))
    raw["joints"][2]["a_m"] = 0.25
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(raw))
    assert content_key(load_spec(changed)) != content_key(load_spec(leg_file))


def test_entries_are_written_whole(tmp_path, warm_dir, leg_file):
    key = content_key(load_spec(leg_file))
    payload = DerivationCache(warm_dir).load(key)
    DerivationCache(tmp_path / "new").store(key, payload)
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == [
        f"{key}.json", SECRET_NAME]  # no temporary files


def test_a_cache_that_cannot_be_written_still_gives_the_derivation(tmp_path, leg_file, caplog):
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("")
    result = derive(load_spec(leg_file), DerivationCache(blocker / "lab"))
    assert not result.from_cache and result.jacobian.shape == (6, 3)
    assert "cannot write the lab cache entry" in caplog.text


def _zero_jacobian_source(source: str) -> str:
    """The cached source with every return value replaced by zeros of the same shape."""
    if "out = numpy.zeros" in source:  # the batch version fills a preallocated array
        body = source.split("    out = numpy.zeros", 1)[0]
        shape = source.split("    out = numpy.zeros(", 1)[1].split("\n", 1)[0]
        return f"{body}    return numpy.zeros({shape}\n"
    return (source.split("    return", 1)[0]
            + "    return numpy.zeros((6, len(numpy.atleast_1d(q))))\n")


@pytest.mark.parametrize("field", ["scalar_source", "batch_source"])
@pytest.mark.parametrize("damage", ["truncated", "zeros"])
def test_cached_code_that_does_not_compute_the_jacobian_is_derived_again(
        tmp_path, warm_dir, leg_file, caplog, field, damage):
    spec = load_spec(leg_file)
    key = content_key(spec)
    payload = DerivationCache(warm_dir).load(key)
    source = payload[field]
    payload[field] = (source[: len(source) // 2] if damage == "truncated"
                      else _zero_jacobian_source(source))
    DerivationCache(tmp_path).store(key, payload)
    result = derive(spec, DerivationCache(tmp_path))
    assert not result.from_cache
    assert "ignoring damaged lab cache entry" in caplog.text and "deriving again" in caplog.text
    q = np.array([0.3, -0.4, 0.5])
    # What is used now is right: against the toolbox's jacob0 through the model.
    assert np.allclose(result.jacobian_function(q), load_robot(leg_file).jacobian(q), atol=1e-9)
    rewritten = DerivationCache(tmp_path).load(key)
    assert rewritten[field] == source  # the entry was rewritten with working code


MARKER_CODE = "__import__('pathlib').Path({marker!r}).touch()"


def _edited_entry(warm_dir, cache_dir, key, marker) -> None:
    """The warm entry copied with code that leaves ``marker`` if it ever runs, its MAC kept."""
    stored = json.loads(DerivationCache(warm_dir).path(key).read_text())
    payload = json.loads(stored["payload"])
    run_me = MARKER_CODE.format(marker=str(marker))
    payload["scalar_source"] = f"{run_me}\n" + payload["scalar_source"]
    payload["jacobian"][0][0] = run_me  # sympify evaluates what it parses
    payload["analysis"]["constant"] = run_me
    stored["payload"] = json.dumps(payload)
    cache_dir.mkdir(exist_ok=True)
    (cache_dir / SECRET_NAME).write_bytes((warm_dir / SECRET_NAME).read_bytes())
    (cache_dir / SECRET_NAME).chmod(0o600)
    DerivationCache(cache_dir).path(key).write_text(json.dumps(stored))


def test_an_edited_entry_is_refused_before_any_of_it_runs(tmp_path, warm_dir, leg_file, caplog):
    spec = load_spec(leg_file)
    key = content_key(spec)
    marker, cache_dir = tmp_path / "it ran", tmp_path / "cache"
    _edited_entry(warm_dir, cache_dir, key, marker)
    result = derive(spec, DerivationCache(cache_dir))
    assert not marker.exists()
    assert not result.from_cache and "not signed with this user's key" in caplog.text
    assert DerivationCache(cache_dir).load(key)["scalar_source"] == result.scalar_source
    assert "pathlib" not in result.scalar_source  # rewritten with our own


def test_a_recomputed_hash_does_not_make_an_edited_entry_ours(tmp_path, warm_dir, leg_file):
    """Without the secret, the best a forger can do is a plain hash: it is refused."""
    import hashlib

    spec = load_spec(leg_file)
    key = content_key(spec)
    marker, cache_dir = tmp_path / "it ran", tmp_path / "cache"
    _edited_entry(warm_dir, cache_dir, key, marker)
    path = DerivationCache(cache_dir).path(key)
    stored = json.loads(path.read_text())
    stored["mac"] = hashlib.sha256(f"2\n{key}\n{stored['payload']}".encode()).hexdigest()
    path.write_text(json.dumps(stored))
    assert DerivationCache(cache_dir).load(key) is None and not marker.exists()


def test_a_signing_key_others_can_read_signs_nothing(tmp_path, warm_dir, leg_file, caplog):
    spec = load_spec(leg_file)
    key = content_key(spec)
    cache_dir = tmp_path / "cache"
    cache_dir.mkdir()
    for name in (SECRET_NAME, f"{key}.json"):
        (cache_dir / name).write_bytes((warm_dir / name).read_bytes())
    assert stat.S_IMODE((warm_dir / SECRET_NAME).stat().st_mode) == 0o600
    (cache_dir / SECRET_NAME).chmod(0o600)
    assert DerivationCache(cache_dir).load(key) is not None  # the copy of a private key: ours
    (cache_dir / SECRET_NAME).chmod(0o644)
    assert DerivationCache(cache_dir).load(key) is None
    assert "is not a private file of this user (mode 644" in caplog.text
    result = derive(spec, DerivationCache(cache_dir))  # still derived, not cached
    assert not result.from_cache and result.jacobian.shape == (6, 3)
    assert stat.S_IMODE((cache_dir / SECRET_NAME).stat().st_mode) == 0o644  # left as it was


def test_an_entry_that_is_a_fifo_is_neither_read_nor_replaced(tmp_path, leg_file, caplog):
    spec = load_spec(leg_file)
    fifo = DerivationCache(tmp_path).path(content_key(spec))
    os.mkfifo(fifo)
    before = os.lstat(fifo)
    with deadline(30.0):
        result = derive(spec, DerivationCache(tmp_path))
    assert not result.from_cache and result.jacobian.shape == (6, 3)
    assert "is a FIFO, not a regular file" in caplog.text
    assert os.lstat(fifo).st_ino == before.st_ino and stat.S_ISFIFO(os.lstat(fifo).st_mode)
