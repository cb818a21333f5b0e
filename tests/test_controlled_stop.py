"""A pause or a stop is a controlled deceleration along the planned path, never a step.

Checked on the samples the robot is given, as a drive would see them: every joint's second
difference over the sample period squared within its limit (the last sample repeated twice:
the robot holds after it), the TCP on its planned line while it slows down, the quickest
stop of a joint-space line against its hand-derived value; on the stopping segment alone
(random robots, random plans, random stop times), on an output's stream (virtual clock), in
the window's output process, and through ``run`` in real processes (SIGUSR1 pause, SIGINT
stop; ``--trace`` and ``--json``).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, seed, settings
from hypothesis import strategies as st
from robot_files import joint, write_robot

from motion.stopping import StopKind, stopping_segment
from outputs import make_output
from outputs.base import StreamStatus
from robot_model import load_robot
from trajectory_planner import plan_movej, plan_movel
from units import pose_to_operator

ROOT = Path(__file__).resolve().parent.parent
# The second difference of samples written with 6 decimals of a degree: its round-off
# (4e-6 deg / 0.01^2 s^2 = 0.04 deg/s^2) is far below this allowance [deg/s^2].
TRACE_ROUND_OFF_DEG_S2 = 0.1


def held_accelerations(q, dt):
    """|second difference| / dt^2 per sample and joint, the last sample held twice."""
    q = np.vstack([q, q[-1:], q[-1:]])
    return np.abs(np.diff(q, 2, axis=0)) / dt ** 2


class VirtualClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def sleep(self, seconds):
        self.t += max(seconds, 0.0)


def far_movej(model, share=0.15):
    lower, upper = model.spec.limits.T
    start = lower + share * (upper - lower)
    return start, plan_movej(model, start, upper - share * (upper - lower)).trajectory


# ----------------------------------------------------------------- the segment alone

@pytest.fixture(scope="module")
def random_robots(tmp_path_factory):
    """Arms of random dimensions, speeds and accelerations (no robot the product ships)."""
    rng = np.random.default_rng(18)
    directory = tmp_path_factory.mktemp("robots")
    robots = []
    for r in range(4):
        joints = []
        for i in range(6):
            spec = joint(f"joint_{i + 1}", rng.uniform(0, 0.6) if i in (1, 2) else 0.0,
                         [90, 0, 90, -90, 90, 0][i], rng.uniform(0, 0.5) if i in (0, 3, 5)
                         else 0.0, (-160, 160), speed=float(rng.uniform(60, 250)))
            spec["max_accel_deg_s2"] = float(rng.uniform(100, 1200))
            joints.append(spec)
        robots.append(load_robot(write_robot(directory, f"random_{r}", joints), toolbox=False))
    return robots


@seed(18)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_a_stop_from_any_moment_of_any_movej_keeps_every_joint_within_its_limit(
        random_robots, data):
    model = random_robots[data.draw(st.integers(0, len(random_robots) - 1))]
    lower, upper = model.spec.limits.T
    a = data.draw(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6))
    b = data.draw(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6))
    override = data.draw(st.floats(0.1, 1.0))
    start, goal = lower + np.array(a) * (upper - lower), lower + np.array(b) * (upper - lower)
    trajectory = plan_movej(model, start, goal, speed_override=override).trajectory
    if len(trajectory) < 4:
        return
    k = data.draw(st.integers(1, len(trajectory) - 2))
    segment = stopping_segment(trajectory, k, model.max_accel)
    dt = 1.0 / trajectory.rate_hz
    joints = np.vstack([trajectory.q[: k + 1], segment.q]) if len(segment.q) else \
        trajectory.q[: k + 1]
    ratio = held_accelerations(joints, dt) / model.max_accel
    assert ratio.max() <= 1.0 + 1e-9  # the plan's own samples run at the limit, to round-off
    if len(segment.q):
        # along the path: each stopping sample is the plan's joint line, going forward
        path = (segment.q - start) / np.where(goal != start, goal - start, 1.0)
        moving = np.abs(goal - start) > 1e-6
        assert np.ptp(path[:, moving], axis=1).max() <= 1e-9
        assert np.all(np.diff(segment.path_times) >= 0)
        assert segment.rest_path_time_s <= trajectory.duration + 1e-12


@seed(23)
@settings(max_examples=40, deadline=None, database=None)  # (the same draws on every machine)
@given(data=st.data())
def test_a_stop_a_controller_splines_keeps_the_limit_from_the_plans_velocity_to_rest(
        random_robots, data):
    """A controller splining through positions and velocities (ros2_control's) passes the
    last sample with the plan's own velocity: the stop's deceleration starts there, and its
    last point is where a constant deceleration within the limits rests. Seen: a stop
    measured from the last two samples alone, its first segment at 3-5x the limit (the plan
    accelerating, the stop braking), and the spline into the rest one period on at 3x."""
    model = random_robots[data.draw(st.integers(0, len(random_robots) - 1))]
    a = data.draw(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6))
    b = data.draw(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6))
    trajectory = _movej_between(model, a, b)
    if len(trajectory) < 4:
        return
    _splined_stop_keeps_the_limit(model, trajectory,
                                  data.draw(st.integers(1, len(trajectory) - 2)))


def test_a_splined_stop_from_an_accelerating_joint_keeps_the_limit(random_robots):
    """Seen in CI: the first step's feasible advances fell between the grid's candidates
    (its half bound), and the gentlest, no slowing at all, was taken: 2.99x the limit."""
    model = random_robots[1]
    trajectory = _movej_between(model, [0.5, 0.87890625, 0.25, 0.5, 0.5, 0.5],
                                [0.5, 0.375, 0.75, 0.5, 0.5, 0.5])
    _splined_stop_keeps_the_limit(model, trajectory, 32)


def _movej_between(model, a, b):
    lower, upper = model.spec.limits.T
    return plan_movej(model, lower + np.array(a) * (upper - lower),
                      lower + np.array(b) * (upper - lower)).trajectory


def _splined_stop_keeps_the_limit(model, trajectory, k: int) -> None:
    """The controller's cubic (scipy's) through sample k and the splined stop from it."""
    from scipy.interpolate import CubicHermiteSpline

    segment = stopping_segment(trajectory, k, model.max_decel, splined=True)
    if len(segment.q) < 2:
        return
    spline = CubicHermiteSpline(np.r_[0.0, segment.times], np.vstack([trajectory.q[k],
                                                                      segment.q]),
                                np.vstack([trajectory.qd[k], segment.qd]))
    during = np.linspace(0.0, segment.times[-1], 50 * len(segment.times))
    ratio = np.abs(spline(during, 2)) / model.max_decel
    assert ratio.max() <= 1.1  # (between samples, the cubic's own share: measured 1.08)
    np.testing.assert_allclose(spline(segment.times[-1], 1), 0.0, atol=1e-12)


def test_the_quickest_stop_of_a_joint_line_is_the_hand_derived_one(er50):
    """A MoveJ is a line in joint space q = q0 + u d; at cruise its path speed v = |du/dt| is
    bounded by the joints' decelerations as a = min_i(decel_i / |d_i|): it rests after
    v / a seconds, v^2 / (2 a) along u. The greedy stop meets both to a sample period."""
    start, trajectory = far_movej(er50)
    d = trajectory.q[-1] - trajectory.q[0]
    k = len(trajectory) // 2  # cruise: the middle of a long MoveJ
    dt = 1.0 / trajectory.rate_hz
    v = np.abs((trajectory.q[k] - trajectory.q[k - 1]) / d).max() / dt
    a = (er50.max_accel / np.abs(d)).min()
    segment = stopping_segment(trajectory, k, er50.max_accel)
    assert segment.duration_s == pytest.approx(v / a, abs=2 * dt)
    travelled = np.abs((segment.q[-1] - trajectory.q[k]) / d).max()
    assert travelled == pytest.approx(v * v / (2 * a), abs=v * dt)


def test_a_stop_keeps_the_tcp_on_its_line(er50):
    """A 250 mm/s MoveL stopped at full speed: the TCP (the model's FK, the toolbox's) stays
    on the planned line within 0.01 mm while it slows down, and rests past the stop point."""
    model = load_robot("er50")
    start_pose = model.fk(model.home)
    goal = start_pose.copy()
    goal[:3, 3] += [0.3, 0.4, -0.2]
    trajectory = plan_movel(model, model.home, goal, 0.25).trajectory
    k = len(trajectory) // 2
    segment = stopping_segment(trajectory, k, model.max_decel)
    assert len(segment.q) > 1
    tcp = model.fk(segment.q)[:, :3, 3]
    a, b = start_pose[:3, 3], goal[:3, 3]
    direction = (b - a) / np.linalg.norm(b - a)
    off = tcp - a
    across = off - np.outer(off @ direction, direction)
    assert np.linalg.norm(across, axis=1).max() <= 1e-5
    along = off @ direction
    assert np.all(np.diff(along) > 0)  # forward, never back
    assert along[0] > (model.fk(trajectory.q[k])[:3, 3] - a) @ direction
    ratio = held_accelerations(np.vstack([trajectory.q[: k + 1], segment.q]),
                               1.0 / trajectory.rate_hz) / model.max_decel
    assert ratio.max() <= 1.0 + 1e-9
    assert segment.tcp_distance_m == pytest.approx(
        np.linalg.norm(tcp[-1] - model.fk(trajectory.q[k])[:3, 3]), rel=1e-3)


def quick_er50_file(tmp_path, decel_over_accel: float):
    """The ER50's file with every joint's max_decel_deg_s2 a multiple of its acceleration
    limit: (its YAML as data, its path)."""
    spec = yaml.safe_load((ROOT / "config" / "robots" / "er50.yaml").read_text())
    for entry in spec["joints"]:
        entry["max_decel_deg_s2"] = decel_over_accel * entry["max_accel_deg_s2"]
    path = tmp_path / "er50_quick.yaml"
    path.write_text(yaml.safe_dump(spec))
    return spec, path


def test_max_decel_in_a_robot_file(tmp_path):
    spec, path = quick_er50_file(tmp_path, 2)
    quick = load_robot(path, toolbox=False)
    np.testing.assert_allclose(quick.max_decel, 2 * quick.max_accel)
    plain = load_robot("er50", toolbox=False)
    np.testing.assert_allclose(plain.max_decel, plain.max_accel)  # the default
    spec["joints"][2]["max_decel_deg_s2"] = 100  # below its acceleration limit
    path.write_text(yaml.safe_dump(spec))
    from errors import RobotFileError

    with pytest.raises(RobotFileError, match=r"joints\[2\]\.max_decel_deg_s2' is 100; allowed 340"):
        load_robot(path, toolbox=False)


# ----------------------------------------------------------------- an output's stream

def stream_and_stop(output, trajectory, at_sample, kinds):
    """Stream on a virtual clock; at sample ``at_sample`` ask ``kinds[0]``, one sample
    later ``kinds[1]`` (if any). The joints delivered and the result."""
    delivered = []

    def on_sample(k, t, q):
        delivered.append(np.array(q))
        for i, kind in enumerate(kinds):
            if len(delivered) == at_sample + i:
                output.stop(kind)

    clock = VirtualClock()
    result = output.stream(trajectory, on_sample=on_sample, clock=clock, sleep=clock.sleep)
    return np.array(delivered), result


def test_an_output_decelerates_and_holds_where_it_came_to_rest(er50, tmp_path):
    start, trajectory = far_movej(er50)
    output = make_output("none", er50)
    output.open(start_q=start)
    joints, result = stream_and_stop(output, trajectory, 60, [StopKind.STOP])
    assert result.status is StreamStatus.STOPPED
    assert result.stop.kind is StopKind.STOP and result.stop.samples > 10
    assert result.samples_sent == len(joints) == 60 + result.stop.samples
    np.testing.assert_array_equal(result.last_q, joints[-1])
    assert (held_accelerations(joints, 0.01) / er50.max_decel).max() <= 1.0 + 1e-9
    assert "decelerated along the path for 0.50 s" in result.message
    # the step the old stop made: the held sample right after a full-speed one
    step = held_accelerations(joints[:60], 0.01) / er50.max_accel
    assert step.max() > 40
    # the next motion starts where it rests
    after = plan_movej(er50, result.last_q, start).trajectory
    assert output.stream(after).ok


def test_a_stop_during_a_pause_decelerates_harder(tmp_path):
    _, path = quick_er50_file(tmp_path, 3)
    model = load_robot(path, toolbox=False)
    start, trajectory = far_movej(model)
    runs = {}
    for name, kinds in {"pause": [StopKind.PAUSE], "stop": [StopKind.STOP],
                        "pause, then stop": [StopKind.PAUSE, StopKind.STOP],
                        "stop, then pause": [StopKind.STOP, StopKind.PAUSE]}.items():
        output = make_output("none", model)
        output.open(start_q=start)
        joints, result = stream_and_stop(output, trajectory, 60, kinds)
        limit = model.max_accel if name == "pause" else model.max_decel
        assert (held_accelerations(joints, 0.01) / limit).max() <= 1.0 + 1e-9, name
        runs[name] = result.stop
    assert runs["stop"].duration_s == pytest.approx(runs["pause"].duration_s / 3, abs=0.02)
    assert runs["stop"].duration_s < runs["pause, then stop"].duration_s \
        < runs["pause"].duration_s
    assert runs["pause, then stop"].kind is StopKind.STOP
    assert runs["stop, then pause"] == runs["stop"]  # a pause never softens a stop


def test_the_windows_output_process_decelerates_too(er50):
    """ProcessOutput (the window's): the child computes the stop itself and reports each
    stopping sample with its own joints."""
    from outputs.process_output import ProcessOutput

    start, trajectory = far_movej(er50)
    output = ProcessOutput("none", er50)
    try:
        output.open(start_q=start)
        seen = []

        def on_sample(k, t, q):  # batches every 20 ms: a pause asked at speed
            seen.append((k, t, np.array(q)))
            if k >= 60 and len(seen) == k + 1:
                output.stop(StopKind.PAUSE)

        result = output.stream(trajectory, on_sample=on_sample)
        assert result.status is StreamStatus.STOPPED and result.stop.samples > 1
        joints = np.array([q for _, _, q in seen])
        assert len(joints) == result.samples_sent
        np.testing.assert_array_equal(joints[-1], result.last_q)
        assert (held_accelerations(joints, 0.01) / er50.max_accel).max() <= 1.0 + 1e-9
        assert [k for k, _, _ in seen] == sorted(k for k, _, _ in seen)
        assert seen[-1][0] == result.rest_index
    finally:
        output.close()


# ----------------------------------------------------------------- run, real processes

@pytest.fixture(scope="module")
def weld_program(tmp_path_factory, er50):
    """A full-speed MoveJ, then a 120 mm/s welded MoveL (about 3 s under the arc)."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))

    def pose(dx=0.0, dy=0.0, dz=0.0):
        return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz,
                                                      *rpy)) + "]"

    path = tmp_path_factory.mktemp("stop") / "weld.weld"
    path.write_text(f"movej p={pose(0, -500, -300)} speed=100%\n"
                    "set do=x value=1\n"
                    f"movej p={pose(0, 300, -300)} speed=100%\n"
                    "arc on schedule=1\n"
                    f"movel p={pose(0, -100, -300)} speed=120\n"
                    "arc off\n")
    return str(path)


@pytest.fixture(scope="module")
def weld_timeline(weld_program):
    """When each event comes [s from the start], from a run on the virtual clock (a
    real-time run follows the same plan): where to signal, as evidence rather than a guess.
    In this process: the same CLI without a subprocess's start-up."""
    from cli_run import run_main

    done = run_main("run", weld_program, "--json")
    summary = json.loads(done.out)
    assert summary["status"] == "completed", done.err
    return {(e["kind"], e["value"]): e["t_s"] for e in summary["events"]}


def start_run(program, trace):
    return subprocess.Popen(
        [sys.executable, "main.py", "run", program, "--output", "none", "--realtime",
         "--trace", str(trace), "--json"], cwd=ROOT, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_line(process, starts: str, timeout_s: float = 120.0) -> float:
    """The monotonic time the child's stderr said a line starting so (waiting for it)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if line.startswith(starts):
            return time.monotonic()
        assert line, f"the run ended before saying {starts!r}"
    raise AssertionError(f"no {starts!r} within {timeout_s} s")


def read_trace(path):
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    return rows[:, 0], rows[:, 1].astype(int), rows[:, 2:]


def limits_deg(model, which):
    return np.degrees(getattr(model, which))


def test_run_pauses_a_weld_and_stops_a_movej_along_their_paths(weld_program, weld_timeline,
                                                                 tmp_path, er50):
    """SIGUSR1 in the welded MoveL: the arc goes out before the robot holds, the joints
    decelerate within their acceleration limits, SIGUSR2 strikes the arc again and the
    program ends; SIGINT in a full-speed MoveJ of a second run: the quickest stop within the
    deceleration limits, the status stopped."""
    trace = tmp_path / "paused.csv"
    process = start_run(weld_program, trace)
    wait_for_line(process, "running weld.weld on none")
    struck, out = weld_timeline[("arc", 1)], weld_timeline[("arc", 0)]
    time.sleep((struck + out) / 2)  # the middle of the welded MoveL
    process.send_signal(signal.SIGUSR1)
    wait_for_line(process, "Paused at line")
    time.sleep(0.5)
    process.send_signal(signal.SIGUSR2)
    out, err = process.communicate(timeout=120)
    summary = json.loads(out)
    assert process.returncode == 0 and summary["status"] == "completed", err
    times, lines, joints = read_trace(trace)
    (pause,) = summary["pauses"]
    assert pause["line"] == 5
    gap = int(np.argmax(np.diff(times)))  # the hold
    assert lines[gap] == 5 and times[gap + 1] - times[gap] >= 0.4
    before = joints[: gap + 1]
    assert (held_accelerations(before, 0.01) - TRACE_ROUND_OFF_DEG_S2
            <= limits_deg(er50, "max_accel")).all()
    step = np.abs(np.diff(before, axis=0)).max(axis=1)  # [deg per sample]
    assert step[-20] > 0.02  # it was moving at the weld's speed when the pause came
    arcs = [e for e in summary["events"] if e["kind"] == "arc"]
    assert [e["value"] for e in arcs] == [1, 0, 1, 0]  # struck, out at the pause, again, off
    # out when the pause was asked: before the runner took the pause (once at rest)
    assert arcs[1]["line"] == 5 and arcs[1]["t_s"] < pause["t_s"]
    assert arcs[2]["t_s"] > pause["t_s"] + 0.4  # struck again after the hold

    trace = tmp_path / "stopped.csv"
    process = start_run(weld_program, trace)
    wait_for_line(process, "running weld.weld on none")
    time.sleep(weld_timeline[("set", 1)] / 2)  # the middle of the first MoveJ, at speed
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    summary = json.loads(out)
    assert process.returncode == 1 and summary["status"] == "stopped", err
    times, lines, joints = read_trace(trace)
    assert (held_accelerations(joints, 0.01) - TRACE_ROUND_OFF_DEG_S2
            <= limits_deg(er50, "max_decel")).all()
    speed = np.abs(np.diff(joints, axis=0)).max(axis=1) / 0.01
    assert speed.max() > 30 and lines[-1] == 1  # deg/s: stopped at speed, inside line 1
    assert "decelerated along the path" in summary["message"]
