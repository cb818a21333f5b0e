"""The simulation's collision detection: the robot hitting its true world stops, controlled.

The planner checks a trajectory against the nominal scene; the simulation builds the
parts where they truly are (``actual``). Here a block's true pose is in the way of a move
planned free of its nominal one, in real PyBullet: the stream stops by the stop's own
deceleration along the path (each joint's second difference within its ``max_decel``,
as tests/test_controlled_stop.py measures it), ends REJECTED and names the link and the
part; the same move with the block where the plan thinks completes as before, and the
wire's end touching a weldable part within the allowance is no collision.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from touch_scenes import DOWN, plate_scene

from motion.stopping import StopKind
from outputs import make_output
from outputs.base import StreamStatus
from outputs.pybullet.collision import WIRE_PENETRATION_M
from outputs.pybullet.torch import TORCH_RADIUS_M
from outputs.scene import parse_scene
from programs.cell import load_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.runner import RecordingIO, run_program
from programs.syntax import parse_program
from trajectory_planner import plan_movel

TORCH = load_cell().tools["torch"]  # config/cell.yaml: 250 mm along the flange's z
DROP_M = 0.060  # the move: the torch (pointing down at home) 60 mm straight down
SPEED_M_S = 0.25  # fast enough for a stop to take several samples
BLOCK_MM = (60.0, 60.0, 40.0)


def held_accelerations(q, dt):
    """|second difference| / dt^2 per sample and joint, the last sample held twice."""
    q = np.vstack([q, q[-1:], q[-1:]])
    return np.abs(np.diff(q, 2, axis=0)) / dt ** 2


def block_scene(top_nominal_m, top_actual_m, weldable=True, x_offset_m=0.0):
    """A block under the TCP at home: its top at these heights [m] (nominal, true)."""
    def centre(top):
        return [v * 1000 for v in (top[0] + x_offset_m, top[1], top[2] - BLOCK_MM[2] / 2000)]

    return parse_scene({"floor_z_mm": 0, "obstacles": [{
        "name": "part", "shape": "box", "size_mm": list(BLOCK_MM),
        "xyz_mm": centre(top_nominal_m), "actual": {"xyz_mm": centre(top_actual_m)},
        "weldable": weldable}]}, "collision stop test")


def down_move(er50):
    goal = er50.fk(er50.home).copy()
    goal[2, 3] -= DROP_M
    return plan_movel(er50, er50.home, goal, SPEED_M_S).trajectory


def stream(er50, scene):
    """The move on a fresh sim at pace fast: the joints delivered, the result. The contacts
    are read after each sample's physics and the stop is seen before the next sample, the
    same at any wall-clock pace (tests/test_sim_pace.py)."""
    output = make_output("sim", er50, tool=TORCH, scene=scene, pace="fast")
    delivered = []
    try:
        output.open()
        result = output.stream(down_move(er50),
                               on_sample=lambda k, t, q: delivered.append(np.array(q)))
    finally:
        output.close()
    return np.array(delivered), result


def tcp_end(er50):
    return (er50.fk(er50.home) @ TORCH)[:3, 3]


def test_a_part_truly_in_the_way_is_hit_and_the_robot_stops_controlled(er50):
    end = tcp_end(er50)
    nominal, actual = end - [0, 0, DROP_M + 0.010], end - [0, 0, 0.020]  # 20 mm below
    joints, result = stream(er50, block_scene(nominal, actual))
    assert result.status is StreamStatus.REJECTED, result.message
    assert "collision detected" in result.message and "wire_tip hit part" in result.message
    depth_mm = float(result.message.split("(")[1].split(" mm")[0])
    # found at the first sample past the allowance: at most one sample's travel deeper
    assert WIRE_PENETRATION_M * 1000 <= depth_mm < WIRE_PENETRATION_M * 1000 + SPEED_M_S * 10
    # a controlled stop: decelerated along the path, every joint within its limit
    assert result.stop is not None and result.stop.kind is StopKind.STOP
    assert result.stop.samples >= 1, result.message
    assert result.samples_sent == len(joints)
    np.testing.assert_array_equal(result.last_q, joints[-1])
    assert (held_accelerations(joints, 0.01) / er50.max_decel).max() <= 1.0 + 1e-9
    # the step a stop without its deceleration would make: held at the collision's sample
    planned = len(joints) - result.stop.samples
    assert (held_accelerations(joints[:planned], 0.01) / er50.max_decel).max() > 1.0
    # it rests short of the move's end, past the first touch by the detection and the stop
    travelled = end[2] - (er50.fk(joints[-1]) @ TORCH)[2, 3]
    assert 0.020 + WIRE_PENETRATION_M < travelled < DROP_M - 0.010, travelled


def test_the_torch_body_hitting_a_part_is_named(er50):
    end = tcp_end(er50)  # its top level with the wire's end, 5 mm under the nozzle's rim
    side = TORCH_RADIUS_M + BLOCK_MM[0] / 2000 - 0.005  # and 10 mm clear of the wire
    scene = block_scene(end - [0, 0, 0.1], end, x_offset_m=side)
    _, result = stream(er50, scene)
    assert result.status is StreamStatus.REJECTED, result.message
    assert "torch hit part" in result.message


def test_a_run_without_contact_is_unchanged(er50):
    end = tcp_end(er50)
    top = end - [0, 0, DROP_M + 0.010]
    joints, result = stream(er50, block_scene(top, top))
    assert result.status is StreamStatus.COMPLETED, result.message
    assert result.message.startswith(f"Sent {len(joints)} samples") and \
        "collision" not in result.message
    assert result.stop is None


@pytest.mark.parametrize("weldable", [True, False])
def test_the_wire_touching_a_part_is_allowed_on_a_weldable_one_only(er50, weldable):
    end = tcp_end(er50)
    top = end - [0, 0, DROP_M - WIRE_PENETRATION_M / 2]  # the move ends 1 mm into it
    nominal = end - [0, 0, DROP_M + 0.010]
    _, result = stream(er50, block_scene(nominal, top, weldable=weldable))
    if weldable:
        assert result.status is StreamStatus.COMPLETED, result.message
    else:
        assert result.status is StreamStatus.REJECTED, result.message
        assert "wire_tip hit part" in result.message


def test_the_check_costs_little_per_sample(er50):
    """Measured: the watch's query per sample (the sim's physics steps excluded)."""
    end = tcp_end(er50)
    top = end - [0, 0, DROP_M + 0.010]
    output = make_output("sim", er50, tool=TORCH, scene=block_scene(top, top))
    try:
        output.open()
        trajectory = down_move(er50)
        costs = []
        for k, q in enumerate(trajectory.q):
            started = time.perf_counter()
            assert output._watch.collision(0.01 * k, q) is None
            costs.append(time.perf_counter() - started)
    finally:
        output.close()
    assert np.percentile(costs, 50) < 1e-3  # of the 10 ms period; measured ~0.05 ms


class CountingIO(RecordingIO):
    """The program's I/O, noting how many samples were delivered when the arc went out."""

    def __init__(self, delivered):
        super().__init__()
        self.delivered, self.arc_off_after = delivered, None

    def set_arc(self, schedule: int) -> None:
        super().set_arc(schedule)
        if schedule == 0 and self.arc_off_after is None:
            self.arc_off_after = len(self.delivered)


def test_a_program_hitting_the_true_part_stops_with_the_arc_off_first(er50):
    """The plate truly 20 mm higher (tests/touch_scenes.py): a weld planned on the nominal
    plate drives into the true one; the program ends rejected at that line, its arc put out
    before the stop's deceleration was delivered (the program's stop), not after it."""
    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[200, 100, 60, {DOWN}] speed=100%\narc on\n"
            f"movel p=[200, 100, 12, {DOWN}] speed=250\narc off\n")
    cell = load_cell()
    program = resolve(parse_program(text, "crash.weld"), "crash.weld", er50, cell)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    # pace fast: the hit and the arc's order are per sample, as in stream()
    output = make_output("sim", er50, tool=TORCH, scene=plate_scene((0, 0, 20)), pace="fast")
    delivered = []
    io = CountingIO(delivered)
    try:
        output.open(start_q=plan.start_q)
        result = run_program(plan, er50, output, io, program=program,
                             on_sample=lambda line, q: delivered.append(line))
    finally:
        output.close()
    assert result.status.value == "rejected", result.message
    assert result.message.startswith("Line 7") and "wire_tip hit plate" in result.message
    assert [e.value for e in result.events if e.kind == "arc"] == [1, 0] and io.arc == 0
    assert result.stop is not None and result.stop.samples >= 1
    assert io.arc_off_after <= len(delivered) - result.stop.samples
    assert output.on_collision is None  # the run's hook ended with it
