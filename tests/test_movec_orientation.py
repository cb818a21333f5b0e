"""MoveC orientation modes (issue 22): path (RAPID's PathFrame), object (SLERP), via.

The torch's orientation on the samples is read through the toolbox's fkine of the
planned joints and the torch composed by hand; what it should be is written here
from the program's numbers: at the angle phi around the circle's centre a torch
tilted 20 deg toward the centre is Rz(phi) Ry(-20) Rz(-phi) R0 (R0 straight down,
its spin about the torch kept in the world, as a welder writes the quarters' RPY).
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp
from spatialmath import SE3

from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import ProgramError, parse_program
from units import pose_to_operator, rpy_to_matrix

CELL = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250], "rpy_deg": [0, 0, 0]}},
                   "wobjs": {"table": {"xyz_mm": [1300, -300, 300], "rpy_deg": [0, 0, 0]}}},
                  "cell")
TORCH = SE3.Trans(0, 0, 0.250)
CENTRE_MM = np.array([100.0, 200.0, 5.0])  # in the table's frame
TABLE_MM = np.array([1300.0, -300.0, 300.0])
RADIUS_MM = 40.0
R0 = rpy_to_matrix(np.radians([180.0, 0.0, 180.0]))


def tilted(phi_deg, tilt_deg=20.0) -> np.ndarray:
    """The torch tilted toward the centre at the angle phi around it."""
    turn = Rotation.from_euler("z", phi_deg, degrees=True).as_matrix()
    return turn @ Rotation.from_euler("y", -tilt_deg, degrees=True).as_matrix() @ turn.T @ R0


def target(phi_deg, tilt_deg=20.0) -> str:
    xyz = CENTRE_MM + RADIUS_MM * np.array([math.cos(math.radians(phi_deg)),
                                            math.sin(math.radians(phi_deg)), 0.0])
    pose = np.eye(4)
    pose[:3, :3] = tilted(phi_deg, tilt_deg)
    _, rpy = pose_to_operator(pose)
    return "[" + ", ".join(f"{v:.7f}" for v in (*xyz, *rpy)) + "]"


def circle_program(mode: str | None, via_tilt=20.0) -> str:
    option = "" if mode is None else f" mode={mode}"
    return (f"tool torch\nwobj table\nspeed 40\nmovej p={target(-90)}\n"
            f"movec via={target(-45, via_tilt)} to={target(0)}{option}\n"
            f"movec via={target(45, via_tilt)} to={target(90)}{option}\n")


def planned_arc_samples(model, text, on_circle_mm=1e-5):
    """(phi [deg] around the centre, torch rotations (N, 3, 3)) of the MoveCs' samples,
    which lie on the circle within ``on_circle_mm``."""
    program = resolve(parse_program(text, "t.weld"), "t.weld", model, CELL)
    plan = plan_program(model, program, model.home)
    assert plan.ok, plan.message
    q = np.vstack([m.trajectory.q for m in plan.motions[1:]])
    poses = [model.robot.fkine(row) * TORCH for row in q]
    centre = (TABLE_MM + CENTRE_MM) / 1000.0
    offsets = np.array([p.t for p in poses]) - centre
    off = np.abs(np.linalg.norm(offsets[:, :2], axis=1) - RADIUS_MM / 1000.0)
    assert off.max() <= on_circle_mm / 1000.0
    phi = np.degrees(np.unwrap(np.arctan2(offsets[:, 1], offsets[:, 0])))
    return phi, np.array([p.R for p in poses])


def angle_deg(a, b) -> np.ndarray:
    return np.degrees(Rotation.from_matrix(np.swapaxes(a, -1, -2) @ b).magnitude())


@pytest.fixture(scope="module")
def path_samples(er50):
    return planned_arc_samples(er50, circle_program(None))


def test_the_default_path_mode_keeps_the_tilt_toward_the_centre_within_0_01_deg(path_samples):
    phi, rotations = path_samples
    assert (phi[0], phi[-1]) == pytest.approx((-90.0, 90.0), abs=1e-6)
    wanted = np.array([tilted(p) for p in phi])
    assert angle_deg(rotations, wanted).max() < 0.01
    # the tilt itself, the angle between the torch and the vertical
    tilt = np.degrees(np.arccos(np.clip(-rotations[:, 2, 2], -1.0, 1.0)))
    assert np.abs(tilt - 20.0).max() < 0.01


@pytest.mark.parametrize("zone", ["2", "5", "10", "20"])
def test_path_quarters_blended_by_zones_keep_the_tilt_within_0_01_deg(er50, zone):
    """Two quarters of one circle in path mode agree where they meet, so their orientation
    zone follows them: the torch stays tilted 20 deg toward the centre (at the angle of the
    TCP around it, which a position blend moves a little inside the circle) through zones
    of 2 to 20 mm (an orientation zone 1.5 times that); a Bezier through the orientations
    themselves drifted by 0.015 deg at 10 mm and 0.24 deg at 20. And its turn rate has no
    step: the torch precesses at 2 sin(10 deg) x 40 mm/s / 40 mm = 19.9 deg/s, reached in
    the TCP's 0.25 s ramp, 0.8 deg/s per sample at 100 Hz."""
    text = circle_program(None).replace("speed 40\n", f"speed 40\nzone {zone}\n")
    phi, rotations = planned_arc_samples(er50, text, on_circle_mm=1.0)
    assert angle_deg(rotations, np.array([tilted(p) for p in phi])).max() < 0.01
    omega = np.degrees(Rotation.from_matrix(np.swapaxes(rotations[:-1], 1, 2)
                                            @ rotations[1:]).as_rotvec()) * 100.0
    assert np.linalg.norm(omega, axis=1).max() == pytest.approx(19.9, abs=0.2)
    assert np.linalg.norm(np.diff(omega, axis=0), axis=1).max() < 0.85


def test_object_mode_is_the_slerp_of_before_and_loses_the_tilt_between_quarters(er50,
                                                                               path_samples):
    phi, rotations = planned_arc_samples(er50, circle_program("object"))
    # each quarter: SLERP from its start's to its end's at the share of its sweep
    for start in (-90.0, 0.0):
        half = (phi >= start) & (phi <= start + 90.0)
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix([tilted(start), tilted(start + 90.0)]))
        wanted = slerp((phi[half] - start) / 90.0).as_matrix()
        assert angle_deg(rotations[half], wanted).max() < 1e-3
    tilt = np.degrees(np.arccos(np.clip(-rotations[:, 2, 2], -1.0, 1.0)))
    assert tilt.min() < 14.5  # the 14.2 deg at the octants (20 cos 45 deg)
    assert angle_deg(rotations, np.array([tilted(p) for p in phi])).max() > 5.0


def test_via_mode_passes_the_via_orientation_and_turns_without_a_step(er50, path_samples):
    phi, rotations = planned_arc_samples(er50, circle_program("via", via_tilt=30.0))
    for via, start in ((-45.0, -90.0), (45.0, 0.0)):
        k = int(np.searchsorted(phi, via)) - 1  # the samples either side of the via point
        share = (via - phi[k]) / (phi[k + 1] - phi[k])
        between = Slerp([0.0, 1.0], Rotation.from_matrix(rotations[k:k + 2]))([share])
        assert angle_deg(between.as_matrix()[0], tilted(via, 30.0)) < 0.01
        assert angle_deg(rotations[phi <= start + 1e-9][-1], tilted(start)) < 1e-3
    assert angle_deg(rotations[-1], tilted(90.0)) < 1e-3
    # continuous, and so is its rate: around the via point, where the TCP cruises, the turn
    # per sample (a vector, in the torch's frame) changes smoothly; a kink there (SLERP to the
    # via, then on to the end) would change it by some 0.2 deg at once
    turns = np.degrees(Rotation.from_matrix(np.swapaxes(rotations[:-1], 1, 2)
                                            @ rotations[1:]).as_rotvec())
    change = np.linalg.norm(np.diff(turns, axis=0), axis=1)
    for via in (-45.0, 45.0):
        near = np.abs(phi[1:-1] - via) < 10.0
        assert change[near].max() < 0.01
    # the path mode ignores the via's orientation: the same program keeps 20 deg throughout
    phi_p, rotations_p = planned_arc_samples(er50, circle_program("path", via_tilt=30.0))
    assert angle_deg(rotations_p, np.array([tilted(p) for p in phi_p])).max() < 0.01


def test_an_unknown_arc_mode_is_an_error_naming_the_modes():
    text = "movec via=[1, 2, 3, 0, 0, 0] to=[4, 0, 3, 0, 0, 0] mode=circle"
    with pytest.raises(ProgramError) as caught:
        parse_program(text, "t.weld")
    assert caught.value.column == text.index("circle") + 1
    assert caught.value.allowed == "path | object | via"


def _pose(rotation, position) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, position
    return pose


def test_a_path_arc_of_270_deg_whose_ends_agree_keeps_the_tool_still():
    """The relative turn -270 deg about n, not its alias +90 deg (a whole turn in the world)."""
    from motion.movec import Arc, ArcMode

    rotation = rpy_to_matrix(np.radians([170.0, 10.0, 30.0]))
    start = _pose(rotation, [0.1, 0.0, 0.0])
    end = _pose(rotation, [0.0, -0.1, 0.0])  # 270 deg round z through (-0.1, 0, 0)
    arc = Arc.through(start, [-0.1, 0.0, 0.0], end, ArcMode.PATH)
    assert math.degrees(arc.sweep_rad) == pytest.approx(270.0)
    turned = arc.rotation(np.linspace(0.0, 1.0, 41))
    assert angle_deg(turned, rotation).max() < 1e-9


def test_a_path_arc_resumed_from_a_point_on_it_turns_exactly_as_before():
    """A MoveC resumed mid-arc (its rest through a via point on the rest of the circle)."""
    from motion.movec import Arc, ArcMode

    start = _pose(tilted(-90.0), [0.0, -0.04, 0.0])
    end = _pose(tilted(60.0, 35.0), [0.04 * math.cos(math.radians(60)),
                                     0.04 * math.sin(math.radians(60)), 0.0])
    arc = Arc.through(start, [0.04, 0.0, 0.0], end, ArcMode.PATH)
    u0 = 0.3
    middle = _pose(arc.rotation([u0])[0], arc.position([u0])[0])
    rest = Arc.through(middle, arc.position([0.7])[0], end, ArcMode.PATH)
    u = np.linspace(0.0, 1.0, 21)
    assert np.allclose(rest.position(u), arc.position(u0 + u * (1 - u0)), atol=1e-12)
    assert angle_deg(rest.rotation(u), arc.rotation(u0 + u * (1 - u0))).max() < 1e-9


TILTED_RPY_DEG = [10.0, -5.0, 30.0]  # a work object turned and tilted against the world
TILTED_CELL = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250], "rpy_deg": [0, 0, 0]}},
                          "wobjs": {"tilted": {"xyz_mm": [1300, -300, 300],
                                               "rpy_deg": TILTED_RPY_DEG}}}, "cell")


def in_the_tilted_object(model, q):
    """(phi [deg] around the centre, torch rotations (N, 3, 3)), both in the work object,
    from the toolbox's fkine and the work object's pose composed by hand."""
    wobj = SE3.Trans(*(TABLE_MM / 1000.0)) * SE3.RPY(np.radians(TILTED_RPY_DEG), order="zyx")
    poses = [wobj.inv() * model.robot.fkine(row) * TORCH for row in q]
    offsets = np.array([p.t for p in poses]) - CENTRE_MM / 1000.0
    assert np.allclose(np.linalg.norm(offsets[:, :2], axis=1), RADIUS_MM / 1000.0, atol=1e-8)
    assert np.abs(offsets[:, 2]).max() < 1e-8  # on the circle in the object's xy plane
    phi = np.degrees(np.unwrap(np.arctan2(offsets[:, 1], offsets[:, 0])))
    return phi, np.array([p.R for p in poses])


@pytest.mark.parametrize("end_yaw_deg", [180.0, 150.0])
def test_object_mode_turns_in_the_work_object_constant_when_the_ends_agree(er50, end_yaw_deg):
    """In a turned and tilted work object: ends that agree (in the object's RPY) keep the
    torch constant in the object; a 30 deg spin between them is the SLERP of the object's
    RPYs (scipy's), at the arc's share, in the object's frame."""
    def pose(phi_deg, yaw_deg=180.0):
        xyz = CENTRE_MM + RADIUS_MM * np.array([math.cos(math.radians(phi_deg)),
                                                math.sin(math.radians(phi_deg)), 0.0])
        return "[" + ", ".join(f"{v:.7f}" for v in (*xyz, 180.0, 0.0, yaw_deg)) + "]"

    text = (f"tool torch\nwobj tilted\nspeed 40\nmovej p={pose(-90)}\n"
            f"movec via={pose(0, 165.0)} to={pose(90, end_yaw_deg)} mode=object\n")
    program = resolve(parse_program(text, "t.weld"), "t.weld", er50, TILTED_CELL)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    phi, rotations = in_the_tilted_object(er50, plan.motions[1].trajectory.q)
    assert (phi[0], phi[-1]) == pytest.approx((-90.0, 90.0), abs=1e-6)
    ends = Rotation.from_euler("ZYX", [[180.0, 0.0, 180.0], [end_yaw_deg, 0.0, 180.0]],
                               degrees=True)
    wanted = Slerp([0.0, 1.0], ends)((phi + 90.0) / 180.0).as_matrix()
    assert angle_deg(rotations, wanted).max() < 1e-4
    if end_yaw_deg == 180.0:
        assert angle_deg(rotations, rotations[0]).max() < 1e-4
