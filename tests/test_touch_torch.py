"""The torch on the simulated robot: its links where the cell tool says, what may touch."""

from __future__ import annotations

import numpy as np
import pytest

from outputs import make_output
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.collision import CollisionChecker
from outputs.pybullet.torch import STICKOUT_M, TORCH_RADIUS_M
from outputs.scene import parse_scene
from programs.cell import load_cell

TORCH = load_cell().tools["torch"]  # config/cell.yaml: 250 mm along the flange's z


def block(centre_m, size_mm=(40, 40, 40), weldable=True):
    return {"name": "part", "shape": "box", "size_mm": list(size_mm),
            "xyz_mm": [float(v * 1000) for v in centre_m], "weldable": weldable}


@pytest.fixture(scope="module")
def sim(er50):
    output = make_output("sim", er50, tool=TORCH)
    output.open()
    yield output
    output.close()


def test_the_wire_tip_is_the_cell_tools_tcp(sim, er50):
    robot = sim._robot
    for q in (er50.home, er50.home + np.radians([20, 10, -15, 30, -20, 45])):
        sim._place(q, 0.0)
        state = pybullet.getLinkState(robot.body, robot.wire_index,
                                      computeForwardKinematics=True,
                                      physicsClientId=robot.client)
        # er50.yaml's tool is the identity: model.fk is the flange, the TCP is fk @ TORCH.
        expected = er50.fk(q) @ TORCH
        np.testing.assert_allclose(state[4], expected[:3, 3], atol=1e-6)
        rotation = np.reshape(pybullet.getMatrixFromQuaternion(state[5]), (3, 3))
        np.testing.assert_allclose(rotation, expected[:3, :3], atol=1e-6)
    assert "torch" in sim._urdf.note and sim.urdf_path.name.startswith("er50-")


def tcp_at_home(er50):
    return (er50.fk(er50.home) @ TORCH)[:3, 3]


@pytest.mark.parametrize("weldable, expected", [(True, []), (False, ["wire_tip"])])
def test_the_wire_may_touch_a_weldable_part_only(er50, sim, weldable, expected):
    tcp = tcp_at_home(er50)  # the torch points down at home: a block 1 mm into the wire's end
    scene = parse_scene({"floor_z_mm": None,
                         "obstacles": [block(tcp - [0, 0, 0.020 - 0.001], weldable=weldable)]},
                        "t")
    with CollisionChecker(er50, sim.urdf_path, scene) as checker:
        assert [c[0] for c in checker.contacts_at(er50.home)] == expected


def test_the_torch_body_touching_a_weldable_part_is_a_collision(er50, sim):
    tcp = tcp_at_home(er50)  # beside the nozzle, 3 mm into the torch's cylinder
    side = tcp + [0, TORCH_RADIUS_M + 0.020 - 0.003, STICKOUT_M + 0.030]
    scene = parse_scene({"floor_z_mm": None, "obstacles": [block(side)]}, "t")
    with CollisionChecker(er50, sim.urdf_path, scene) as checker:
        assert [c[0] for c in checker.contacts_at(er50.home)] == ["torch"]


def test_the_sim_says_when_the_wire_touches(er50):
    tcp = tcp_at_home(er50)
    gap_m = 0.0005  # the block's top 0.5 mm below the wire's end, then 0.5 mm above it
    for offset, touching in ((-gap_m, False), (gap_m, True)):
        scene = parse_scene({"floor_z_mm": None, "obstacles": [
            block(tcp + [0, 0, offset - 0.020])]}, "t")
        output = make_output("sim", er50, tool=TORCH, scene=scene)
        try:
            output.open()
            contact = output.wire_contact()
        finally:
            output.close()
        assert (contact is not None) is touching
        if touching:
            assert contact.body == "part"
            assert contact.distance_m == pytest.approx(-gap_m, abs=2e-5)
            np.testing.assert_allclose(contact.normal, [0, 0, 1], atol=1e-6)


@pytest.mark.parametrize("depth_mm, searching, expected", [
    (1.5, False, []),  # within WIRE_PENETRATION_M: the weld's tip at the joint
    (3.0, False, ["wire_tip"]),  # driven into the part
    (3.0, True, []),  # a search goes as deep as its distance (the touch stops it)
])
def test_the_wire_may_be_only_shallow_in_a_weldable_part_outside_a_search(
        er50, sim, depth_mm, searching, expected):
    tcp = tcp_at_home(er50)  # the block's top depth_mm above the wire's end
    scene = parse_scene({"floor_z_mm": None, "obstacles": [
        block(tcp - [0, 0, 0.020 - depth_mm / 1000])]}, "t")
    with CollisionChecker(er50, sim.urdf_path, scene) as checker:
        assert [c[0] for c in checker.contacts_at(er50.home, searching)] == expected


def test_a_move_may_take_the_wire_out_of_where_it_stands_but_not_drive_it_in(er50, sim):
    """A move starting with the wire 5 mm in (where a touch's stop left it) may take it
    out; the same move reversed drives it in and collides."""
    low = er50.home.copy()
    high = low + np.radians([0, -2.0, -2.0, 0, 0, 0])
    z_low, z_high = ((er50.fk(q) @ TORCH)[2, 3] for q in (low, high))
    assert z_high - z_low > 0.010  # by FK: the tip rises more than 10 mm
    tcp = tcp_at_home(er50)
    scene = parse_scene({"floor_z_mm": None, "obstacles": [
        block(tcp - [0, 0, 0.020 - 0.005])]}, "t")
    path = np.linspace(low, high, 30)
    times = np.arange(30) * 0.01
    with CollisionChecker(er50, sim.urdf_path, scene) as checker:
        assert checker.first_collision(times, path) is None
        found = checker.first_collision(times, path[::-1])
        assert found is not None and found.link_a == "wire_tip" and found.link_b == "part"
        assert -found.distance_m > 0.002
