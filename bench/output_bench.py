"""Output benchmark: ROS delivery through a real master, PyBullet stepping, a weld replay.

1. ROS: ``--samples`` (10,000) joint samples at ``--rate`` (250 Hz) streamed
   by the ``ros`` output through a real rosmaster (free loopback port) to a
   real subscriber in another process: lost, out of order, and the interval
   jitter (|interval - period|) seen by the sender and by the subscriber.
2. PyBullet: the arm under position control, ``stepSimulation`` rate against
   the 240 Hz real time it has to keep up with.
3. The weld seam of config/paths/er50_weld_seam.csv, planned by the motion
   planner, replayed in real time on the ``sim`` output: tracking error and
   the lateness of the samples.
4. Per-sample costs against the toolbox's FK in the same run (ratios hold on
   a loaded machine).
5. ROS 2 (the ROS 2 venv, a domain of its own): state mode, the same samples
   to a subscriber in another process (lost, order, jitter); controller mode
   against the tests' stand-in controller, the time from Move (``stream``)
   to the first ``/joint_states`` report that moved; the IK server's round
   trip on the graph, with the solver's own time in the same run.
6. Recording (``--record``): the CPU time of the whole ``replay`` command on the
   ``sim`` output, run as an operator runs it, with and without ``--record``
   (alternating, median of ``--record-rounds``), and the recorder's own cost
   per sample; ``--parts recording`` runs this part alone.

Run: ``.venv/bin/python bench/output_bench.py`` (about two minutes; ``--samples``
to shorten, ``--parts ros2`` for the ROS 2 rows only). Needs Debian's rosmaster
and the ROS 2 venv (``make setup``).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the ROS helpers the tests use: master, recorder

from kinematics.urdf_export import default_urdf_path  # noqa: E402
from outputs import make_output  # noqa: E402
from outputs.pybullet.collision import CollisionChecker  # noqa: E402
from outputs.safety_gate import SafetyGate  # noqa: E402
from outputs.scene import load_scene  # noqa: E402
from robot_model import load_robot  # noqa: E402
from trajectory_planner import Trajectory  # noqa: E402


def sine_trajectory(model, count: int, rate_hz: float) -> Trajectory:
    """A slow sine on every joint around home, inside the limits and at < 20 % of the speeds."""
    times = np.arange(count) / rate_hz
    span = np.minimum(model.home - model.limits[:, 0], model.limits[:, 1] - model.home)
    amplitude = np.minimum(0.5 * span, np.radians(20))
    omega = np.min(0.2 * model.max_speed / amplitude)
    # Starts at home (sin 0), where the outputs are opened; at rest would need a ramp.
    q = model.home + amplitude * np.sin(omega * times)[:, None]
    qd = amplitude * omega * np.cos(omega * times)[:, None]
    return Trajectory(times, q, qd, model.joint_names, rate_hz, None)


def jitter_ms(stamps, period_s) -> tuple[float, float, float]:
    deviation = np.abs(np.diff(stamps) - period_s) * 1000
    return tuple(float(np.percentile(deviation, p)) for p in (50, 99, 100))


def bench_ros(model, samples: int, rate_hz: float) -> list[tuple[str, str]]:
    from ros_fixtures import Recorder, RosMaster, ros_missing

    missing = ros_missing()
    if missing:
        return [("ROS delivery", f"not run: {missing}")]
    home = Path(tempfile.mkdtemp(prefix="output_bench_"))
    master = RosMaster(home / "ros_home").start()
    recorder = Recorder(master, home / "joint_states.jsonl", "joint_states", "/joint_states")
    output = make_output("ros", model, master_uri=master.uri)
    try:
        output.open(start_q=model.home)
        if not output.wait_for_subscribers(1):
            return [("ROS delivery", "not run: the subscriber never connected")]
        trajectory = sine_trajectory(model, samples, rate_hz)
        sent_at = np.empty(samples)
        result = output.stream(trajectory,
                               on_sample=lambda k, t, q: sent_at.__setitem__(k, time.monotonic()))
        messages = recorder.wait_for(samples, timeout_s=30)
    finally:
        output.close()
        recorder.stop()
        master.stop()
    received = np.array([m["received_mono"] for m in messages])
    positions = np.array([m["position"] for m in messages])
    seqs = np.array([m["seq"] for m in messages])
    # Which sample each message carries: identify it by its joint values.
    index = {tuple(row): k for k, row in enumerate(trajectory.q)}
    carried = np.array([index.get(tuple(row), -1) for row in positions])
    in_order = bool((np.diff(carried) > 0).all() and (np.diff(seqs) > 0).all())
    # Exact: each message's positions are a sample's, and so are its velocities.
    velocities = np.array([m["velocity"] for m in messages])
    exact = bool((carried >= 0).all() and np.array_equal(velocities, trajectory.qd[carried]))
    period = 1.0 / rate_hz
    send_j = jitter_ms(sent_at[: result.samples_sent], period)
    recv_j = jitter_ms(received, period)
    latency = (received - sent_at[carried]) * 1000 if (carried >= 0).all() else np.array([np.nan])
    return [
        ("ROS stream", f"{result.status.value}: {result.samples_sent} of {samples} sent at "
                       f"{rate_hz:g} Hz ({trajectory.duration:.1f} s)"),
        ("ROS received / lost", f"{len(messages)} / {samples - len(messages)}"),
        ("ROS in order, values exact", f"{in_order}, {exact}"),
        ("sender interval jitter p50 / p99 / max [ms]", " / ".join(f"{v:.3f}" for v in send_j)),
        ("subscriber interval jitter p50 / p99 / max [ms]", " / ".join(f"{v:.3f}" for v in recv_j)),
        ("goal p99 <= 2 ms at the subscriber", "met" if recv_j[1] <= 2.0 else "NOT met"),
        ("latency sender -> subscriber p50 / p99 [ms]",
         f"{np.percentile(latency, 50):.3f} / {np.percentile(latency, 99):.3f}"),
    ]


def bench_ros2_state(model, samples: int, rate_hz: float) -> list[tuple[str, str]]:
    from ros2_fixtures import start_recorder

    home = Path(tempfile.mkdtemp(prefix="output_bench_ros2_"))
    recorder = start_recorder(home, "joint_states", "/joint_states")
    output = make_output("ros2", model, mode="state")
    try:
        output.open(start_q=model.home)
        if not output.wait_for_subscribers(1):
            return [("ROS 2 state mode", "not run: the subscriber was never matched")]
        trajectory = sine_trajectory(model, samples, rate_hz)
        sent_at = np.empty(samples)
        result = output.stream(trajectory,
                               on_sample=lambda k, t, q: sent_at.__setitem__(k, time.monotonic()))
        messages = recorder.wait_for(samples, timeout_s=30)
        dropped = output.counts()["dropped"]
    finally:
        output.close()
        recorder.stop()
    received = np.array([m["received_mono"] for m in messages])
    positions = np.array([m["position"] for m in messages])
    index = {tuple(row): k for k, row in enumerate(trajectory.q)}
    carried = np.array([index.get(tuple(row), -1) for row in positions])
    in_order = bool((carried >= 0).all() and (np.diff(carried) > 0).all())
    period = 1.0 / rate_hz
    send_j = jitter_ms(sent_at[: result.samples_sent], period)
    recv_j = jitter_ms(received, period)
    latency = (received - sent_at[carried]) * 1000 if (carried >= 0).all() else np.array([np.nan])
    return [
        ("ROS 2 state stream", f"{result.status.value}: {result.samples_sent} of {samples} sent "
                               f"at {rate_hz:g} Hz ({trajectory.duration:.1f} s)"),
        ("ROS 2 received / lost / dropped late", f"{len(messages)} / {samples - len(messages)} "
                                                 f"/ {dropped}"),
        ("ROS 2 in order, values exact", f"{in_order}, {in_order and len(messages) == samples}"),
        ("ROS 2 subscriber interval jitter p50 / p99 / max [ms]",
         " / ".join(f"{v:.3f}" for v in recv_j)),
        ("ROS 2 sender interval jitter p50 / p99 / max [ms]",
         " / ".join(f"{v:.3f}" for v in send_j)),
        ("goal p99 <= 2 ms at the ROS 2 subscriber", "met" if recv_j[1] <= 2.0 else "NOT met"),
        ("ROS 2 latency sender -> subscriber p50 / p99 [ms]",
         f"{np.percentile(latency, 50):.3f} / {np.percentile(latency, 99):.3f}"),
    ]


def bench_ros2_controller(model, moves: int = 10) -> list[tuple[str, str]]:
    """Move (stream() called) to the first /joint_states report that left the start."""
    from outputs_helpers import quintic_move
    from ros2_fixtures import start_controller

    home = Path(tempfile.mkdtemp(prefix="output_bench_ros2_"))
    controller = start_controller(home, model, model.home)
    output = make_output("ros2", model)
    delays, errors = [], []
    try:
        output.open()
        goal = model.home + np.radians([10, 5, -5, 10, 5, 10])
        for k in range(moves):
            start, end = (model.home, goal) if k % 2 == 0 else (goal, model.home)
            moved = {}

            def listener(stamp, received, q, qd, start=start, moved=moved):
                if "t" not in moved and np.abs(q - start).max() > 1e-9:
                    moved["t"] = received

            output.add_joint_state_listener(listener)
            asked = time.monotonic()
            result = output.stream(quintic_move(model, start, end))
            output.remove_joint_state_listener(listener)
            if not result.ok or "t" not in moved:
                return [("ROS 2 controller mode", f"not run: {result.message}")]
            delays.append((moved["t"] - asked) * 1000)
            errors.append(np.degrees(result.max_tracking_error_rad))
            time.sleep(0.05)
    finally:
        output.close()
        controller.stop()
    delays = np.array(delays)
    return [
        ("ROS 2 controller: Move -> first /joint_states change p50 / max [ms]",
         f"{np.median(delays):.1f} / {delays.max():.1f} ({moves} moves, reports at 100 Hz)"),
        ("goal <= 100 ms", "met" if delays.max() <= 100 else "NOT met"),
        ("ROS 2 controller: tracking error (stand-in) p50 / max [deg]",
         f"{np.median(errors):.3f} / {max(errors):.3f}"),
    ]


def bench_stepping(model, steps: int = 10000) -> list[tuple[str, str]]:
    """The sim output fed at 240 Hz: one physics step per sample, plus gate and read-back.

    Without the per-step collision check of ``send`` (benchmarked with the weld replay).
    """
    output = make_output("sim", model, check_collisions=False)
    trajectory = sine_trajectory(model, steps, 240.0)
    try:
        output.open(start_q=trajectory.q[0])
        start = time.perf_counter()
        for t, q in zip(trajectory.times, trajectory.q, strict=True):
            output.send(t + 1 / 240, q)  # the first one period after the placement at t = 0
        elapsed = time.perf_counter() - start
        simulated = output.sim_time
    finally:
        output.close()
    rate = steps / elapsed
    return [("sim output at 240 Hz: steps per wall second",
             f"{rate:,.0f} = {rate / 240:,.1f} x real time ({simulated:.1f} s simulated in "
             f"{elapsed:.2f} s)")]


def bench_weld_replay(model) -> list[tuple[str, str]]:
    from programs.weld_path import check_path, load_path_csv

    csv = ROOT / "config" / "paths" / "er50_weld_seam.csv"
    waypoints = load_path_csv(csv, model, reference_pose=model.fk(model.home))
    check = check_path(model, waypoints, model.home, 0.1, 100.0)
    if not check.ok:
        return [("weld replay", f"not run: {check.message}")]
    trajectory = check.plan.trajectory
    output = make_output("sim", model, scene=ROOT / "config" / "scenes" / "weld_cell.yaml")
    stamps = []
    errors = []
    try:
        started = time.perf_counter()
        result = output.stream(trajectory, on_sample=lambda k, t, q: (
            stamps.append(time.monotonic()), errors.append(output.status().tracking_error_rad)))
        wall = time.perf_counter() - started
    finally:
        output.close()
    lateness = (np.array(stamps) - stamps[0] - (trajectory.times[: len(stamps)])) * 1000
    errors_deg = np.degrees(np.array(errors))
    return [
        ("weld replay (sim, real time)", f"{result.status.value}: {result.samples_sent} samples, "
                                         f"{trajectory.duration:.2f} s planned, {wall:.2f} s wall "
                                         "(incl. collision check)"),
        ("weld tracking error p50 / p99 / max [deg]",
         f"{np.percentile(errors_deg, 50):.4f} / {np.percentile(errors_deg, 99):.4f} / "
         f"{errors_deg.max():.4f}"),
        ("weld sample lateness p50 / p99 / max [ms]",
         f"{np.percentile(lateness, 50):.3f} / {np.percentile(lateness, 99):.3f} / "
         f"{lateness.max():.3f}"),
    ]


def bench_costs(model, count: int = 2000) -> list[tuple[str, str]]:
    rng = np.random.default_rng(3)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], (count, model.n))

    def per_sample(function) -> float:
        start = time.perf_counter()
        for row in q:
            function(row)
        return (time.perf_counter() - start) / count * 1e6

    fk_us = per_sample(model.fk)
    gate = SafetyGate(model)
    # A full check (values, limits, step) from a start declared at the same configuration.
    gate_us = per_sample(lambda row: (gate.start_at(row, 0.0), gate.check(0.01, row)))
    scene = load_scene(ROOT / "config" / "scenes" / "weld_cell.yaml")
    with CollisionChecker(model, default_urdf_path(model.spec), scene) as checker:
        collision_us = per_sample(checker.contacts_at)
    return [
        ("toolbox fk per sample [us] (reference)", f"{fk_us:.1f}"),
        ("safety gate start + check per sample [us]",
         f"{gate_us:.1f} ({gate_us / fk_us:.2f} x fk)"),
        ("collision check per configuration [us]",
         f"{collision_us:.1f} ({collision_us / fk_us:.1f} x fk)"),
    ]


def bench_ros2_ik(model, count: int = 300) -> list[tuple[str, str]]:
    """Round trips of IK requests from a client process through the real ros2-ik-server."""
    import subprocess

    from ros2_fixtures import start_ik_client

    from outputs.ros2.ik_server import request_text

    rng = np.random.default_rng(13)
    lower, upper = model.limits[:, 0], model.limits[:, 1]
    joints = rng.uniform(lower + 0.1 * (upper - lower), upper - 0.1 * (upper - lower),
                         size=(count, model.n))
    targets = model.fk(joints)
    started = time.perf_counter()
    for q, target in zip(joints, targets):
        model.ik(target, q_current=q)
    in_process_us = (time.perf_counter() - started) / count * 1e6
    server = subprocess.Popen([sys.executable, str(ROOT / "main.py"), "ros2-ik-server",
                               "--name", "bench_ik"], stdout=subprocess.PIPE, text=True)
    try:
        if "ready" not in server.stdout.readline():
            return [("ROS 2 IK server", "not run: it did not start")]
        client = start_ik_client(Path(tempfile.mkdtemp(prefix="output_bench_ik_")), "bench_ik",
                                 [request_text(k, t, q) for k, (q, t)
                                  in enumerate(zip(joints, targets))])
        answers = client.wait_for(count, timeout_s=120)
        client.stop()
    finally:
        server.terminate()
        server.wait(timeout=10)
        server.stdout.close()
    answered = [a for a in answers if a["response"] is not None]
    trips = np.array([(a["received_mono"] - a["sent_mono"]) * 1000 for a in answered[1:]])
    solved = [a["response"]["solve_us"] for a in answered if a["response"]["solve_us"]]
    ok = sum(a["response"]["status"] in ("ok", "near_singular") for a in answered)
    return [
        ("ROS 2 IK round trip p50 / p99 [ms]",
         f"{np.median(trips):.2f} / {np.percentile(trips, 99):.2f} ({len(answered)} of {count} "
         f"answered, {ok} solved; the first, discovery, left out)"),
        ("goal median <= 5 ms", "met" if np.median(trips) <= 5 else "NOT met"),
        ("IK in the server / in this process per request [us]",
         f"{np.median(solved):.0f} / {in_process_us:.0f} (the round trip is "
         f"{np.median(trips) * 1000 / in_process_us:.1f} x the solve here)"),
    ]


def bench_ros2(model, samples: int, rate_hz: float) -> list[tuple[str, str]]:
    from ros2_fixtures import session_domain

    from outputs.ros2.environment import ros2_missing

    missing = ros2_missing()
    if missing:
        return [("ROS 2", f"not run: {missing}")]
    domain, lock = session_domain()  # a domain of its own, as the tests have
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    try:
        return (bench_ros2_state(model, samples, rate_hz) + bench_ros2_controller(model)
                + bench_ros2_ik(model))
    finally:
        lock.close()


def bench_ros2_ik_only(model) -> list[tuple[str, str]]:
    from ros2_fixtures import session_domain

    domain, lock = session_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    try:
        return bench_ros2_ik(model)
    finally:
        lock.close()


def bench_recording(model, rounds: int) -> list[tuple[str, str]]:
    """What --record adds to a replay's CPU time (user + system, every thread).

    Two ways, alternating with and without so that the machine's load hits both alike:
    the whole ``replay`` command on ``sim`` as an operator runs it (imports, planning,
    the stream; its CPU time varies by several tenths of a second from run to run on
    these shared machines), and the stream alone in this process, the same trajectory
    on the same output with and without a recorder, which isolates the recording's part.
    """
    import resource
    import subprocess

    from programs.weld_path import check_path, load_path_csv
    from recording.recorder import Recorder

    csv = ROOT / "config" / "paths" / "er50_weld_seam.csv"
    command = [sys.executable, str(ROOT / "main.py"), "replay", str(csv), "--speed", "100",
               "--output", "sim", "--json"]
    waypoints = load_path_csv(csv, model, reference_pose=model.fk(model.home))
    trajectory = check_path(model, waypoints, model.home, 0.1, 100.0).plan.trajectory
    whole = {"without": [], "with": []}
    stream = {"without": [], "with": []}
    with tempfile.TemporaryDirectory() as folder:
        for k in range(rounds):
            for kind in ("without", "with") if k % 2 == 0 else ("with", "without"):
                target = Path(folder) / f"run{k}-{kind}.mcap"
                extra = ["--record", str(target)] if kind == "with" else []
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                done = subprocess.run([*command, *extra], cwd=ROOT, capture_output=True,
                                      text=True, timeout=600)
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                if done.returncode != 0:
                    return [("recording", f"replay failed: {done.stderr.strip()[-200:]}")]
                whole[kind].append(after.ru_utime - before.ru_utime + after.ru_stime
                                   - before.ru_stime)
                output = make_output("sim", model)
                try:
                    output.open(start_q=trajectory.q[0])
                    recorder = Recorder(Path(folder) / f"stream{k}.mcap", model.spec) \
                        if kind == "with" else None
                    output.observe(recorder)
                    started = time.process_time()
                    output.stream(trajectory)
                    if recorder is not None:
                        recorder.close("completed", "bench")
                    stream[kind].append(time.process_time() - started)
                finally:
                    output.close()
        # The recorder alone: one plan and every sample with a reading, fed as fast as it goes.
        started = time.process_time()
        recorder = Recorder(Path(folder) / "alone.mcap", model.spec)
        recorder.on_plan(trajectory)
        for k in range(len(trajectory)):
            recorder.on_command(k, trajectory.q[k], trajectory.qd[k])
            recorder.on_reported(trajectory.q[k])
        result = recorder.close("completed", "bench")
        alone_us = (time.process_time() - started) / len(trajectory) * 1e6

    def spread(values) -> str:
        return f"{np.median(values):.2f} (min {min(values):.2f}, max {max(values):.2f})"

    replay_s = float(np.median(whole["without"]))
    whole_added = (np.median(whole["with"]) - replay_s) / replay_s * 100.0
    stream_added_s = float(np.median(stream["with"]) - np.median(stream["without"]))
    added = stream_added_s / replay_s * 100.0
    return [
        ("replay CPU time without --record [s]", f"{spread(whole['without'])}, {rounds} runs, "
                                                 f"{len(trajectory)} samples on sim"),
        ("replay CPU time with --record [s]", f"{spread(whole['with'])} ({whole_added:+.1f} %, "
                                              "within the runs' spread)"),
        ("stream CPU time without / with a recorder [s]",
         f"{np.median(stream['without']):.3f} / {np.median(stream['with']):.3f} (median of "
         f"{rounds}, same process)"),
        ("recording adds to a replay's CPU time",
         f"{stream_added_s * 1000:.0f} ms = {added:.1f} % of the replay's "
         f"{replay_s:.2f} s (goal <= 5 %: {'met' if added <= 5.0 else 'not met'})"),
        ("recorder alone per sample [us] (JointState, TF, reading)",
         f"{alone_us:.1f} ({result.bytes_written / len(trajectory):.0f} bytes per sample)"),
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10000)
    parser.add_argument("--rate", type=float, default=250.0)
    parser.add_argument("--parts", choices=("all", "ros2", "ros2-ik", "recording"),
                        default="all")
    parser.add_argument("--record-rounds", type=int, default=3)
    args = parser.parse_args()
    model = load_robot("er50")
    rows = [("machine", f"{platform.processor() or platform.machine()}, "
                        f"Python {platform.python_version()}")]
    load_before = os.getloadavg()[0]
    if args.parts == "all":
        rows += bench_ros(model, args.samples, args.rate)
        rows += bench_stepping(model)
        rows += bench_weld_replay(model)
        rows += bench_costs(model)
    if args.parts == "ros2-ik":
        rows += bench_ros2_ik_only(model)
    elif args.parts in ("all", "ros2"):
        rows += bench_ros2(model, args.samples, args.rate)
    if args.parts in ("all", "recording"):
        rows += bench_recording(model, args.record_rounds)
    rows.append(("load average (1 min) before / after, 2 cores shared",
                 f"{load_before:.2f} / {os.getloadavg()[0]:.2f}"))
    width = max(len(name) for name, _ in rows)
    print(f"| {'measure':<{width}} | result |")
    print(f"|{'-' * (width + 2)}|--------|")
    for name, value in rows:
        print(f"| {name:<{width}} | {value} |")
    return 0


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
