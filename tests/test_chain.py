"""The numpy FK and Jacobian of the chain (the CLI's, without the toolbox) against the
toolbox's own DHRobot.fkine and jacob0 (roboticstoolbox-python 1.5), and the toolbox-free
model against the full one."""

from __future__ import annotations

import numpy as np
import pytest
from robot_files import joint, write_robot

from kinematics.chain import SMALL_BATCH
from robot_model import load_robot


def random_arm(directory, seed: int, convention: str, n: int = 6, kind: str = "arm"):
    rng = np.random.default_rng(seed)
    twists = [-90, 0, 90, rng.uniform(-180, 180)]
    joints = [joint(f"j{i}", rng.uniform(-0.5, 0.5), rng.choice(twists), rng.uniform(-0.5, 0.5),
                    (-170, 170), rng.uniform(-90, 90)) for i in range(n)]
    pose = (rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
    tool = (rng.uniform(-0.2, 0.2, 3), rng.uniform(-180, 180, 3))
    return write_robot(directory, f"random{seed}", joints, convention, kind, base=pose, tool=tool)


@pytest.fixture(scope="module", params=["er50", "leg", ("dh", 6), ("mdh", 6), ("dh", 7),
                                        ("mdh", 7)], ids=str)
def model(request, tmp_path_factory):
    if isinstance(request.param, str):
        return load_robot(request.param)
    convention, n = request.param
    path = random_arm(tmp_path_factory.mktemp("arm"), 11 * n + len(convention), convention, n)
    return load_robot(path)


def configurations(model, count=40, seed=3):
    return np.random.default_rng(seed).uniform(model.limits[:, 0], model.limits[:, 1],
                                               (count, model.n))


def test_chain_fk_is_the_toolboxs_fkine(model):
    q = configurations(model)
    assert len(q) > SMALL_BATCH  # both ways of multiplying: a batch, and one at a time
    chain = model._chain.fk(q)
    for k in range(len(q)):
        reference = model.robot.fkine(q[k]).A
        np.testing.assert_allclose(chain[k], reference, rtol=0, atol=1e-12)
        np.testing.assert_allclose(model._chain.fk(q[k]), reference, rtol=0, atol=1e-12)


def test_chain_jacobian_is_the_toolboxs_jacob0(model):
    q = configurations(model)
    batch = model._chain.jacobian(q)
    assert batch.shape == (len(q), 6, model.n)
    for k in range(len(q)):
        reference = model.robot.jacob0(q[k])
        np.testing.assert_allclose(batch[k], reference, rtol=0, atol=1e-12)
        np.testing.assert_allclose(model._chain.jacobian(q[k]), reference, rtol=0, atol=1e-12)


@pytest.mark.parametrize("ik_in_c", [False, True], ids=["numba", "window"])
def test_the_model_without_the_toolbox_answers_as_the_full_one(model, ik_in_c):
    """ik_in_c: the window's model (numpy FK, a closed form's IK in its C export)."""
    lean = load_robot(model.spec.source, toolbox=False, ik_in_c=ik_in_c)
    q = configurations(model, 20)
    np.testing.assert_allclose(lean.fk(q), model.fk(q), rtol=0, atol=1e-12)
    assert lean.fk(q[0]).shape == (4, 4) and lean.fk(q[:1]).shape == (1, 4, 4)
    np.testing.assert_allclose(lean.jacobian(q[0]), model.jacobian(q[0]), rtol=0, atol=1e-12)
    assert lean.condition_number(q[0]) == pytest.approx(model.condition_number(q[0]), rel=1e-9)
    if model.ik_method.closed_form:  # numeric robots: the same toolbox search in both
        assert lean.ik_method is model.ik_method
        assert lean.ik_code.backend.value == ("c" if ik_in_c else "numba"), lean.ik_code
        for row in q[:5]:
            full, mine = model.ik(model.fk(row), row), lean.ik(model.fk(row), row)
            assert mine.status is full.status and mine.message == full.message
            np.testing.assert_allclose(mine.q, full.q, rtol=0, atol=1e-12)
        targets = model.fk(q)[:, :3, 3] if model.position_only else model.fk(q)
        mine, full = (m.ik_all_detailed(targets, False, q[0]) for m in (lean, model))
        for name in ("labels", "within", "counts"):
            np.testing.assert_array_equal(getattr(mine, name), getattr(full, name))
        np.testing.assert_allclose(mine.q, full.q, rtol=0, atol=1e-12)
