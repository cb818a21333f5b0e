"""Real robots' joint ranges (issue 20, item 6): a UR5 with Universal Robots' +-360 deg on every
joint, a J6 of +-450 deg (Fanuc), an axis 6 of +-400 deg (ABB) load; the nearest solution
is the nearest over every 2*pi-equivalent; a listing stops at MAX_LISTED_SOLUTIONS and
counts what it left out.

The reference is independent of the expansion under test: the same geometry with one-turn
ranges (-180..180 deg, where every angle has exactly one equivalent off the limits) gives
each configuration once; the test adds whole turns per joint itself (itertools over -3..3
turns), keeps what fits the wide ranges, and picks or counts by brute force. FK of every
listed solution is the Robotics Toolbox's ``fkine`` (roboticstoolbox-python 1.5).
"""

from __future__ import annotations

import copy
import itertools
import math
import time

import numpy as np
import pytest
import yaml
from cli_run import run_main
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.joint_ranges import LIMIT_SLACK_RAD, MAX_LISTED_SOLUTIONS
from kinematics.spec import ROBOTS_DIR
from robot_model import IKMethod, load_robot
from tests.robot_files import ur5_joints, write_robot

TWO_PI = 2.0 * math.pi
HOME_UR5 = [0.0, -90.0, 90.0, 0.0, 90.0, 0.0]


def ur5_file(directory, name, j6=(-360, 360)):
    joints = ur5_joints((-360, 360))
    joints[5]["limits_deg"] = [float(v) for v in j6]
    return write_robot(directory, name, joints, convention="dh", home_deg=HOME_UR5)


def abb_like_file(directory, name):
    """The ER50's geometry (a spherical wrist) with ABB-like wrist ranges: axis 4 +-300 deg,
    axis 6 +-400 deg."""
    document = yaml.safe_load((ROBOTS_DIR / "er50.yaml").read_text())
    document = copy.deepcopy(document)
    document["name"] = name
    document["joints"][3]["limits_deg"] = [-300.0, 300.0]
    document["joints"][5]["limits_deg"] = [-400.0, 400.0]
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def one_turn_twin(directory, path):
    """The same robot file with every range -180..180 deg (the brute force's source)."""
    document = yaml.safe_load(path.read_text())
    for j in document["joints"]:
        j["limits_deg"] = [-180.0, 180.0]
    document["home_deg"] = [0.0] * len(document["joints"])
    twin = directory / f"{path.stem}-one-turn.yaml"
    twin.write_text(yaml.safe_dump(document, sort_keys=False))
    return twin


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """name -> (wide model with the toolbox, its one-turn twin)."""
    directory = tmp_path_factory.mktemp("wide")
    files = {"ur5_360": ur5_file(directory, "ur5_360"),
             "ur5_j6_450": ur5_file(directory, "ur5_j6_450", (-450, 450)),
             "abb_j6_400": abb_like_file(directory, "abb_j6_400")}
    return {name: (load_robot(path), load_robot(one_turn_twin(directory, path), toolbox=False),
                   path)
            for name, path in files.items()}


def brute_force(model, twin, target):
    """Every solution of ``target`` within ``model``'s ranges (k, n), and how many more lie
    outside (a configuration with a joint that fits no range counts once per combination
    of the other joints' equivalents, as the listing without limits has them): each
    configuration of the one-turn twin, every whole-turn shift per joint."""
    base = twin.ik_all(target, respect_limits=False)
    distinct = []  # the twin lists a solution on a +-180 deg limit twice
    for q in base:
        if not any(np.max(np.abs((q - o + math.pi) % TWO_PI - math.pi)) < 1e-6 for o in distinct):
            distinct.append(q)
    lower = model.limits[:, 0] - LIMIT_SLACK_RAD
    upper = model.limits[:, 1] + LIMIT_SLACK_RAD
    rows, outside = [], 0
    for q in distinct:
        per_joint = [[v + k * TWO_PI for k in range(-3, 4) if lo <= v + k * TWO_PI <= hi]
                     for v, lo, hi in zip(q, lower, upper, strict=True)]
        if all(per_joint):
            rows.extend(itertools.product(*per_joint))
        else:
            outside += math.prod(max(len(values), 1) for values in per_joint)
    return np.array(rows, dtype=float).reshape(-1, model.n), outside


def toolbox_fk(model, q) -> np.ndarray:
    return np.array([np.asarray(model.robot.fkine(row).A) for row in q])


@pytest.mark.parametrize("name", ["ur5_360", "ur5_j6_450", "abb_j6_400"])
def test_real_ranges_load_with_their_closed_form(robots, name):
    model, _, _ = robots[name]
    assert model.ik_method in (IKMethod.THREE_PARALLEL, IKMethod.SPHERICAL_WRIST), model.ik_reason
    assert "verified" in model.ik_reason


@pytest.mark.parametrize("name", ["ur5_360", "ur5_j6_450", "abb_j6_400"])
@settings(derandomize=True, max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_nearest_is_the_nearest_over_every_equivalent(robots, name, seed):
    model, twin, _ = robots[name]
    rng = np.random.default_rng(seed)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    q_goal, q_current = rng.uniform(lower, upper), rng.uniform(lower, upper)
    target = model.fk(q_goal)
    everything, outside = brute_force(model, twin, target)
    assert len(everything)
    distances = model.joint_distance(everything, q_current)
    result = model.ik(target, q_current=q_current)
    assert result.status.has_solution, result.message
    got = float(model.joint_distance(result.q, q_current))
    assert got == pytest.approx(distances.min(), abs=1e-9)
    order = np.sort(distances)
    if len(order) == 1 or order[1] - order[0] > 1e-6:  # a unique nearest: the same joints
        np.testing.assert_allclose(result.q, everything[np.argmin(distances)], atol=1e-7)
    # The batch makes the same choice and counts every equivalent, none listed.
    batch = model.ik_batch(target[None], q_current=q_current)
    np.testing.assert_allclose(batch.q[0], result.q, atol=1e-9)
    assert int(batch.within_limits[0]) == len(everything)
    assert int(batch.solutions[0]) == len(everything) + outside


@pytest.mark.parametrize("name", ["ur5_360", "ur5_j6_450", "abb_j6_400"])
def test_a_listing_stops_at_the_cap_and_counts_the_rest(robots, name):
    model, twin, _ = robots[name]
    rng = np.random.default_rng(20)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    for q_goal in rng.uniform(lower, upper, (4, model.n)):
        target = model.fk(q_goal)
        everything, outside = brute_force(model, twin, target)
        listed = model.ik_all(target)
        detailed = model.ik_all_detailed(target)
        assert len(listed) == len(detailed.q) == min(len(everything), MAX_LISTED_SOLUTIONS)
        assert detailed.not_listed == len(everything) - len(listed)
        assert list(detailed.left_out) == [len(everything) - len(listed), 0]
        for row in listed:  # each listed one is one of the brute force's, once
            assert np.sum(np.max(np.abs(everything - row), axis=1) < 1e-7) == 1
        assert len(np.unique(np.round(listed, 6), axis=0)) == len(listed)
        # FK of every listed solution is the target (the toolbox's own FK).
        reached = toolbox_fk(model, listed)
        assert np.abs(reached[:, :3, 3] - target[:3, 3]).max() < 1e-9
        assert np.abs(reached[:, :3, :3] - target[:3, :3]).max() < 1e-9
        # The operator's answer lists those outside the limits too (blocked), as many at most.
        result = model.ik(target, q_current=q_goal)
        total = len(everything) + outside
        assert len(result.solutions) == min(total, MAX_LISTED_SOLUTIONS)
        assert result.not_listed == total - len(result.solutions)
        assert result.message.startswith(f"{len(everything)} of {total} solutions")
        if result.not_listed:
            assert f"{result.not_listed} more are not" in result.message


def test_the_fanuc_like_wrist_is_cut_and_the_cut_is_counted(robots):
    """8 branches x 2**5 x (2 or 3 for J6's 2.5 turns): more than the cap lists."""
    model, twin, _ = robots["ur5_j6_450"]
    q = np.deg2rad([10.0, -70.0, 80.0, -30.0, 40.0, 50.0])
    everything, outside = brute_force(model, twin, model.fk(q))
    assert outside == 0 and 512 < len(everything) <= 768
    found = model.ik_all_detailed(model.fk(q), q_ref=q)
    assert found.count == MAX_LISTED_SOLUTIONS
    assert found.not_listed == len(everything) - MAX_LISTED_SOLUTIONS
    # Every configuration's equivalent nearest the reference is listed first.
    assert len(set(found.labels[:8].tolist())) == 8
    np.testing.assert_allclose(found.q[np.argmin(model.joint_distance(found.q, q))], q,
                               atol=1e-9)
    unlimited = model.ik_all_detailed(model.fk(q), respect_limits=False)
    assert unlimited.count + unlimited.not_listed == len(everything) and unlimited.within.all()


def test_ik_answers_within_ten_milliseconds(robots):
    """The issue's bound for one IK call, with 512 solutions listed; the fastest of 15 calls
    (the machine is shared: one undisturbed call shows the cost)."""
    model, _, _ = robots["ur5_j6_450"]
    rng = np.random.default_rng(3)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    target, q_current = model.fk(rng.uniform(lower, upper)), rng.uniform(lower, upper)
    model.ik(target, q_current=q_current)
    seconds = []
    for _ in range(15):
        started = time.perf_counter()
        result = model.ik(target, q_current=q_current)
        seconds.append(time.perf_counter() - started)
    assert len(result.solutions) == MAX_LISTED_SOLUTIONS
    assert min(seconds) < 0.010, seconds


def test_the_cli_solves_on_the_ur5_with_its_real_ranges(robots):
    _, _, path = robots["ur5_360"]
    run = run_main("solve", "--robot", path, "--pose", 300, 200, 400, 180, 0, 0, "--current",
                   *HOME_UR5)
    assert run.code == 0, run.err
    first = run.out.splitlines()[0]
    assert "solutions are within the joint limits" in first, first
    assert sum(line.startswith("*") for line in run.out.splitlines()) == 1
    json_run = run_main("solve", "--robot", path, "--pose", 300, 200, 400, 180, 0, 0, "--json")
    assert json_run.code == 0 and '"not_listed": 0' in json_run.out, json_run.out[-300:]


@pytest.mark.parametrize("name", ["ur5_360", "abb_j6_400"])
def test_a_configuration_the_batch_guard_drops_is_not_counted(robots, name, monkeypatch):
    """ik_batch drops a solution whose FK misses its target (the guard; none is expected):
    with it goes its configuration, every equivalent of it, listed or left out, and the
    counts are the brute force's without it. The miss is made by the model's pose errors
    saying that every equivalent of one configuration misses."""
    model, twin, _ = robots[name]
    rng = np.random.default_rng(11)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    for q_goal in rng.uniform(lower, upper, (3, model.n)):
        target = model.fk(q_goal)
        everything, outside = brute_force(model, twin, target)

        def missed(q, q_goal=q_goal):  # the equivalents of q_goal's configuration
            wrapped = (np.atleast_2d(q) - q_goal + math.pi) % TWO_PI - math.pi
            return np.max(np.abs(wrapped), axis=1) < 1e-6

        real = type(model).pose_errors.__get__(model)
        monkeypatch.setattr(model, "pose_errors", lambda q, t, real=real, missed=missed: tuple(
            np.where(missed(q), 1.0, error) for error in real(q, t)))
        kept = everything[~missed(everything)]
        assert 0 < len(kept) < len(everything)
        q_current = rng.uniform(lower, upper)
        batch = model.ik_batch(target[None], q_current=q_current)
        assert int(batch.within_limits[0]) == len(kept)
        assert int(batch.solutions[0]) == len(kept) + outside
        assert not missed(batch.q[0])[0]
        assert float(model.joint_distance(batch.q[0], q_current)) == pytest.approx(
            model.joint_distance(kept, q_current).min(), abs=1e-9)
        monkeypatch.undo()
