"""The flat geometry of a spherical-wrist or 3R chain held as today's MDH tuple
(cos alpha, sin alpha, a, d, placed point, pre^-1, post^-1): for callers that build such a
tuple themselves (the redundancy sweep's inner chain)."""

from __future__ import annotations

import numpy as np

from kinematics.analytic import classes
from kinematics.chain import MdhChain

_prepared: dict[int, tuple[tuple, np.ndarray]] = {}


def geometry_of(geometry: tuple, case: int, ranges) -> np.ndarray:
    """The flat geometry (:mod:`kinematics.analytic.layout`), built once per tuple."""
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
