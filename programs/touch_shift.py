"""A work object corrected by touch searches: ``wobj W shift NAME [NAME2 ...]``.

Each search went from a start along a direction ``d`` (a unit vector) and touched the
part: ``found`` is the TCP where the wire touched the real part, ``nominal`` where it
would have touched the part at its nominal pose (the same search in the planner's model).
A search is made square to a face of the part (within programs.touch.MAX_OBLIQUE_DEG),
so the nominal face (as the wire's tip meets it) is the plane through ``nominal`` with
normal ``d``: the taught face's own normal where the nominal search met it (programs.resolve
passes it as ``direction``), else the search's direction. The correction ``C = (R, t)``
in W's frame moves the nominal part onto the real one (``W_new = W @ C``); a found point
lies on the moved face::

    (R d_i) . (found_i - t) = d_i . nominal_i          (one equation a search)

What a set of searches determines (docs/weld-programs.md, "Touch sensing"):

=======  ==========================================================================
count    determines
=======  ==========================================================================
1        the shift along its direction
2        the shift in the plane of their directions (not parallel)
3        the shift in x, y and z (directions not in one plane)
4        the shift and the rotation about W's z: three as above and a fourth along
         one of the horizontal directions again, at another point of that face
6        the whole pose, the 3-2-1 pattern: three on one face (not on a line), two on
         a second face (apart along it), one on a third
=======  ==========================================================================

The equations are solved by Newton's method over just those unknowns (exact for a
translation, quadratic otherwise: to round-off in a few steps); a set whose
equations do not fix them (parallel directions, points on a line, a name twice) is
refused with what is allowed.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from errors import InputError

# The Jacobian's reciprocal condition number below which a set of searches is taken as
# not determining its unknowns (parallel directions, three points on a line).
MIN_CONDITION = 1e-6
MAX_ITERATIONS = 30
TOLERANCE_M = 1e-13
# A shift whose equations leave more than this [m] has not converged (no rigid motion of
# the part puts every found point on its face): refused at its line (programs.resolve).
MAX_RESIDUAL_M = 1e-6

PATTERNS = ("1: the shift along its direction; 2: in the plane of two directions that are not "
            "parallel; 3: in x, y and z (directions not in one plane); 4: with the rotation "
            "about z (three as for 3, a fourth along one of the horizontal directions again "
            "at another point of its face); 6: the whole pose (3-2-1: three on one face not "
            "on a line, two on a second face apart, one on a third)")


class ShiftKind(enum.Enum):
    ALONG = 1  # along one direction
    PLANE = 2  # in the plane of two
    TRANSLATION = 3
    TRANSLATION_YAW = 4  # and the rotation about the work object's z
    POSE = 6


class ShiftError(InputError):
    """A set of searches that does not determine the correction asked for."""

    def __init__(self, found: str, allowed: str = PATTERNS):
        super().__init__(f"{found}; allowed {allowed}")
        self.found, self.allowed = found, allowed


@dataclass(frozen=True)
class Touch:
    """One search's result, in the work object's (nominal) frame [m]."""

    name: str
    direction: np.ndarray  # (3,) unit
    nominal: np.ndarray  # (3,) the TCP where the nominal part is touched
    found: np.ndarray  # (3,) the TCP where the real part was touched


@dataclass(frozen=True)
class Shift:
    kind: ShiftKind
    correction: np.ndarray  # (4, 4) in W's frame: W_new = W @ correction
    residual_m: float  # the largest |equation| left

    @property
    def message(self) -> str:
        t = self.correction[:3, 3] * 1000
        angle = np.degrees(Rotation.from_matrix(self.correction[:3, :3]).magnitude())
        return (f"shifted by ({t[0]:.3f}, {t[1]:.3f}, {t[2]:.3f}) mm and turned "
                f"{angle:.3f} deg ({self.kind.name.lower().replace('_', ' and ')})")


def shift_of(touches) -> Shift:
    """The correction a set of searches determines (see the module docstring)."""
    touches = list(touches)
    names = [t.name for t in touches]
    twice = next((n for i, n in enumerate(names) if n in names[:i]), None)
    if twice is not None:
        raise ShiftError(f"search {twice} named twice", f"each search once ({PATTERNS})")
    if len(touches) not in (1, 2, 3, 4, 6):
        raise ShiftError(f"{len(touches)} searches")
    kind = ShiftKind(len(touches))
    d = np.array([t.direction for t in touches], dtype=float)
    d /= np.linalg.norm(d, axis=1)[:, None]
    nominal = np.array([t.nominal for t in touches], dtype=float)
    found = np.array([t.found for t in touches], dtype=float)
    # The unknowns: translation along a basis, rotation about a basis.
    if kind is ShiftKind.ALONG:
        moves, turns = d[:1].T, np.zeros((3, 0))
    elif kind is ShiftKind.PLANE:
        moves, turns = d.T, np.zeros((3, 0))
    else:
        moves = np.eye(3)
        turns = {ShiftKind.TRANSLATION: np.zeros((3, 0)),
                 ShiftKind.TRANSLATION_YAW: np.array([[0.0], [0.0], [1.0]]),
                 ShiftKind.POSE: np.eye(3)}[kind]
    rotation, t = np.eye(3), np.zeros(3)
    jacobian = _jacobian(d, nominal, rotation, t, moves, turns)  # at the nominal: the design
    singular = np.linalg.svd(jacobian, compute_uv=False)
    if singular[-1] < MIN_CONDITION * max(singular[0], 1e-12):
        raise ShiftError(f"{len(touches)} searches ({', '.join(names)}) that do not "
                         f"determine {_what(kind)}: {_why(kind)}")
    for _ in range(MAX_ITERATIONS):
        residual = _residual(d, nominal, found, rotation, t)
        if not np.abs(residual).max() >= TOLERANCE_M:  # converged, or not finite
            break
        try:
            step = np.linalg.solve(_jacobian(d, found, rotation, t, moves, turns), -residual)
        except np.linalg.LinAlgError:
            break  # singular on the way: the residual left says it did not converge
        t = t + moves @ step[:moves.shape[1]]
        rotation = Rotation.from_rotvec(turns @ step[moves.shape[1]:]).as_matrix() @ rotation
    residual = _residual(d, nominal, found, rotation, t)
    correction = np.eye(4)
    correction[:3, :3], correction[:3, 3] = rotation, t
    left = float(np.abs(residual).max())
    return Shift(kind, correction, left if np.isfinite(left) else float("inf"))


def _residual(d, nominal, found, rotation, t) -> np.ndarray:
    return np.einsum("ij,ij->i", d @ rotation.T, found - t) - np.einsum("ij,ij->i", d, nominal)


def _jacobian(d, points, rotation, t, moves, turns) -> np.ndarray:
    """d residual / d (translation along ``moves``, rotation about ``turns``, applied on
    the left of R)."""
    turned = d @ rotation.T
    return np.hstack([-turned @ moves, np.cross(turned, points - t) @ turns])


def _what(kind: ShiftKind) -> str:
    return {ShiftKind.ALONG: "a shift", ShiftKind.PLANE: "a shift in two axes",
            ShiftKind.TRANSLATION: "a shift in three axes",
            ShiftKind.TRANSLATION_YAW: "a shift and the rotation about z",
            ShiftKind.POSE: "a whole pose"}[kind]


def _why(kind: ShiftKind) -> str:
    return {ShiftKind.ALONG: "its direction is zero",
            ShiftKind.PLANE: "their directions are parallel",
            ShiftKind.TRANSLATION: "their directions lie in one plane",
            ShiftKind.TRANSLATION_YAW: "no two searches go along one horizontal direction at "
                                       "different points, or the rest lie in one plane",
            ShiftKind.POSE: "they are not three on a face, two on another and one on a third"
            }[kind]
