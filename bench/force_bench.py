"""Force bench: the flange F/T sensor's error, hand guiding's speed bound and stop, the
sensor's cost per streamed sample.

1. Sensor error: at ``--poses`` (20) seeded random in-range poses of the ER50 (no
   floor), held by the drives, a hand force (seeded, 10..200 N, at a random point
   within 0.1 m of the TCP) is read back after 0.2 s against the force rotated by the
   model's FK and its torque r x F; the errors' median and max.
2. Hand guiding (T1, `outputs/hand_guiding.py`): pushes of 60 N and 150 N for 1 s at
   home, the fastest TCP speed commanded and measured (the sim's joints, over 50 ms),
   the distance and time from the release to rest.
3. Constant contact force (`outputs/contact_force.py`): 50 N pressed on a plate of
   contact stiffness 3e4, 1e5 and 3e5 N/m (a 5 mm probe sphere on tool0) while moving
   100 mm along it at 30 mm/s: the settle time (10 %) and the force after 0.3 s; and on
   1e5 N/m at 10, 30, 60 and 100 mm/s, the force error after 0.3 s by PyBullet's contact
   points (``--contact-speeds``: these rows only).
4. The sensor's cost: ``FlangeWrenchSensor.read`` per call, and the weld seam
   (config/paths/er50_weld_seam.csv) streamed in real time on the sim with the sensor
   read every sample and with the read taken out: the samples' lateness p50 / p95 / max
   (goal: p95 <= 2 ms with the sensor).

Run: ``.venv/bin/python bench/force_bench.py`` (about 35 s).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from motion.admittance import AdmittanceParams  # noqa: E402
from motion.speed_cap import T1_TCP_SPEED_M_S, OperatingMode  # noqa: E402
from outputs import make_output  # noqa: E402
from outputs.hand_guiding import PERIOD_S, guide  # noqa: E402
from outputs.scene import Scene  # noqa: E402
from robot_model import load_robot  # noqa: E402

LATENESS_GOAL_MS = 2.0


def hold(sim, q, seconds, t):
    for _ in range(round(seconds / PERIOD_S)):
        t += PERIOD_S
        sim.send(t, q)
    return t


def sensor_errors(model, poses: int) -> list[tuple[str, str]]:
    rng = np.random.default_rng(23)
    force_errors, torque_errors, relative = [], [], []
    margin = np.radians(10)
    for _ in range(poses):
        q = rng.uniform(model.limits[:, 0] + margin, model.limits[:, 1] - margin)
        # No floor: a random pose may reach below it, and the floor would push the arm.
        sim = make_output("sim", model, scene=Scene(None, (), "no floor"),
                          check_collisions=False)
        try:
            sim.open(start_q=q)
            t = hold(sim, q, 0.05, 0.0)
            direction = rng.normal(size=3)
            force = rng.uniform(10, 200) * direction / np.linalg.norm(direction)
            offset = rng.uniform(-0.1, 0.1, 3)
            sim.set_hand_force(force, offset)
            hold(sim, q, 0.2, t)
            reading = sim.wrench()
            pose = model.fk(sim.measured_q())
            flange = pose[:3, :3] @ model.spec.tool[:3, :3].T
            tool = model.spec.tool
            point = tool[:3, :3] @ offset + tool[:3, 3]
            expected = flange.T @ force
            force_errors.append(np.linalg.norm(reading.force_n - expected))
            torque_errors.append(np.linalg.norm(reading.torque_nm - np.cross(point, expected)))
            relative.append(force_errors[-1] / np.linalg.norm(force))
        finally:
            sim.close()
    f, m, r = map(np.array, (force_errors, torque_errors, relative))
    return [
        (f"F/T sensor |F error| median / max [N] ({poses} poses, 10..200 N)",
         f"{np.median(f):.4f} / {f.max():.4f} (relative max {r.max() * 100:.3f} %)"),
        ("F/T sensor |torque error| median / max [N m] (force within 0.1 m of the TCP)",
         f"{np.median(m):.5f} / {m.max():.5f}"),
    ]


def guiding(model) -> list[tuple[str, str]]:
    rows = []
    params = AdmittanceParams()
    for push in (60.0, 150.0):
        sim = make_output("sim", model, check_collisions=False)
        measured = []
        try:
            sim.open()
            result = guide(sim, model, OperatingMode.T1, lambda t, push=push: [0, push, 0], 1.0,
                           on_sample=lambda s, sim=sim, measured=measured: measured.append(
                               [sim.sim_time, *model.fk(sim.measured_q())[:3, 3]]))
        finally:
            sim.close()
        steps = np.diff(np.array(measured)[::5], axis=0)
        fastest = (np.linalg.norm(steps[:, 1:], axis=1) / steps[:, 0]).max()
        steady = min((push - params.deadband_n) / params.damping_n_s_m, T1_TCP_SPEED_M_S)
        rows.append((f"guide, {push:.0f} N for 1 s: TCP speed commanded / measured max "
                     f"[mm/s] (law {steady * 1000:.1f}, cap 250)",
                     f"{result.max_speed_m_s * 1000:.2f} / {fastest * 1000:.2f}"))
        rows.append((f"guide, {push:.0f} N: released, to rest in [mm] / [s] "
                     f"(v0 tau = {steady * params.mass_kg / params.damping_n_s_m * 1000:.1f} mm)",
                     f"{result.stop_distance_m * 1000:.2f} / {result.stop_time_s:.2f} "
                     f"({result.status.value})"))
    return rows


def _pressing_setup(model, directory: Path):
    """(a URDF whose tool0 is a 5 mm probe sphere, the joints above the plate, the goal
    100 mm along y) for the contact rows."""
    from kinematics.urdf_export import urdf_text

    probe = ('  <link name="tool0">\n    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
             '      <geometry><sphere radius="0.005"/></geometry>\n    </collision>')
    urdf = directory / "probe.urdf"
    urdf.write_text(urdf_text(model.spec).replace('  <link name="tool0">', probe, 1))
    pose = np.eye(4)
    pose[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    pose[:3, 3] = [1.5, -0.05, 0.5]
    q0 = model.ik(pose, model.home).q
    goal = pose.copy()
    goal[:3, 3] += [0.0, 0.1, 0.0]
    return urdf, q0, goal


def _soft_plate(sim, stiffness_n_m: float) -> tuple[int, int]:
    """(client, body) of a 400 x 400 x 40 mm plate of that contact stiffness under the probe."""
    from outputs.pybullet.bullet import pybullet

    client = sim._robot.client
    shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.2, 0.2, 0.02],
                                          physicsClientId=client)
    plate = pybullet.createMultiBody(0, shape, basePosition=[1.5, 0, 0.475],
                                     physicsClientId=client)
    pybullet.changeDynamics(plate, -1, contactStiffness=stiffness_n_m, contactDamping=2e3,
                            lateralFriction=0.3, physicsClientId=client)
    return client, plate


def contact(model) -> list[tuple[str, str]]:
    from outputs.contact_force import press_along
    from trajectory_planner import plan_movel

    rows = []
    with tempfile.TemporaryDirectory() as directory:
        urdf, q0, goal = _pressing_setup(model, Path(directory))
        trajectory = plan_movel(model, q0, goal, 0.03).trajectory
        for stiffness in (3e4, 1e5, 3e5):
            sim = make_output("sim", model, scene=Scene(None, (), "plate"), urdf=urdf,
                              check_collisions=False)
            try:
                sim.open(start_q=q0)
                client, plate = _soft_plate(sim, stiffness)
                result = press_along(sim, model, trajectory, 50.0, [0.0, 0.0, -1.0])
            finally:
                sim.close()
            late = result.normal_force_n[result.times_s >= 0.3]
            settle = "-" if result.settle_time_s is None else f"{result.settle_time_s:.2f} s"
            rows.append((f"contact 50 N on {stiffness:.0e} N/m, 100 mm at 30 mm/s: settled / "
                         "force after 0.3 s [N]",
                         f"{settle} / {late.min():.1f}..{late.max():.1f} "
                         f"({result.status.value})"))
    return rows


def contact_speeds(model, speeds_mm_s=(10.0, 30.0, 60.0, 100.0)) -> list[tuple[str, str]]:
    """50 N on the 1e5 N/m plate along 100 mm at each speed (SimOutput.press through the
    stream's correction, on a virtual clock: the physics steps per sample whatever the
    clock): the force error after 0.3 s by PyBullet's contact points (not the sensor)."""
    from outputs.contact_force import press_along
    from outputs.pybullet.bullet import pybullet
    from trajectory_planner import plan_movel

    class Clock:
        now = 0.0

        def __call__(self):
            return self.now

        def sleep(self, seconds):
            self.now += seconds

    rows = []
    with tempfile.TemporaryDirectory() as directory:
        urdf, q0, goal = _pressing_setup(model, Path(directory))
        for speed in speeds_mm_s:
            trajectory = plan_movel(model, q0, goal, speed / 1000).trajectory
            sim = make_output("sim", model, scene=Scene(None, (), "plate"), urdf=urdf,
                              check_collisions=False)
            solver = []
            try:
                sim.open(start_q=q0)
                client, plate = _soft_plate(sim, 1e5)

                def on_sample(k, t, q, client=client, plate=plate, sim=sim, solver=solver):
                    points = pybullet.getContactPoints(sim._robot.body, plate,
                                                       physicsClientId=client)
                    solver.append((t, sum(p[9] for p in points)))

                clock = Clock()
                result = press_along(sim, model, trajectory, 50.0, [0.0, 0.0, -1.0],
                                     on_sample=on_sample, clock=clock, sleep=clock.sleep)
            finally:
                sim.close()
            times, force = np.array(solver).T
            late = (times >= 0.3) & (times <= trajectory.duration)
            error = np.abs(force - 50.0) / 50.0 * 100
            settled = late & (times >= 0.5)
            rows.append((f"contact 50 N on 1e+05 N/m, 100 mm at {speed:g} mm/s: |force error| "
                         "by the contact points after 0.3 s median / max, after 0.5 s max [%]",
                         f"{np.median(error[late]):.2f} / {error[late].max():.2f}, "
                         f"{error[settled].max():.2f} ({result.status.value})"))
    return rows


def weld_stream(model, with_sensor: bool) -> np.ndarray:
    from programs.weld_path import check_path, load_path_csv

    csv = ROOT / "config" / "paths" / "er50_weld_seam.csv"
    waypoints = load_path_csv(csv, model, reference_pose=model.fk(model.home))
    trajectory = check_path(model, waypoints, model.home, 0.1, 100.0).plan.trajectory
    sim = make_output("sim", model, check_collisions=False)
    stamps = []
    try:
        sim.open(start_q=trajectory.q[0])
        if not with_sensor:  # the bench's baseline: one reading, never read again
            reading = sim._sensor.read(0.0)
            sim._sensor.read = lambda time_s: reading
        sim.stream(trajectory, on_sample=lambda k, t, q: stamps.append(time.monotonic()))
    finally:
        sim.close()
    return (np.array(stamps) - stamps[0] - trajectory.times[: len(stamps)]) * 1000


def sensor_cost(model) -> list[tuple[str, str]]:
    sim = make_output("sim", model, check_collisions=False)
    try:
        sim.open()
        sensor = sim._sensor
        count = 2000
        start = time.perf_counter()
        for k in range(count):
            sensor.read(k * PERIOD_S)
        per_read = (time.perf_counter() - start) / count
    finally:
        sim.close()
    rows = [("FlangeWrenchSensor.read per call [us]", f"{per_read * 1e6:.1f} "
             f"({per_read / PERIOD_S * 100:.2f} % of a 10 ms sample)")]
    for with_sensor in (True, False):
        late = weld_stream(model, with_sensor)
        p95 = np.percentile(late, 95)
        goal = ("met" if p95 <= LATENESS_GOAL_MS else "NOT met") if with_sensor else "-"
        rows.append((f"weld seam streamed on sim, {'with' if with_sensor else 'without'} the "
                     "sensor: lateness p50 / p95 / max [ms]",
                     f"{np.percentile(late, 50):.3f} / {p95:.3f} / {late.max():.3f} "
                     f"(p95 <= {LATENESS_GOAL_MS:g} ms: {goal})"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--contact-speeds", action="store_true",
                        help="only the contact force's error against speed")
    args = parser.parse_args()
    model = load_robot("er50")
    load = os.getloadavg()
    rows = [*contact_speeds(model)] if args.contact_speeds else \
        [*sensor_errors(model, args.poses), *guiding(model), *contact(model),
         *contact_speeds(model), *sensor_cost(model)]
    after = os.getloadavg()
    rows.append(("load average (1 min) before / after, 2 cores shared",
                 f"{load[0]:.2f} / {after[0]:.2f}"))
    width = max(len(name) for name, _ in rows)
    print(f"| {'measure':<{width}} | result |")
    print(f"|{'-' * (width + 2)}|--------|")
    for name, value in rows:
        print(f"| {name:<{width}} | {value} |")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
