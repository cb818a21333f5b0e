"""Where numba caches the compiled kernels; imported by every module that defines one.

The kernels (:mod:`kinematics.analytic`'s modules call into :mod:`kinematics.joint_ranges`;
the planner's loops in :mod:`motion.path_kernels`) are cached on disk by numba,
which tracks only the file a function is defined in: a change to a function it
calls in another file would leave a stale, wrongly compiled kernel in the
cache. The cache therefore lives in a directory named by a hash of all the
kernels' sources, and each kernel module imports this one before its first
``@njit`` (numba picks the cache directory when a function is decorated).
(Not in the package's ``__init__``, so that reading a robot file does not
import numba.) :mod:`motion.warm_kernels` fills it at setup.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

import numba

# Every file with an @njit function, and every file of constants they read (numba
# compiles a global's value into the kernel), relative to the repository root
# (tests/test_warm_kernels.py checks that none is missing).
KERNEL_SOURCES = ("kinematics/analytic/batch.py", "kinematics/analytic/layout.py",
                  "kinematics/analytic/numbers.py", "kinematics/analytic/position.py",
                  "kinematics/analytic/position_chain.py", "kinematics/analytic/roots.py",
                  "kinematics/analytic/three_parallel.py", "kinematics/analytic/wrist.py",
                  "kinematics/joint_ranges.py", "kinematics/kernel_cache.py",
                  "kinematics/numeric_kernel.py", "kinematics/range_rules.py",
                  "kinematics/redundant_kernel.py", "motion/path_kernels.py")
ROOT = Path(__file__).resolve().parent.parent


def kernel_cache_dir() -> Path:
    """The directory of the current sources' compiled kernels (JIT cache and build)."""
    digest = hashlib.sha256(b"".join((ROOT / name).read_bytes() for name in KERNEL_SOURCES))
    return ROOT / ".numba-cache" / digest.hexdigest()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):  # an explicit choice of the user's wins
    numba.config.CACHE_DIR = str(kernel_cache_dir())


def _skip_numba_blas_probe() -> None:
    """numba's ``arraymath`` imports ``scipy.linalg`` when numba sets up its target (the
    first kernel call) only to learn whether BLAS exists: 13 MB and 0.2 s of a CLI solve,
    for kernels that call no BLAS. Told "no" here, it uses its own loop in the only
    functions that ask (``np.correlate``, ``np.convolve``; no kernel uses them), and
    numba's linear algebra still imports SciPy itself when a kernel calls it."""
    if "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        return  # already paid for, or numba already set up
    sys.modules["scipy.linalg.cython_blas"] = None  # the probe's import fails: no BLAS
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        del sys.modules["scipy.linalg.cython_blas"]


_skip_numba_blas_probe()
