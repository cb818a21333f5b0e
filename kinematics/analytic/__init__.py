"""Closed-form inverse kinematics with every branch, derived from a robot's joint axes.

* :mod:`.classes`: which closed form a chain has (spherical wrist, spherical base,
  three parallel axes, a 3R positioning chain), from its axes as lines; the flat
  geometry the kernels read (:mod:`.layout`).
* :mod:`.roots`: sinusoids and degree-2 trigonometric polynomials.
* :mod:`.position`: three joints placing a point (Craig 4.7), :mod:`.wrist`: the
  spherical wrist on top of it, :mod:`.three_parallel`: the UR class (IK-Geo's
  subproblems 1, 3, 4 and 6).
* :mod:`.batch`: one pose or a batch, checked against FK, expanded into the joint ranges.
* :mod:`.numbers`, :mod:`.position_chain`: the constants and the 3R chain's data, without
  numba; the kernels (and numba) are imported at their first use here.

``prepare(H, P)`` / ``solve_prepared`` are the product-of-exponentials face for
callers that hold a chain as joint axes and offsets (see :mod:`.classes`).
"""

from __future__ import annotations

import importlib

import numpy as np

from kinematics.analytic.classes import (
    ChainClass,
    Lines,
    PreparedChain,
    classify,
    classify_lines,
    lines_of_mdh,
    lines_of_poe,
    lines_to_mdh,
    prepare,
    prepare_lines,
    reversed_lines,
    why_not,
)
from kinematics.analytic.numbers import (
    DOMAIN_EPS,
    ELBOW_DOWN,
    FREE_AXIS_EPS,
    GEOMETRY_EPS,
    MAX_ARM_SOLUTIONS,
    MAX_POSITION_SOLUTIONS,
    SHOULDER_BACK,
    WRIST_FLIP,
)
from kinematics.analytic.position_chain import (
    PositionCase,
    PositionChain,
    classify_position_chain,
)

# The compiled kernels, imported at their first use: importing them imports numba (a
# third of a second and 60-130 MB), which a solve through the C export never needs.
_KERNELS = {
    "PARALLEL_FROM": "batch", "fk_misses": "batch", "make_scratch": "batch",
    "solve_batch": "batch", "solve_chain": "batch", "solve_packed": "batch",
    "solve_pose": "batch", "solve_raw": "batch", "solve_single": "batch",
    "solve_position": "position", "solve_arm": "wrist",
}
_SUBMODULES = ("batch", "position", "roots", "three_parallel", "wrist")

__all__ = [
    "DOMAIN_EPS", "ELBOW_DOWN", "FREE_AXIS_EPS", "GEOMETRY_EPS", "MAX_ARM_SOLUTIONS",
    "MAX_POSITION_SOLUTIONS", "PARALLEL_FROM", "SHOULDER_BACK", "WRIST_FLIP", "ChainClass",
    "Lines", "PositionCase", "PositionChain", "PreparedChain", "classify", "classify_lines",
    "classify_position_chain", "fk_misses", "lines_of_mdh", "lines_of_poe", "lines_to_mdh",
    "make_scratch", "prepare", "prepare_lines", "reversed_lines", "solve_arm", "solve_batch",
    "solve_chain", "solve_pose", "solve_packed", "solve_position", "solve_prepared", "solve_raw",
    "solve_single", "why_not",
]


def __getattr__(name: str):
    """A kernel (or a kernel module) on first use (PEP 562)."""
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _KERNELS:
        value = getattr(importlib.import_module(f"{__name__}.{_KERNELS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def solve_prepared(chain: PreparedChain, target, ref=None) -> tuple[np.ndarray, int]:
    """Every branch of a prepared chain at one (4, 4) target, no joint limits:
    (q (8, n) with rows [:count] valid [rad], count)."""
    n = int(chain.geometry[3])
    q = np.full((8, n), np.nan)
    labels = np.zeros(8, np.int64)
    ref = np.zeros(n) if ref is None else np.asarray(ref, float)
    count = __getattr__("solve_raw")(chain.geometry, np.ascontiguousarray(target, dtype=float),
                                     ref, q, labels)
    return q, int(count)
