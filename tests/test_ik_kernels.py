"""The IK entry kernels compiled ahead of time (kinematics/ik_kernels.py): built by setup,
equal to the JIT kernels of the same source bit for bit on every robot class, safe with
arguments of any type, and a one-shot CLI solve sets up no compiler."""

from __future__ import annotations

import collections
import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from errors import InputError
from kinematics import ik, ik_kernels
from kinematics.analytic import ChainClass
from robot_model import IKMethod, load_robot
from tests.robot_files import joint, random_arm, write_robot

ROOT = Path(__file__).resolve().parent.parent


def test_setup_built_the_module_for_these_sources():
    assert ik_kernels.AHEAD_OF_TIME, f"{ik_kernels.module_path()} is missing: run make setup"


def _same(got, want) -> bool:
    if isinstance(want, tuple):
        return len(got) == len(want) and all(_same(g, w) for g, w in zip(got, want, strict=True))
    if isinstance(want, np.ndarray):
        return (got.dtype == want.dtype and got.shape == want.shape
                and np.array_equal(got, want, equal_nan=want.dtype.kind == "f"))
    return type(got) is type(want) and got == want or (got != got and want != want)


def _compare_kernels(patch) -> collections.Counter:
    """From here on, every call of a compiled kernel also runs its JIT kernel on copies of
    the arguments; the results (and what an in-place kernel wrote) must be equal bit for
    bit. Returns the count of calls per kernel."""
    calls = collections.Counter()

    def comparing(name, compiled, jit):
        def both(*args):
            copies = copy.deepcopy(args)
            got = compiled(*args)
            want = jit(*copies)
            assert _same(got, want), f"{name}: compiled {got} != JIT {want}"
            assert _same(args, copies), f"{name}: the in-place results differ"
            calls[name] += 1
            return got
        return both

    for name, (jit, _) in ik_kernels._EXPORTS.items():
        patch.setattr(ik_kernels._active, name,
                      comparing(name, getattr(ik_kernels._compiled, name), jit))
    return calls


@pytest.fixture
def compared(monkeypatch):
    return _compare_kernels(monkeypatch)


def _exercise(model, rng, samples=6):
    """The IK calls the product makes: single, nearest, batch, and a path for 7 joints."""
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], (samples, model.n))
    poses = model.fk(q)
    targets = poses[:, :3, 3] if model.position_only else poses
    for k in range(samples):
        model.ik_all(targets[k])
        model.ik(targets[k], q_current=q[(k + 1) % samples])
    model.ik_batch(targets)
    model.ik_all_detailed(targets[0], respect_limits=False, q_ref=q[1], branch=0)
    far = poses[0].copy()
    far[:3, 3] *= 10.0  # unreachable
    model.ik(far[:3, 3] if model.position_only else far)
    if model.ik_method is IKMethod.REDUNDANT:
        ik.path_set(model, poses, q[0])


def test_the_shipped_robots_get_the_same_answers(compared):
    rng = np.random.default_rng(12)
    for name in ("er50", "leg", "panda"):
        _exercise(load_robot(name, toolbox=False), rng)
    assert {"solve_packed", "solve_single", "solve_batch", "expand_batch", "sweep",
            "polish_all", "solve_each", "solve_sequence"} <= set(compared)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(kind=st.sampled_from([*ChainClass, None]), seed=st.integers(0, 2**32 - 1))
def test_random_arms_of_every_class_get_the_same_answers(tmp_path_factory, kind, seed):
    """Random dimensions, bases and tools; ``None``: random twists, which no closed form
    fits (the numeric search)."""
    with pytest.MonkeyPatch.context() as patch:
        calls = _compare_kernels(patch)
        rng = np.random.default_rng(seed)
        if kind is None:
            alpha = rng.uniform(-170, 170, 6)
            a, d = rng.uniform(-0.4, 0.4, 6), rng.uniform(-0.4, 0.4, 6)
        else:
            alpha, a, d = random_arm(rng, kind)
        joints = [joint(f"j{i + 1}", a[i], alpha[i], d[i]) for i in range(len(alpha))]
        base = (rng.uniform(-0.5, 0.5, 3), rng.uniform(-180, 180, 3))
        tool = (rng.uniform(-0.2, 0.2, 3), rng.uniform(-180, 180, 3))
        kind_name = "leg" if len(joints) == 3 else "arm"
        path = write_robot(tmp_path_factory.mktemp("arm"), "arm", joints, convention="dh",
                           kind=kind_name, base=base, tool=None if len(joints) == 3 else tool)
        model = load_robot(path, toolbox=False)
        if kind is None:
            assert model.ik_method is IKMethod.NUMERIC, model.ik_reason
        _exercise(model, rng, samples=3)
        assert calls


def test_arguments_of_other_types_are_converted_not_misread():
    """The compiled functions would misread a float32 or Fortran-ordered array; the
    functions in front of them convert, so the answer is the one of exact types."""
    model = load_robot("er50", toolbox=False)
    geometry, home, ranges, capacity, packed = model._single_call
    target = model.fk(model.home + 0.1)
    want = ik_kernels.solve_single(geometry, target, home, -1, ranges, True, capacity)
    got = ik_kernels.solve_single(list(geometry), np.asfortranarray(target.astype(np.float32)),
                                  home.tolist(), np.int32(-1), np.asfortranarray(ranges), 1,
                                  float(capacity))
    assert len(want[0]) > 0 and want[3] == 0
    np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-6)  # float32: 1e-7 rounding
    np.testing.assert_array_equal(got[1], want[1])
    # The single call converts nothing: its caller takes the general path for anything else.
    assert _same(model.ik_all(np.asfortranarray(target)), model.ik_all(target))
    assert _same(model.ik_all(target.astype(np.float32)), model.ik_all(target.astype(np.float32)
                                                                      .astype(np.float64)))
    with pytest.raises(TypeError, match="in place"):
        ik_kernels.polish_all(model._numeric.geometry, target[None], np.zeros((1, 1, 6)),
                              np.zeros((1, 1), np.int32), model.limits[:, 0], model.limits[:, 1],
                              6, 1e-12, 8)


@pytest.mark.parametrize("robot", ["er50", "leg", "panda"])
def test_a_reference_of_the_wrong_shape_is_refused_not_misread(robot):
    """The compiled kernels read arrays by their declared shapes: a (1, n) reference would
    be read as memory (it crashed the process), so it is refused at the model's door, and
    the functions in front of the kernels refuse the wrong number of dimensions too."""
    model = load_robot(robot, toolbox=False)
    target = model.fk(model.home)
    target = target[:3, 3] if model.position_only else target
    for wrong in (model.home[None], model.home[:-1], np.append(model.home, 0.0)):
        with pytest.raises(InputError, match="reference joints"):
            model.ik_all_detailed(target, q_ref=wrong)
    if model._single_call is not None:
        geometry, home, ranges, capacity, _ = model._single_call
        with pytest.raises(ValueError, match="2-D array"):
            ik_kernels.solve_single(geometry, target[None], home, -1, ranges, True, capacity)


def test_the_jit_block_restores_what_was_bound_before():
    compiled = ik_kernels._active.solve_single
    with ik_kernels.jit_kernels():
        with ik_kernels.jit_kernels():
            pass
        assert ik_kernels._active.solve_single is ik_kernels._EXPORTS["solve_single"][0]
    assert ik_kernels._active.solve_single is compiled


@pytest.mark.parametrize("robot, pose", [("er50", ["1443.5", "0", "1663", "0", "90", "0"]),
                                         ("leg", ["0", "0", "-350"]),
                                         ("panda", ["385.4", "0", "623.4", "180", "0", "-45"])])
def test_a_cli_solve_sets_up_no_compiler(robot, pose):
    """numba's compiler (its target context) is what a JIT kernel's first call sets up,
    even from the disk cache: ~50 MB of a one-shot solve."""
    code = ("import sys, main\n"
            f"code = main.main(['solve', '--robot', {robot!r}, '--pose', *{pose!r}])\n"
            "print('compiler set up:', 'numba.np.npyimpl' in sys.modules, file=sys.stderr)\n"
            "sys.exit(code)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip().endswith("compiler set up: False"), done.stderr
