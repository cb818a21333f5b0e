"""The closed form with joint limits returns exactly the in-range part of its no-limit set.

The kernel skips the wrist of a position solution whose joints fit no range (a pre-check
that saves work). The ranges are the original chain's; the solver may run on a chain it
re-derived from the axes (other theta offsets) or on the reversed chain (joints read
backwards), so the pre-check must map the solver's angles first. Before it did, a chain
re-derived by ``prepare_lines`` (a 7-DOF arm's frozen-joint rest, a table that does not
write its wrist as a4 = a5 = d5 = 0) lost valid in-range solutions (4 without limits, 0
with, one of them in range: ik-redundant's measurement).

The reference is the same kernel without limits, filtered by its in-range flags, which are
themselves checked against the ranges here; each target comes from the chain's FK at an
in-range q (numpy, :meth:`MdhChain.fk`), which must be among the solutions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import analytic
from kinematics.analytic import ChainClass
from kinematics.chain import MdhChain
from kinematics.joint_ranges import LIMIT_SLACK_RAD, equivalents_bound
from kinematics.spec import load_spec
from robot_model import load_robot
from tests.robot_files import joint, offset_wrist_joints, random_arm, ur5_joints, write_robot

TWO_PI = 2.0 * math.pi
SAME = 1e-12  # the two calls run the same arithmetic on the same solutions


def random_chain(directory, rng, kind: ChainClass) -> MdhChain:
    """A random standard-DH arm of the class with random offsets, base and tool."""
    alpha, a, d = random_arm(rng, kind)
    n = len(alpha)
    offsets = rng.uniform(-180.0, 180.0, n)
    joints = [joint(f"joint_{i + 1}", a[i], alpha[i], d[i], (-180, 180), offsets[i])
              for i in range(n)]
    base = (rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
    tool = (rng.uniform(-0.2, 0.2, 3), rng.uniform(-180, 180, 3))
    path = write_robot(directory, "arm", joints, convention="dh", kind="arm" if n == 6 else "leg",
                       base=base, tool=tool, home_deg=[0.0] * n)
    return MdhChain.from_spec(load_spec(path))


def random_ranges(rng, offsets) -> np.ndarray:
    """(3, n): offsets, then ranges not centred on zero, some exactly one turn wide (twins on
    the limits), some wider than one turn (two equivalents inside)."""
    n = len(offsets)
    lower = rng.uniform(-TWO_PI, math.pi, n)
    width = np.array([rng.choice([rng.uniform(0.3, TWO_PI - 0.1), TWO_PI,
                                  rng.uniform(TWO_PI + 0.1, 3.0 * math.pi)]) for _ in range(n)])
    return np.vstack([offsets, lower, lower + width])


def solve(chain, target, ranges, respect_limits):
    capacity = analytic.MAX_ARM_SOLUTIONS * equivalents_bound(ranges[1], ranges[2])
    q, labels, within, status, left_out = analytic.solve_single(
        chain.geometry, target, ranges[0].copy(), -1, ranges, respect_limits, capacity)
    assert status == 0 and not left_out.any()
    return q, labels, within


def in_range(q, ranges) -> np.ndarray:
    return np.all((q >= ranges[1] - LIMIT_SLACK_RAD) & (q <= ranges[2] + LIMIT_SLACK_RAD),
                  axis=-1)


def rows_sorted(q, labels):
    """Rows (label, q...) in lexicographic order: a set compared row by row."""
    rows = np.column_stack([np.broadcast_to(labels, len(q)), q])
    return rows[np.lexsort(rows.T[::-1])]


def assert_limits_are_a_filter(chain, target, ranges, q_true=None):
    q_with, labels_with, within_with = solve(chain, target, ranges, True)
    q_all, labels_all, within_all = solve(chain, target, ranges, False)
    assert within_with.all() and in_range(q_with, ranges).all()
    np.testing.assert_array_equal(within_all, in_range(q_all, ranges))
    expected = rows_sorted(q_all[within_all], labels_all[within_all])
    got = rows_sorted(q_with, labels_with)
    assert got.shape == expected.shape, (f"{len(q_with)} with limits, {int(within_all.sum())} "
                                         f"in range of {len(q_all)} without")
    np.testing.assert_allclose(got, expected, atol=SAME, rtol=0)
    # Every 2*pi-equivalent inside the ranges is a solution of its own.
    for row in q_with:
        for j in range(len(row)):
            for turn in (-TWO_PI, TWO_PI):
                twin = row.copy()
                twin[j] += turn
                if in_range(twin, ranges):
                    assert np.min(np.max(np.abs(q_with - twin), axis=1)) < 1e-9
    if q_true is not None:  # the configuration the target came from is among them
        assert len(q_with) and np.min(np.max(np.abs(q_with - q_true), axis=1)) < 1e-7


@pytest.mark.parametrize("table_given", [True, False], ids=["own-table", "re-derived"])
@pytest.mark.parametrize("kind", list(ChainClass), ids=lambda kind: kind.name)
@settings(derandomize=True, max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_limits_return_the_in_range_part_of_every_branch(tmp_path_factory, kind, table_given,
                                                         seed):
    rng = np.random.default_rng(seed)
    mdh = random_chain(tmp_path_factory.mktemp("arm"), rng, kind)
    chain = analytic.prepare_lines(analytic.lines_of_mdh(mdh), mdh.offset,
                                   mdh if table_given else None)
    assert chain is not None and chain.kind is kind
    ranges = random_ranges(rng, mdh.offset)
    for _ in range(3):
        q_true = rng.uniform(ranges[1], ranges[2])
        assert_limits_are_a_filter(chain, np.ascontiguousarray(mdh.fk(q_true)), ranges, q_true)
    q_any = rng.uniform(-math.pi, math.pi, mdh.a.size)  # maybe no solution in range
    assert_limits_are_a_filter(chain, np.ascontiguousarray(mdh.fk(q_any)), ranges)


def model_cases(directory):
    off_centre = [(-100, 260), (-300, 60), (20, 380), (-350, 350), (-45, 200), (-170, 250)]
    yield load_robot("config/robots/er50.yaml")
    yield load_robot("config/robots/leg.yaml")
    for joints in (ur5_joints, offset_wrist_joints):
        rows = joints()
        for row, limits in zip(rows, off_centre, strict=True):
            row["limits_deg"] = [float(v) for v in limits]
        yield load_robot(write_robot(directory, joints.__name__, rows, convention="dh",
                                     home_deg=[float(np.mean(v)) for v in off_centre]))


def test_models_with_limits_return_the_in_range_part(tmp_path):
    """RobotModel's own paths (single call, detailed, batch) on the shipped robots and the test
    files' arms: with limits = without, filtered."""
    rng = np.random.default_rng(12)
    for model in model_cases(tmp_path):
        q = rng.uniform(model.limits[:, 0], model.limits[:, 1], (6, model.n))
        targets = model.fk(q)
        if model.position_only:
            targets = targets[:, :3, 3]
        batch = model.ik_all(targets)
        for k, target in enumerate(targets):
            everything = model.ik_all_detailed(target, respect_limits=False)
            expected = rows_sorted(everything.q[everything.within], 0)
            single = model.ik_all(target)
            rows = batch[k][~np.isnan(batch[k][:, 0])]
            assert single.shape == expected[:, 1:].shape, model.name
            np.testing.assert_allclose(rows_sorted(single, 0), expected, atol=SAME, rtol=0)
            np.testing.assert_allclose(rows_sorted(rows, 0), expected, atol=SAME, rtol=0)
            assert np.min(np.max(np.abs(single - q[k]), axis=1)) < 1e-7
