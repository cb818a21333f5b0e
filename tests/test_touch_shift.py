"""The shift math of ``wobj W shift``: known corrections recovered from simulated touches.

The found points are made here independently of the solver: each search's line is
intersected with the face of the moved part (a plane turned by R and moved by t), as a
ray cast would; the solver must give back (R, t) to 1e-9."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from programs.touch_shift import ShiftError, ShiftKind, Touch, shift_of

X, Y, Z = np.eye(3)
# Searches square to the faces of a part whose corner is W's origin (x, y >= 0, top at z = 0):
# (direction, nominal contact) [m]. The 3-2-1 pattern: top, the x = 0 face, the y = 0 face.
TOP = [(-Z, np.array(p)) for p in ((0.05, 0.05, 0), (0.25, 0.05, 0), (0.05, 0.15, 0))]
FRONT = [(X, np.array(p)) for p in ((0, 0.03, -0.005), (0, 0.17, -0.005))]
SIDE = [(Y, np.array((0.1, 0, -0.005)))]
PATTERNS = {
    ShiftKind.ALONG: TOP[:1],
    ShiftKind.PLANE: FRONT[:1] + SIDE,
    ShiftKind.TRANSLATION: TOP[:1] + FRONT[:1] + SIDE,
    ShiftKind.TRANSLATION_YAW: TOP[:1] + FRONT + SIDE,
    ShiftKind.POSE: TOP + FRONT + SIDE,
}


def touched(pattern, correction):
    """Touches of the moved part: each search starts 10 mm before its nominal contact."""
    rotation, t = correction[:3, :3], correction[:3, 3]
    out = []
    for i, (d, nominal) in enumerate(pattern):
        start = nominal - 0.01 * d
        normal, on_face = rotation @ d, rotation @ nominal + t
        along = normal @ (on_face - start) / (normal @ d)
        out.append(Touch(f"s{i}", d, nominal, start + along * d))
    return out


def transform(rotvec, t):
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    out[:3, 3] = t
    return out


mm = st.floats(-10e-3, 10e-3)
small_angle = st.floats(-np.radians(5), np.radians(5))


@settings(max_examples=60, deadline=None, database=None, derandomize=True)
@given(t=st.tuples(mm, mm, mm), yaw=small_angle, tilt=st.tuples(small_angle, small_angle))
def test_known_corrections_are_recovered_exactly(t, yaw, tilt):
    t = np.array(t)
    cases = {ShiftKind.TRANSLATION: transform([0, 0, 0], t),
             ShiftKind.TRANSLATION_YAW: transform([0, 0, yaw], t),
             ShiftKind.POSE: transform([tilt[0], tilt[1], yaw], t)}
    for kind, correction in cases.items():
        shift = shift_of(touched(PATTERNS[kind], correction))
        assert shift.kind is kind
        np.testing.assert_allclose(shift.correction, correction, atol=1e-9, rtol=0)
        assert shift.residual_m < 1e-12


@settings(max_examples=40, deadline=None, database=None, derandomize=True)
@given(t=st.tuples(mm, mm, mm))
def test_one_and_two_searches_shift_along_their_directions_only(t):
    t = np.array(t)
    one = shift_of(touched(PATTERNS[ShiftKind.ALONG], transform([0, 0, 0], t)))
    np.testing.assert_allclose(one.correction[:3, 3], [0, 0, t[2]], atol=1e-12)
    two = shift_of(touched(PATTERNS[ShiftKind.PLANE], transform([0, 0, 0], t)))
    np.testing.assert_allclose(two.correction[:3, 3], [t[0], t[1], 0], atol=1e-12)
    np.testing.assert_allclose(two.correction[:3, :3], np.eye(3), atol=0)


def test_the_message_says_the_shift_in_mm_and_the_turn_in_degrees():
    shift = shift_of(touched(PATTERNS[ShiftKind.TRANSLATION_YAW],
                             transform([0, 0, np.radians(2)], [0.003, -0.004, 0.002])))
    assert shift.message == ("shifted by (3.000, -4.000, 2.000) mm and turned 2.000 deg "
                             "(translation and yaw)")


@pytest.mark.parametrize("pattern, problem", [
    ([(X, np.zeros(3)), (-X, np.array([0, 0.1, 0]))], "their directions are parallel"),
    ([(X, np.zeros(3)), (Y, np.zeros(3)), ((X + Y) / np.sqrt(2), np.zeros(3))],
     "their directions lie in one plane"),
    (TOP[:1] + FRONT[:1] + SIDE + [(X, FRONT[0][1] + [0, 0, -0.002])],
     "no two searches go along one horizontal direction at different points"),
    (TOP[:1] * 2 + FRONT + SIDE + FRONT[:1], "named twice"),
    (TOP + FRONT, "5 searches"),
])
def test_sets_that_do_not_determine_the_shift_are_refused(pattern, problem):
    touches = [Touch(f"s{i}", d, p, p) for i, (d, p) in enumerate(pattern)]
    if problem == "named twice":
        touches[1] = Touch("s0", *pattern[1], pattern[1][1])
    with pytest.raises(ShiftError, match=problem) as error:
        shift_of(touches)
    assert "1: the shift along its direction" in str(error.value)
