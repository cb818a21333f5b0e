"""Multi-seed, limit-respecting numeric IK for robots without a closed form.

The search runs the toolbox's C++ Levenberg-Marquardt (``ETS.ik_LM``) from
several seeds: the current joints, home, mid-range and seeded random
restarts, so results repeat from run to run. Each converged seed is then
polished by Gauss-Newton steps on the toolbox's Jacobian until the pose error
is at the 1e-12 level, far inside the project's 1e-9 m / 1e-9 rad bound
(``ik_LM``'s own tolerance leaves millimetres).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RANDOM_SEEDS = 24
SEED = 20261212
POLISH_STEPS = 8
POLISH_TOLERANCE = 1e-13


@dataclass(frozen=True)
class NumericSettings:
    random_seeds: int = RANDOM_SEEDS
    seed: int = SEED


def pose_error(ets, q, target, position_only: bool) -> np.ndarray:
    """6-vector (position [m], rotation vector [rad]) from the reached pose to the target."""
    reached = ets.eval(q)
    error_p = target[:3, 3] - reached[:3, 3]
    if position_only:
        return error_p
    rot = target[:3, :3] @ reached[:3, :3].T
    angle = np.arccos(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if angle < 1e-12:
        error_r = 0.5 * axis
    elif np.pi - angle < 1e-6:
        # near a half turn the skew part vanishes; take the axis from the symmetric part
        w, v = np.linalg.eigh((rot + rot.T) / 2.0)
        error_r = v[:, np.argmax(w)] * angle
    else:
        error_r = axis * (angle / (2.0 * np.sin(angle)))
    return np.concatenate([error_p, error_r])


def polish(ets, q, target, position_only: bool) -> tuple[np.ndarray, float]:
    """Gauss-Newton refinement; returns q and the final error norm."""
    q = np.array(q, dtype=float)
    error = pose_error(ets, q, target, position_only)
    for _ in range(POLISH_STEPS):
        if np.linalg.norm(error) < POLISH_TOLERANCE:
            break
        jacobian = ets.jacob0(q)
        if position_only:
            jacobian = jacobian[:3]
        q = q + np.linalg.lstsq(jacobian, error, rcond=None)[0]
        error = pose_error(ets, q, target, position_only)
    return q, float(np.linalg.norm(error))


def search(ets, target, seeds, position_only: bool, accept: float) -> list[np.ndarray]:
    """Converged, polished solutions from every seed (possibly repeated)."""
    mask = np.array([1, 1, 1, 0, 0, 0], dtype=float) if position_only else None
    found = []
    for seed in seeds:
        try:
            result = ets.ik_LM(target, q0=seed, ilimit=60, slimit=1, tol=1e-10, mask=mask,
                               joint_limits=False)
        except (np.linalg.LinAlgError, ValueError):
            continue  # a singular step from this seed; the others go on
        q, residual = polish(ets, result.q, target, position_only)
        if residual <= accept and np.all(np.isfinite(q)):
            found.append(q)
    return found


def seeds_for(lower, upper, home, q_current, settings: NumericSettings) -> list[np.ndarray]:
    rng = np.random.default_rng(settings.seed)
    seeds = [] if q_current is None else [np.asarray(q_current, float)]
    seeds += [np.asarray(home, float), (lower + upper) / 2.0]
    seeds += list(rng.uniform(lower, upper, size=(settings.random_seeds, len(lower))))
    return seeds
