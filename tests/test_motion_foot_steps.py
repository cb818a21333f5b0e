"""The leg's step generator: the foot's path by construction, then planned within the limits."""

import numpy as np
import pytest

from errors import InputError
from programs.foot_steps import StepGait, make_gait, plan_steps, step_waypoints

LENGTH, HEIGHT, DURATION = 0.1, 0.04, 1.0


@pytest.fixture(scope="module")
def gait(leg):
    return make_gait(leg, LENGTH, HEIGHT, DURATION, steps=2)


def test_timeline(gait):
    # Half a stance to the rear, 2 steps, half a stance back: 0.25 + 2 + 0.25 s.
    assert gait.total_s == pytest.approx(2.5)
    ends = gait.position_at(np.array([0.0, gait.total_s]))
    assert np.allclose(ends, gait.neutral_m, atol=1e-15)


def test_swing_lifts_and_places_the_foot_stance_pushes_back_on_the_ground(gait):
    neutral = gait.neutral_m
    start = gait.settle_s
    # Swing: from the rear end to the front end, peak lift in the middle.
    rear, peak, front = gait.position_at(np.array([start, start + 0.25, start + 0.5]))
    assert np.allclose(rear, neutral + [-LENGTH / 2, 0, 0])
    assert np.allclose(peak, neutral + [0, 0, HEIGHT])
    assert np.allclose(front, neutral + [LENGTH / 2, 0, 0])
    # Stance: on the ground, moving backwards only.
    times = np.linspace(start + 0.5, start + 1.0, 51)
    stance = gait.position_at(times)
    assert np.allclose(stance[:, 1:], neutral[1:], atol=1e-15)
    assert np.all(np.diff(stance[:, 0]) <= 1e-15)
    # Swing stays above the ground, at most the step height.
    swing = gait.position_at(np.linspace(start, start + 0.5, 51))
    assert np.all(swing[:, 2] >= neutral[2] - 1e-15)
    assert swing[:, 2].max() == pytest.approx(neutral[2] + HEIGHT)


def test_phases_meet_at_rest(gait):
    # Finite differences at every phase boundary: speed and acceleration vanish (to O(h)).
    h = 1e-5
    for boundary in gait.settle_s + np.array([0.0, 0.5, 1.0, 1.5, 2.0]):
        p = gait.position_at(boundary + np.array([-h, 0.0, h]))
        speed = np.linalg.norm(p[2] - p[0]) / (2 * h)
        accel = np.linalg.norm(p[2] - 2 * p[1] + p[0]) / h**2
        assert speed < 1e-6 and accel < 1e-2


def test_waypoints_follow_the_gait(leg, gait):
    points = step_waypoints(leg, LENGTH, HEIGHT, DURATION, steps=2)
    assert len(points) == 251
    assert np.allclose(points, gait.position_at(np.linspace(0, gait.total_s, 251)))


def test_planned_step_follows_the_foot_path_within_the_limits(leg, gait):
    result = plan_steps(leg, leg.home, gait)
    assert result.ok and not result.slowed
    trajectory = result.trajectory
    reached = np.array([leg.robot.fkine(q).t for q in trajectory.q])
    assert np.max(np.linalg.norm(reached - gait.position_at(trajectory.times), axis=1)) < 1e-9
    dt = 1 / trajectory.rate_hz
    step = np.diff(trajectory.q, axis=0) / dt
    assert np.all(np.abs(step) <= leg.max_speed)
    assert np.all(trajectory.qd[-1] == 0)


def test_a_step_too_fast_for_the_joints_is_played_slower(leg):
    quick = make_gait(leg, LENGTH, HEIGHT, 0.1)
    result = plan_steps(leg, leg.home, quick)
    assert result.ok and result.slowed and "slower" in result.message
    assert result.trajectory.duration > quick.total_s
    step = np.diff(result.trajectory.q, axis=0) * result.trajectory.rate_hz
    assert np.all(np.abs(step) <= leg.max_speed)


@pytest.mark.parametrize("kwargs, message", [
    ({"length_m": 0.0}, "step length"), ({"height_m": -0.01}, "step height"),
    ({"duration_s": 0.0}, "duration"), ({"steps": 0}, "steps"),
    ({"swing_fraction": 1.0}, "swing fraction"),
    ({"steps": 1000, "duration_s": 10.0}, "1000 steps of 10 s take .* allowed at most 3600 s"),
])
def test_bad_gaits(kwargs, message):
    values = {"neutral_m": np.zeros(3), "length_m": LENGTH, "height_m": HEIGHT,
              "duration_s": DURATION, **kwargs}
    with pytest.raises(InputError, match=message):
        StepGait(**values)


def test_the_gait_starts_where_the_foot_is(leg, gait):
    with pytest.raises(InputError, match="must start where the foot is"):
        plan_steps(leg, leg.home + 0.1, gait)
