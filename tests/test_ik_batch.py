"""RobotModel.ik_batch (the CLI's solve --file and serve) answers as ik does, target by target."""

from __future__ import annotations

import numpy as np
import pytest

from robot_model import IKStatus, load_robot


def mixed_targets(model, seed=5, count=30):
    """Reachable, near-singular, blocked and unreachable targets."""
    rng = np.random.default_rng(seed)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    q = rng.uniform(lower, upper, (count, model.n))
    if model.n == 6:
        q[:8, 4] = rng.uniform(-0.02, 0.02, 8)  # wrist singular
    wide = rng.uniform(lower - 1.0, upper + 1.0, (count // 3, model.n))  # some blocked
    poses = model.fk(np.vstack([q, wide]))
    far = poses[:6].copy()
    far[:, :3, 3] *= 5.0  # out of reach
    poses = np.concatenate([poses, far])
    return poses[:, :3, 3] if model.position_only else poses


@pytest.mark.parametrize("name", ["er50", "leg"])
@pytest.mark.parametrize("toolbox", [True, False])
def test_the_batch_is_ik_target_by_target(name, toolbox):
    model = load_robot(name, toolbox=toolbox)
    targets = mixed_targets(model)
    current = model.home + 0.1
    batch = model.ik_batch(targets, current)
    seen = set()
    for k, target in enumerate(targets):
        one = model.ik(target, current)
        seen.add(one.status)
        assert batch.status[k] is one.status, k
        assert batch.solutions[k] == len(one.solutions)
        assert batch.within_limits[k] == sum(s.within_limits for s in one.solutions)
        if one.status is IKStatus.UNREACHABLE:
            assert batch.message[k].startswith("The target is out of reach: its ")
            assert np.isnan(batch.q[k]).all()
            continue
        assert batch.message[k] == one.message
        if one.q is None:
            assert np.isnan(batch.q[k]).all() and np.isnan(batch.condition_number[k])
            continue
        np.testing.assert_allclose(batch.q[k], one.q, rtol=0, atol=0)
        assert batch.configuration[k] == one.solutions[one.best].configuration
        assert batch.condition_number[k] == pytest.approx(one.condition_number, rel=1e-8)
    assert {IKStatus.OK, IKStatus.JOINT_LIMITS, IKStatus.UNREACHABLE} <= seen
    if name == "er50":
        assert IKStatus.NEAR_SINGULAR in seen


def test_an_empty_batch(er50):
    batch = er50.ik_batch(np.zeros((0, 4, 4)))
    assert batch.status == () and batch.q.shape == (0, 6)
