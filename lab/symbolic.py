"""Symbolic forward kinematics and geometric Jacobian of a robot file.

The chain is built from the :class:`~kinematics.spec.RobotSpec` the model is
built from, so the symbolic and numeric models can only differ by a bug. Each
link is split around its joint rotation, which makes DH and MDH one loop:

* standard DH: ``Rz(theta_i)`` then the fixed ``Tz(d_i) Tx(a_i) Rx(alpha_i)``;
  joint i turns about z of the frame before it (Spong's frame i-1);
* modified DH: the fixed ``Rx(alpha_{i-1}) Tx(a_{i-1})`` then ``Rz(theta_i) Tz(d_i)``;
  joint i turns about z of the frame after the fixed part (Craig's frame i).

``theta_i = q_i + theta_offset_i``; the symbols are the joint values ``q1..qn``
[rad]. Numbers from the file become exact where they obviously are (twists
and offsets that are multiples of 15 deg, rotation entries 0, +-1/2,
+-sqrt(2)/2, +-sqrt(3)/2) and exact decimals otherwise, so that trigonometric
simplification can cancel terms instead of leaving 1e-17 residues.

Simplification is bounded: the cumulative transforms are simplified joint by
joint (small expressions, where ``trigsimp`` is quick and finds the
``cos(q2 + q3)`` terms of parallel axes) until a time budget runs out, and an
entry larger than ``MAX_SIMPLIFY_OPS`` operations is never handed to
``trigsimp``. What is left unsimplified is still exact. The linear Jacobian is
the derivative of the TCP position (for revolute joints it equals
``z_i x (p - o_i)``), the angular one the joint axes ``z_i``; rows are
``vx vy vz wx wy wz`` in the world frame, like the toolbox's ``jacob0``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import sympy as sp

from kinematics.spec import Convention, RobotSpec

DEFAULT_SIMPLIFY_BUDGET_S = 20.0
# trigsimp's time grows steeply with size; an entry above this is left as is.
MAX_SIMPLIFY_OPS = 600
# Numbers this close to a "nice" value are taken to be exactly that value.
SNAP_TOLERANCE = 1e-12
EXACT_ANGLE_STEP_DEG = 15  # sympy evaluates cos/sin of multiples of pi/12 in radicals

_NICE_VALUES = (sp.Integer(0), sp.Rational(1, 2), sp.sqrt(2) / 2, sp.sqrt(3) / 2, sp.Integer(1))


@dataclass(frozen=True)
class SymbolicKinematics:
    """FK and Jacobian of one robot as SymPy matrices in the joint symbols ``q``.

    ``axis_points``/``axis_directions`` are a point on each joint axis and its
    direction, ``link_origins`` the origin of every frame of the chain (after
    each link) and ``tcp_position`` the TCP, all in the robot's base frame:
    the constant base rotation would only make them longer, and what they are
    used for (the singular determinant, distances between points and axes)
    does not change under it.
    """

    q: tuple[sp.Symbol, ...]
    fk: sp.Matrix  # (4, 4) world -> TCP
    jacobian: sp.Matrix  # (6, n) world frame, rows vx vy vz wx wy wz
    axis_points: tuple[sp.Matrix, ...]  # (3, 1) each [m], base frame
    axis_directions: tuple[sp.Matrix, ...]  # (3, 1) unit vectors, base frame
    link_origins: tuple[sp.Matrix, ...]  # (3, 1) each [m], base frame
    tcp_position: sp.Matrix  # (3, 1) [m], base frame
    fully_simplified: bool  # False when the budget or the size cap stopped trigsimp


def joint_symbols(n: int) -> tuple[sp.Symbol, ...]:
    return tuple(sp.symbols(f"q1:{n + 1}", real=True))


def exact_number(value: float) -> sp.Expr:
    """A float from the robot file as an exact SymPy number (see the module docstring)."""
    value = float(value)
    for nice in _NICE_VALUES:
        for signed in (nice, -nice):
            if abs(value - float(signed)) < SNAP_TOLERANCE:
                return signed
    if abs(value - round(value)) < SNAP_TOLERANCE:
        return sp.Integer(round(value))
    return sp.Rational(repr(value))


def exact_angle(angle_rad: float) -> sp.Expr:
    """An angle [rad] as a multiple of pi when it is a multiple of 15 deg, else a decimal."""
    degrees = math.degrees(angle_rad)
    steps = round(degrees / EXACT_ANGLE_STEP_DEG)
    if abs(degrees - steps * EXACT_ANGLE_STEP_DEG) < 1e-9:
        return sp.pi * steps * EXACT_ANGLE_STEP_DEG / 180
    return sp.Rational(repr(float(angle_rad)))


def exact_transform(matrix) -> sp.Matrix:
    return sp.Matrix(4, 4, lambda i, j: exact_number(matrix[i][j]))


def rot_x(angle) -> sp.Matrix:
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def rot_z(angle) -> sp.Matrix:
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def translation(x=0, y=0, z=0) -> sp.Matrix:
    matrix = sp.eye(4)
    matrix[0, 3], matrix[1, 3], matrix[2, 3] = x, y, z
    return matrix


class _Simplifier:
    """trigsimp under a deadline; remembers whether it ever had to give up.

    The budget is this process's CPU time, not the wall clock: what is simplified (and
    cached, keyed by the inputs) must not depend on how loaded the machine is; the
    operator's wait is bounded by the derivation's own wall-clock deadline (lab.bounded)."""

    def __init__(self, budget_s: float, clock=time.process_time):
        self._clock = clock
        self._deadline = clock() + budget_s
        self.complete = True

    def __call__(self, expr: sp.Expr) -> sp.Expr:
        expanded = sp.expand(expr)
        if not expanded.has(sp.sin, sp.cos):
            return expanded
        if self._clock() > self._deadline or sp.count_ops(expanded) > MAX_SIMPLIFY_OPS:
            self.complete = False
            return expanded
        return sp.trigsimp(expanded)

    def matrix(self, matrix: sp.Matrix) -> sp.Matrix:
        return matrix.applyfunc(self)


def derive_kinematics(spec: RobotSpec,
                      budget_s: float = DEFAULT_SIMPLIFY_BUDGET_S) -> SymbolicKinematics:
    """Symbolic FK and geometric Jacobian of ``spec``; simplifies for at most ``budget_s`` [s]."""
    simplify = _Simplifier(budget_s)
    q = joint_symbols(spec.n)
    # The chain is simplified in the base frame; the constant base rotation is
    # applied at the end, so it cannot make the simplified expressions larger.
    frame = sp.eye(4)
    axis_frames, origins = [], []
    for joint, qi in zip(spec.joints, q):
        a, d = exact_number(joint.a), exact_number(joint.d)
        alpha, theta = exact_angle(joint.alpha), qi + exact_angle(joint.theta_offset)
        if spec.convention is Convention.MDH:
            frame = frame * rot_x(alpha) * translation(x=a)
            axis_frames.append(frame)
            frame = simplify.matrix(frame * rot_z(theta) * translation(z=d))
        else:
            axis_frames.append(frame)
            frame = simplify.matrix(frame * rot_z(theta) * translation(z=d) * translation(x=a)
                                    * rot_x(alpha))
        origins.append(frame[:3, 3])
    # Base and tool are constant: a product with them is a linear combination of
    # simplified entries, and trigsimp could only spend time on it.
    base, tool = exact_transform(spec.base), exact_transform(spec.tool)
    tcp = (frame * tool).applyfunc(sp.expand)
    fk = (base * tcp).applyfunc(sp.expand)
    linear = fk[:3, 3].jacobian(sp.Matrix(q)).applyfunc(sp.expand)
    directions = [f[:3, 2] for f in axis_frames]
    angular = (base[:3, :3] * sp.Matrix.hstack(*directions)).applyfunc(sp.expand)
    return SymbolicKinematics(
        q=q,
        fk=fk,
        jacobian=sp.Matrix.vstack(linear, angular),
        axis_points=tuple(f[:3, 3] for f in axis_frames),
        axis_directions=tuple(directions),
        link_origins=tuple(origins),
        tcp_position=tcp[:3, 3],
        fully_simplified=simplify.complete,
    )
