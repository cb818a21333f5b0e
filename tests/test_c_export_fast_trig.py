"""fast_trig.c's sin and cos (the double build's NAME_fk) against numpy's, which are the C
library's: every quadrant, the reduction's range up to 1e5 rad and the library's beyond,
the tiny arguments' shortcut, signed zeros and NaN."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from kinematics.c_export import prelude
from kinematics.c_export.generate import FRAGMENTS
from kinematics.c_export.prelude import Precision
from tests.c_build import compile_shared

WRAPPER = r"""
void t_sincos(const real *x, int n, real *s, real *c)
{
    int i;
    for (i = 0; i < n; i++)
        TRIG_SINCOS(x[i], &s[i], &c[i]);
}
"""
# |sin(x) - sin_lib(x)|: fdlibm's kernels are within 1 ulp of the true values, of at most 1 in
# magnitude: 2.2e-16 covers theirs and the library's half-ulp; the reduction's own error is
# below 1e-21 for |x| < 1e5.
ABSOLUTE = 2.3e-16


@pytest.fixture(scope="module")
def sincos(tmp_path_factory):
    source = "\n".join([prelude.scalar_block(Precision.DOUBLE),
                        (FRAGMENTS / "fast_trig.c").read_text(), WRAPPER])
    lib = compile_shared(source, tmp_path_factory.mktemp("fast_trig"))
    ptr = ctypes.POINTER(ctypes.c_double)
    lib.t_sincos.argtypes = [ptr, ctypes.c_int, ptr, ptr]
    lib.t_sincos.restype = None

    def run(x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        s, c = np.empty_like(x), np.empty_like(x)
        lib.t_sincos(x.ctypes.data_as(ptr), len(x),
                     s.ctypes.data_as(ptr), c.ctypes.data_as(ptr))
        return s, c
    return run


def test_sin_and_cos_are_the_librarys_within_an_ulp_of_one(sincos):
    rng = np.random.default_rng(21)
    half_pi = np.pi / 2
    x = np.concatenate([
        rng.uniform(-2 * np.pi, 2 * np.pi, 100_000),  # joint values with offsets
        rng.uniform(-1e5, 1e5, 20_000),               # the reduction's whole range
        # next to multiples of pi/2, where the reduction cancels most
        (rng.integers(-2000, 2000, 20_000) * half_pi) * (1 + rng.uniform(-1e-15, 1e-15, 20_000)),
        rng.uniform(-1e-8, 1e-8, 1000),               # the 2^-27 shortcut's neighbourhood
        [3e5, -7.5e6, 1e300],                         # the library's
    ])
    s, c = sincos(x)
    assert np.max(np.abs(s - np.sin(x))) <= ABSOLUTE
    assert np.max(np.abs(c - np.cos(x))) <= ABSOLUTE


def test_signed_zeros_and_nan_are_the_librarys(sincos):
    s, c = sincos(np.array([0.0, -0.0, np.nan, np.inf]))
    assert np.signbit(s[:2]).tolist() == [False, True] and c[:2].tolist() == [1.0, 1.0]
    assert np.isnan(s[2:]).all() and np.isnan(c[2:]).all()
