"""Today's batch entry points (``arm_ik``, ``position_ik`` and their parallel twins) for
callers that still hold the MDH geometry tuple; they run the one driver,
:func:`kinematics.analytic.batch.solve_batch`, on the prepared chain built (once per
tuple) from it."""

from __future__ import annotations

import numba
import numpy as np

from kinematics.analytic import classes
from kinematics.analytic.batch import solve_batch
from kinematics.chain import MdhChain

_prepared: dict[int, tuple[tuple, np.ndarray]] = {}


def geometry_of(geometry: tuple, case: int, ranges) -> np.ndarray:
    """The flat geometry of an MDH tuple (cos alpha, sin alpha, a, d, point, pre^-1, post^-1)."""
    cached = _prepared.get(id(geometry))
    if cached is not None and cached[0] is geometry:
        return cached[1]
    ca, sa, a, d, _, pre_inv, post_inv = geometry
    chain = MdhChain(np.arctan2(sa, ca), np.asarray(a, float), np.asarray(d, float),
                     np.asarray(ranges[0], float), np.linalg.inv(pre_inv),
                     np.linalg.inv(post_inv))
    kind = classes.ChainClass.POSITION_3R if len(a) == 3 else classes.ChainClass.SPHERICAL_WRIST
    flat = classes._geometry(kind, chain, classes.lines_of_mdh(chain), chain.offset)
    _prepared[id(geometry)] = (geometry, flat)
    return flat


def _poses(points) -> np.ndarray:
    poses = np.zeros((len(points), 4, 4))
    poses[:, :3, 3] = points
    poses[:, 3, 3] = 1.0
    return poses


def arm_ik(geometry, case, flanges, ref, branch, ranges, respect_limits, capacity):
    return solve_batch(geometry_of(geometry, case, ranges), flanges, ref, branch, ranges,
                       respect_limits, capacity, 1)


def arm_ik_parallel(geometry, case, flanges, ref, branch, ranges, respect_limits, capacity,
                    chunks=None):
    chunks = 4 * numba.get_num_threads() if chunks is None else chunks
    return solve_batch(geometry_of(geometry, case, ranges), flanges, ref, branch, ranges,
                       respect_limits, capacity, chunks)


def position_ik(geometry, case, targets, ref, branch, ranges, respect_limits, capacity):
    return solve_batch(geometry_of(geometry, case, ranges), _poses(targets), ref, branch, ranges,
                       respect_limits, capacity, 1)


def position_ik_parallel(geometry, case, targets, ref, branch, ranges, respect_limits, capacity,
                         chunks=None):
    chunks = 4 * numba.get_num_threads() if chunks is None else chunks
    return solve_batch(geometry_of(geometry, case, ranges), _poses(targets), ref, branch, ranges,
                       respect_limits, capacity, chunks)
