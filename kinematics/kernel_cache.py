"""Where numba caches the compiled IK kernels; imported by the modules that define them.

The kernels (:mod:`kinematics.analytic` calls into :mod:`kinematics.joint_ranges`)
are cached on disk by numba, which tracks only the file a function is defined
in: a change to a function it calls in another file would leave a stale,
wrongly compiled kernel in the cache. The cache therefore lives in a directory
named by a hash of the kernels' sources. (Not in the package's ``__init__``,
so that reading a robot file does not import numba.)
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_KERNEL_SOURCES = ("analytic.py", "joint_ranges.py", "kernel_cache.py")


def _kernel_cache_dir() -> Path:
    here = Path(__file__).resolve().parent
    digest = hashlib.sha256(b"".join((here / name).read_bytes() for name in _KERNEL_SOURCES))
    return here.parent / ".numba-cache" / digest.hexdigest()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):  # an explicit choice of the user's wins
    numba.config.CACHE_DIR = str(_kernel_cache_dir())
