"""Compile every numba kernel once, at setup: ``python -m motion.warm_kernels``.

numba compiles a kernel on its first call for each argument signature (types
and array layouts) and caches it on disk (:mod:`kinematics.kernel_cache`).
Compiling the planner's kernels costs 20 s and more on a loaded 2-core
machine: done on the first MoveL, that is a window sitting in PLANNING. So
``make setup`` runs this module: for every shipped robot it calls each kernel
that Python code calls, with the signature the planner uses (the callers pass
contiguous arrays and plain scalars, so there is one signature per kernel),
through the real entry points where they are cheap to reach:

* the batch IK (one driver, serial below ``analytic.PARALLEL_FROM`` poses, parallel from),
  restricted to one branch and not, within the limits and not;
* a real MoveL (branch tracking along the line) and the speed-limited time
  law a slowed MoveL uses;
* the joint-range expansion of numerically solved robots (a robot file of
  another shape), on arrays of the types the numeric solver returns;
* the closed form's product-of-exponentials entry (``analytic.solve_raw``);
* the compiled numeric search (every robot's, whatever its IK method: a robot
  file of another shape uses it, a 7-joint arm as its fallback) and the
  redundancy sweep's kernels (through the shipped 7-joint arm's IK).

The kernels they call in turn are compiled with them. A kernel left
uncompiled is an error here, so a new kernel cannot slip past setup. Last, the IK
entry kernels are compiled ahead of time (:mod:`kinematics.ik_kernels`).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from kinematics import analytic, ik_kernels, joint_ranges, numeric_kernel, redundant_kernel
from kinematics.spec import robot_names
from motion import path_kernels, retiming
from motion.movel import plan_movel
from robot_model import load_robot

# The kernels that Python code calls (the others are called from these).
ENTRY_KERNELS = (analytic.solve_batch, analytic.solve_single, analytic.solve_packed,
                 analytic.solve_raw, joint_ranges.expand_batch,
                 path_kernels.track_branch, path_kernels.reachable_speed,
                 numeric_kernel.solve_seeds, numeric_kernel.polish_all,
                 numeric_kernel.solve_each, numeric_kernel.solve_sequence, redundant_kernel.sweep)
SEED = 3


def warm_robot(model) -> None:
    """Every kernel signature the planner uses for this robot (loading it ran the serial IK)."""
    rng = np.random.default_rng(SEED)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1],
                    size=(analytic.PARALLEL_FROM + 1, model.n))
    poses = model.fk(q)
    targets = poses[:, :3, 3] if model.position_only else poses
    label = int(model.ik_all_detailed(targets[0], q_ref=q[0]).labels[0])  # the single call
    model.ik_all(targets[0])  # its fast path
    for batch in (targets[:2], targets):  # serial, then parallel
        for respect_limits in (True, False):
            for branch in (None, label):
                model.ik_all_detailed(batch, respect_limits, q_ref=model.home, branch=branch)
    goal = model.fk(model.home)
    goal[2, 3] -= 0.05
    plan_movel(model, model.home, goal, 0.2)
    model._numeric.solve(poses[0], model.home)  # the multi-seed search, as numeric robots call it


def warm_retiming() -> None:
    """The speed-limited time law of a slowed line, on a small grid."""
    s = np.linspace(0.0, 1.0, 16)
    q = np.outer(s, np.ones(3))
    retiming.slowed_law(s, q, np.full(16, 4.0), 2.0, np.full(3, 10.0))


def warm_expansion() -> None:
    """The joint-range expansion that numerically solved robots use."""
    theta = np.zeros((2, 1, 3))
    labels = np.zeros((2, 1), dtype=np.int64)
    ranges = np.array([[0.0] * 3, [-3.0] * 3, [3.0] * 3])  # offsets, lower, upper
    for respect_limits in (True, False):
        joint_ranges.expand_batch(theta, labels, ranges[0], ranges, respect_limits, 4)


def warm_poe() -> None:
    """The product-of-exponentials entry (``solve_raw``) that other solvers call."""
    model = load_robot("er50")
    H, P, R = analytic.classes.poe_of_lines(analytic.lines_of_mdh(model._chain))
    analytic.solve_prepared(analytic.prepare(H.T, P.T, R), model.fk(model.home))


def warm(names=None) -> dict[str, float]:
    """Compile (or load from the cache) every kernel for every robot; seconds per step."""
    seconds = {}
    with ik_kernels.jit_kernels():  # the JIT's cache complete, whether or not a build exists
        for name in robot_names() if names is None else names:
            started = time.perf_counter()
            warm_robot(load_robot(name))
            seconds[name] = time.perf_counter() - started
        started = time.perf_counter()
        warm_retiming()
        warm_expansion()
        warm_poe()
        seconds["planner and numeric kernels"] = time.perf_counter() - started
    missing = [kernel.__name__ for kernel in ENTRY_KERNELS if not kernel.signatures]
    if missing:
        raise RuntimeError(f"kernels not compiled by the warm-up: {', '.join(missing)}")
    started = time.perf_counter()
    if not ik_kernels.AHEAD_OF_TIME:  # none yet, or one that does not load: replaced
        ik_kernels.build()
        if not ik_kernels.loads():
            raise RuntimeError(f"the IK kernels built ahead of time do not load: "
                               f"{ik_kernels.module_path()}")
    seconds["IK entry kernels ahead of time"] = time.perf_counter() - started
    return seconds


def main() -> int:
    for step, took in warm().items():
        print(f"compiled kernels: {step} ({took:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
