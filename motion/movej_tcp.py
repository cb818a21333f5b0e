"""A MoveJ's TCP speed bound (as RAPID's speeddata on a MoveJ): the joint move slowed so
that its TCP never moves faster than the bound.

On the joint line q(s) = q0 + s (q1 - q0) the TCP moves at |dp/ds| s', so s' <= v / max_s
|dp/ds| keeps it within v; max |dp/ds| comes from the FK at :data:`GRID` points (chords, a
hair below the curve's own maximum: hence :data:`MARGIN`). A single MoveJ caps its time
law's peak rate there (:func:`tcp_rate`, the joints' accelerations unchanged); a MoveJ in
a blended run takes the share of the joint speeds that does it (:func:`tcp_share`: the
blend's time law scales the accelerations by its square, the same motion played slower).
:func:`peak_tcp_speed` measures the samples (finite differences of the TCP through the FK).
"""

from __future__ import annotations

import numpy as np

GRID = 513
MARGIN = 0.999


def tcp_positions(model, q, flange_from_tcp=None) -> np.ndarray:
    """(N, 3) [m] the programmed tool's TCP at joints q (N, n) [rad]."""
    poses = model.fk(np.atleast_2d(np.asarray(q, float)))
    if flange_from_tcp is not None:
        poses = poses @ np.linalg.inv(flange_from_tcp)
    return poses[:, :3, 3]


def tcp_rate(model, q_start, q_goal, tcp_speed_m_s: float, flange_from_tcp=None) -> float:
    """The highest rate s' [1/s] of the joint line from q_start to q_goal [rad] (s 0..1) at
    which its TCP stays within ``tcp_speed_m_s`` [m/s] (inf: the TCP stays put)."""
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    s = np.linspace(0.0, 1.0, GRID)
    p = tcp_positions(model, q_start + s[:, None] * (q_goal - q_start), flange_from_tcp)
    dp_ds = float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) / (s[1] - s[0]))
    return np.inf if dp_ds <= 0.0 else MARGIN * tcp_speed_m_s / dp_ds


def tcp_share(model, q_start, q_goal, tcp_speed_m_s: float, flange_from_tcp=None) -> float:
    """The largest share (<= 1) of the joint speeds at which the joint move from q_start to
    q_goal [rad] keeps its TCP within ``tcp_speed_m_s`` [m/s] (an override scales both
    alike)."""
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    delta = q_goal - q_start
    moving = np.abs(delta) > 1e-12
    if not moving.any():
        return 1.0
    s_dot = float(np.min(np.asarray(model.max_speed, float)[moving] / np.abs(delta[moving])))
    return min(1.0, tcp_rate(model, q_start, q_goal, tcp_speed_m_s, flange_from_tcp) / s_dot)


def peak_tcp_speed(model, q, dt: float, flange_from_tcp=None) -> float:
    """The highest TCP speed [m/s] between samples q (N, n) [rad] dt [s] apart."""
    p = tcp_positions(model, q, flange_from_tcp)
    if len(p) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) / dt)


def joint_share(model, move, q_start, q_goal) -> float:
    """A program move's share of the joint speeds from q_start to q_goal [rad]: its own,
    lowered to keep its TCP within its ``tcp_speed_m_s`` when it has one."""
    if move.tcp_speed_m_s is None:
        return move.joint_share
    return min(move.joint_share, tcp_share(model, q_start, q_goal, move.tcp_speed_m_s,
                                           move.flange_from_tcp))
