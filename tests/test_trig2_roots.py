"""The degree-2 trigonometric root finder against numpy.roots and against roots placed by hand.

``_trig2_roots`` finds the real roots of k0 + k1 cos t + k2 sin t + k3 cos 2t + k4 sin 2t
without eigenvalues (no LAPACK, so a solve loads no SciPy). The references: numpy's
companion-matrix roots of z^2 F(t) on the unit circle (the method it replaced), and
products of half-angle sines whose roots are chosen, including double, near-double and
quadruple roots and roots at +-pi, where tan(t/2) is infinite.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinematics.analytic.roots import _mul_affine, _trig2_roots


def value(k, t):
    return k[0] + k[1] * math.cos(t) + k[2] * math.sin(t) + k[3] * math.cos(2 * t) + \
        k[4] * math.sin(2 * t)


def solve(k) -> list[float]:
    out = np.empty(4)
    return list(out[:_trig2_roots(np.asarray(k, float), out)])


def numpy_roots(k) -> list[float]:
    """Unit-circle roots of the quartic z^2 F in z = exp(i t), by numpy.roots."""
    poly = [0.5 * complex(k[3], -k[4]), 0.5 * complex(k[1], -k[2]), complex(k[0]),
            0.5 * complex(k[1], k[2]), 0.5 * complex(k[3], k[4])]
    return [math.atan2(z.imag, z.real) for z in np.roots(poly) if abs(abs(z) - 1) < 1e-6]


def with_roots(roots) -> np.ndarray:
    """Coefficients of prod sin((t - r_i) / 2) over four roots: each pair of half-angle
    sines is (cos((a - b) / 2) - cos(t - (a + b) / 2)) / 2, a sinusoid."""
    def pair(a, b):
        mid = (a + b) / 2
        return (0.5 * math.cos((a - b) / 2), -0.5 * math.cos(mid), -0.5 * math.sin(mid))

    k = np.zeros(5)
    _mul_affine(pair(roots[0], roots[1]), pair(roots[2], roots[3]), k)
    return k


def apart(a, b) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def check(k, expected, tolerance):
    found = solve(k)
    scale = float(np.abs(k).sum())
    assert len(found) <= 4
    for t in found:
        assert abs(value(k, t)) <= 1e-9 * scale
    for t in expected:
        assert min((apart(t, f) for f in found), default=math.inf) <= tolerance, (k, expected,
                                                                                  found)
    for f in found:  # nothing that is not a root
        assert min(apart(t, f) for t in expected) <= tolerance, (k, expected, found)


def test_random_coefficients_match_numpy_roots():
    rng = np.random.default_rng(12)
    for _ in range(4000):
        k = rng.normal(size=5) * rng.choice([1e-3, 1.0, 1e3])
        expected = numpy_roots(k)
        # numpy's simple roots are good to ~1e-12; a near-tangent pair may fall either side
        # of the unit-circle cut, so compare only when neither method is near a double root
        if all(apart(a, b) > 1e-3 for i, a in enumerate(expected) for b in expected[:i]):
            found = solve(k)
            if len(found) == len(expected):
                check(k, expected, 1e-9)
            else:  # a tangent pair numpy missed or split: every root found still meets F
                assert all(abs(value(k, t)) <= 1e-9 * np.abs(k).sum() for t in found)


def test_placed_simple_roots_are_found_to_1e9():
    rng = np.random.default_rng(13)
    for _ in range(3000):
        roots = rng.uniform(-math.pi, math.pi, 4)
        if min(apart(a, b) for i, a in enumerate(roots) for b in roots[:i]) < 1e-2:
            continue
        check(with_roots(roots), roots, 1e-9)


@pytest.mark.parametrize("gap", [0.0, 1e-7, 1e-4])
def test_double_and_near_double_roots(gap):
    rng = np.random.default_rng(14)
    for _ in range(1000):
        a, b = rng.uniform(-math.pi, math.pi, 2)
        if apart(a, b) < 0.1:
            continue
        roots = [a, a, b, b + gap]
        # a double root is good to ~sqrt(eps); the pair may merge into one
        check(with_roots(roots), roots, 1e-6)


def test_roots_at_pi_and_a_quadruple_root():
    rng = np.random.default_rng(15)
    for _ in range(500):
        roots = [math.pi, -math.pi + 1e-9, *rng.uniform(-3.0, 3.0, 2)]
        check(with_roots(roots), roots, 1e-6)
    for root in (0.0, 1.0, math.pi):
        check(with_roots([root] * 4), [root], 1e-3)  # eps ** (1 / 4): the conditioning
    check(with_roots([0.3, 0.3, 0.3, 2.0]), [0.3, 2.0], 1e-4)


def test_no_double_angle_terms_is_a_sinusoid():
    assert sorted(solve([0.0, 1.0, 0.0, 0.0, 0.0])) == pytest.approx([-math.pi / 2,
                                                                      math.pi / 2])
    assert solve([2.0, 1.0, 0.0, 0.0, 0.0]) == []
    assert solve([0.0] * 5) == []
