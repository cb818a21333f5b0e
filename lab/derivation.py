"""One robot's derivation: symbolic FK and Jacobian, singularities and generated code, cached.

``derive(model)`` returns a :class:`Derivation`; the first call for a robot
file runs SymPy (seconds for the ER50), later ones read the disk cache
(:mod:`lab.cache`) or this process's memory. A cache entry is used only when
it carries this user's signature (checked by the cache before anything in it is
parsed) and its generated code compiles and agrees with its stored Jacobian at
fixed configurations; a damaged one is logged and derived again (a cache miss).
``summary(model)`` is what a display shows: strings only, ready for a label or
a table.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import sympy as sp

from errors import DataFileError
from kinematics.spec import RobotSpec, load_spec
from lab import bounded, codegen
from lab.cache import DerivationCache, content_key, default_cache_dir
from lab.singularities import (
    AffineSolution,
    DetFactor,
    FactorRole,
    SingularCondition,
    SingularityAnalysis,
    analyse,
)
from lab.symbolic import DEFAULT_SIMPLIFY_BUDGET_S, derive_kinematics, joint_symbols

log = logging.getLogger(__name__)

_caches: dict[Path, DerivationCache] = {}


def default_cache() -> DerivationCache:
    """The cache in :func:`lab.cache.default_cache_dir`, one per directory in this process."""
    directory = default_cache_dir()
    if directory not in _caches:
        _caches[directory] = DerivationCache(directory)
    return _caches[directory]


@dataclass(frozen=True)
class Derivation:
    """What SymPy found for one robot; ``fk``/``jacobian`` are in the symbols ``q`` [rad]."""

    robot: str
    joint_names: tuple[str, ...]
    q: tuple[sp.Symbol, ...]
    fk: sp.Matrix  # (4, 4) world -> TCP
    jacobian: sp.Matrix  # (6, n) world frame, rows vx vy vz wx wy wz
    fully_simplified: bool
    analysis: SingularityAnalysis
    scalar_source: str  # Python source of jacobian(q) for one configuration
    batch_source: str  # Python source of jacobian(q) for q (..., n)
    derive_s: float  # how long the cold derivation took [s]
    from_cache: bool = False
    load_s: float = 0.0  # how long this call took when it was served from the cache [s]
    key: str = field(default="", compare=False)

    @cached_property
    def jacobian_function(self):
        """q (n,) [rad] -> (6, n), generated straight-line Python."""
        return codegen.compile_python(self.scalar_source, f"{self.robot} jacobian")

    @cached_property
    def batch_jacobian_function(self):
        """q (..., n) [rad] -> (..., 6, n), generated numpy."""
        return codegen.compile_python(self.batch_source, f"{self.robot} batch jacobian")

    def c_source(self) -> codegen.CSource:
        return codegen.c_source(self.jacobian, self.q, self.robot)


def derive(robot, cache: DerivationCache | None = None,
           budget_s: float = DEFAULT_SIMPLIFY_BUDGET_S,
           deadline_s: float | None = None) -> Derivation:
    """The derivation of ``robot`` (a RobotModel, a RobotSpec, a name or a YAML path).

    deadline_s [s]: a cold derivation runs in a child process stopped after this
    long (:class:`lab.bounded.DerivationTimeout`); None runs it here, unbounded.
    """
    spec = _spec_of(robot)
    cache = cache if cache is not None else default_cache()
    key = content_key(spec)
    remembered = cache.remembered(key)
    if remembered is not None:
        return remembered
    started = time.perf_counter()
    payload = cache.load(key)
    derivation = None
    if payload is not None:
        try:
            loaded = _from_payload(payload, spec, key)
            _check_generated_code(loaded)
            derivation = dataclasses.replace(loaded, load_s=time.perf_counter() - started)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError, NameError,
                ArithmeticError, SyntaxError, sp.SympifyError) as exc:
            log.warning("ignoring damaged lab cache entry %s (%s); deriving again",
                        cache.path(key), exc)
    if derivation is None:
        if deadline_s is not None:
            payload = bounded.derive_payload(spec, key, budget_s, deadline_s)
            derivation = dataclasses.replace(_from_payload(payload, spec, key),
                                             from_cache=False)
        else:
            derivation = _derive_cold(spec, key, budget_s)
            payload = _to_payload(derivation)
        try:
            cache.store(key, payload)
        except (OSError, DataFileError) as exc:  # a read-only or full disk, a FIFO in the way:
            # it costs a derivation next time, no more
            log.warning("cannot write the lab cache entry %s (%s)", cache.path(key), exc)
    cache.remember(key, derivation)
    return derivation


def _spec_of(robot) -> RobotSpec:
    if isinstance(robot, RobotSpec):
        return robot
    spec = getattr(robot, "spec", None)
    if isinstance(spec, RobotSpec):
        return spec
    return load_spec(robot)


def _derive_cold(spec: RobotSpec, key: str, budget_s: float) -> Derivation:
    started = time.perf_counter()
    kin = derive_kinematics(spec, budget_s)
    analysis = analyse(kin, spec)
    scalar = codegen.python_source(kin.jacobian, kin.q, batch=False)
    batch = codegen.python_source(kin.jacobian, kin.q, batch=True)
    return Derivation(spec.name, tuple(j.name for j in spec.joints), kin.q, kin.fk, kin.jacobian,
                      kin.fully_simplified, analysis, scalar, batch,
                      time.perf_counter() - started, key=key)


# ------------------------------------------------------------ checking a cache entry
# Generated code read back from the cache must agree with the stored Jacobian to this
# relative tolerance at each of CHECK_CONFIGURATIONS fixed configurations.
CODE_CHECK_TOLERANCE = 1e-9
CHECK_CONFIGURATIONS = 3


class _CodeMismatch(ValueError):
    """Cached generated code that does not compute the cached Jacobian (internal)."""


def check_configurations(n: int) -> np.ndarray:
    """(CHECK_CONFIGURATIONS, n) fixed joint values [rad], generic (no zeros, no right angles)."""
    return np.random.default_rng(20261212).uniform(-2.5, 2.5, (CHECK_CONFIGURATIONS, n))


def _check_generated_code(d: Derivation) -> None:
    """Compile both cached sources and compare them with lambdify of the cached Jacobian.

    Raises SyntaxError (or what running it raises) for source that does not run, and
    _CodeMismatch when it runs but computes something else, so that the caller
    derives again instead of exec'ing code that answers wrongly ever after.
    """
    reference = sp.lambdify([d.q], d.jacobian, modules="numpy")
    configurations = check_configurations(len(d.q))
    scalar, batch = d.jacobian_function, d.batch_jacobian_function
    batched = np.asarray(batch(configurations), dtype=float)
    for k, q in enumerate(configurations):
        expected = np.asarray(reference(q), dtype=float)
        for what, got in (("scalar", scalar(q)), ("batch", batched[k])):
            got = np.asarray(got, dtype=float)
            if got.shape != expected.shape or not np.allclose(
                    got, expected, rtol=CODE_CHECK_TOLERANCE, atol=CODE_CHECK_TOLERANCE):
                raise _CodeMismatch(f"its {what} Jacobian code disagrees with its Jacobian at "
                                    f"q = {np.round(q, 3).tolist()}")


# ------------------------------------------------------------ stored form
def _matrix_out(matrix: sp.Matrix) -> list[list[str]]:
    return [[sp.srepr(matrix[i, j]) for j in range(matrix.cols)] for i in range(matrix.rows)]


def _matrix_in(rows) -> sp.Matrix:
    return sp.Matrix([[sp.sympify(text) for text in row] for row in rows])


def _to_payload(d: Derivation) -> dict:
    a = d.analysis
    return {
        "robot": d.robot,
        "fk": _matrix_out(d.fk),
        "jacobian": _matrix_out(d.jacobian),
        "fully_simplified": d.fully_simplified,
        "analysis": {
            "determinant_of": a.determinant_of,
            "constant": sp.srepr(a.constant),
            "note": a.note,
            "factors": [
                {"expr": sp.srepr(f.expr), "multiplicity": f.multiplicity, "role": f.role.value,
                 "solution": None if f.solution is None else {
                     "joint": f.solution.joint, "divisor": f.solution.divisor,
                     "a": sp.srepr(f.solution.a), "b": sp.srepr(f.solution.b),
                     "c": sp.srepr(f.solution.c)}}
                for f in a.factors],
            "conditions": [
                {"role": c.role.value, "condition": c.condition, "solution": c.solution,
                 "meaning": c.meaning, "angles_deg": list(c.angles_deg)}
                for c in a.conditions],
        },
        "scalar_source": d.scalar_source,
        "batch_source": d.batch_source,
        "derive_s": d.derive_s,
    }


def _from_payload(payload: dict, spec: RobotSpec, key: str) -> Derivation:
    raw = payload["analysis"]
    factors = []
    for f in raw["factors"]:
        s = f["solution"]
        solution = None if s is None else AffineSolution(
            int(s["joint"]), int(s["divisor"]), sp.sympify(s["a"]), sp.sympify(s["b"]),
            sp.sympify(s["c"]))
        factors.append(DetFactor(sp.sympify(f["expr"]), int(f["multiplicity"]),
                                 FactorRole(f["role"]), solution))
    conditions = tuple(
        SingularCondition(FactorRole(c["role"]), str(c["condition"]), str(c["solution"]),
                          str(c["meaning"]), tuple(float(v) for v in c["angles_deg"]))
        for c in raw["conditions"])
    analysis = SingularityAnalysis(str(raw["determinant_of"]), sp.sympify(raw["constant"]),
                                   tuple(factors), conditions, str(raw["note"]))
    fk, jacobian = _matrix_in(payload["fk"]), _matrix_in(payload["jacobian"])
    if fk.shape != (4, 4) or jacobian.shape != (6, spec.n):
        raise ValueError(f"stored matrices have shapes {fk.shape} and {jacobian.shape}")
    q = joint_symbols(spec.n)
    return Derivation(spec.name, tuple(j.name for j in spec.joints), q, fk, jacobian,
                      bool(payload["fully_simplified"]), analysis,
                      str(payload["scalar_source"]), str(payload["batch_source"]),
                      float(payload["derive_s"]), from_cache=True, key=key)


# ------------------------------------------------------------ for displays
@dataclass(frozen=True)
class LabSummary:
    """The Jacobian and its singular conditions as text, for a window or the CLI."""

    robot: str
    symbols: tuple[tuple[str, str], ...]  # (symbol, joint name), e.g. ("q1", "joint_1")
    jacobian: tuple[tuple[str, ...], ...]  # (6, n) entries, rows vx vy vz wx wy wz
    jacobian_latex: str
    determinant_of: str
    det_factors: tuple[str, ...]  # the constant first, then each factor (with its power)
    singularities: tuple[SingularCondition, ...]
    fully_simplified: bool
    from_cache: bool
    note: str = ""

    def to_json(self) -> dict:
        return {
            "robot": self.robot,
            "symbols": dict(self.symbols),
            "jacobian": [list(row) for row in self.jacobian],
            "determinant_of": self.determinant_of,
            "det_factors": list(self.det_factors),
            "singularities": [
                {"condition": c.condition, "solution": c.solution, "meaning": c.meaning,
                 "kind": c.role.value}
                for c in self.singularities],
            "fully_simplified": self.fully_simplified,
            "note": self.note,
        }


# Exact decimals from a rotated base or tool (cos 17 deg, ...) print as 17-digit
# fractions; a display shows them as 15-digit decimals instead.
DISPLAY_MAX_DENOMINATOR = 10**6
DISPLAY_DIGITS = 15


def _for_display(expr: sp.Expr) -> sp.Expr:
    long = {r: sp.Float(r, DISPLAY_DIGITS) for r in expr.atoms(sp.Rational)
            if r.q > DISPLAY_MAX_DENOMINATOR}
    return expr.xreplace(long) if long else expr


def summary(robot, cache: DerivationCache | None = None,
            deadline_s: float | None = None) -> LabSummary:
    """Text of ``derive(robot)``: Jacobian entries, determinant factors, singular conditions."""
    d = derive(robot, cache, deadline_s=deadline_s)
    a = d.analysis
    factors = [str(_for_display(a.constant))] if a.factors else []
    factors += [str(f.expr) if f.multiplicity == 1 else f"({f.expr})**{f.multiplicity}"
                for f in a.factors]
    jacobian = d.jacobian.applyfunc(_for_display)
    return LabSummary(
        robot=d.robot,
        symbols=tuple((str(s), name) for s, name in zip(d.q, d.joint_names)),
        jacobian=tuple(tuple(str(jacobian[i, j]) for j in range(jacobian.cols))
                       for i in range(jacobian.rows)),
        jacobian_latex=sp.latex(jacobian),
        determinant_of=a.determinant_of,
        det_factors=tuple(factors),
        singularities=a.conditions,
        fully_simplified=d.fully_simplified,
        from_cache=d.from_cache,
        note=a.note,
    )
