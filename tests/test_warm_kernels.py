"""Setup compiles every kernel: the warm-up covers what the planner calls, in a keyed cache."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kinematics import joint_ranges, kernel_cache
from kinematics.analytic import batch, position, roots, three_parallel, wrist
from motion import path_kernels, warm_kernels
from programs.foot_steps import make_gait, plan_steps
from programs.weld_path import load_path_csv
from robot_model import load_robot
from trajectory_planner import plan_movej, plan_movel, plan_path

ROOT = Path(__file__).resolve().parent.parent
KERNEL_MODULES = (batch, position, roots, three_parallel, wrist, joint_ranges, path_kernels)


def _kernel_files() -> set[str]:
    found = set()
    for path in ROOT.rglob("*.py"):
        relative = path.relative_to(ROOT).as_posix()
        if relative.startswith((".venv/", "tests/")):
            continue
        # path_kernels compiles its loops with numba.njit(...)(f) only once numba is loaded
        if re.search(r"@numba\.njit|@njit|numba\.njit\(", path.read_text(encoding="utf-8")):
            found.add(relative)
    return found


def _signatures() -> dict[str, set[str]]:
    return {f"{module.__name__}.{name}": {str(s) for s in value.signatures}
            for module in KERNEL_MODULES for name, value in vars(module).items()
            if hasattr(value, "signatures") and hasattr(value, "py_func")}


def test_every_kernel_file_keys_the_cache_directory():
    kernel_files = _kernel_files()
    assert kernel_files <= set(kernel_cache.KERNEL_SOURCES)
    assert {"kinematics/analytic/batch.py", "motion/path_kernels.py"} <= kernel_files


@pytest.mark.parametrize("module", ["motion.path_kernels", "kinematics.analytic.batch"])
def test_a_kernel_module_imported_alone_caches_in_the_keyed_directory(module):
    code = (f"import numba, {module} as m\n"
            "k = next(v for v in vars(m).values() if hasattr(v, 'signatures'))\n"
            "print(k._cache._cache_path); print(numba.config.CACHE_DIR)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, check=True, env={"PATH": "/usr/bin:/bin"})
    cache_path, cache_dir = done.stdout.split()
    assert Path(cache_dir).parent == ROOT / ".numba-cache"
    assert Path(cache_path).is_relative_to(cache_dir)


def test_after_the_warm_up_planning_compiles_nothing_new():
    warm_kernels.warm()
    before = _signatures()
    assert all(kernel.signatures for kernel in warm_kernels.ENTRY_KERNELS)
    er50, leg = load_robot("er50"), load_robot("leg")
    home = er50.fk(er50.home)
    far, near = home.copy(), home.copy()
    far[:3, 3] += [-0.4, 0.5, -0.6]
    near[0, 3] += 0.001
    plan_movel(er50, er50.home, far, 0.08)  # > PARALLEL_FROM samples
    plan_movel(er50, er50.home, near, 0.1)  # a jog
    plan_movel(er50, er50.home, far, 2.0)  # slowed by the joints
    beyond = home.copy()
    beyond[0, 3] += 3.0
    plan_movel(er50, er50.home, beyond, 0.5)  # stops at the workspace's end
    plan_movej(er50, er50.home, er50.home + 0.3)
    seam = load_path_csv(ROOT / "config/paths/er50_weld_seam.csv", er50)
    plan_path(er50, er50.home, seam, 0.05)
    plan_steps(leg, leg.home, make_gait(leg, 0.1, 0.04, 1.0))
    foot = load_path_csv(ROOT / "config/paths/leg_foot_path.csv", leg)
    plan_path(leg, leg.home, foot, 0.1)
    plan_movel(leg, leg.home, leg.fk(leg.home)[:3, 3] + np.array([0.0, 0.0, 0.02]), 0.05)
    assert _signatures() == before
