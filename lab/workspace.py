"""Manipulability over a slice of the workspace, for a plot beside the Jacobian.

* An arm: over J2 x J3 inside their ranges, the other joints at the current
  configuration; the value is Yoshikawa's ``sqrt(det(J J^T)) = |det J|`` of the
  6x6 Jacobian (translation rows in m, rotation rows in rad).
* A leg: over foot positions in the sagittal plane (world x forward, z up)
  through the current foot; each point is solved by the model's IK, keeping
  the in-limit solution nearest the current joints (as ``model.ik`` does),
  and the value is ``|det|`` of the 3x3 position Jacobian. Points without an
  in-limit solution are NaN.

The Jacobians of the whole grid come from the generated batch function
(:mod:`lab.codegen`), one numpy call instead of one toolbox call per point.
Everything is SI: the display converts to mm and degrees through :mod:`units`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.cache import DerivationCache
from lab.derivation import derive

DEFAULT_RESOLUTION = 61
REACH_SAMPLES = 2000
REACH_MARGIN = 1.05


@dataclass(frozen=True)
class ManipulabilitySlice:
    """``values[i, j]`` at ``(x[j], y[i])``; NaN where the robot cannot be."""

    x_label: str
    y_label: str
    unit: str  # "m" (leg: foot position) or "rad" (arm: joint angles)
    x: np.ndarray  # (nx,)
    y: np.ndarray  # (ny,)
    values: np.ndarray  # (ny, nx) manipulability; NaN outside reach or joint limits
    current: tuple[float, float]  # where the current configuration lies on the slice
    current_value: float  # manipulability at the current configuration


def manipulability_slice(model, q_current=None, resolution: int = DEFAULT_RESOLUTION,
                         cache: DerivationCache | None = None) -> ManipulabilitySlice:
    """The slice for ``model`` around ``q_current`` [rad] (default: home)."""
    q_now = model.home if q_current is None else np.asarray(q_current, dtype=float)
    jacobian = derive(model, cache).batch_jacobian_function
    if model.position_only:
        return _leg_slice(model, q_now, resolution, jacobian)
    return _arm_slice(model, q_now, resolution, jacobian)


def task_manipulability(model, jacobians: np.ndarray) -> np.ndarray:
    """Yoshikawa's measure of each (..., 6, n) Jacobian's task rows."""
    task = jacobians[..., :3, :] if model.position_only else jacobians
    gram = task @ np.swapaxes(task, -1, -2)
    return np.sqrt(np.clip(np.linalg.det(gram), 0.0, None))


def _arm_slice(model, q_now, resolution, jacobian) -> ManipulabilitySlice:
    (low2, high2), (low3, high3) = model.limits[1], model.limits[2]
    x = np.linspace(low2, high2, resolution)
    y = np.linspace(low3, high3, resolution)
    grid = np.broadcast_to(q_now, (resolution, resolution, model.n)).copy()
    grid[..., 1], grid[..., 2] = np.meshgrid(x, y)
    values = task_manipulability(model, jacobian(grid))
    names = model.joint_names
    current_value = float(task_manipulability(model, jacobian(q_now)))
    return ManipulabilitySlice(names[1], names[2], "rad", x, y, values,
                               (float(q_now[1]), float(q_now[2])), current_value)


def _leg_slice(model, q_now, resolution, jacobian) -> ManipulabilitySlice:
    foot = model.fk(q_now)[:3, 3]
    hip = model.spec.base[:3, 3]  # the leg's base frame is at the hip
    rng = np.random.default_rng(0)
    samples = rng.uniform(model.limits[:, 0], model.limits[:, 1], (REACH_SAMPLES, model.n))
    reach = REACH_MARGIN * float(np.max(np.linalg.norm(model.fk(samples)[:, :3, 3] - hip, axis=1)))
    x = np.linspace(hip[0] - reach, hip[0] + reach, resolution)
    z = np.linspace(hip[2] - reach, hip[2] + reach, resolution)
    xx, zz = np.meshgrid(x, z)
    points = np.stack([xx.ravel(), np.full(xx.size, foot[1]), zz.ravel()], axis=1)
    found = model.ik_all_detailed(points, respect_limits=True, q_ref=q_now)
    q = np.full((len(points), model.n), np.nan)
    for k in range(len(points)):
        count = int(found.counts[k])
        if count:
            candidates = found.q[k, :count]
            q[k] = candidates[np.argmin(model.joint_distance(candidates, q_now))]
    values = np.full(len(points), np.nan)
    reachable = np.all(np.isfinite(q), axis=1)
    values[reachable] = task_manipulability(model, jacobian(q[reachable]))
    current_value = float(task_manipulability(model, jacobian(q_now)))
    return ManipulabilitySlice("x", "z", "m", x, z, values.reshape(xx.shape),
                               (float(foot[0]), float(foot[2])), current_value)
