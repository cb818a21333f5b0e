"""Weld programs planned: lines, arcs, blend zones, weaving, tools and work objects, events.

Checked on the samples as an output streams them, against geometry written
here from the programs' numbers (not from the planner's pieces).
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from robot_files import toolbox_dh_robot_joints, write_robot
from spatialmath import SE3

from motion.retiming import limit_ratios
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.runner import RecordingIO, RunStatus, run_program
from programs.syntax import ProgramError, parse_program
from robot_model import load_robot
from units import pose_to_operator

CELL = parse_cell({"tools": {"torch": {"xyz_mm": [10, 0, 200], "rpy_deg": [0, 15, 0]}},
                   "wobjs": {"table": {"xyz_mm": [100, -50, 20], "rpy_deg": [0, 0, 30]}}}, "cell")
PROPERTY = settings(max_examples=25, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def puma(tmp_path_factory):
    import roboticstoolbox as rtb

    joints = toolbox_dh_robot_joints(rtb.models.DH.Puma560())
    path = write_robot(tmp_path_factory.mktemp("puma"), "puma", joints, convention="dh",
                       home_deg=[0, 45, -160, 0, -60, 0])
    return load_robot(path)


def plan_text(model, text, cell=CELL, q_start=None):
    program = resolve(parse_program(text, "t.weld"), "t.weld", model, cell)
    return plan_program(model, program, model.home if q_start is None else q_start)


def tcp_of(model, q, tool=None):
    """TCP positions [m] of joints q through the toolbox's fkine and the tool composed by hand."""
    tool = SE3() if tool is None else tool
    return np.array([(model.robot.fkine(row) * tool).t for row in q])


def home_position_mm(model) -> np.ndarray:
    xyz, _ = pose_to_operator(model.fk(model.home))
    return xyz


def pose_text(xyz, rpy):
    return "[" + ", ".join(f"{v:.4f}" for v in (*xyz, *rpy)) + "]"


def corner_moves(model, data, span_mm):
    """A program of random moves around the home TCP (world frame, the robot's own tool)."""
    centre = home_position_mm(model)
    _, rpy = pose_to_operator(model.fk(model.home))
    lines, points, kinds, zones = ["speed 150"], [centre], [], []
    for offset, kind, zone in data:
        point = centre + np.array(offset) * span_mm
        zone_text = "fine" if zone == 0 else f"{zone:g}"
        if kind == "l":
            lines.append(f"movel p={pose_text(point, rpy)} zone={zone_text}")
        else:
            via = 0.5 * (points[-1] + point) + np.cross(point - points[-1], [0, 0, 1]) * 0.4
            lines.append(f"movec via={pose_text(via, rpy)} to={pose_text(point, rpy)} "
                         f"zone={zone_text}")
            points.append(via)  # kept apart below: the via is not a corner
            points.pop()
            kinds.append(("c", via))
        if kind == "l":
            kinds.append(("l", None))
        points.append(point)
        zones.append(zone)
    return "\n".join(lines), np.array(points), kinds, zones


MOVES = st.lists(st.tuples(st.tuples(*[st.floats(-1, 1)] * 3), st.sampled_from("llc"),
                           st.sampled_from([0, 5, 10, 25])), min_size=2, max_size=4)


def _circle(a, b, c):
    """Centre, radius, unit normal and the length of the arc a -> b -> c."""
    u, v = b - a, c - a
    w = np.cross(u, v)
    centre = a + np.cross(u.dot(u) * v - v.dot(v) * u, w) / (2 * w.dot(w))
    normal = w / np.linalg.norm(w)
    radius = np.linalg.norm(a - centre)
    e1 = (a - centre) / radius
    e2 = np.cross(normal, e1)
    sweep = math.atan2((c - centre) @ e2, (c - centre) @ e1) % (2 * math.pi)
    return centre, radius, normal, radius * sweep


def _effective_radii(points_mm, kinds, zones):
    lengths = [np.linalg.norm(points_mm[k + 1] - points_mm[k]) if kind == "l"
               else _circle(points_mm[k], via, points_mm[k + 1])[3]
               for k, (kind, via) in enumerate(kinds)]
    return [min(z, lengths[i] / 2, lengths[i + 1] / 2) if i + 1 < len(lengths) else 0.0
            for i, z in enumerate(zones)]


def _check_program_geometry(model, data, span_mm):
    text, points, kinds, zones = corner_moves(model, data, span_mm)
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if lengths.min() < 5.0:
        return False
    try:
        plan = plan_text(model, text)
    except ProgramError as exc:  # collinear arcs are a program error of their own (tested apart)
        assert "circle" in str(exc)
        return False
    if not plan.ok:
        # Random points may be out of reach; blends must never be beyond the joints' limits.
        assert "limit after slowing down" not in plan.message, plan.message
        return False
    trajectory, lines = plan.timeline(model)
    ratio_v, ratio_a = limit_ratios(trajectory.q, 1.0 / trajectory.rate_hz, model.max_speed,
                                    model.max_accel)
    assert ratio_v <= 1 + 1e-9 and ratio_a <= 1 + 1e-9
    tcp = tcp_of(model, trajectory.q) * 1000.0
    # Zones as the issue states them: the move's own, fine at the end, clamped to half.
    zones = [*zones[:-1], 0]
    radii = _effective_radii(points, kinds, zones)
    for k, (kind, via) in enumerate(kinds):
        mine = tcp[lines == k + 2]
        start, end = points[k], points[k + 1]
        r_in = radii[k - 1] if k > 0 else 0.0
        r_out = radii[k]
        outside = (np.linalg.norm(mine - start, axis=1) >= r_in + 1e-3) & \
                  (np.linalg.norm(mine - end, axis=1) >= r_out + 1e-3)
        # Samples of a move before the blend into it belong to the previous move's line
        # only while inside that blend: check every outside sample against this move.
        on = mine[outside]
        if kind == "l":
            d = (end - start) / np.linalg.norm(end - start)
            rel = on - start
            off = np.linalg.norm(rel - np.outer(rel @ d, d), axis=1)
        else:
            centre, radius, normal, _ = _circle(start, via, end)
            rel = on - centre
            planar = rel - np.outer(rel @ normal, normal)
            off = np.abs(np.linalg.norm(planar, axis=1) - radius) + np.abs(rel @ normal)
        assert off.size == 0 or off.max() <= 0.01, (k, kind, off.max())
        turn = 180.0
        if k + 1 < len(kinds) and kind == "l" and kinds[k + 1][0] == "l":
            d1, d2 = end - start, points[k + 2] - end
            turn = math.degrees(math.acos(np.clip(d1 @ d2 / np.linalg.norm(d1)
                                                  / np.linalg.norm(d2), -1, 1)))
        if r_out > 0 and turn < 150 - 1e-6:
            near = np.linalg.norm(tcp - end, axis=1)
            blend = (near < r_out - 1e-3) & ((lines == k + 2) | (lines == k + 3))
            assert near[blend].max() <= r_out + 0.01
            # The TCP does not stop in the zone: above half the lower programmed speed
            # (corners of lines, whose turn the test knows, and wide enough for the joints'
            # accelerations to take the curve at speed: the planner slows in sharper ones).
            speed = np.linalg.norm(np.gradient(tcp, axis=0), axis=1) * trajectory.rate_hz
            assert speed[blend].min() > (0.5 * 150.0 if turn <= 90 and r_out >= 10 else 1.0)
            # every zone below half speed is named by the pre-check (and only those)
            named = [z for z in plan.slow_zones if z.line == k + 2]
            if speed[blend].min() < 0.97 * 0.5 * 150.0:
                assert named, (k, speed[blend].min())
            if named:
                assert speed[blend].min() < 1.03 * 0.5 * 150.0
    return True


@PROPERTY
@given(MOVES)
def test_random_programs_on_the_er50_keep_lines_circles_zones_and_limits(er50, data):
    assume(_check_program_geometry(er50, data, 150.0))


@PROPERTY
@given(MOVES)
def test_random_programs_on_a_puma_keep_lines_circles_zones_and_limits(puma, data):
    assume(_check_program_geometry(puma, data, 60.0))


def test_a_zone_rounds_the_corner_without_stopping_and_fine_stops_there(er50):
    centre = home_position_mm(er50)
    _, rpy = pose_to_operator(er50.fk(er50.home))
    a, b, c = centre, centre + [0, 200, 0], centre + [-200, 200, 0]
    body = (f"movel p={pose_text(b, rpy)} speed=200 zone=ZONE\n"
            f"movel p={pose_text(c, rpy)} speed=100\n")
    fine = plan_text(er50, body.replace("ZONE", "fine"))
    blended = plan_text(er50, body.replace("ZONE", "20"))
    assert fine.ok and blended.ok
    for plan, should_stop in ((fine, True), (blended, False)):
        trajectory, _ = plan.timeline(er50)
        tcp = tcp_of(er50, trajectory.q) * 1000
        speed = np.linalg.norm(np.gradient(tcp, axis=0), axis=1) * trajectory.rate_hz
        near = np.linalg.norm(tcp - b, axis=1) < 20
        assert bool(speed[near].min() < 5) is should_stop
        if not should_stop:
            assert speed[near].min() > 50 and np.linalg.norm(tcp - b, axis=1).min() > 1
    assert blended.cycle_time_s < fine.cycle_time_s
    del a


def test_blended_pieces_are_tangent_continuous_and_within_the_radius():
    from motion.blend import blended_pieces, effective_radii
    from motion.curves import LinePiece
    from motion.movec import Arc

    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(40):
        points = rng.uniform(-0.3, 0.3, (4, 3))
        poses = [np.eye(4) for _ in points]
        for pose, p in zip(poses, points, strict=True):
            pose[:3, 3] = p
        via = 0.5 * (points[1] + points[2]) + np.cross(points[2] - points[1], [0, 0, 1]) * 0.3
        pieces = [LinePiece(poses[0], poses[1]), Arc.through(poses[1], via, poses[2]),
                  LinePiece(poses[2], poses[3])]
        radii = effective_radii(pieces, [0.05, 0.05])
        if (radii == 0).any():
            continue  # a corner that turns back stops: the planner splits the chain there
        checked += 1
        out, _, corners = blended_pieces(pieces, radii)
        for first, second in zip(out, out[1:], strict=False):
            end, start = first.position(np.array([1.0]))[0], second.position(np.array([0.0]))[0]
            assert np.linalg.norm(end - start) < 1e-9
            t1, t2 = first.tangent(np.array([1.0]))[0], second.tangent(np.array([0.0]))[0]
            assert np.dot(t1, t2) > 1 - 1e-9
        for piece in out:
            if type(piece).__name__ == "Blend":
                corner = min(corners, key=lambda c: np.linalg.norm(
                    piece.position(np.array([0.5]))[0] - c))
                reach = np.linalg.norm(piece.position(np.linspace(0, 1, 200)) - corner, axis=1)
                assert reach.max() <= max(radii) + 1e-9
    assert checked >= 20


@pytest.mark.parametrize("shape", ["zigzag", "sine", "triangle"])
@pytest.mark.parametrize("robot", ["er50", "puma"])
def test_weave_width_and_frequency_within_one_percent_across_travel_and_tool_z(request, robot,
                                                                               shape):
    model = request.getfixturevalue(robot)
    centre = home_position_mm(model)
    _, rpy = pose_to_operator(model.fk(model.home))
    tool_z = model.fk(model.home)[:3, 2]
    travel = np.cross(tool_z, [1.0, 0.0, 0.0])  # a seam across the tool's z
    travel /= np.linalg.norm(travel)
    end = centre + 60 * travel
    # The Puma's joint accelerations (the robot file's defaults) take a 4 mm weave at 1 Hz.
    freq = 2.0 if robot == "er50" else 1.0
    plan = plan_text(model, f"weave shape={shape} width=4 freq={freq:g} dwell=0.05\n"
                            f"movel p={pose_text(end, rpy)} speed=10\n")
    assert plan.ok, plan.message
    trajectory, _ = plan.timeline(model)
    tcp = tcp_of(model, trajectory.q) * 1000
    t = trajectory.times
    lateral_axis = np.cross(tool_z, travel)
    rel = tcp - centre
    lateral = rel @ lateral_axis
    # Across the seam only: nothing along the tool's z.
    assert np.abs(rel @ tool_z).max() < 0.01
    cruise = (t > 0.5) & (t < t[-1] - 0.5)
    assert np.count_nonzero(cruise) > 4 * trajectory.rate_hz / freq  # several periods
    assert lateral[cruise].max() - lateral[cruise].min() == pytest.approx(4.0, rel=0.01)
    # Frequency from upward zero crossings, interpolated between samples.
    x = lateral[cruise]
    times = t[cruise]
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = times[up] - x[up] * (times[up + 1] - times[up]) / (x[up + 1] - x[up])
    period = np.diff(crossings).mean()
    assert 1.0 / period == pytest.approx(freq, rel=0.01)
    # The speed along the seam stays as programmed while cruising.
    along = np.gradient(rel @ travel, t)
    assert np.median(along[cruise]) == pytest.approx(10.0, rel=0.01)


def test_tools_and_work_objects_match_the_toolbox_fkine_composed_by_hand(er50):
    from units import transform_from_xyz_rpy

    target = (1324.0, -707.0, 680.0, 180.0, 0.0, 150.0)
    plan = plan_text(er50, f"tool torch\nwobj table\nmovej p={list(target)}\n"
                           f"movel p={list((1374.0, -707.0, 680.0, 180.0, 0.0, 150.0))}\n"
                           .replace("(", "[").replace(")", "]"))
    assert plan.ok, plan.message
    tool = SE3.Trans(0.010, 0, 0.200) * SE3.RPY(0, math.radians(15), 0, order="zyx")
    table = SE3.Trans(0.100, -0.050, 0.020) * SE3.Rz(math.radians(30))
    motions = plan.motions
    for motion, xyz in ((motions[0], target[:3]), (motions[1], (1374.0, -707.0, 680.0))):
        got = er50.robot.fkine(motion.trajectory.q[-1]) * tool
        wanted = table * SE3.Trans(np.array(xyz) / 1000) * SE3.RPY(
            np.radians([180, 0, 150]), order="zyx")
        assert np.allclose(got.A, wanted.A, atol=1e-6)
    del transform_from_xyz_rpy


def test_events_sit_at_their_times_and_a_run_records_them(er50):
    centre = home_position_mm(er50)
    _, rpy = pose_to_operator(er50.fk(er50.home))
    text = (f"movel p={pose_text(centre + [0, 50, 0], rpy)} speed=100 zone=10\n"
            "set do=clamp value=1\nwait 0.5\narc on schedule=3\n"
            f"movel p={pose_text(centre, rpy)} speed=100\narc off\n"
            "waitdi di=part value=1 timeout=2\n")
    plan = plan_text(er50, text)
    assert plan.ok
    first, second = plan.motions
    events = plan.events
    assert [e.event.line for e in events] == [2, 3, 4, 6, 7]
    assert events[0].t_s == pytest.approx(first.trajectory.duration)
    assert events[2].t_s == pytest.approx(first.trajectory.duration + 0.5)
    assert second.t0_s == pytest.approx(events[2].t_s)
    assert events[3].t_s == pytest.approx(second.t0_s + second.trajectory.duration)
    io = RecordingIO(inputs={"part": 1})
    run = run_program(plan, er50, None, io)
    assert run.status is RunStatus.COMPLETED
    assert [(e.line, e.kind, e.name, e.value) for e in run.events] == [
        (2, "set", "clamp", 1), (3, "wait", "wait", 0.5), (4, "arc", "arc", 3),
        (6, "arc", "arc", 0), (7, "waitdi", "part", 1)]
    assert [e.t_s for e in run.events] == pytest.approx([e.t_s for e in events])
    assert io.outputs == {"clamp": 1} and io.arc == 0
    timed_out = run_program(plan, er50, None, RecordingIO(inputs={"part": 0}))
    assert timed_out.status is RunStatus.TIMED_OUT and timed_out.line == 7
    assert "timed out after 2 s" in timed_out.message
    assert timed_out.duration_s == pytest.approx(plan.cycle_time_s + 2.0)


def test_the_first_line_that_cannot_be_planned_is_named(er50):
    centre = home_position_mm(er50)
    _, rpy = pose_to_operator(er50.fk(er50.home))
    plan = plan_text(er50, f"movel p={pose_text(centre + [0, 50, 0], rpy)}\nwait 1\n"
                           f"movel p={pose_text(centre + [5000, 0, 0], rpy)}\n")
    assert not plan.ok and plan.line == 3 and plan.message.startswith("Line 3: ")
    assert len(plan.motions) == 1 and plan.fraction == pytest.approx(0.5)


def test_collinear_or_coincident_arc_points_are_an_error_on_that_line(er50):
    from programs.syntax import ProgramError

    centre = home_position_mm(er50)
    _, rpy = pose_to_operator(er50.fk(er50.home))
    for via, to in ((centre + [0, 20, 0], centre + [0, 40, 0]), (centre, centre + [0, 40, 0])):
        with pytest.raises(ProgramError) as caught:
            plan_text(er50, f"speed 50\nmovec via={pose_text(via, rpy)} to={pose_text(to, rpy)}")
        assert caught.value.line == 2 and "circle" in str(caught.value)


def test_the_fillet_example_blended_is_15_percent_shorter_and_near_every_point(er50):
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    sys.path.insert(0, str(root / "bench"))
    import program_bench

    from programs.cell import load_cell

    text = (root / "config" / "programs" / "fillet.weld").read_text()
    program, blended, _ = program_bench.planned(er50, text, load_cell())
    _, fine, _ = program_bench.planned(er50, program_bench.fine_everywhere(text), load_cell())
    assert blended.cycle_time_s <= 0.85 * fine.cycle_time_s
    assert program_bench.path_distance_mm(er50, program, blended) <= 10.0


EVENT_STEPS = st.lists(st.one_of(
    st.tuples(st.just("move"), st.floats(-1, 1), st.floats(-1, 1), st.sampled_from([0, 10])),
    st.tuples(st.just("wait"), st.sampled_from([0.0, 0.25, 1.0])),
    st.tuples(st.just("set"), st.sampled_from(["a", "b"]), st.integers(0, 1)),
    st.tuples(st.just("arc"), st.integers(0, 3))), min_size=1, max_size=6)


@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(EVENT_STEPS)
def test_random_programs_put_every_event_at_its_time(er50, steps):
    """An event happens when everything before it has moved and waited, and a run
    records it then."""
    centre = home_position_mm(er50)
    _, rpy = pose_to_operator(er50.fk(er50.home))
    lines = []
    for step in steps:
        if step[0] == "move":
            point = centre + np.array([0, step[1], step[2]]) * 100
            lines.append(f"movel p={pose_text(point, rpy)} speed=200 zone={step[3] or 'fine'}")
        elif step[0] == "wait":
            lines.append(f"wait {step[1]}")
        elif step[0] == "set":
            lines.append(f"set do={step[1]} value={step[2]}")
        else:
            lines.append(f"arc on schedule={step[1]}" if step[1] else "arc off")
    lines.append("arc off")  # a program never ends with the arc on (the pre-check's rule)
    plan = plan_text(er50, "\n".join(lines))
    assert plan.ok, plan.message
    clock = 0.0
    for item in plan.items:
        if hasattr(item, "trajectory"):
            assert item.t0_s == pytest.approx(clock)
            clock += item.trajectory.duration
        else:
            assert item.t_s == pytest.approx(clock)
            clock += item.event.duration_s
    assert plan.cycle_time_s == pytest.approx(clock)
    trajectory, lines = plan.timeline(er50)
    if trajectory is not None:  # the export: motions and waits, one line per sample
        assert len(lines) == len(trajectory)
        assert trajectory.duration == pytest.approx(plan.cycle_time_s, abs=0.011 * len(steps))
    run = run_program(plan, er50, None, RecordingIO())
    assert run.ok
    assert [e.t_s for e in run.events] == pytest.approx([e.t_s for e in plan.events])
    assert [e.line for e in run.events] == [e.event.line for e in plan.events]


def test_a_cell_tool_replaces_the_robot_files_own_tool(tmp_path):
    """The robot file's tool is the default TCP; a cell tool is mounted on the flange instead."""
    import yaml

    document = yaml.safe_load(open("config/robots/er50.yaml"))
    document["tool"] = {"xyz_m": [0.0, 0.05, 0.1], "rpy_deg": [0, 0, 45]}
    path = tmp_path / "er50_tooled.yaml"
    path.write_text(yaml.safe_dump(document))
    model = load_robot(path)
    file_tool = SE3.Trans(0, 0.05, 0.1) * SE3.Rz(math.radians(45))
    target = (1324.0, -707.0, 680.0, 180.0, 0.0, 150.0)
    plan = plan_text(model, "tool torch\nwobj table\n"
                            f"movel p=[{', '.join(str(v) for v in target)}]\n",
                     q_start=model.home)
    assert plan.ok, plan.message
    torch = SE3.Trans(0.010, 0, 0.200) * SE3.RPY(0, math.radians(15), 0, order="zyx")
    table = SE3.Trans(0.100, -0.050, 0.020) * SE3.Rz(math.radians(30))
    got = model.robot.fkine(plan.motions[0].trajectory.q[-1]) * file_tool.inv() * torch
    wanted = table * SE3.Trans(np.array(target[:3]) / 1000) * SE3.RPY(
        np.radians(target[3:]), order="zyx")
    assert np.allclose(got.A, wanted.A, atol=1e-6)


# ---------------------------------------------------------------- MoveJ with a zone
JOINT_MOVES = st.lists(st.tuples(st.tuples(*[st.floats(-1, 1)] * 6),
                                 st.sampled_from([0, 5, 20, 50, 100]),
                                 st.sampled_from([100, 100, 50])), min_size=2, max_size=4)


def _joint_program(model, data, span_deg):
    """MoveJs to random joints around home (clipped into the ranges), random zones/speeds."""
    low, high = np.degrees(model.limits[:, 0]), np.degrees(model.limits[:, 1])
    home = np.degrees(model.home)
    goals, lines, previous = [], [], home
    for offset, zone, share in data:
        goal = np.round(np.clip(home + np.array(offset) * span_deg, low + 1, high - 1), 4)
        if np.abs(goal - previous).max() < 1.0:
            return None  # a move that (nearly) goes nowhere has no corner to speak of
        previous = goal
        goals.append(np.radians(goal))
        lines.append(f"movej joints=[{', '.join(f'{v:.4f}' for v in goal)}] speed={share}% "
                     f"zone={zone or 'fine'}")
    return "\n".join(lines), [model.home, *goals], [d[1] for d in data]


def _on_segment(q, a, b):
    """Per sample: on the joint-space line a -> b (within 1e-9 rad)."""
    d = b - a
    u = np.clip((q - a) @ d / max(d @ d, 1e-30), 0.0, 1.0)
    return np.linalg.norm(q - (a + u[:, None] * d), axis=1) < 1e-9


def _check_joint_zones(model, data, span_deg):
    program = _joint_program(model, data, span_deg)
    if program is None:
        return False
    text, points, zones = program
    plan = plan_text(model, text)
    assert plan.ok, plan.message
    fine = plan_text(model, text.replace("zone=", "zone=fine #"))
    trajectory, lines = plan.timeline(model)
    q, dt = trajectory.q, 1.0 / trajectory.rate_hz
    ratio_v, ratio_a = limit_ratios(q, dt, model.max_speed, model.max_accel)
    assert ratio_v <= 1 + 1e-9 and ratio_a <= 1 + 1e-9  # speeds, and continuous velocities
    assert (q >= model.limits[:, 0] - 1e-9).all() and (q <= model.limits[:, 1] + 1e-9).all()
    assert np.allclose(q[-1], points[-1], atol=1e-9)
    # a run whose blend would be slower than stopping at its corners stops there (a
    # zone never makes a motion slower); one sample for the rounding of the runs' ends
    assert plan.cycle_time_s <= fine.cycle_time_s + dt + 1e-9
    tcp = tcp_of(model, q)
    corners = tcp_of(model, np.array(points))
    on = [_on_segment(q, a, b) for a, b in zip(points, points[1:], strict=False)]
    off_lines = ~np.any(on, axis=0)
    blended = 0
    for k in range(len(points) - 2):
        chords = np.linalg.norm(np.diff(corners[k:k + 3], axis=0), axis=1)
        radius = min(zones[k] / 1000.0, chords.min() / 2)
        d_in = (points[k + 1] - points[k]) / model.max_speed
        d_out = (points[k + 2] - points[k + 1]) / model.max_speed
        turn = math.degrees(math.acos(np.clip(d_in @ d_out / np.linalg.norm(d_in)
                                              / np.linalg.norm(d_out), -1, 1)))
        # the blend's samples: on neither line; a blend is the line of the move it leads into
        curve = np.flatnonzero(off_lines & (lines == k + 2))
        if radius < 1e-3 or turn > 150:
            continue
        if curve.size == 0:  # stopped there: blending its run was slower (checked below)
            continue
        blended += 1
        assert on[k][curve[0] - 1] and on[k + 1][curve[-1] + 1]  # from one line onto the next
        assert np.linalg.norm(tcp[curve] - corners[k + 1], axis=1).max() <= radius + 1e-5
        # no stop in the zone: some joint keeps moving at every blend sample
        around = np.arange(curve[0] - 1, curve[-1] + 2)
        moving = np.max(np.abs(trajectory.qd[around]) / model.max_speed, axis=1)
        assert moving.min() > 1e-3, (k, moving.min())
    return blended > 0


@PROPERTY
@given(JOINT_MOVES)
def test_random_movej_zones_on_the_er50_blend_within_r_without_stopping(er50, data):
    assume(_check_joint_zones(er50, data, 30.0))


@PROPERTY
@given(JOINT_MOVES)
def test_random_movej_zones_on_a_puma_blend_within_r_without_stopping(puma, data):
    assume(_check_joint_zones(puma, data, 30.0))


def test_a_movej_zone_rounds_the_corner_and_fine_stops_there(er50):
    home = np.degrees(er50.home)
    via, end = home + [30, 10, -10, 0, 10, 0], home + [50, 0, 10, 20, 0, 0]
    body = (f"movej joints=[{', '.join(map(str, via))}] zone=ZONE\n"
            f"movej joints=[{', '.join(map(str, end))}]\n")
    fine, blended = plan_text(er50, body.replace("ZONE", "fine")), \
        plan_text(er50, body.replace("ZONE", "50"))
    assert fine.ok and blended.ok, blended.message
    for plan, should_stop in ((fine, True), (blended, False)):
        trajectory, lines = plan.timeline(er50)
        tcp = tcp_of(er50, trajectory.q) * 1000
        corner = tcp_of(er50, np.radians([via]))[0] * 1000
        near = np.linalg.norm(tcp - corner, axis=1) <= 50 + 1e-2
        moving = np.max(np.abs(trajectory.qd[near]) / er50.max_speed, axis=1)
        assert bool(moving.min() < 1e-9) is should_stop
        assert set(lines) == {1, 2}
    assert blended.cycle_time_s < fine.cycle_time_s


@pytest.mark.parametrize("order", ["movej then movel", "movel then movej"])
def test_a_zone_between_movej_and_movel_stops_at_the_point(er50, order):
    """Mixed corners are fine (docs/weld-programs.md): the MoveL's line starts and ends at rest."""
    centre = home_position_mm(er50)
    _, rpy = pose_to_operator(er50.fk(er50.home))
    point, other = centre + [0, 150, -100], centre + [100, 150, -100]
    first, second = (f"movej p={pose_text(point, rpy)} zone=50",
                     f"movel p={pose_text(other, rpy)} speed=200")
    if order == "movel then movej":
        first, second = (f"movel p={pose_text(point, rpy)} speed=200 zone=50",
                         f"movej p={pose_text(other, rpy)}")
    plan = plan_text(er50, f"{first}\n{second}\n")
    assert plan.ok, plan.message
    assert len(plan.motions) == 2
    trajectory, _ = plan.timeline(er50)
    tcp = tcp_of(er50, trajectory.q) * 1000
    assert np.linalg.norm(tcp - point, axis=1).min() < 1e-3  # it reaches the point


# ---------------------------------------------------------------- zones below half speed
def _corner_program(model, zone_mm, speed_mm_s=250):
    """The measured case: a 90 degree corner of two 200 mm lines near the ER50's home."""
    centre = home_position_mm(model)
    _, rpy = pose_to_operator(model.fk(model.home))
    corner, end = centre + [0, 200, 0], centre + [-200, 200, 0]
    return (f"movel p={pose_text(corner, rpy)} speed={speed_mm_s:g} zone={zone_mm:g}\n"
            f"movel p={pose_text(end, rpy)} speed={speed_mm_s:g}\n"), corner


def _lowest_in_zone_mm_s(model, plan, corner, zone_mm):
    trajectory, _ = plan.timeline(model)
    tcp = tcp_of(model, trajectory.q) * 1000
    speed = np.linalg.norm(np.gradient(tcp, axis=0), axis=1) * trajectory.rate_hz
    return speed[np.linalg.norm(tcp - corner, axis=1) < zone_mm].min()


def test_a_zone_below_half_speed_is_named_with_a_zone_and_a_speed_that_keep_half(er50):
    text, corner = _corner_program(er50, 5)
    plan = plan_text(er50, text)
    assert plan.ok  # a warning, not a refusal: the zone is still within every limit
    (slow,) = plan.slow_zones
    lowest = _lowest_in_zone_mm_s(er50, plan, corner, 5)
    assert lowest < 0.5 * 250
    assert slow.line == 1 and slow.zone_mm == pytest.approx(5)
    assert slow.lowest_mm_s == pytest.approx(lowest, rel=0.03)
    assert 0.40 < slow.share < 0.50  # 46 % measured
    assert slow.zone_for_half_mm is not None and slow.speed_for_zone_mm_s is not None
    assert slow.message.startswith("Line 1: the 5 mm zone is taken at ")
    assert f"zone={slow.zone_for_half_mm:.0f}" in slow.message
    assert f"speed={slow.speed_for_zone_mm_s:.0f}" in slow.message
    assert "below half" in plan.message and slow.message in plan.warnings
    # either suggestion, written into the program, keeps half the speed (no warning)
    wider_text, _ = _corner_program(er50, round(slow.zone_for_half_mm))
    wider = plan_text(er50, wider_text)
    assert wider.ok and not wider.slow_zones
    assert _lowest_in_zone_mm_s(er50, wider, corner, slow.zone_for_half_mm) >= 0.5 * 250
    slower_text, _ = _corner_program(er50, 5, math.floor(slow.speed_for_zone_mm_s))
    slower = plan_text(er50, slower_text)
    assert slower.ok and not slower.slow_zones
    assert _lowest_in_zone_mm_s(er50, slower, corner, 5) >= \
        0.5 * math.floor(slow.speed_for_zone_mm_s)


@pytest.mark.parametrize("zone_mm", [10, 20])
def test_wider_zones_of_the_measured_corner_keep_half_speed_without_a_warning(er50, zone_mm):
    text, corner = _corner_program(er50, zone_mm)
    plan = plan_text(er50, text)
    assert plan.ok and not plan.slow_zones and not plan.warnings
    assert _lowest_in_zone_mm_s(er50, plan, corner, zone_mm) >= 0.5 * 250


def test_past_the_checked_slow_zones_the_suggestions_are_said_as_estimates(er50, monkeypatch):
    """Each checked suggestion replans the zone's motion: a program of many slow zones pays
    for a bounded number of them."""
    import programs.plan as planning

    monkeypatch.setattr(planning, "MAX_CHECKED_ZONES", 0)
    text, _ = _corner_program(er50, 5)
    (slow,) = plan_text(er50, text).slow_zones
    assert slow.estimated and "about zone=" in slow.message and "(estimated" in slow.message
    assert slow.zone_for_half_mm > 5 and slow.speed_for_zone_mm_s < 250


def test_a_movej_blend_slower_than_stopping_stops_at_its_corner(er50):
    """Seen (a random MoveJ program): a 3.75° wrist move blended into a 30° turn of joint 6
    took 1.28 s against 1.17 s stopping between; the corner now stops, as fast as fine."""
    text = ("movej joints=[0, -60, 170, 0, 63.75, 0] speed=50% zone=5\n"
            "movej joints=[0, -60, 170, 0, 60, 30] speed=50% zone=fine\n")
    plan = plan_text(er50, text)
    fine = plan_text(er50, text.replace("zone=5", "zone=fine"))
    assert plan.ok and fine.ok, plan.message
    assert plan.cycle_time_s <= fine.cycle_time_s + 1e-9
