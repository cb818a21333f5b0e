"""The sim's drives and its flange force/torque sensor, in real PyBullet.

The sensor is checked against the force the test applies (PyBullet's
``applyExternalForce`` through the sim's simulated hand), rotated into the
flange frame by the model's FK (not PyBullet's), and its torque against
r x F computed by hand from the point the force is applied at.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinematics.urdf_export import HAND_PUSH_N, downstream_reach, urdf_text
from outputs import make_output

PERIOD_S = 0.01


@pytest.fixture
def sim(er50):
    output = make_output("sim", er50, check_collisions=False)
    yield output
    output.close()


def hold(sim, q, seconds: float, start_s: float = 0.0) -> float:
    """Send q every period for ``seconds`` (the physics steps, the drives hold); the end time."""
    t = start_s
    for _ in range(round(seconds / PERIOD_S)):
        t += PERIOD_S
        sim.send(t, q)
    return t


def flange_rotation(model, q) -> np.ndarray:
    """World -> flange rotation from the model's FK: the TCP's, less the tool's."""
    return model.fk(q)[:3, :3] @ model.spec.tool[:3, :3].T


# A pose away from home too: the wrist turned, the flange not pointing down.
POSES_DEG = [None, [40, -20, 150, 60, -45, 30]]


@pytest.mark.parametrize("pose_deg", POSES_DEG)
def test_the_sensor_reads_zero_at_rest(sim, er50, pose_deg):
    q = er50.home if pose_deg is None else np.radians(pose_deg)
    sim.open(start_q=q)
    hold(sim, q, 0.3)
    reading = sim.wrench()
    # The tool's weight (2 g here, 0.02 N) is taken off; what remains is the solver's residual.
    assert np.abs(reading.force_n).max() < 1e-3
    assert np.abs(reading.torque_nm).max() < 1e-4
    assert reading.time_s == pytest.approx(0.3)


@pytest.mark.parametrize("pose_deg", POSES_DEG)
@pytest.mark.parametrize(("force_n", "offset_m"), [
    ([60.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([0.0, -40.0, 25.0], [0.0, 0.0, 0.0]),
    ([20.0, 30.0, -50.0], [0.05, -0.02, 0.1]),  # off the TCP: a torque too
])
def test_the_sensor_reads_the_applied_force(sim, er50, pose_deg, force_n, offset_m):
    q = er50.home if pose_deg is None else np.radians(pose_deg)
    sim.open(start_q=q)
    t = hold(sim, q, 0.1)
    sim.set_hand_force(force_n, offset_m)
    hold(sim, q, 0.2, t)
    reading = sim.wrench()
    rotation = flange_rotation(er50, sim.measured_q())
    tcp_in_flange = er50.spec.tool  # flange -> TCP
    point = tcp_in_flange[:3, :3] @ np.array(offset_m) + tcp_in_flange[:3, 3]
    expected_force = rotation.T @ np.array(force_n)
    expected_torque = np.cross(point, expected_force)
    # Tolerance: the drives hold the flange within 0.01 deg (below), so R is right to
    # 2e-4 rad, i.e. 2e-4 |F| < 0.02 N; the flange and tool0 (2 g) accelerating while the
    # arm settles read as m a < 1e-3 N. 0.5 % of |F| + 0.01 N bounds both.
    tolerance = 0.005 * np.linalg.norm(force_n) + 0.01
    np.testing.assert_allclose(reading.force_n, expected_force, atol=tolerance)
    np.testing.assert_allclose(reading.torque_nm, expected_torque,
                               atol=tolerance * max(np.linalg.norm(point), 0.01))
    sim.set_hand_force(None)
    hold(sim, q, 0.1, t + 0.2)
    assert np.abs(sim.wrench().force_n).max() < 1e-3  # released: zero again


@pytest.mark.parametrize("direction", [
    [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0],
    "twist",  # on the wrist's housing, tangential: the last axis turned by the hand
])
def test_the_drives_hold_the_arm_against_a_hand_push(sim, er50, direction):
    sim.open()
    q = er50.home
    t = hold(sim, q, 0.1)
    if direction == "twist":
        radius = downstream_reach(er50.spec)[-1]  # the widest housing's radius (reach 0)
        force, offset = er50.fk(q)[:3, :3] @ [0.0, HAND_PUSH_N, 0.0], [radius, 0.0, 0.0]
    else:
        force, offset = HAND_PUSH_N * np.array(direction), [0.0, 0.0, 0.0]
    sim.set_hand_force(force, offset)
    hold(sim, q, 0.5, t)
    # Position control within its efforts: the push moves no joint measurably
    # (with joint_6's old 5 N m, the twist turned it by degrees).
    assert np.degrees(np.abs(sim.measured_q() - q)).max() < 0.01
    assert math.isclose(sim.wrench().force_magnitude_n, HAND_PUSH_N, rel_tol=0.01)


def heavy_tool_urdf(er50, path):
    """The ER50's URDF with a 1 kg flange (its centre 30 mm off the axis) and a 2.5 kg tool0
    (its centre 50 mm aside and 100 mm out): loads whose weight and moment must come off."""
    text = urdf_text(er50.spec)
    token = ('<origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="0.001"/>\n'
             '      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>')
    assert text.count(token) == 2
    loads = [('<origin xyz="0 0.03 0.02" rpy="0 0 0"/>\n      <mass value="1.0"/>\n'
              '      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>'),
             ('<origin xyz="0.05 0 0.1" rpy="0 0 0"/>\n      <mass value="2.5"/>\n'
              '      <inertia ixx="4e-3" ixy="0" ixz="0" iyy="4e-3" iyz="0" izz="2e-3"/>')]
    for load in loads:
        text = text.replace(token, load, 1)
    path.write_text(text)
    return path


@pytest.mark.parametrize("pose_deg", POSES_DEG)
def test_a_heavy_tool_is_compensated_and_a_force_on_it_read(er50, tmp_path, pose_deg):
    urdf = heavy_tool_urdf(er50, tmp_path / "heavy.urdf")
    sim = make_output("sim", er50, urdf=urdf, check_collisions=False)
    try:
        q = er50.home if pose_deg is None else np.radians(pose_deg)
        sim.open(start_q=q)
        t = hold(sim, q, 0.3)
        rest = sim.wrench()
        # 3.5 kg weigh 34 N and their moment about the flange is up to 2.7 N m: gone, to the
        # solver's residual and the drives' hold (0.01 deg of R: 34 N x 2e-4 = 0.007 N).
        assert np.abs(rest.force_n).max() < 0.02
        assert np.abs(rest.torque_nm).max() < 0.005
        force, offset = np.array([30.0, -20.0, 40.0]), np.array([0.0, 0.02, 0.05])
        sim.set_hand_force(force, offset)
        hold(sim, q, 0.2, t)
        reading = sim.wrench()
        rotation = flange_rotation(er50, sim.measured_q())
        expected = rotation.T @ force
        np.testing.assert_allclose(reading.force_n, expected, atol=0.005 * 54 + 0.02)
        np.testing.assert_allclose(reading.torque_nm, np.cross(offset, expected), atol=0.01)
    finally:
        sim.close()
