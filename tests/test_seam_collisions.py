"""A seam's groove is plates to every check: the planner's and the simulation's detection.

A workpiece described only as a seam (outputs/seams.py) used to be invisible to the
collision checks: its mesh was built for the laser's rays, out of contact with the robot.
Here a straight V-groove (90 deg opening, 5 mm deep flanks, 20 mm plates beside them) runs
along world x under the torch at home, at heights set against the wire's end (the TCP):
the wire's end in the groove within the allowance touches nothing; deeper, or the nozzle
in the plates, is a collision for the CollisionChecker and stops a stream on ``sim``; and
the laser's rays still read the groove in the simulation where the robot carries it.
"""

from __future__ import annotations

import numpy as np
import pytest

from outputs import make_output
from outputs.base import StreamStatus
from outputs.pybullet.collision import CollisionChecker
from outputs.pybullet.laser_line import LaserLine
from outputs.pybullet.torch import STICKOUT_M
from outputs.scene import parse_scene
from outputs.seam_sensor import SensorConfig
from programs.cell import load_cell
from trajectory_planner import plan_movel

TORCH = load_cell().tools["torch"]  # config/cell.yaml: 250 mm along the flange's z
DEPTH_M = 0.005  # the groove's flanks (the default), at 45 deg from the vertical


def tcp_at_home(er50):
    return (er50.fk(er50.home) @ TORCH)[:3, 3]


def groove_scene(er50, root_above_tcp_m):
    """The groove along x through the TCP at home, its root this far above the TCP [m]."""
    x, y, z = tcp_at_home(er50) * 1000
    root = z + root_above_tcp_m * 1000
    return parse_scene({"floor_z_mm": 0, "seams": [{
        "name": "groove", "groove": "v_groove",
        "points_mm": [[x - 150, y, root], [x + 150, y, root]]}]}, "seam collision test")


@pytest.fixture(scope="module")
def torch_urdf(er50):
    output = make_output("sim", er50, tool=TORCH)
    try:
        output.open()
        yield output.urdf_path
    finally:
        output.close()


# The wire's end 1 mm below the root: in the flanks within the allowance; 12 mm below: the
# nozzle's bottom (15 mm above the TCP) 2 mm below the plates' top (5 mm above the root).
@pytest.mark.parametrize("root_above_m, link", [(0.001, None), (0.012, "torch")])
def test_the_planners_check_sees_the_grooves_plates(er50, torch_urdf, root_above_m, link):
    assert (STICKOUT_M - root_above_m < DEPTH_M) is (link == "torch")
    with CollisionChecker(er50, torch_urdf, groove_scene(er50, root_above_m)) as checker:
        contacts = checker.contacts_at(er50.home)
        wire = checker.wire_contact_at(er50.home)
    if link is None:
        assert contacts == [] and wire is None  # the seam is no weldable obstacle
    else:
        assert link in {name for name, _, _ in contacts}
        assert all(other == "groove" for _, other, _ in contacts)


def test_a_stream_into_the_plates_stops_on_the_sim(er50):
    """Planned free (the planner's scene without the seam), the torch driven 20 mm down
    into the groove: the sim's detection stops it, naming the link and the seam (the
    nozzle on the plates' top, or the wire first: a thin wire along the root reads
    shallow in a surface mesh once past its flanks, see docs/outputs.md)."""
    goal = er50.fk(er50.home).copy()
    goal[2, 3] -= 0.020
    trajectory = plan_movel(er50, er50.home, goal, 0.1).trajectory
    # pace fast: the hit is read after each sample's physics, at any wall-clock pace
    output = make_output("sim", er50, tool=TORCH, scene=groove_scene(er50, -0.005), pace="fast")
    output.scene = parse_scene({"floor_z_mm": 0}, "the planner's, without the seam")
    try:
        output.open()
        result = output.stream(trajectory)
    finally:
        output.close()
    assert result.status is StreamStatus.REJECTED, result.message
    assert "torch hit groove" in result.message or "wire_tip hit groove" in result.message
    assert result.stop is not None


def test_the_wire_in_the_groove_streams_and_the_laser_reads_it(er50):
    """The torch 1 mm below the root, down from 10 mm above: no collision; the rays cast in
    the simulation hit the groove's mesh (no collision filter hides it) where it is."""
    root_above_m = 0.001
    start = er50.fk(er50.home).copy()
    start[2, 3] += 0.010 + root_above_m
    q_start = er50.ik(start, er50.home).q
    trajectory = plan_movel(er50, q_start, er50.fk(er50.home), 0.05).trajectory
    # pace fast: the claims are the stream's end and a reading after it
    output = make_output("sim", er50, tool=TORCH, scene=groove_scene(er50, root_above_m),
                         pace="fast")
    try:
        output.open(start_q=q_start)
        result = output.stream(trajectory)
        robot = output._robot
        reading = LaserLine(robot.client, SensorConfig(), robot.body).measure(
            0.0, er50.fk(output.measured_q()) @ TORCH, [1.0, 0.0, 0.0])
    finally:
        output.close()
    assert result.status is StreamStatus.COMPLETED, result.message
    assert reading.found, reading.message
    root = tcp_at_home(er50) + [0, 0, root_above_m]
    np.testing.assert_allclose(reading.root[1:], root[1:], atol=0.1e-3)  # across and height
