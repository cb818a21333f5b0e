"""The C fragments roots.c, position.c, wrist.c and fits_range.c against their numba kernels.

Each library is one translation unit as the export builds it (prelude, layout, a robot's
geometry as ``G``, the fragments) plus a few non-static wrappers, compiled once per module
with the strict flags. Double must give the numba kernel's solutions: the same count, labels
and order, angles within 1e-9 rad. Float is held to what its use needs downstream (see
``FLOAT_RAD``) and must lose no branch of a well-conditioned target.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest

from kinematics.analytic import roots
from kinematics.c_export import prelude
from kinematics.c_export.prelude import Precision
from robot_model import load_robot
from tests.c_build import compile_shared

FRAGMENTS = Path(__file__).resolve().parents[1] / "kinematics" / "c_export" / "c"
DOUBLE_RAD = 1e-9
# Float: unit round-off 6e-8 on operands of the coefficients' scale, divided by a root's slope
# (at least 0.05 of the scale where FLOAT_RAD is asserted) and a dozen operations deep, is
# about 1.5e-5 rad; 1e-4 rad leaves margin and is still 0.006 deg.
FLOAT_RAD = 1e-4

WRAPPERS = r"""
int t_geometry_size(void) { return (int)(sizeof G / sizeof G[0]); }
int t_solve_sinusoid(real c_cos, real c_sin, real rhs, real *out)
{ return solve_sinusoid(c_cos, c_sin, rhs, out, 0); }
int t_trig2_roots(const real *k, real *out) { return trig2_roots(k, out); }
"""


def source(precision: Precision, geometry, fragments: list[str], wrappers: str) -> str:
    parts = [prelude.scalar_block(precision), prelude.layout_block(),
             prelude.array_block("G", geometry, prelude.geometry_comments())]
    parts += [(FRAGMENTS / name).read_text() for name in fragments]
    return "\n".join(parts + [wrappers])


class Library:
    """One compiled library and the ctypes arrays of its precision."""

    def __init__(self, cdll: ctypes.CDLL, precision: Precision):
        self.cdll = cdll
        self.precision = precision
        self.real = ctypes.c_float if precision is Precision.FLOAT else ctypes.c_double
        self.dtype = np.float32 if precision is Precision.FLOAT else np.float64
        self.tol = FLOAT_RAD if precision is Precision.FLOAT else DOUBLE_RAD
        real, ptr = self.real, ctypes.POINTER(self.real)
        self._sign("t_geometry_size", ctypes.c_int)
        self._sign("t_solve_sinusoid", ctypes.c_int, real, real, real, ptr)
        self._sign("t_trig2_roots", ctypes.c_int, ptr, ptr)

    def _sign(self, name, restype, *argtypes):
        function = getattr(self.cdll, name)
        function.restype, function.argtypes = restype, list(argtypes)

    def array(self, values) -> np.ndarray:
        return np.ascontiguousarray(values, dtype=self.dtype)

    def ptr(self, array: np.ndarray):
        assert array.dtype == self.dtype and array.flags.c_contiguous
        return array.ctypes.data_as(ctypes.POINTER(self.real))

    def sinusoid(self, c_cos, c_sin, rhs) -> np.ndarray:
        out = self.array(np.zeros(2))
        n = self.cdll.t_solve_sinusoid(c_cos, c_sin, rhs, self.ptr(out))
        return out[:n].astype(float)

    def trig2(self, k) -> np.ndarray:
        k, out = self.array(k), self.array(np.zeros(4))
        n = self.cdll.t_trig2_roots(self.ptr(k), self.ptr(out))
        return out[:n].astype(float)


@pytest.fixture(scope="module")
def er50():
    return load_robot("er50")


@pytest.fixture(scope="module")
def libraries(tmp_path_factory, er50):
    """Per precision, the fragments with the ER50's geometry as G."""
    built = {}
    for precision in Precision:
        directory = tmp_path_factory.mktemp(f"roots_{precision.value}")
        text = source(precision, er50._closed_form.geometry, ["roots.c"], WRAPPERS)
        built[precision] = Library(compile_shared(text, directory), precision)
    return built


@pytest.fixture(params=list(Precision), ids=lambda p: p.value)
def lib(request, libraries) -> Library:
    return libraries[request.param]


def numba_sinusoid(c_cos, c_sin, rhs) -> np.ndarray:
    out = np.zeros(2)
    return out[:roots._solve_sinusoid(c_cos, c_sin, rhs, out, 0)]


def numba_trig2(k) -> np.ndarray:
    out = np.zeros(4)
    return out[:roots._trig2_roots(np.asarray(k, float), out)]


def wrapped(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def trig2_slope(k, t):
    return (-k[1] * np.sin(t) + k[2] * np.cos(t) - 2 * k[3] * np.sin(2 * t)
            + 2 * k[4] * np.cos(2 * t))


def test_geometry_is_the_layouts(lib, er50):
    assert lib.cdll.t_geometry_size() == len(er50._closed_form.geometry)


def sinusoid_cases(rng, count):
    """Random sinusoids, half of them tangent or just past tangency by rounding."""
    for i in range(count):
        c_cos, c_sin = rng.normal(size=2) * rng.choice([1e-3, 1.0, 100.0])
        amplitude = math.hypot(c_cos, c_sin)
        if i % 2:
            rhs = amplitude * rng.uniform(-1.2, 1.2)
        else:  # on the boundary, up to a few units of rounding either way
            rhs = amplitude * rng.choice([-1.0, 1.0]) * (1.0 + rng.normal() * 1e-14)
        yield c_cos, c_sin, rhs


def test_sinusoid_matches_numba(lib):
    rng = np.random.default_rng(21)
    for c_cos, c_sin, rhs in sinusoid_cases(rng, 2000):
        expected = numba_sinusoid(c_cos, c_sin, rhs)
        if lib.precision is Precision.FLOAT:
            c_cos, c_sin, rhs = (float(np.float32(v)) for v in (c_cos, c_sin, rhs))
        got = lib.sinusoid(c_cos, c_sin, rhs)
        tangent = abs(abs(rhs) - math.hypot(c_cos, c_sin)) < 1e-5 * math.hypot(c_cos, c_sin)
        if lib.precision is Precision.FLOAT and tangent:
            # a double root: float may see one or two, within sqrt(round-off) of each other
            assert len(got) >= 1 and len(expected) >= 1
            assert np.abs(wrapped(got[:, None] - expected[None, :])).min(axis=1).max() < 1e-2
            continue
        assert len(got) == len(expected), (c_cos, c_sin, rhs)
        assert np.abs(wrapped(got - expected)).max(initial=0.0) <= lib.tol


def trig2_cases(rng, count):
    """Random degree-2 polynomials; a third of them the square of a sinusoid (double roots)
    shifted by nothing or by rounding either way; some without double-angle terms (the
    sinusoid path)."""
    for i in range(count):
        k = rng.normal(size=5) * rng.choice([1e-2, 1.0, 1e3])
        if i % 3 == 1:
            p = rng.normal(size=3)
            k = np.zeros(5)
            roots._mul_affine(p, p, k)
            k[0] += rng.choice([0.0, 1e-12, -1e-12, 1e-6]) * np.abs(k).sum()
        elif i % 9 == 2:
            k[3:] = 0.0
        yield k


def trig2_value(k, t):
    return k[0] + k[1] * np.cos(t) + k[2] * np.sin(t) + k[3] * np.cos(2 * t) + k[4] * np.sin(2 * t)


def float_tolerance(k, t, scale):
    """How far a float root may be from the double one: FLOAT_RAD where the slope is at least
    0.05 of the scale; near a double root (a small slope) a pair may merge or split within
    the square root of float's round-off relative to the curvature, 3e-2 rad."""
    return np.where(np.abs(trig2_slope(k, t)) >= 0.05 * scale, FLOAT_RAD, 3e-2)


def test_trig2_roots_match_numba(lib):
    rng = np.random.default_rng(2121)
    compared = 0
    for k in trig2_cases(rng, 1200):
        expected = numba_trig2(k)
        if lib.precision is Precision.DOUBLE:
            got = lib.trig2(k)
            assert len(got) == len(expected), k
            assert np.abs(wrapped(got - expected)).max(initial=0.0) <= DOUBLE_RAD, k
            compared += len(got)
            continue
        k = np.asarray(k, np.float32).astype(float)  # what the float build is given
        expected, got = numba_trig2(k), lib.trig2(k)
        scale = np.abs(k).sum()
        gap = np.abs(wrapped(expected[:, None] - got[None, :]))
        if len(expected):  # no root lost
            assert len(got) and (gap.min(axis=1) <= float_tolerance(k, expected, scale)).all(), k
        for j, t in enumerate(got):  # none made up: near a root, or a touching point that
            near = len(expected) and gap[:, j].min() <= 3e-2  # float's rounding reaches
            assert near or abs(trig2_value(k, t)) <= 1e-9 * 2.3e4 * scale, (k, t)
        compared += len(expected)
    assert compared > 800
