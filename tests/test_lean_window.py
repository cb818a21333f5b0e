"""The window's kinematics without the toolbox or numba (issue 21 item 6): its model (numpy
FK, the closed form's C export, a held branch as that branch's rows of the C's listing) and
the planner's loops as Python give the numba kernels' results; the window's controllers,
loaded, warmed and moving as in the window, import neither."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from cli_run import ROOT

from kinematics import ik_kernels
from motion import path_kernels
from robot_model import load_robot

HEAVY = ("numba", "llvmlite", "roboticstoolbox", "spatialmath", "sympy")

# The window's controllers headless (tests/gui_testing.py), its warm-up, a MoveJ and a
# MoveL typed into the form; then what the process imported and what it delivered.
_CHILD = r"""
import json, sys
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/tests"]
import numpy as np
from gui_testing import finish, started, type_fk_of
from er50_gui.controllers.motion_runner import _warm_planner
from er50_gui.controllers.target import MoveMode
from er50_gui.scene import robot_picture

state = started(sys.argv[2], output="none")
model = state.runner.model
_warm_planner(model)
robot_picture(model, state.runner.q)
offset = np.array(json.loads(sys.argv[3]))


def joints_at(offset):
    target = model.fk(state.runner.q)
    target[:3, 3] += offset
    return model.ik(target[:3, 3] if model.position_only else target, state.runner.q).q


for mode, step in ((MoveMode.MOVEJ, offset), (MoveMode.MOVEL, -offset / 2)):
    type_fk_of(state, joints_at(step))
    state.target.set_mode(mode)
    state.target.solve()
    assert state.target.move(), state.log.status_line
    finish(state)
delivered = [q.tolist() for _, q in state.runner.output.delivered]
state.close()
print(json.dumps({"modules": sorted({m.split(".")[0] for m in sys.modules}),
                  "backend": model.ik_code.backend.value, "delivered": len(delivered)}))
"""


@pytest.mark.parametrize(("robot", "offset_m"), [("er50", [0.0, 0.3, -0.2]),
                                                 ("leg", [0.03, 0.0, 0.04])])
def test_the_window_loads_warms_and_moves_without_numba_or_the_toolbox(robot, offset_m):
    done = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT), robot, json.dumps(offset_m)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["backend"] == "c"
    assert report["delivered"] > 10
    assert not set(HEAVY) & set(report["modules"]), set(HEAVY) & set(report["modules"])


@pytest.mark.parametrize("robot", ["er50", "leg"])
def test_a_held_branch_is_its_rows_of_the_c_listing(robot, monkeypatch):
    """The C model's one-branch batch against the numba kernel's: the same counts, labels,
    in-range flags, shapes and what is left out; the joints within 1e-12 rad (the numba
    kernel's one-branch code rounds apart from its every-branch code by up to 4e-16, and
    the C is that every-branch code to the bit: tests/test_lean_solve.py)."""
    c_model = load_robot(robot, toolbox=False, ik_in_c=True)
    numba_model = load_robot(robot, toolbox=False)
    assert c_model._c_library is not None
    rng = np.random.default_rng(2121)
    lower, upper = c_model.limits[:, 0], c_model.limits[:, 1]
    q = rng.uniform(lower - 0.5, upper + 0.5, (150, c_model.n))
    one_turn = np.isclose(upper - lower, 2 * np.pi)
    q[:40, one_turn] = lower[one_turn]  # on a one-turn range's limit: its twin listed too
    poses = c_model.fk(q)
    targets = poses[:, :3, 3] if c_model.position_only else poses
    ref = rng.uniform(lower, upper)
    compared = 0
    for respect_limits in (True, False):
        for label in range(8):
            with monkeypatch.context() as patched:  # the C alone (numba: not loaded)
                patched.setattr(ik_kernels, "solve_batch", _not_numba)
                ours = c_model.ik_all_detailed(targets, respect_limits, ref, branch=label)
            theirs = numba_model.ik_all_detailed(targets, respect_limits, ref, branch=label)
            for name in ("labels", "within", "counts", "left_out"):
                np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name))
            assert ours.q.shape == theirs.q.shape
            np.testing.assert_allclose(ours.q, theirs.q, rtol=0, atol=1e-12)
            compared += int(ours.counts.sum())
    assert compared > 500


def _not_numba(*args):
    raise AssertionError("the C model ran the numba kernel")


def _tracking_cases(model, rng):
    """IK batches (every branch, NaN-padded, as the planner hands them over) along the FK of
    straight joint-space segments, from the start's in-range solution and label, with step
    limits from generous to tight: whole paths and stops (jumps, a joint's range)."""
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    for _ in range(25):
        ends = rng.uniform(lower, upper, (2, model.n))
        s = np.linspace(0.0, 1.0, 60)[:, None]
        poses = model.fk((1 - s) * ends[0] + s * ends[1])
        targets = poses[:, :3, 3] if model.position_only else poses
        found = model.ik_all_detailed(targets, respect_limits=False, q_ref=ends[0])
        start = np.flatnonzero(found.within[0])
        if len(start) == 0:
            continue
        case = (found.q, found.labels, found.within)
        # and with every solution twice, a joint a turn apart (as a range over a turn lists
        # it): the nearest is then chosen among two or more
        twin_q = found.q.copy()
        twin_q[..., rng.integers(model.n)] += rng.choice([-2 * np.pi, 2 * np.pi])
        twins = tuple(np.concatenate(pair, axis=1) for pair in
                      zip(case, (twin_q, found.labels, found.within), strict=True))
        for q, labels, within in (case, twins):
            yield (np.ascontiguousarray(q), np.ascontiguousarray(labels),
                   np.ascontiguousarray(within), int(found.labels[0, start[0]]),
                   found.q[0, start[0]].copy(), rng.uniform(0.002, 0.2, model.n),
                   1.0 / model.max_speed)


@pytest.mark.parametrize("robot", ["er50", "leg"])
def test_the_tracking_loop_in_python_is_the_compiled_one(robot):
    model = load_robot(robot, toolbox=False)
    rng = np.random.default_rng(77)
    codes, multiple = set(), 0
    for case in _tracking_cases(model, rng):
        ours = path_kernels._track_branch_in_python(*case)
        theirs = path_kernels._compiled_loops()["track_branch"](*case)
        assert (ours[1], ours[2]) == (int(theirs[1]), int(theirs[2]))
        np.testing.assert_array_equal(ours[0], theirs[0])
        codes.add(ours[2])
        multiple += int(((case[1] == case[3]).sum(axis=1) > 1).sum())
    assert len(codes) >= 2, codes  # stops as well as whole paths
    assert multiple > 0  # samples with two or more candidates of the label


def test_the_speed_loop_in_python_is_the_compiled_one():
    loops = path_kernels._compiled_loops()
    rng = np.random.default_rng(5)
    for nodes in (2, 3, 40, 300):
        n = int(rng.integers(3, 8))
        ds = rng.uniform(1e-3, 1e-2, nodes - 1)
        qp, qpp = rng.normal(size=(nodes, n)), rng.normal(scale=5.0, size=(nodes, n))
        qp[rng.random((nodes, n)) < 0.05] = 0.0  # a joint at rest: skipped by both
        u_limit = rng.uniform(0.1, 50.0, nodes)
        u_limit[rng.random(nodes) < 0.1] = np.inf
        args = (ds, qp, qpp, u_limit, float(rng.uniform(0.5, 20.0)), rng.uniform(0.5, 10.0, n))
        ours = path_kernels._reachable_speed_in_python(*args)
        theirs = loops["reachable_speed"](*args)
        assert ours.dtype == theirs.dtype and ours.shape == theirs.shape
        np.testing.assert_array_equal(ours, theirs)
        assert nodes == 2 or (ours > 0).any()  # not only the rest at both ends


def test_a_process_without_numba_plans_in_python():
    """The loops' dispatch: Python while numba is not loaded (a child process of its own)."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import numpy as np\n"
            "from motion import path_kernels as p\n"
            "u = p.reachable_speed(np.full(3, 0.01), np.ones((4, 2)), np.zeros((4, 2)),"
            " np.full(4, 9.0), 5.0, np.ones(2))\n"
            "print('numba' in sys.modules, p._compiled == {}, u.shape)")
    done = subprocess.run([sys.executable, "-c", code, str(ROOT)], capture_output=True,
                          text=True, cwd=ROOT, timeout=120, check=True)
    assert done.stdout.split() == ["False", "True", "(4,)"]
