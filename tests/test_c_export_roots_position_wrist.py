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

from kinematics import joint_ranges
from kinematics.analytic import ChainClass, make_scratch, position, roots, wrist
from kinematics.analytic import layout as L
from kinematics.c_export import prelude
from kinematics.c_export.prelude import Precision
from robot_model import load_robot
from tests.c_build import compile_shared
from tests.robot_files import joint, write_random_arm, write_robot

ER50_G = load_robot("er50")._closed_form.geometry  # the libraries' G
FRAGMENTS = Path(__file__).resolve().parents[1] / "kinematics" / "c_export" / "c"
DOUBLE_RAD = 1e-9
# Float: unit round-off 6e-8 on operands of the coefficients' scale, divided by a root's slope
# (at least 0.05 of the scale where FLOAT_RAD is asserted) and a dozen operations deep, is
# about 1.5e-5 rad; 1e-4 rad leaves margin and is still 0.006 deg.
FLOAT_RAD = 1e-4
FRAGMENT_FILES = ["roots.c", "fits_range.c", "position.c", "wrist.c"]

WRAPPERS = r"""
int t_geometry_size(void) { return (int)(sizeof G / sizeof G[0]); }
int t_solve_sinusoid(real c_cos, real c_sin, real rhs, real *out)
{ return solve_sinusoid(c_cos, c_sin, rhs, out, 0); }
int t_trig2_roots(const real *k, real *out) { return trig2_roots(k, out); }
real t_clamped_sqrt(real x, real scale) { return clamped_sqrt(x, scale); }
int t_solve_position(const real *g, int chain_case, const real *target, real ref, int branch,
                     real *out, int *labels, real *trig)
{
    if (!g) { /* the export's way: the static geometry */
        g = G;
    }
    return solve_position(g, chain_case, target, ref, branch, 0, (real (*)[3])out, labels,
                          (real (*)[6])trig);
}
int t_solve_arm(const real *g, int chain_case, const real *flange, const real *ref, int branch,
                const real *ranges, int within_only, real *out, int *labels)
{
    if (!g) {
        g = G;
    }
    return solve_arm(g, chain_case, flange, ref, branch, ranges, within_only,
                     (real (*)[6])out, labels);
}
int t_fits_range(real value, const real *ranges, int n, int j)
{ return fits_range(value, ranges, n, j); }
int t_ceil_small(real x) { return R_CEIL_SMALL(x); }
int t_floor_small(real x) { return R_FLOOR_SMALL(x); }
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
        self._sign("t_clamped_sqrt", real, real, real)
        self._sign("t_solve_position", ctypes.c_int, ptr, ctypes.c_int, ptr, real, ctypes.c_int,
                   ptr, ctypes.POINTER(ctypes.c_int), ptr)
        self._sign("t_solve_arm", ctypes.c_int, ptr, ctypes.c_int, ptr, ptr, ctypes.c_int, ptr,
                   ctypes.c_int, ptr, ctypes.POINTER(ctypes.c_int))
        self._sign("t_fits_range", ctypes.c_int, real, ptr, ctypes.c_int, ctypes.c_int)
        self._sign("t_ceil_small", ctypes.c_int, real)
        self._sign("t_floor_small", ctypes.c_int, real)

    def _sign(self, name, restype, *argtypes):
        function = getattr(self.cdll, name)
        function.restype, function.argtypes = restype, list(argtypes)

    def array(self, values) -> np.ndarray:
        return np.ascontiguousarray(values, dtype=self.dtype)

    def ptr(self, array: np.ndarray | None):
        if array is None:
            return None
        assert array.dtype == self.dtype and array.flags.c_contiguous
        return array.ctypes.data_as(ctypes.POINTER(self.real))

    def arm(self, g, flange, ref, branch, ranges, within_only):
        """solve_arm on geometry g (None: G): (theta (m, 6), labels)."""
        out, labels = self.array(np.zeros((8, 6))), np.zeros(8, np.intc)
        case = int(geometry_of(g)[L.CASE])
        g = None if g is None else self.array(g)
        m = self.cdll.t_solve_arm(self.ptr(g), case, self.ptr(self.array(flange)),
                                  self.ptr(self.array(ref)), branch,
                                  self.ptr(self.array(ranges)), int(within_only), self.ptr(out),
                                  labels.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        return out[:m].astype(float), labels[:m].astype(int)

    def position(self, g, target, ref, branch):
        """solve_position on geometry g (None: the library's G): (theta (m, 3), labels,
        trig (m, 6))."""
        out, trig = self.array(np.zeros((4, 3))), self.array(np.zeros((4, 6)))
        labels = np.zeros(4, np.intc)
        g = None if g is None else self.array(g)
        m = self.cdll.t_solve_position(self.ptr(g), int(geometry_of(g)[L.CASE]),
                                       self.ptr(self.array(target)), ref, branch,
                                       self.ptr(out), labels.ctypes.data_as(
                                           ctypes.POINTER(ctypes.c_int)), self.ptr(trig))
        return out[:m].astype(float), labels[:m].astype(int), trig[:m].astype(float)

    def sinusoid(self, c_cos, c_sin, rhs) -> np.ndarray:
        out = self.array(np.zeros(2))
        n = self.cdll.t_solve_sinusoid(c_cos, c_sin, rhs, self.ptr(out))
        return out[:n].astype(float)

    def trig2(self, k) -> np.ndarray:
        k, out = self.array(k), self.array(np.zeros(4))
        n = self.cdll.t_trig2_roots(self.ptr(k), self.ptr(out))
        return out[:n].astype(float)


def geometry_of(g):
    return ER50_G if g is None else g


@pytest.fixture(scope="module")
def libraries(tmp_path_factory):
    """Per precision, the fragments with the ER50's geometry as G."""
    built = {}
    for precision in Precision:
        directory = tmp_path_factory.mktemp(f"fragments_{precision.value}")
        text = source(precision, ER50_G, FRAGMENT_FILES, WRAPPERS)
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


def test_geometry_is_the_layouts(lib):
    assert lib.cdll.t_geometry_size() == L.SIZE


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


def test_clamped_sqrt_accepts_rounding_only(lib):
    assert lib.cdll.t_clamped_sqrt(4.0, 1.0) == 2.0
    assert lib.cdll.t_clamped_sqrt(-1e-12, 1.0) == 0.0  # rounding below zero
    assert lib.cdll.t_clamped_sqrt(-1e-3, 1.0) == -1.0  # no real root


# --- position.c -------------------------------------------------------------------------

def mdh_link(g, i, theta):
    """The MDH transform of solver joint i of geometry g at theta."""
    ca, sa, a, d = g[L.CA + i], g[L.SA + i], g[L.A + i], g[L.D + i]
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0, a], [s * ca, c * ca, -sa, -sa * d],
                     [s * sa, c * sa, ca, ca * d], [0.0, 0.0, 0.0, 1.0]])


def placed_point(g, theta) -> np.ndarray:
    """Where the first three joints at theta put G_POINT, in frame 0 [m]."""
    t = mdh_link(g, 0, theta[0]) @ mdh_link(g, 1, theta[1]) @ mdh_link(g, 2, theta[2])
    return (t @ np.append(g[L.POINT:L.POINT + 3], 1.0))[:3]


def numba_position(g, target, ref, branch):
    out, trig, labels, work = np.zeros((4, 3)), np.zeros((4, 6)), np.zeros(4, np.int64), \
        np.zeros(16)
    m = position.solve_position(g, int(g[L.CASE]), np.asarray(target, float), ref, branch, out,
                                labels, trig, work)
    return out[:m], labels[:m], trig[:m]


def mdh_robot(directory, rng, name, twists_deg, a1_zero):
    """A random 3R MDH chain placing a tool point: twists alpha0..alpha2 as given."""
    def length(low=0.05, high=0.4):
        return float(rng.uniform(low, high) * rng.choice([-1, 1]))
    a = [length(), 0.0 if a1_zero else length(0.2, 0.5), length(0.2, 0.5)]
    d = [length(), length(), length()]
    joints = [joint(f"joint_{i + 1}", a[i], twists_deg[i], d[i], (-180, 180),
                    float(rng.choice([0.0, 30.0, -90.0]))) for i in range(3)]
    tool = (rng.uniform(-0.3, 0.3, 3), (0.0, 0.0, 0.0))
    return load_robot(write_robot(directory, name, joints, kind="leg", tool=tool,
                                  home_deg=[0.0] * 3))


@pytest.fixture(scope="module")
def position_geometries(tmp_path_factory):
    """The leg, the ER50's arm, and random 3R chains of every PositionCase."""
    directory = tmp_path_factory.mktemp("robots")
    rng = np.random.default_rng(2100)
    found = {"leg": load_robot("leg")._closed_form.geometry, "er50": ER50_G}
    shapes = {"intersecting": ([90.0, -90.0, 60.0], True), "parallel_j1_j2": ([90.0, 0.0, 90.0],
              False), "parallel_j2_j3": ([-90.0, 90.0, 0.0], False),
              "general": ([90.0, 60.0, -45.0], False)}
    for name, (twists, a1_zero) in shapes.items():
        for copy in range(2):
            model = mdh_robot(directory, rng, f"{name}{copy}", twists, a1_zero)
            found[f"{name}{copy}"] = model._closed_form.geometry
    cases = {int(g[L.CASE]) for g in found.values()}
    assert cases == {1, 2, 3, 4}, cases
    return found


def position_targets(g, rng, count):
    """(target, singular) pairs: FK at random theta; the arm straight or folded (theta3 at
    the straight-arm angle, give or take rounding); the point on or next to axis 1."""
    s1, s2 = straight_arm_coefficients(g)
    for i in range(count):
        theta = rng.uniform(-np.pi, np.pi, 3)
        kind = i % 4
        if kind == 2:
            theta[2] = math.atan2(s2, s1) + rng.choice([0.0, np.pi]) + rng.choice(
                [0.0, 1e-12, -1e-9, 1e-6])
        point = placed_point(g, theta)
        singular = kind >= 2 or not well_conditioned(g, theta)
        if kind == 3:  # onto axis 1 at the same height, up to a tiny radius
            ca0, sa0, a0 = g[L.CA], g[L.SA], g[L.A]
            z = -sa0 * point[1] + ca0 * point[2]
            local = np.array([a0, 0.0, z]) + np.append(rng.normal(size=2), 0.0) * rng.choice(
                [0.0, 1e-13, 1e-8])
            point = np.array([local[0], ca0 * local[1] - sa0 * local[2],
                              sa0 * local[1] + ca0 * local[2]])
        yield point, singular


def well_conditioned(g, theta) -> bool:
    """Whether the point's Jacobian at theta has every singular value above a tenth of the
    chain's size: there float's relative round-off grows into at most ~1e-5 rad (below
    FLOAT_RAD); random theta can fall near a singularity by chance."""
    step = 1e-6
    jacobian = np.column_stack([(placed_point(g, theta + step * e) - placed_point(g, theta))
                                / step for e in np.eye(3)])
    size = math.sqrt(np.sum(g[L.A:L.A + 3] ** 2 + g[L.D:L.D + 3] ** 2)
                     + g[L.POINT:L.POINT + 3] @ g[L.POINT:L.POINT + 3])
    return np.linalg.svd(jacobian, compute_uv=False).min() >= 0.1 * size


def straight_arm_coefficients(g):
    """S1, S2 of |v|^2 = S0 + S1 cos(theta3) + S2 sin(theta3) (the straight-arm angle)."""
    sa2, a2, d2 = g[L.SA + 2], g[L.A + 2], g[L.D + 1]
    u0, u1 = g[L.POINT], g[L.POINT + 1]
    return 2 * a2 * u0 + 2 * d2 * sa2 * u1, -2 * a2 * u1 + 2 * d2 * sa2 * u0


# Float's split of a double root: about the square root of its round-off, 3.5e-4 relative.
FLOAT_SPLIT_RAD = 1e-3


def distinct(found, tol=FLOAT_SPLIT_RAD):
    """Rows apart from every earlier one by more than tol. The kernel keeps a root of the
    theta3 equation as often as its candidates reach it, and some chains' equations have
    double roots (double may list one solution twice): float splits such a root into two,
    about FLOAT_SPLIT_RAD apart, or merges two."""
    theta, labels, trig = found
    keep = [i for i in range(len(theta))
            if not any(np.abs(wrapped(theta[i] - theta[j])).max() <= tol for j in range(i))]
    return theta[keep], labels[keep], trig[keep]


def assert_same(got, expected, tol, what):
    assert len(got[0]) == len(expected[0]), what
    assert (got[1] == expected[1]).all(), what
    assert np.abs(wrapped(got[0] - expected[0])).max(initial=0.0) <= tol, what
    assert np.abs(got[2] - expected[2]).max(initial=0.0) <= tol, what


FLOAT_EPS = 1.1920929e-07


def singular_reach_m(g, target) -> float:
    """How far a float solution may place the point at a singularity [m]: there two
    solutions meet in a double root of a radicand that float rounds by about its epsilon
    times the problem's scale [m^2], which moves the root by the square root of that."""
    scale = (target @ target + g[L.POINT:L.POINT + 3] @ g[L.POINT:L.POINT + 3]
             + np.sum(g[L.A:L.A + 3] ** 2 + g[L.D:L.D + 3] ** 2))
    return 2.0 * math.sqrt(FLOAT_EPS * scale)


def assert_float_keeps_branches(g, got, expected, target, branch, what):
    """Near a singularity float may merge, split or relabel a near-double solution and take
    a free angle from the reference where double computes it: every float solution still
    places the point (within :func:`singular_reach_m`), and with every branch asked for, every
    double solution has a float one at its elbow angle. (A label there is the sign of a
    rounded zero: one branch asked may be found under the other.)"""
    for theta in got[0]:
        assert np.linalg.norm(placed_point(g, theta) - target) <= singular_reach_m(g, target), \
            what
    if branch >= 0:
        return
    for theta in expected[0]:
        assert len(got[0]) and np.abs(wrapped(got[0][:, 2] - theta[2])).min() < 3e-2, what


def compare_position(lib, g, target, ref, branch, singular, static=False):
    """The C solve (on G when static) against numba's; returns the numba solutions."""
    expected = numba_position(g, target, ref, branch)
    what = (target.tolist(), ref, branch)
    if lib.precision is Precision.DOUBLE:
        assert_same(lib.position(None if static else g, target, ref, branch), expected,
                    DOUBLE_RAD, what)
        return expected
    got = lib.position(None if static else g, np.float32(target).astype(float),
                       np.float32(ref), branch)
    if singular:
        assert_float_keeps_branches(g, got, expected, target, branch, what)
    else:
        assert_same(distinct(got), distinct(expected), FLOAT_RAD, what)
        for theta in got[0]:  # the leg's 0.01 mm
            assert np.linalg.norm(placed_point(g, theta) - target) <= 1e-5, what
    return expected


def test_position_matches_numba(lib, position_geometries):
    rng = np.random.default_rng(2101)
    solved = 0
    for g in position_geometries.values():
        for target, singular in position_targets(g, rng, 240):
            ref = float(rng.uniform(-np.pi, np.pi))
            branch = int(rng.choice([-1, -1, 0, 1, 2, 3]))
            solved += len(compare_position(lib, g, target, ref, branch, singular)[0])
    assert solved > 2000


def test_position_on_the_static_geometry(lib):
    """The export's way: the geometry as the file's static G (the ER50's arm)."""
    rng = np.random.default_rng(2102)
    for target, singular in position_targets(ER50_G, rng, 40):
        compare_position(lib, ER50_G, target, 0.3, -1, singular, static=True)


# --- fits_range.c and wrist.c --------------------------------------------------------------

def test_fits_range_matches_numba(lib):
    rng = np.random.default_rng(2103)
    ranges = np.vstack([rng.uniform(-1, 1, 6), rng.uniform(-4, 0, 6), rng.uniform(0, 4, 6)])
    ranges[2, 0] = ranges[1, 0] + 2 * np.pi  # exactly one turn: both limits' equivalents
    for _ in range(3000):
        j = int(rng.integers(6))
        value = rng.uniform(-10, 10) if rng.random() < 0.7 else ranges[0, j] + ranges[
            int(rng.integers(1, 3)), j] + rng.choice([0.0, 1e-10, -1e-10, 2e-9, -2e-9])
        expected = bool(joint_ranges.fits_range(value, ranges, j))
        if lib.precision is Precision.FLOAT:
            near_limit = min(abs(wrapped(value - ranges[0, j] - ranges[1:, j]))) < 1e-4
            if near_limit:  # float's slack is R_TOL(1e-9) = 2.3e-5 rad: checked below
                continue
        got = lib.cdll.t_fits_range(value, lib.ptr(lib.array(ranges)), 6, j)
        assert bool(got) == expected, (value, j)
    if lib.precision is Precision.FLOAT:  # rounding past a limit fits, 1e-4 past does not
        narrow = np.array([[0.0], [-1.0], [1.0]])
        r = lib.ptr(lib.array(narrow))
        assert lib.cdll.t_fits_range(1.0 + 1e-5, r, 1, 0) and lib.cdll.t_fits_range(1.0, r, 1, 0)
        assert not lib.cdll.t_fits_range(1.0 + 1e-4, r, 1, 0)


def test_small_ceil_and_floor_are_ceil_and_floor(lib):
    """R_CEIL_SMALL and R_FLOOR_SMALL (a truncation and a compare, for |x| < R_SMALL = 1e6)
    against numpy's ceil and floor of the same value of the build's type: whole numbers,
    their neighbours one ulp away, signed zeros, and random values of every scale."""
    rng = np.random.default_rng(2104)
    whole = np.concatenate([np.arange(-50, 51), rng.integers(-999_999, 1_000_000, 300),
                            [-999_999, 999_999]])
    values = [whole, -0.0 * np.ones(1), rng.uniform(-1, 1, 500),
              rng.uniform(-999_999, 999_999, 500)]
    for x in [lib.array(v) for v in values]:
        x = np.concatenate([x, np.nextafter(x, x.dtype.type(np.inf)),
                            np.nextafter(x, x.dtype.type(-np.inf))])
        x = x[np.abs(x) < 1e6]
        got = [(lib.cdll.t_ceil_small(v), lib.cdll.t_floor_small(v)) for v in x]
        assert got == [(int(np.ceil(v)), int(np.floor(v))) for v in x]


def test_fits_range_beyond_the_small_turns_matches_numba(lib):
    """Turns either side of R_SMALL (ints below, ceil and floor past it): numba's answer."""
    ranges = np.array([[0.0], [-1.0], [1.0]])
    r = lib.ptr(lib.array(ranges))
    # (float: 1e5 turns, where its ulp, 0.06 rad, is still under the range's 2 rad; its
    # values past 1e6 turns have ulps of turns)
    scales = (1e5,) if lib.precision is Precision.FLOAT else (1e5, 9e5, 2e6, 1e7)
    for turns in scales:
        for value in (turns * 2 * np.pi, turns * 2 * np.pi + 3.0, -turns * 2 * np.pi):
            stored = float(lib.array([value])[0])  # (the float build's value)
            expected = bool(joint_ranges.fits_range(stored, ranges, 0))
            assert bool(lib.cdll.t_fits_range(value, r, 1, 0)) == expected, value


def flange_of(g, theta) -> np.ndarray:
    """Frame 6 of the solver's MDH chain at theta, in its frame 0."""
    t = np.eye(4)
    for i in range(6):
        t = t @ mdh_link(g, i, theta[i])
    return t


def numba_arm(g, flange, ref, branch, ranges, within_only):
    out, labels = np.zeros((8, 6)), np.zeros(8, np.int64)
    scratch = make_scratch(6)[0][:6]
    m = wrist.solve_arm(g, int(g[L.CASE]), np.ascontiguousarray(flange), np.asarray(ref, float),
                        branch, ranges, within_only, out, labels, scratch)
    return out[:m], labels[:m]


def mdh_wrist_robot(directory, rng, name):
    """A random MDH arm whose wrist axes meet at twists that are not right angles."""
    def length(low=0.05, high=0.4):
        return float(rng.uniform(low, high) * rng.choice([-1, 1]))
    alpha = [0.0, 90.0, 0.0, 70.0, -60.0, 50.0]
    a = [0.0, length(), length(0.3, 0.6), length(), 0.0, 0.0]
    d = [length(), length(), length(), length(0.3, 0.6), 0.0, length()]
    joints = [joint(f"joint_{i + 1}", a[i], alpha[i], d[i], (-180, 180)) for i in range(6)]
    return load_robot(write_robot(directory, name, joints, home_deg=[0.0] * 6))


@pytest.fixture(scope="module")
def arm_models(tmp_path_factory):
    """The ER50, random spherical-wrist and spherical-base arms as the closed-form tests draw
    them (DH, offsets, base, tool), and a wrist of skew twists."""
    directory = tmp_path_factory.mktemp("arms")
    rng = np.random.default_rng(2104)
    models = {"er50": load_robot("er50")}
    for kind in (ChainClass.SPHERICAL_WRIST, ChainClass.SPHERICAL_BASE):
        for copy in range(3):
            path, _ = write_random_arm(directory, rng, kind, f"{kind.name}{copy}")
            models[f"{kind.name}{copy}"] = load_robot(path)
    models["skew_wrist"] = mdh_wrist_robot(directory, rng, "skew_wrist")
    for model in models.values():
        assert model._closed_form.geometry[L.KIND] == L.KIND_SPHERICAL
    return models


def arm_targets(g, rng, count):
    """(flange, singular): FK at random theta; the wrist at or next to its singularity
    (theta5 at 0 or pi); the arm straight or folded."""
    s1, s2 = straight_arm_coefficients(g)
    for i in range(count):
        theta = rng.uniform(-np.pi, np.pi, 6)
        kind = i % 3
        if kind == 1:
            theta[4] = rng.choice([0.0, np.pi]) + rng.choice([0.0, 1e-12, -1e-9, 1e-6])
        elif kind == 2:
            theta[2] = math.atan2(s2, s1) + rng.choice([0.0, np.pi]) + rng.choice(
                [0.0, 1e-12, -1e-9, 1e-6])
        singular = (kind > 0 or not well_conditioned(g, theta[:3])
                    or abs(math.sin(theta[4])) < 0.1)
        yield flange_of(g, theta), singular


def rotation_error_rad(a, b) -> float:
    return float(np.linalg.norm(a[:3, :3] - b[:3, :3]) / math.sqrt(2.0))


def assert_reaches(g, theta_rows, flange, position_m, what):
    """Each row's flange within position_m and 0.01 deg of the target (FK in double)."""
    for theta in theta_rows:
        reached = flange_of(g, theta)
        assert np.linalg.norm(reached[:3, 3] - flange[:3, 3]) <= position_m, what
        assert rotation_error_rad(reached, flange) <= math.radians(0.01), what


def compare_arm(lib, g, flange, ref, branch, ranges, within_only, singular, static=False):
    expected = numba_arm(g, flange, ref, branch, ranges, within_only)
    what = (flange.tolist(), list(ref), branch, within_only)
    geometry = None if static else g
    if lib.precision is Precision.DOUBLE:
        got = lib.arm(geometry, flange, ref, branch, ranges, within_only)
        assert len(got[0]) == len(expected[0]), what
        assert (got[1] == expected[1]).all(), what
        assert np.abs(wrapped(got[0] - expected[0])).max(initial=0.0) <= DOUBLE_RAD, what
        return expected
    got = lib.arm(geometry, np.float32(flange).astype(float), np.float32(ref), branch, ranges,
                  within_only)
    if not singular:
        a, b = distinct(got + (got[0],)), distinct(expected + (expected[0],))
        assert len(a[0]) == len(b[0]) and (a[1] == b[1]).all(), what
        assert np.abs(wrapped(a[0] - b[0])).max(initial=0.0) <= FLOAT_RAD, what
        assert_reaches(g, got[0], flange, 5e-5, what)  # the 0.05 mm and 0.01 deg
        return expected
    assert_reaches(g, got[0], flange, singular_reach_m(g, flange[:3, 3]), what)
    # No branch lost: every double arm solution has a float one (the arm's joints).
    if branch < 0 and not within_only:
        for theta in expected[0]:
            near = np.abs(wrapped(got[0][:, [0, 1, 2]] - theta[[0, 1, 2]])).max(axis=1)
            assert len(got[0]) and near.min() < 3e-2, what
    return expected


def test_arm_matches_numba(lib, arm_models):
    rng = np.random.default_rng(2105)
    solved = 0
    for model in arm_models.values():
        g = model._closed_form.geometry
        narrow = np.vstack([model._ranges[0], rng.uniform(-3, -0.5, 6), rng.uniform(0.5, 3, 6)])
        for flange, singular in arm_targets(g, rng, 150):
            ref = rng.uniform(-np.pi, np.pi, 6)
            branch = int(rng.choice([-1, -1, 0, 3, 4, 6]))
            within_only = bool(rng.random() < 0.3)
            ranges = narrow if rng.random() < 0.5 else model._ranges
            solved += len(compare_arm(lib, g, flange, ref, branch, ranges, within_only,
                                      singular)[0])
    assert solved > 1500


def test_arm_on_the_static_geometry(lib, arm_models):
    rng = np.random.default_rng(2106)
    er50 = arm_models["er50"]
    for flange, singular in arm_targets(ER50_G, rng, 60):
        compare_arm(lib, ER50_G, flange, np.zeros(6), -1, er50._ranges, True, singular,
                    static=True)
