"""A tracked weld on a real PyBullet scene: the ER50's torch pointing down along +y over a
V-groove bent off the programmed line (tests/test_seam_tracking_sim.py, bench/seam_bench.py).

The programmed line runs from (1500, -150, 800) mm to (1500, 150, 800) mm, the torch
straight down (tool z = -Z, its x along the travel). The seam's root starts on the
line's start (the torch starts on the seam) and bends in x: +5 mm at y = -75, -5 mm
at y = +75, back at +150, then runs on straight (the sensor looks beyond the line's end). Errors are
measured on the executed joints (read back from the simulation) by the model's FK,
against the scene's root polyline: the TCP's distance from the root line."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from outputs_helpers import VirtualClock

from motion.seam_tracking import TrackingLimits
from outputs.pybullet.sim_output import SimOutput
from outputs.scene import parse_scene
from outputs.seam_sensor import SensorConfig
from trajectory_planner import plan_movel

START_MM = np.array([1500.0, -150.0, 800.0])
LENGTH_MM = 300.0
DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # tool x along +y


def bent_points(bend_mm=5.0, gap_mm=None):
    """The root polylines [mm]: the bent seam (and the rest after a gap ``(from, to)`` along
    y from the start, the groove missing there)."""
    x, y, z = START_MM
    ys = np.array([0, 75, 225, 300, 400])
    xs = x + np.array([0, bend_mm, -bend_mm, 0, 0])
    points = np.column_stack([xs, y + ys, np.full(len(ys), z)])
    if gap_mm is None:
        return [points]
    # split the polyline at the gap, interpolated where it is cut
    a, b = gap_mm
    def at(s):
        return np.array([np.interp(s, ys, xs), y + s, z])
    first = [p for p, s in zip(points, ys) if s < a] + [at(a)]
    second = [at(b)] + [p for p, s in zip(points, ys) if s > b]
    return [np.array(first), np.array(second)]


def seam_scene(bend_mm=5.0, gap_mm=None):
    """The scene with the bent seam (its groove missing over ``gap_mm``)."""
    return parse_scene({"seams": [{"name": f"bent_{i}", "groove": "v_groove",
                                   "points_mm": p.tolist()}
                                  for i, p in enumerate(bent_points(bend_mm, gap_mm))]},
                       "seam_runs")


@dataclass
class TrackedRun:
    result: object  # the StreamResult
    correction: object  # the SeamCorrection (log, readings)
    tcp: np.ndarray  # (N, 3) executed TCP positions [m]
    truth: object  # the whole seam (a gap's groove missing, its root line still there)
    q: np.ndarray  # (N, n) commanded joints delivered
    planned: object  # the MoveL's Trajectory as planned

    def errors_m(self) -> np.ndarray:
        """Each executed TCP's distance from the seam's root line [m]."""
        return np.array([np.linalg.norm(self.truth.root_nearest(p)[0] - p) for p in self.tcp])


def tracked_run(model, speed_mm_s=10.0, noise_mm=0.1, latency_ms=30.0, bend_mm=5.0,
                gap_mm=None, length_mm=LENGTH_MM, limits=None, rays=41, on_lost=None,
                control=None, clock=None, sleep=None, track=True,
                output_class=SimOutput, expect=True, observer=None) -> TrackedRun:
    """One tracked MoveL over the bent seam on a fresh sim (virtual clock by default);
    ``control``: a RunControl whose motion halts stop this output; ``track`` False: the
    same motion untracked; ``expect`` False: tracking armed, the MoveL not announced to it
    (as a regain's stream is not); ``observer``: told of the stream (a recorder)."""
    scene = seam_scene(bend_mm, gap_mm)
    truth = seam_scene(bend_mm).seams[0]
    start = np.eye(4)
    start[:3, :3], start[:3, 3] = DOWN, START_MM / 1000
    q_start = model.ik(start, model.home).q
    goal = start.copy()
    goal[1, 3] += length_mm / 1000
    plan = plan_movel(model, q_start, goal, speed_mm_s / 1000)
    assert plan.ok, plan.message
    # The flange is the TCP here (no tool, no torch on the sim), so the wrist's housing
    # stands in the groove's plates, a collision the sim would stop for at once.
    output = output_class(model, scene=scene, check_collisions=False)
    try:
        output.open(start_q=q_start)
        output.observe(observer)
        config = SensorConfig(noise=noise_mm / 1000, latency=latency_ms / 1000, rays=rays,
                              seed=11)
        correction = output.track(config if track else None, limits or TrackingLimits(),
                                  on_lost)
        if correction is not None and expect:  # the MoveL's stream is the one tracked
            correction.expect(plan.trajectory, None)
        if control is not None:
            control.halt_motion = output.stop
        tcp, q = [], []

        def sample(k, t, q_k):
            tcp.append(model.fk(output.measured_q())[:3, 3])
            q.append(np.array(q_k))

        if clock is None:
            clock = VirtualClock()
            sleep = clock.sleep
        result = output.stream(plan.trajectory, on_sample=sample, clock=clock, sleep=sleep)
    finally:
        output.close()
    return TrackedRun(result, correction, np.array(tcp), truth, np.array(q), plan.trajectory)
