"""Compliant parts in scene files, pressed on purpose, and single samples watched.

``compliance: {stiffness_n_per_mm, damping_n_s_per_mm}`` on a scene obstacle is read back
from PyBullet (getDynamicsInfo) on the simulated body; a weld program's ``contact`` presses
such a part end to end on the CLI, the force measured by PyBullet's contact points between
the robot and the part (independent of the flange sensor the law reads). The collision
watch lets the pressing link (the wire's tip) be in a compliant part up to the law's
max_mm while a contact force is armed, nothing else; hand guiding's single samples are
watched too: a push into a part's true pose the nominal model lacks ends in guiding's
controlled stop.
"""

from __future__ import annotations

import numpy as np
import pytest
from cli_run import run_main

from errors import DataFileError
from motion.contact_force import ContactParams
from motion.speed_cap import OperatingMode
from outputs import make_output
from outputs.hand_guiding import GuideStatus, guide
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.sim_output import SimOutput
from outputs.safety_gate import SafetyError
from outputs.scene import Obstacle, Scene, Shape, default_scene, parse_scene
from programs.cell import parse_cell

PLATE = ("{name: plate, shape: box, size_mm: [400, 450, 40], xyz_mm: [1500, -25, 480], "
         "weldable: true, compliance: {stiffness_n_per_mm: %s, damping_n_s_per_mm: 2}}")
TOP_M = 0.5  # the plate's top
# The program's max_mm=10 keeps the torch's nozzle, 15 mm short of the wire's tip, out of
# the plate at the press's full reach (the pre-check refuses more: tests/test_contact_plan.py).
FORCE_N = 50.0
PROGRAM = """robot er50
tool torch
movel p=[1500, -50, 500, 180, 0, 180] speed=50
contact force=50 dir=[0, 0, -1] max_mm=10
movel p=[1500, -26, 500, 180, 0, 180] speed=30
contact off
"""


def scene_text(stiffness="100"):
    return f"floor_z_mm: 0\nobstacles:\n  - {PLATE % stiffness}\n"


def test_compliance_is_set_on_the_simulated_body(er50):
    scene = parse_scene({"obstacles": [{"shape": "sphere", "radius_mm": 50,
                                        "xyz_mm": [0, 2000, 500],
                                        "compliance": {"stiffness_n_per_mm": 100,
                                                       "damping_n_s_per_mm": 2}}]}, "t")
    sim = SimOutput(er50, scene=scene)
    try:
        sim.open()
        info = pybullet.getDynamicsInfo(sim._bodies["obstacle_1"], -1,
                                        physicsClientId=sim._robot.client)
    finally:
        sim.close()
    assert info[9] == pytest.approx(1e5) and info[8] == pytest.approx(2e3)  # N/m, N s/m


@pytest.mark.parametrize(("compliance", "found"), [
    ({"stiffness_n_per_mm": 0.5, "damping_n_s_per_mm": 2},
     "compliance.stiffness_n_per_mm' is 0.5; allowed 1 <= value <= 100000"),
    ({"stiffness_n_per_mm": 100, "damping_n_s_per_mm": -1},
     "compliance.damping_n_s_per_mm' is -1; allowed 0 <= value <= 1000"),
    ({"stiffness_n_per_mm": 100}, "compliance.damping_n_s_per_mm' is missing"),
    ({"stiffness_n_per_mm": "hard", "damping_n_s_per_mm": 2},
     "compliance.stiffness_n_per_mm' must be a finite number"),
    ({"stiffness": 100, "damping_n_s_per_mm": 2}, "compliance.stiffness' is unknown"),
    ([100, 2], "compliance' must be a mapping"),
])
def test_bad_compliance_is_refused_in_one_line_naming_the_key(compliance, found):
    raw = {"obstacles": [{"shape": "box", "size_mm": [1, 1, 1], "xyz_mm": [0, 0, 0],
                          "compliance": compliance}]}
    with pytest.raises(DataFileError) as info:
        parse_scene(raw, "s.yaml")
    assert f"key 'obstacles[0].{found}" in str(info.value) and "\n" not in str(info.value)


def run_pressed(tmp_path, monkeypatch, er50, stiffness: str, program: str):
    """The CLI run of ``program`` on the sim with the plate of ``stiffness`` [N/mm] and the
    cell's torch: (the run, times [s], PyBullet's normal force [N], deepest contact [m])
    after each sample delivered."""
    (tmp_path / "s.yaml").write_text(scene_text(stiffness))
    (tmp_path / "p.weld").write_text(program)
    rows = []
    deliver = SimOutput._deliver

    def watched(self, time_s, q, first):
        deliver(self, time_s, q, first)
        points = pybullet.getContactPoints(self._robot.body, self._bodies["plate"],
                                           physicsClientId=self._robot.client)
        rows.append((time_s, sum(p[9] for p in points), max((-p[8] for p in points),
                                                             default=0.0)))

    monkeypatch.setattr(SimOutput, "_deliver", watched)
    torch = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}}}, "cell").tools["torch"]
    pose = np.eye(4)
    pose[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    pose[:3, 3] = [1.5, -0.05, 0.52]
    q0 = er50.ik(pose @ np.linalg.inv(torch), er50.home).q
    # pace fast: the forces and depths after each sample are the physics', in stream time
    run = run_main("run", tmp_path / "p.weld", "--output", "sim", "--sim-pace", "fast",
                   "--scene", tmp_path / "s.yaml", "--start-joints", *np.degrees(q0).round(6))
    return (run, *np.array(rows).T)


def test_the_cli_presses_a_scene_part_50_n_within_10_percent_after_0_3_s(tmp_path, er50,
                                                                          monkeypatch):
    run, t, f, _ = run_pressed(tmp_path, monkeypatch, er50, "100", PROGRAM)
    assert run.code == 0, run.err + run.out
    assert "Program completed" in run.out
    start = t[np.argmax(f > 1.0)]  # the first touch: the approach ends on the top
    pressed = (t > start + 0.3) & (t < start + 0.024 / 0.03)  # the pressed move, then release
    assert pressed.sum() > 40
    assert np.all(np.abs(f[pressed] - FORCE_N) <= 0.1 * FORCE_N), f[pressed]


def test_the_cli_presses_a_soft_part_deeper_than_the_wire_may_be_without_a_collision(
        tmp_path, er50, monkeypatch):
    """5 N/mm: the law sinks the wire about 4 mm in 1.5 s (its D / k = 2 s), beyond the 2 mm
    the wire may be in a part; while pressing that is the contact, not a collision."""
    program = PROGRAM.replace("[1500, -26, 500", "[1500, -5, 500")
    run, t, f, depth = run_pressed(tmp_path, monkeypatch, er50, "5", program)
    assert run.code == 0, run.err + run.out
    assert "Program completed" in run.out and "collision" not in run.out
    assert depth.max() > 0.003


@pytest.fixture
def pressed_sim(er50):
    """The torch on the sim, a soft weldable plate (10 N/mm, so 50 N sink it 5 mm), a rigid
    one beside it and a soft fixture that is not weldable, all with their tops at TOP_M."""
    rigid = PLATE.replace("plate", "rigid").replace("-25, 480", "-500, 480").replace(
        ", compliance: {stiffness_n_per_mm: %s, damping_n_s_per_mm: 2}", "")
    soft = (PLATE % "10").replace("plate", "fixture").replace("-25, 480", "-1000, 480") \
        .replace("weldable: true, ", "")
    raw = f"obstacles:\n  - {PLATE % '10'}\n  - {rigid}\n  - {soft}\n"
    import yaml

    torch = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}}}, "cell").tools["torch"]
    sim = SimOutput(er50, scene=parse_scene(yaml.safe_load(raw), "t", None), tool=torch)
    sim.open()

    def joints(y_m, depth_m):
        pose = np.eye(4)
        pose[:3, :3] = np.diag([-1.0, 1.0, -1.0])
        pose[:3, 3] = [1.5, y_m, TOP_M - depth_m]
        return er50.ik(pose @ np.linalg.inv(torch), er50.home).q

    yield sim, joints
    sim.close()


@pytest.mark.parametrize(("plate_y_m", "depth_m", "max_mm", "hit"), [
    (-0.05, 0.003, None, "wire_tip hit plate"),  # deeper than the wire may be: unarmed
    (-0.05, 0.003, 5.0, None),  # pressing on purpose, within max_mm
    (-0.05, 0.006, 5.0, "wire_tip hit plate"),  # deeper than max_mm
    (-0.50, 0.003, 5.0, "wire_tip hit rigid"),  # a part without compliance
    (-1.00, 0.003, 5.0, "wire_tip hit fixture"),  # compliant, not weldable: not a workpiece
    (-0.05, 0.040, 50.0, "hit plate"),  # the torch's body in it: never the pressing link
])
def test_pressing_a_compliant_part_is_a_contact_only_for_the_pressing_link_within_max_mm(
        pressed_sim, plate_y_m, depth_m, max_mm, hit):
    sim, joints = pressed_sim
    if max_mm is not None:
        sim.press(FORCE_N, [0, 0, -1], ContactParams(max_offset_m=max_mm / 1000))
    q = joints(plate_y_m, depth_m)
    collision = sim._watch.collision(0.0, q, sim._pressing())
    if hit is None:
        assert collision is None
    else:
        assert collision is not None and hit in collision.message, collision
        if depth_m > 0.02:
            assert collision.link != "wire_tip"


def test_a_guiding_push_into_a_part_the_model_lacks_ends_in_the_controlled_stop(er50):
    """The wall stands 250 mm beside home in the simulation but 5 m away in the nominal
    model (the planner's, guiding's look-ahead): the push at 300 N comes at full speed, the
    watch refuses the sample that hits it and guiding ends in its controlled stop."""
    true = np.eye(4)
    true[:3, 3] = er50.fk(er50.home)[:3, 3] + [0.0, 0.30, 0.0]
    nominal = np.eye(4)
    nominal[:3, 3] = [5.0, 5.0, 5.0]
    wall = Obstacle("wall", Shape.BOX, nominal, np.array([0.6, 0.1, 0.8]), actual=true)
    sim = make_output("sim", er50, scene=Scene(default_scene(er50).floor_z, (wall,), "test"))
    try:
        sim.open()
        result = guide(sim, er50, OperatingMode.T1, lambda t: [0.0, 300.0, 0.0], 2.0)
        # Pushing on into the wall, 2.5 mm a sample: let through (the stop's allowance)
        # until 10 mm deeper than the refusal, then refused again.
        moving = [s.q for s in result.samples if not s.stopping]
        step = moving[-1] - moving[-2]
        q, t = result.samples[-1].q, sim.gate.last_time
        sent = 0
        with pytest.raises(SafetyError, match="collision detected.*wall"):
            for k in range(1, 10):
                sim.send(t + 0.01 * k, q + k * step)
                sent += 1
        assert 2 <= sent <= 6
    finally:
        sim.close()
    assert result.status is GuideStatus.REFUSED, result.message
    assert "collision detected" in result.message and "wall" in result.message
    assert result.controlled_stop is not None
    stop = [s for s in result.samples if s.stopping]
    assert stop and np.linalg.norm(stop[-1].tcp_m - stop[0].tcp_m) < 0.05
    q = np.array([s.q for s in result.samples])
    accel = np.abs(np.diff(q, 2, axis=0)) / 0.01 ** 2  # within every joint's max_decel
    assert (accel / np.asarray(er50.max_decel)).max() <= 1.0 + 1e-9
