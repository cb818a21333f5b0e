"""Where the Jacobian loses rank: its determinant, factored, each factor solved and explained.

* A 3-joint leg: ``det`` of the 3x3 position Jacobian of the foot.
* A 6-joint arm with a spherical wrist: the Jacobian referred to the wrist
  centre is block triangular (the wrist joints do not move the wrist centre),
  so ``det J = det(A) * det([z4 z5 z6])`` with ``A`` the 3x3 position Jacobian
  of the wrist centre in the first three joints. Moving the reference point to
  the TCP multiplies J by a unit-determinant matrix, so this is the det of the
  model's own 6x6 Jacobian too. The wrist factor is ``sin(theta5)``; ``det A``
  splits into an elbow factor (in theta3 alone) and a shoulder factor.

Trigonometric polynomials do not factor uniquely as written (``1 + cos q`` is
``2 cos^2(q/2)``), so the determinant is expanded into sines and cosines of
single joints, factored as a polynomial in them, and each factor is split
again sum-to-product (``sin(q2 + q3) - sin(q2) = 2 sin(q3/2) cos(q2 + q3/2)``).

Each factor is then solved for one joint ``u`` it contains as
``A cos(u) + B sin(u) + C = 0`` (A, B, C free of u), which gives
``u = atan2(B, A) +- acos(-C / sqrt(A^2 + B^2))`` and numbers when the factor
has one joint. What a factor means is decided by geometry, not by its look:
does it depend on the third joint alone (elbow: stretched where the point is
farthest from the second axis, folded where nearest); on sampled points of its
zero set, is the foot (wrist centre) in the plane through the first axis along
the second (shoulder; without a shoulder offset that is the first axis
itself); or is it the wrist determinant.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.simplify.fu import TR9

from kinematics.spec import RobotKind, RobotSpec
from lab.symbolic import SymbolicKinematics

# A candidate wrist centre must lie this close [m] to all three wrist axes.
WRIST_CENTRE_TOLERANCE_M = 1e-9
# A factor is a shoulder factor when its zero set keeps the point this close [m] to axis 1.
ON_AXIS_TOLERANCE_M = 1e-7
ZERO_SET_SAMPLES = 12
SAMPLE_SEED = 11
ANGLE_DECIMALS = 4


class FactorRole(enum.Enum):
    ELBOW = "elbow"  # the third joint alone: stretched or folded
    SHOULDER = "shoulder"  # the foot / wrist centre on the first joint axis
    WRIST = "wrist"  # wrist axes 4 and 6 aligned
    OTHER = "other"


@dataclass(frozen=True)
class AffineSolution:
    """``A cos(u) + B sin(u) + C = 0`` with ``u = q_k / divisor``."""

    joint: int  # index k
    divisor: int  # 1, or 2 for a half angle
    a: sp.Expr
    b: sp.Expr
    c: sp.Expr

    def angles(self, values: dict) -> np.ndarray:
        """Every q_k [rad] in (-pi, pi] on the zero set, given the other joints (by symbol)."""
        a, b, c = (float(e.subs(values)) for e in (self.a, self.b, self.c))
        radius = math.hypot(a, b)
        if radius == 0 or abs(c) > radius * (1 + 1e-12):
            return np.empty(0)
        spread = math.acos(max(-1.0, min(1.0, -c / radius)))
        q = np.sort(_wrap((math.atan2(b, a) + np.array([-spread, spread])) * self.divisor))
        if abs(q[1] - q[0]) < 1e-12 or abs(q[1] - q[0] - 2 * math.pi) < 1e-12:
            return q[:1]  # a double root
        return q

    def formula(self, symbol: sp.Symbol) -> str:
        radius_sq = sp.trigsimp(self.a**2 + self.b**2)
        base = f"atan2({self.b}, {self.a})"
        spread = "pi/2" if self.c == 0 else f"acos({sp.simplify(-self.c / sp.sqrt(radius_sq))})"
        left = str(symbol) if self.divisor == 1 else f"{symbol}/{self.divisor}"
        return f"{left} = {base} +- {spread}"


@dataclass(frozen=True)
class DetFactor:
    expr: sp.Expr
    multiplicity: int
    role: FactorRole
    solution: AffineSolution | None


@dataclass(frozen=True)
class SingularCondition:
    """One singular set: ``condition`` holds there; ``solution`` solves it; ``meaning`` in words."""

    role: FactorRole
    condition: str  # e.g. "sin(q5) = 0"
    solution: str  # e.g. "q5 = 0.0000 deg (+ k*360; inside joint_5's range -115..115 deg)"
    meaning: str
    angles_deg: tuple[float, ...] = ()  # for a factor of one joint: its roots in (-180, 180]


@dataclass(frozen=True)
class SingularityAnalysis:
    """``det J_task(q) = constant * prod(f.expr ** f.multiplicity)``, explained."""

    determinant_of: str  # what was factored, in words
    constant: sp.Expr
    factors: tuple[DetFactor, ...]
    conditions: tuple[SingularCondition, ...]
    note: str = ""


def analyse(kin: SymbolicKinematics, spec: RobotSpec) -> SingularityAnalysis:
    """Factor and explain the singular determinant of the robot's task Jacobian."""
    q = kin.q
    if spec.kind is RobotKind.LEG:
        if spec.n != 3:
            return _not_analysed(f"a leg with {spec.n} joints has no square position Jacobian")
        point = kin.tcp_position
        what = "det of the 3x3 position Jacobian of the foot"
        wrist = None
    else:
        if spec.n != 6:
            return _not_analysed(f"an arm with {spec.n} joints has no square 6x6 Jacobian")
        point = _wrist_centre(kin)
        if point is None:
            return _not_analysed("the last three axes do not meet in a point (no spherical "
                                 "wrist); the full 6x6 determinant is not factored")
        what = ("det of the 6x6 Jacobian = det(3x3 position Jacobian of the wrist centre in "
                "joints 1-3) * det([z4 z5 z6])")
        wrist = sp.Matrix.hstack(*kin.axis_directions[3:6]).det(method="berkowitz")
    position = point.jacobian(sp.Matrix(q[:3])).det(method="berkowitz")
    geometry = _Geometry(kin, point, spec)
    constant, factors = _factor(position, geometry, FactorRole.OTHER)
    if wrist is not None:
        wrist_constant, wrist_factors = _factor(wrist, geometry, FactorRole.WRIST)
        constant *= wrist_constant
        factors += wrist_factors
    conditions = _merged([c for f in factors for c in _conditions(f, geometry)])
    return SingularityAnalysis(what, constant, tuple(factors), conditions)


def _merged(conditions: list[SingularCondition]) -> tuple[SingularCondition, ...]:
    """One entry per singular set: factors with the same roots and meaning are joined."""
    merged: dict[tuple[str, str], SingularCondition] = {}
    for c in conditions:
        key = (c.solution, c.meaning)
        if key in merged:
            first = merged[key]
            c = SingularCondition(c.role, f"{first.condition} or {c.condition}", c.solution,
                                  c.meaning, c.angles_deg)
        merged[key] = c
    return tuple(merged.values())


def _not_analysed(reason: str) -> SingularityAnalysis:
    return SingularityAnalysis("", sp.Integer(1), (), (), note=reason)


def _wrist_centre(kin: SymbolicKinematics) -> sp.Matrix | None:
    """The frame origin on all three wrist axes, or None (checked at random configurations)."""
    candidates = list(kin.link_origins[3:6]) + list(kin.axis_points[3:6])
    lines = [(sp.lambdify(kin.q, kin.axis_points[k], "numpy"),
              sp.lambdify(kin.q, kin.axis_directions[k], "numpy")) for k in (3, 4, 5)]
    rng = np.random.default_rng(SAMPLE_SEED)
    samples = rng.uniform(-math.pi, math.pi, size=(3, len(kin.q)))
    for candidate in candidates:
        if candidate.free_symbols - set(kin.q[:3]):
            continue
        where = sp.lambdify(kin.q, candidate, "numpy")
        if all(_distance_to_line(where(*s), point(*s), direction(*s)) < WRIST_CENTRE_TOLERANCE_M
               for s in samples for point, direction in lines):
            return candidate
    return None


def _distance_to_line(x, point, direction) -> float:
    x, point, direction = (np.asarray(v, float).ravel() for v in (x, point, direction))
    return float(np.linalg.norm(np.cross(x - point, direction)))


class _Geometry:
    """Numeric views of the placed point and the first two axes, for naming factors."""

    def __init__(self, kin: SymbolicKinematics, point: sp.Matrix, spec: RobotSpec):
        self.q = kin.q
        self.spec = spec
        self.point = sp.lambdify(kin.q, point, "numpy")
        self.axis1 = (sp.lambdify(kin.q, kin.axis_points[0], "numpy"),
                      sp.lambdify(kin.q, kin.axis_directions[0], "numpy"))
        self.axis2_point = sp.lambdify(kin.q, kin.axis_points[1], "numpy")
        self.axis2_direction = sp.lambdify(kin.q, kin.axis_directions[1], "numpy")
        self.rng = np.random.default_rng(SAMPLE_SEED)

    @property
    def is_leg(self) -> bool:
        return self.spec.kind is RobotKind.LEG

    def names(self, k: int) -> str:
        return self.spec.joints[k].name

    def random_configuration(self) -> np.ndarray:
        return self.rng.uniform(-math.pi, math.pi, len(self.q))

    def distance_from_axis1(self, q) -> float:
        point, direction = self.axis1
        return _distance_to_line(self.point(*q), point(*q), direction(*q))

    def shoulder_offset(self, q) -> float:
        """Distance [m] of the point from the plane through axis 1 along axes 1 and 2.

        Joint 1 moves the point across that plane and joints 2 and 3 (parallel
        or not) move it within planes normal to axis 2; on the plane all three
        velocities are normal to axis 2 and the point loses that direction.
        Without a shoulder offset the zero set is the axis itself.
        """
        point, direction = self.axis1
        normal = np.cross(np.ravel(direction(*q)), np.ravel(self.axis2_direction(*q)))
        size = np.linalg.norm(normal)
        if size < 1e-12:
            return math.inf  # axes 1 and 2 parallel: no shoulder singularity of this kind
        offset = np.ravel(self.point(*q)) - np.ravel(point(*q))
        return abs(float(np.dot(offset, normal))) / size

    def reach_from_axis2(self, q) -> float:
        return float(np.linalg.norm(np.ravel(self.point(*q)) - np.ravel(self.axis2_point(*q))))


def _factor(det: sp.Expr, geometry: _Geometry, default_role: FactorRole):
    """(constant, factors) with det == constant * prod(factor ** multiplicity)."""
    expanded = sp.expand(sp.expand_trig(det))
    constant, pieces = sp.factor_list(expanded)
    split = []
    for piece, multiplicity in pieces:
        sub_constant, sub_pieces = sp.factor_list(TR9(sp.trigsimp(piece)))
        constant *= sub_constant**multiplicity
        split += [(sp.trigsimp(p), m * multiplicity) for p, m in sub_pieces]
    factors = []
    for expr, multiplicity in split:
        if not expr.free_symbols:
            constant *= expr**multiplicity
            continue
        solution = _solve_affine(expr, geometry.q)
        role = default_role if default_role is FactorRole.WRIST else _role(expr, solution, geometry)
        factors.append(DetFactor(expr, multiplicity, role, solution))
    return sp.nsimplify(constant), factors


def _solve_affine(expr: sp.Expr, q) -> AffineSolution | None:
    """Write expr as A cos(u) + B sin(u) + C in one of its joints (lowest index first)."""
    expanded = sp.expand(sp.expand_trig(expr))
    for k, symbol in enumerate(q):
        if symbol not in expanded.free_symbols:
            continue
        trig = {f for f in expanded.atoms(sp.sin, sp.cos) if f.has(symbol)}
        arguments = {f.args[0] for f in trig}
        if len(arguments) != 1:
            continue
        (argument,) = arguments
        divisor = sp.simplify(symbol / argument)
        if divisor not in (1, 2):
            continue
        cos_u, sin_u = sp.cos(argument), sp.sin(argument)
        a = expanded.coeff(cos_u)
        b = expanded.coeff(sin_u)
        c = sp.expand(expanded - a * cos_u - b * sin_u)
        if any(part.has(symbol) for part in (a, b, c)):
            continue
        return AffineSolution(k, int(divisor), sp.trigsimp(a), sp.trigsimp(b), sp.trigsimp(c))
    return None


def _zero_set_samples(solution: AffineSolution, geometry: _Geometry) -> list[np.ndarray]:
    samples = []
    for _ in range(4 * ZERO_SET_SAMPLES):
        q = geometry.random_configuration()
        values = {s: q[i] for i, s in enumerate(geometry.q) if i != solution.joint}
        for angle in solution.angles(values):
            q = q.copy()
            q[solution.joint] = angle
            samples.append(q)
        if len(samples) >= ZERO_SET_SAMPLES:
            break
    return samples


def _role(expr: sp.Expr, solution: AffineSolution | None, geometry: _Geometry) -> FactorRole:
    if expr.free_symbols == {geometry.q[2]}:
        return FactorRole.ELBOW
    if solution is None:
        return FactorRole.OTHER
    samples = _zero_set_samples(solution, geometry)
    if samples and all(geometry.shoulder_offset(q) < ON_AXIS_TOLERANCE_M for q in samples):
        return FactorRole.SHOULDER
    return FactorRole.OTHER


def _conditions(factor: DetFactor, geometry: _Geometry) -> list[SingularCondition]:
    condition = f"{factor.expr} = 0"
    solution = factor.solution
    if solution is None:
        return [SingularCondition(factor.role, condition, "not solved in closed form",
                                  _meaning(factor.role, geometry))]
    k = solution.joint
    symbol = geometry.q[k]
    if len(factor.expr.free_symbols) > 1:
        on_axis = factor.role is FactorRole.SHOULDER and all(
            geometry.distance_from_axis1(q) < ON_AXIS_TOLERANCE_M
            for q in _zero_set_samples(solution, geometry))
        return [SingularCondition(factor.role, condition, solution.formula(symbol),
                                  _meaning(factor.role, geometry, on_axis))]
    roots = sorted(solution.angles({}), key=abs)
    if factor.role is FactorRole.ELBOW:
        q = geometry.random_configuration()
        reaches = []
        for root in roots:
            q[k] = root
            reaches.append(geometry.reach_from_axis2(q))
        result = []
        for root, reach in zip(roots, reaches):
            if len(roots) > 1:
                stretched = reach >= max(reaches) - 1e-12
            else:
                stretched = reach >= _mean_reach(geometry, k)
            q[k] = root
            meaning = _elbow_meaning(geometry, k, stretched)
            if geometry.distance_from_axis1(q) < ON_AXIS_TOLERANCE_M:
                what = "foot" if geometry.is_leg else "wrist centre"
                meaning += f"; the {what} is then on the {geometry.names(0)} axis as well"
            result.append(SingularCondition(
                factor.role, condition, _angle_text(geometry, k, [root]), meaning,
                (_degrees(root),)))
        return result
    angles_deg = tuple(_degrees(r) for r in roots)
    return [SingularCondition(factor.role, condition, _angle_text(geometry, k, roots),
                              _meaning(factor.role, geometry, angles_deg=angles_deg),
                              angles_deg)]


def _mean_reach(geometry: _Geometry, k: int) -> float:
    q = geometry.random_configuration()
    reaches = []
    for angle in np.linspace(-math.pi, math.pi, 73):
        q[k] = angle
        reaches.append(geometry.reach_from_axis2(q))
    return float(np.mean(reaches))


def _degrees(angle_rad: float) -> float:
    value = round(math.degrees(angle_rad), ANGLE_DECIMALS) + 0.0
    return 180.0 if value == -180.0 else value


def _angle_text(geometry: _Geometry, k: int, roots) -> str:
    joint = geometry.spec.joints[k]
    low, high = math.degrees(joint.lower), math.degrees(joint.upper)
    parts = []
    for root in roots:
        inside = _inside_range(root, joint.lower, joint.upper)
        where = "inside" if inside else "outside"
        parts.append(f"{geometry.q[k]} = {_degrees(root):.{ANGLE_DECIMALS}f} deg (+ k*360; "
                     f"{where} {joint.name}'s range {low:g}..{high:g} deg)")
    return " or ".join(parts)


def _inside_range(angle: float, lower: float, upper: float) -> bool:
    """True when some 2*pi-equivalent of angle [rad] lies in [lower, upper]."""
    first = angle + 2 * math.pi * math.ceil((lower - angle) / (2 * math.pi) - 1e-12)
    return first <= upper + 1e-12


def _elbow_meaning(geometry: _Geometry, k: int, stretched: bool) -> str:
    name = geometry.names(k)
    if geometry.is_leg:
        if stretched:
            return (f"knee straight ({name}): the leg is fully stretched, the foot cannot move "
                    "further from the hip")
        return f"knee fully folded ({name}): the shank lies on the thigh"
    if stretched:
        return (f"elbow stretched ({name}): the wrist centre is at full reach from "
                f"{geometry.names(1)}'s axis and cannot move further out")
    return (f"elbow folded ({name}): the wrist centre is at its nearest to "
            f"{geometry.names(1)}'s axis")


def _meaning(role: FactorRole, geometry: _Geometry, on_axis: bool = False,
             angles_deg: tuple[float, ...] = ()) -> str:
    """The singular set in words; angles_deg [deg]: the factor's roots, when it has one joint."""
    first = geometry.names(0)
    if role is FactorRole.SHOULDER:
        what = "foot" if geometry.is_leg else "wrist centre"
        second = geometry.names(1)
        if on_axis:
            lost = "the foot cannot move sideways" if geometry.is_leg else (
                f"it cannot move along {second}'s axis")
            return (f"{'hip-roll' if geometry.is_leg else 'shoulder'} singularity: the {what} "
                    f"is on the {first} axis, turning {first} does not move it and {lost}")
        return (f"shoulder singularity: the {what} is in the plane through the {first} axis "
                f"along {second}'s axis (over the shoulder, given its offset); it cannot move "
                f"along {second}'s axis")
    if role is FactorRole.WRIST:
        where = (f" ({geometry.names(4)} at {' or '.join(f'{a:g}' for a in sorted(angles_deg))}"
                 " deg)" if angles_deg else "")
        return (f"wrist singularity: the {geometry.names(3)} and {geometry.names(5)} axes are "
                f"aligned{where}; only their sum matters")
    if role is FactorRole.ELBOW:
        return f"{geometry.names(2)} stretched or folded"
    return "the first three joints lose a direction of motion"


def _wrap(angle):
    """Into (-pi, pi]."""
    return math.pi - (math.pi - np.asarray(angle, float)) % (2 * math.pi)
