"""The closed forms' numbers that their callers read: tolerances, counts, label bits.

Kept apart from the compiled kernels (:mod:`.roots`, :mod:`.position`, :mod:`.wrist`
use them as constants), so that a caller reads them without importing numba: a
one-shot CLI solve through the C export imports no kernel module at all.
"""

from __future__ import annotations

# Structural tolerance on geometry (m or unitless sines).
GEOMETRY_EPS = 1e-9
# Relative tolerance for accepting a square root / arccos argument just outside
# its domain (a target on the workspace boundary, up to rounding).
DOMAIN_EPS = 1e-10
# Distance below which an axis is taken to pass through the target (the angle
# about it is then free and taken from the reference configuration).
FREE_AXIS_EPS = 1e-10

# Branches of the 3R positioning chain (:mod:`.position`) and of a 6R arm (:mod:`.wrist`).
MAX_POSITION_SOLUTIONS = 4
MAX_ARM_SOLUTIONS = 8
# Label bits: shoulder "back", elbow "down" (:mod:`.position`), wrist "flip" (:mod:`.wrist`).
SHOULDER_BACK = 1
ELBOW_DOWN = 2
WRIST_FLIP = 4
