"""Constant contact force along a MoveL, in real PyBullet, on a compliant plate.

The robot's URDF gets a probe: a 5 mm sphere on tool0 (beyond the flange's
force/torque sensor; the generated tool0 has no shape). The plate is a scene part
with ``compliance`` (outputs/scene.py: PyBullet's contactStiffness 1e5 N/m,
contactDamping 2e3 N s/m): 50 N presses it 0.5 mm. The force is checked against
PyBullet's contact points' normal forces (the contact solver's, not the joint sensor
the law reads). The streams run on a virtual clock (the simulation steps its physics
per sample whatever the clock).
"""

from __future__ import annotations

import numpy as np
import pytest
from outputs_helpers import VirtualClock

from errors import InputError
from kinematics.urdf_export import urdf_text
from motion.contact_force import ContactForceLaw, ContactParams, ContactState
from outputs import make_output
from outputs.contact_force import TOLERANCE, ContactStatus, press_along
from outputs.pybullet.bullet import pybullet
from outputs.scene import parse_scene
from trajectory_planner import plan_movel

PROBE_RADIUS_M = 0.005
STIFFNESS_N_M = 1e5
FORCE_N = 50.0
START = np.array([1.5, -0.05, 0.5])  # the probe's centre, flange pointing down


@pytest.fixture
def make_probe_sim(er50, tmp_path):
    """A factory: the sim with the probe on tool0 and a compliant 400 mm plate, its top at
    ``top_z`` [m], from the scene file's ``compliance``; (output, the plate's body) once open."""
    probe = (f'  <link name="tool0">\n    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
             f'      <geometry><sphere radius="{PROBE_RADIUS_M}"/></geometry>\n    </collision>')
    urdf = tmp_path / "probe.urdf"
    urdf.write_text(urdf_text(er50.spec).replace('  <link name="tool0">', probe, 1))
    outputs = []

    def make(top_z: float):
        plate = {"name": "plate", "shape": "box", "size_mm": [400, 400, 40],
                 "xyz_mm": [1500, 0, top_z * 1000 - 20],
                 "compliance": {"stiffness_n_per_mm": STIFFNESS_N_M / 1000,
                                "damping_n_s_per_mm": 2}}
        scene = parse_scene({"floor_z_mm": None, "obstacles": [plate]}, "test: a plate")
        output = make_output("sim", er50, scene=scene, urdf=urdf, check_collisions=False)
        outputs.append(output)
        return output

    yield make
    for output in outputs:
        output.close()


def start_pose():
    pose = np.eye(4)
    pose[:3, :3] = np.diag([-1.0, 1.0, -1.0])  # Ry(180 deg): z down, joint_6 near 0
    pose[:3, 3] = START
    return pose


def test_the_force_is_held_within_10_percent_after_0_3_s_along_the_path(make_probe_sim, er50):
    pose = start_pose()
    q0 = er50.ik(pose, er50.home).q
    probe_sim = make_probe_sim(START[2] - PROBE_RADIUS_M)  # touching, no force yet
    probe_sim.open(start_q=q0)
    plate = probe_sim._bodies["plate"]
    goal = pose.copy()
    goal[:3, 3] += [0.0, 0.1, 0.0]  # 100 mm along the surface at 30 mm/s
    plan = plan_movel(er50, q0, goal, 0.03)
    assert plan.ok, plan.message
    trajectory = plan.trajectory
    contact = []

    def on_sample(k, t, q):
        points = pybullet.getContactPoints(probe_sim._robot.body, plate,
                                           physicsClientId=probe_sim._robot.client)
        contact.append((t, sum(p[9] for p in points)))

    clock = VirtualClock()
    result = press_along(probe_sim, er50, trajectory, FORCE_N, [0.0, 0.0, -1.0],
                         on_sample=on_sample, clock=clock, sleep=clock.sleep)
    assert result.status is ContactStatus.HELD, result.message
    assert result.settle_time_s <= 0.3
    times, solver = np.array(contact).T
    along = times <= trajectory.times[-1]  # then the samples at rest releasing the contact
    late = along & (times >= 0.3)
    assert np.all(np.abs(solver[late] - FORCE_N) <= TOLERANCE * FORCE_N)
    assert solver[-1] < 0.02 * FORCE_N  # released at the end, on the path again
    sensed = result.normal_force_n[result.times_s >= 0.3]
    assert np.all(np.abs(sensed - FORCE_N) <= TOLERANCE * FORCE_N)
    # Pressed in by F / k = 0.5 mm (the correction holds it there); the path followed.
    assert result.offset_m[-1] == pytest.approx(FORCE_N / STIFFNESS_N_M, rel=0.1)
    tcp = er50.fk(probe_sim.measured_q())
    np.testing.assert_allclose(tcp[:2, 3], goal[:2, 3], atol=5e-4)


def test_no_contact_within_the_correction_is_said(make_probe_sim, er50):
    pose = start_pose()
    q0 = er50.ik(pose, er50.home).q
    probe_sim = make_probe_sim(START[2] - PROBE_RADIUS_M - 0.03)  # 30 mm below: beyond 20 mm
    probe_sim.open(start_q=q0)
    goal = pose.copy()
    goal[:3, 3] += [0.0, 0.02, 0.0]
    trajectory = plan_movel(er50, q0, goal, 0.03).trajectory
    clock = VirtualClock()
    result = press_along(probe_sim, er50, trajectory, FORCE_N, [0.0, 0.0, -1.0],
                         clock=clock, sleep=clock.sleep)
    assert result.status is ContactStatus.NO_CONTACT, result.message
    assert result.offset_m.max() <= ContactParams().max_offset_m
    assert "never reached" in result.message


@pytest.mark.parametrize(("force", "direction", "match"), [
    (0.0, [0, 0, -1], "contact force"), (50.0, [0, 0, 0], "dir"), (2000.0, [0, 0, 1], "500"),
    (0.5, [0, 0, 1], "1 <= force"),
])
def test_bad_settings_are_refused(force, direction, match):
    with pytest.raises(InputError, match=match):
        ContactForceLaw(force, direction, 0.01)


def test_the_law_keeps_its_offset_speed_and_acceleration_bounds_and_releases_to_zero():
    """No contact (0 N): the offset runs to its bound at F / D = 5 mm/s (speed bound 50 mm/s
    not reached), reaching it LOST; a contact pushing back harder than the set force takes it
    back; the release returns to exactly zero. Every step within the bounds: |s| <= max,
    |ds/dt| <= max_speed, |d2s/dt2| <= max_accel (second differences over dt^2)."""
    params = ContactParams(max_offset_m=0.003)
    law = ContactForceLaw(FORCE_N, [0, 0, -1], 0.01, params)
    offsets, states = [0.0], []
    for force in [0.0] * 80:
        states.append(law.step(force))
        offsets.append(law.offset_m)
    assert states[0] is ContactState.APPROACHING and states[-1] is ContactState.LOST
    assert law.offset_m == pytest.approx(0.003)
    assert (offsets[10] - offsets[9]) / 0.01 == pytest.approx(FORCE_N / params.damping_n_s_m)
    for force in [80.0] * 20:  # pressed harder than 50 N: back off, in contact
        assert law.step(force) is ContactState.PRESSING
        offsets.append(law.offset_m)
    while law.release():
        offsets.append(law.offset_m)
    assert law.offset_m == 0.0 and law.speed_m_s == 0.0
    s = np.array(offsets + [0.0])
    assert np.abs(s).max() <= params.max_offset_m
    assert np.abs(np.diff(s)).max() / 0.01 <= params.max_speed_m_s + 1e-12
    assert np.abs(np.diff(s, 2)).max() / 0.01 ** 2 <= params.max_accel_m_s2 + 1e-9


def test_the_law_brakes_before_its_bound_at_full_speed():
    """500 N with no contact: the approach at the 50 mm/s bound brakes in time, so even
    stopping at the 3 mm bound keeps the acceleration within 2 m/s^2."""
    params = ContactParams(max_offset_m=0.003)
    law = ContactForceLaw(500.0, [0, 0, -1], 0.01, params)
    offsets = [0.0, 0.0]
    for _ in range(60):
        law.step(0.0)
        offsets.append(law.offset_m)
    s = np.array(offsets + [offsets[-1]])
    assert law.offset_m == pytest.approx(0.003, abs=1e-9)
    assert np.abs(np.diff(s)).max() / 0.01 <= params.max_speed_m_s + 1e-12
    assert np.abs(np.diff(s, 2)).max() / 0.01 ** 2 <= params.max_accel_m_s2 + 1e-9
