"""``contact force=N dir=[..]`` ... ``contact off`` in weld programs on the sim output, in real
PyBullet: a 5 mm probe sphere on tool0 (as tests/test_contact_force.py's) pressed 50 N on a
scene's compliant plate (``compliance``: contactStiffness 1e5 N/m, contactDamping 2e3 N s/m)
along a 100 mm MoveL at 30 mm/s (the run is in real time). The force is PyBullet's contact points'
normal forces between the probe and the plate, independent of the flange sensor the law reads.
Pause and STOP while pressing decelerate along the path (every joint's second difference
within its limit, the TCP on its line) and release the contact at rest; the plate ending
beyond max_mm is a controlled stop that says why; bad lines say where."""

from __future__ import annotations

import numpy as np
import pytest
from cli_run import run_main

from errors import InputError
from kinematics.urdf_export import urdf_text
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.sim_output import SimOutput
from outputs.scene import Scene, parse_scene
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import EventKind, resolve
from programs.resume import rest_of_program
from programs.run_control import RunControl
from programs.runner import RecordingIO, run_program
from programs.syntax import ProgramError, parse_program

PROBE_RADIUS_M = 0.005
STIFFNESS_N_M = 1e5
FORCE_N = 50.0
START_MM = (1500.0, -50.0, 500.0)  # the probe's centre; the flange straight down
ORIENTATION = "180, 0, 180"  # Rz(180) Rx(180) = Ry(180): tool z down, joint_6 near 0
PERIOD_S = 0.01


def program_text(force=FORCE_N, max_mm=None, length_mm=100.0):
    x, y, z = START_MM
    bound = "" if max_mm is None else f" max_mm={max_mm:g}"
    return (f"movel p=[{x:g}, {y:g}, {z:g}, {ORIENTATION}] speed=30\n"
            f"contact force={force:g} dir=[0, 0, -1]{bound}\n"
            f"movel p=[{x:g}, {y + length_mm:g}, {z:g}, {ORIENTATION}] speed=30\n"
            "contact off\n")


@pytest.fixture
def probe_sim(er50, tmp_path):
    probe = (f'  <link name="tool0">\n    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
             f'      <geometry><sphere radius="{PROBE_RADIUS_M}"/></geometry>\n    </collision>')
    urdf = tmp_path / "probe.urdf"
    urdf.write_text(urdf_text(er50.spec).replace('  <link name="tool0">', probe, 1))
    # pace fast: the claims are the forces the physics gives along the path (times in
    # stream time) and a pause or a stop asked at a sample's count, not at a time
    output = SimOutput(er50, scene=Scene(None, (), "test: no floor"), urdf=urdf,
                       check_collisions=False, pace="fast")
    yield output
    output.close()


def plate_scene(y_end_m=0.2) -> Scene:
    """The plate's top touching the probe at the start, no force yet; it ends at y_end_m.
    Compliant from the scene file's ``compliance`` key (outputs/scene.py)."""
    y0 = -0.25
    top = START_MM[2] - PROBE_RADIUS_M * 1000
    plate = {"name": "plate", "shape": "box", "size_mm": [400, (y_end_m - y0) * 1000, 40],
             "xyz_mm": [1500, (y0 + y_end_m) / 2 * 1000, top - 20],
             "compliance": {"stiffness_n_per_mm": STIFFNESS_N_M / 1000,
                            "damping_n_s_per_mm": 2}}
    return parse_scene({"floor_z_mm": None, "obstacles": [plate]}, "test: a plate")


def run(er50, sim, text, plate_end_m=0.2, control=None, on_line_sample=None, say=None):
    """The program run on ``sim`` from its start pose: (result, samples, plate) with each
    sample's (line, joints, the plate's normal force [N]) as delivered; ``say(text, plate)``
    hears what the run says."""
    cell = parse_cell({}, "cell")
    program = resolve(parse_program(text, "press.weld"), "press.weld", er50, cell)
    x, y, z = np.array(START_MM) / 1000
    pose = np.eye(4)
    pose[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    pose[:3, 3] = [x, y, z]
    q0 = er50.ik(pose, er50.home).q
    plan = plan_program(er50, program, q0)
    assert plan.ok, plan.message
    sim.world = plate_scene(plate_end_m)  # the simulation's world, built on open
    sim.open(start_q=plan.start_q)
    plate = sim._bodies["plate"]
    samples = []

    def on_sample(line, q):
        points = pybullet.getContactPoints(sim._robot.body, plate,
                                           physicsClientId=sim._robot.client)
        samples.append((line, np.array(q), sum(p[9] for p in points)))
        if on_line_sample is not None:
            on_line_sample(line, len(samples))

    def replan(steps, point, q, fine=False):
        return plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)

    result = run_program(plan, er50, sim, RecordingIO(), program=program, on_sample=on_sample,
                         control=control, replan=replan,
                         say=(lambda text: None) if say is None else lambda text: say(text, plate))
    assert sim._correction is None  # the run's contact ended with it
    return result, samples, plate


def pressed(samples, line=3):
    """The samples of the pressed MoveL: (joints (N, n), forces (N,))."""
    rows = [(q, f) for ln, q, f in samples if ln == line]
    return np.array([q for q, _ in rows]), np.array([f for _, f in rows])


def plate_force(sim, plate) -> float:
    points = pybullet.getContactPoints(sim._robot.body, plate, physicsClientId=sim._robot.client)
    return sum(p[9] for p in points)


def assert_no_step(er50, q):
    """Every joint's second difference within its deceleration limit (as
    tests/test_controlled_stop.py's held_accelerations), the TCP's steps within 30 mm/s
    plus the correction's own 50 mm/s."""
    accel = np.abs(np.diff(q, 2, axis=0)) / PERIOD_S ** 2
    assert (accel / np.asarray(er50.max_decel)).max() <= 1.0
    tcp = er50.fk(q)[:, :3, 3]
    assert np.linalg.norm(np.diff(tcp, axis=0), axis=1).max() <= (0.03 + 0.05) * PERIOD_S


def assert_on_the_line(er50, q):
    """The TCP on the programmed line in x (across it; z holds the pressing offset)."""
    tcp = er50.fk(q)[:, :3, 3]
    assert np.abs(tcp[:, 0] - START_MM[0] / 1000).max() < 2e-4


def test_a_pressed_movel_holds_50_n_within_10_percent_after_0_3_s(er50, probe_sim):
    result, samples, plate = run(er50, probe_sim, program_text())
    assert result.status.value == "completed", result.message
    q, force = pressed(samples)
    duration = 0.1 / 0.03
    moving = slice(int(0.3 / PERIOD_S), int(duration / PERIOD_S))  # then the release at rest
    assert np.all(np.abs(force[moving] - FORCE_N) <= 0.1 * FORCE_N), force[moving]
    assert force[-1] < 0.02 * FORCE_N  # released at the end: on the path again
    assert plate_force(probe_sim, plate) < 0.02 * FORCE_N
    kinds = [(e.kind, e.value) for e in result.events if e.kind == "contact"]
    assert kinds == [("contact", 1), ("contact", 0)]
    tcp = er50.fk(q[-1])[:3, 3]
    np.testing.assert_allclose(tcp, np.array(START_MM) / 1000 + [0, 0.1, 0], atol=1e-6)
    assert_no_step(er50, q)


def test_a_pause_while_pressing_decelerates_releases_and_presses_again(er50, probe_sim):
    control = RunControl()
    at_pause = []

    def on_line_sample(line, count):
        if line == 3 and count == 150 and not at_pause:
            control.request_pause()

    def say(text, plate):
        if text.startswith("Paused"):
            at_pause.append(plate_force(probe_sim, plate))
            control.request_resume()

    result, samples, _ = run(er50, probe_sim, program_text(), control=control,
                             on_line_sample=on_line_sample, say=say)
    assert result.status.value == "completed", result.message
    assert len(result.pauses) == 1 and at_pause and at_pause[0] < 0.02 * FORCE_N
    q, force = pressed(samples)
    assert_no_step(er50, q)
    assert_on_the_line(er50, q)
    # pressing again after the resume: held to the end of the path
    assert np.abs(force[-int(1.0 / PERIOD_S):-int(0.5 / PERIOD_S)] - FORCE_N).max() \
        <= 0.1 * FORCE_N


def test_a_stop_while_pressing_decelerates_along_the_path_and_releases(er50, probe_sim):
    control = RunControl()

    def on_line_sample(line, count):
        if line == 3 and count == 120:
            control.request_stop()

    result, samples, plate = run(er50, probe_sim, program_text(), control=control,
                                 on_line_sample=on_line_sample)
    assert result.status.value == "stopped", result.message
    q, force = pressed(samples)
    assert_no_step(er50, q)
    assert_on_the_line(er50, q)
    assert force[-1] < 0.02 * FORCE_N and plate_force(probe_sim, plate) < 0.02 * FORCE_N
    assert np.abs(force[80:100] - FORCE_N).max() <= 0.1 * FORCE_N  # it was pressing


def test_the_plate_ending_beyond_max_mm_is_a_controlled_stop_that_says_why(er50, probe_sim):
    # the plate ends 50 mm along the 100 mm move; 3 mm below its top is out of reach
    result, samples, plate = run(er50, probe_sim, program_text(max_mm=3), plate_end_m=0.0)
    assert result.status.value == "stopped", result.message
    assert "no contact 3 mm along the pressing direction" in result.message
    q, _ = pressed(samples)
    assert_no_step(er50, q)
    tcp = er50.fk(q)[:, :3, 3]
    assert tcp[:, 2].min() >= START_MM[2] / 1000 - 0.003 - 1e-6  # never beyond max_mm
    assert 0.0 < tcp[-1, 1] < 0.05  # stopped past the plate's end, short of the goal
    np.testing.assert_allclose(tcp[-1, 2], START_MM[2] / 1000, atol=1e-6)  # released


@pytest.mark.parametrize("text, found", [
    ("contact force=0.5 dir=[0, 0, -1]\ncontact off\n", "'0.5'; allowed a contact force 1"),
    ("contact force=600 dir=[0, 0, -1]\ncontact off\n", "'600'"),
    ("contact force=50\ncontact off\n", "no dir= in contact"),
    ("contact dir=[0, 0, -1]\ncontact off\n", "no force= in contact"),
    ("contact force=50 dir=[0, 0, 0]\ncontact off\n", "a zero direction"),
    ("contact off force=50\n", "force= with contact off"),
    ("contact force=50 dir=[0, 0, -1] max_mm=80\ncontact off\n", "'80'"),
    ("contact force=50 dir=[0, 0, -1]\n", "a 'contact' that no 'contact off' follows"),
    ("contact force=50 dir=[0, 0, -1]\nmovej joints=[0, 0, 0, 0, 0, 0]\ncontact off\n",
     "movej while pressing"),
    ("track on\ncontact force=50 dir=[0, 0, -1]\ncontact off\ntrack off\n",
     "contact while track is on"),
    ("contact force=50 dir=[0, 0, -1]\ntrack on\ntrack off\ncontact off\n",
     "track while contact is on"),
])
def test_bad_contact_lines_say_where(er50, text, found):
    with pytest.raises(ProgramError, match=found):
        resolve(parse_program(text, "bad.weld"), "bad.weld", er50, parse_cell({}, "cell"))


def test_dir_is_in_the_work_objects_frame(er50):
    text = ("wobj w xyz=[0, 0, 0] rpy=[90, 0, 0]\ncontact force=50 dir=[0, 1, 0]\n"
            "contact off\n")
    program = resolve(parse_program(text, "w.weld"), "w.weld", er50, parse_cell({}, "cell"))
    event = next(s for s in program.steps if getattr(s, "kind", None) is EventKind.CONTACT)
    # Rx(90) takes the work object's y to the world's z; the bound's default 20 mm
    np.testing.assert_allclose(event.contact.direction, [0, 0, 1], atol=1e-12)
    assert event.contact.max_offset_m == pytest.approx(0.020)


@pytest.mark.parametrize("output", ["none", "ros"])
def test_contact_needs_the_sim_output(tmp_path, output):
    path = tmp_path / "p.weld"
    path.write_text(program_text())
    run_main("run", path, "--output", output).assert_refused(
        "p.weld:2: contact needs --output sim")


def test_the_sim_refuses_contact_and_tracking_at_once(er50, probe_sim):
    probe_sim.open()
    probe_sim.press(FORCE_N, [0, 0, -1])
    with pytest.raises(InputError, match="turn the contact off first"):
        probe_sim.track(parse_cell({}, "cell").sensors["laser"])
