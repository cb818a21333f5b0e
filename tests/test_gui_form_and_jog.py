"""Seeded property tests of the form's round trip and the jog goals, against the toolbox.

The form shows a pose rounded to 1 um and 0.0001 deg; typed back, it must
give the same pose within that rounding. A jog step must move the TCP by
exactly the step in the chosen frame, whatever the pose; a joint step stops at
the joint's soft limit.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from er50_gui.controllers import jog_goals as jog
from er50_gui.controllers import target_form
from errors import InputError
from units import rpy_to_matrix

SETTINGS = settings(derandomize=True, max_examples=200, deadline=None)
fractions = st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6)


def in_limits(model, u):
    u = np.asarray(u[: model.n])
    return model.limits[:, 0] + u * (model.limits[:, 1] - model.limits[:, 0])


@SETTINGS
@given(fractions)
def test_the_form_round_trips_a_pose_within_its_rounding(er50, u):
    q = in_limits(er50, u)
    tcp = np.asarray(er50.robot.fkine(q).A)  # the toolbox's FK, independent of the model's
    check = target_form.check_form(target_form.target_fields(er50),
                                   target_form.texts_from_pose(er50, tcp))
    assert check.ok, check.errors
    typed = target_form.target_from_values(er50, check.values)
    np.testing.assert_allclose(typed[:3, 3], tcp[:3, 3], atol=0.5e-6 + 1e-12)
    # 0.00005 deg on each angle: the rotation differs by less than 1e-6 rad per element.
    np.testing.assert_allclose(typed[:3, :3], tcp[:3, :3], atol=3e-6)


@SETTINGS
@given(fractions, st.sampled_from(jog.LINEAR_AXES + jog.ANGULAR_AXES),
       st.floats(-0.05, 0.05), st.sampled_from(list(jog.Frame)))
def test_a_tcp_step_is_exact_in_its_frame(er50, u, axis, step, frame):
    q = in_limits(er50, u)
    tcp = np.asarray(er50.robot.fkine(q).A)
    goal = jog.tcp_goal(er50, q, axis, step, frame)
    if axis in jog.LINEAR_AXES:
        unit = np.eye(3)[jog.LINEAR_AXES.index(axis)]
        direction = tcp[:3, :3] @ unit if frame is jog.Frame.TOOL else unit
        np.testing.assert_allclose(goal[:3, 3] - tcp[:3, 3], step * direction, atol=1e-12)
        np.testing.assert_allclose(goal[:3, :3], tcp[:3, :3], atol=1e-12)
    else:
        rpy = np.zeros(3)
        rpy[jog.ANGULAR_AXES.index(axis)] = step
        turn = rpy_to_matrix(rpy)
        expected = tcp[:3, :3] @ turn if frame is jog.Frame.TOOL else turn @ tcp[:3, :3]
        np.testing.assert_allclose(goal[:3, :3], expected, atol=1e-12)
        np.testing.assert_allclose(goal[:3, 3], tcp[:3, 3], atol=1e-12)  # turns about the TCP


@SETTINGS
@given(fractions, st.integers(0, 2), st.floats(-1.0, 1.0))
def test_a_joint_step_stops_at_the_soft_limit(leg, u, joint, step):
    q = in_limits(leg, u)
    lower, upper = leg.limits[joint]
    try:
        goal, stopped = jog.joint_goal(leg, q, joint, step)
    except InputError as exc:  # already at that end: nothing to move
        assert (step > 0 and q[joint] == upper) or (step < 0 and q[joint] == lower)
        assert "is at the end of its range" in str(exc)
    else:
        assert lower <= goal[joint] <= upper
        assert stopped == (not lower <= q[joint] + step <= upper)
        expected = min(max(q[joint] + step, lower), upper)
        assert goal[joint] == expected
        np.testing.assert_array_equal(np.delete(goal, joint), np.delete(q, joint))
