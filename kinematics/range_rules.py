"""Whole turns of revolute joints: the constants and the bound that the range expansion
(:mod:`kinematics.joint_ranges`, compiled) and its callers share. Plain numpy: a caller
reads them without importing numba."""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi
TURNS_PER_RAD = 1.0 / TWO_PI  # a product is cheaper than a division; the slack covers the ulp
# A value this far past a limit is rounding, not a violation; it is clipped.
LIMIT_SLACK_RAD = 1e-9
# Solutions closer than this (max over joints) are one configuration.
DUPLICATE_RAD = 1e-6
# The one rule that bounds a listing of IK solutions (ik_all, IKResult.solutions, the window's
# list; the C export shares it): at most this many solutions of one pose, every distinct
# configuration's nearest equivalent first, the rest counted as left out. 512 is what the
# ranges allowed before they were unbounded (64 equivalents of 8 branches), and all of a
# UR5's with its real ranges.
MAX_LISTED_SOLUTIONS = 512


def equivalents_bound(lower, upper, on_limits: bool = True) -> int:
    """How many 2*pi-equivalents of one solution can lie in the ranges at most.

    A range exactly one turn wide (J4 of the ER50, -180..180 deg) holds two
    equivalents only for an angle on its limits; ``on_limits`` False leaves
    that case out, which bounds the generic solution.
    """
    slack = 2 * LIMIT_SLACK_RAD if on_limits else -2 * LIMIT_SLACK_RAD
    widths = np.asarray(upper) - np.asarray(lower) + slack
    return int(np.prod(np.floor(widths / TWO_PI) + 1))
