"""The IK kernels that Python code calls, compiled ahead of time.

numba's JIT sets its compiler up at a process's first kernel call, even when every
kernel comes from the disk cache: about 50 MB and a few tenths of a second, a third
of a one-shot ``python main.py solve``'s memory. ``make setup`` therefore also
compiles the IK's entry kernels (closed form, numeric search, redundancy sweep,
joint-range expansion), from the same sources, with numba's ahead-of-time compiler
(:mod:`numba.pycc`) into an extension module in the kernel cache's directory
(:mod:`kinematics.kernel_cache`): a change to any kernel source names a new
directory, a change of the signatures here a new file, so a stale build is never
loaded. Its functions run without numba's compiler, in generic x86-64 code (a
checkout copied to another machine still runs; the host-tuned JIT's single call
is about 1.18 times faster, bench/ik_bench.py).

The compiled functions trust their arguments' types (a float32, Fortran-ordered or
(1, n) array would be misread, not refused), so the functions here pass every array
through ``np.ascontiguousarray(x, np.float64)`` (a no-op for the arrays the callers
build), refuse one with the wrong number of dimensions, and pass every scalar through
its type; all but the single call's :func:`solve_packed`, whose caller checks. Without
the module (a checkout before setup) the JIT kernels run: the same code, the same
results bit for bit (tests/test_ik_kernels.py). A batch spread over the cores
(``chunks`` > 1) is always the JIT's: the ahead-of-time compiler has no parallel loops.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.machinery
import importlib.util
import inspect
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import types
from pathlib import Path

import numba
import numpy as np

from kinematics import analytic, joint_ranges, kernel_cache, numeric_kernel, redundant_kernel

log = logging.getLogger(__name__)

MODULE = "ik_kernels_aot"
# The numeric solver's chain: (cos alpha, sin alpha, a, d, offset, pre, post).
_CHAIN = "Tuple((f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[:, ::1]))"
# The redundancy sweep's fixed transforms: (left, right, outer, d, offset).
_FIXED = "Tuple((f8[:, ::1], f8[:, ::1], f8[:, ::1], f8, f8))"
# name: (the JIT kernel whose source is compiled, its one signature)
_EXPORTS = {
    "solve_packed": (analytic.solve_packed,
                     "Tuple((f8[:, :], i8))(f8[::1], f8[:, ::1], b1)"),
    "solve_single": (analytic.solve_single,
                     "Tuple((f8[:, :], i8[:], b1[:], i8, i8[::1]))"
                     "(f8[::1], f8[:, ::1], f8[::1], i8, f8[:, ::1], b1, i8)"),
    "solve_batch": (analytic.solve_batch,
                    "Tuple((f8[:, :, ::1], i8[:, ::1], b1[:, ::1], i8[::1], i8[:, ::1]))"
                    "(f8[::1], f8[:, :, ::1], f8[::1], i8, f8[:, ::1], b1, i8, i8)"),
    "expand_batch": (joint_ranges.expand_batch,
                     "Tuple((f8[:, :, ::1], i8[:, ::1], b1[:, ::1], i8[::1], i8[:, ::1]))"
                     "(f8[:, :, ::1], i8[:, ::1], f8[::1], f8[:, ::1], b1, i8)"),
    "solve_seeds": (numeric_kernel.solve_seeds,
                    f"Tuple((f8[::1], i8, i8, i8, f8))({_CHAIN}, f8[:, ::1], f8[:, ::1], "
                    "f8[::1], f8[::1], i8, f8, i8, i8)"),
    "polish_all": (numeric_kernel.polish_all,
                   f"void({_CHAIN}, f8[:, :, ::1], f8[:, :, ::1], i8[:, ::1], f8[::1], "
                   "f8[::1], i8, f8, i8)"),
    "solve_each": (numeric_kernel.solve_each,
                   f"f8[:, ::1]({_CHAIN}, f8[:, :, ::1], f8[::1], f8[::1], f8[::1], i8, f8, i8)"),
    "solve_sequence": (numeric_kernel.solve_sequence,
                       f"Tuple((f8[:, ::1], i8))({_CHAIN}, f8[:, :, ::1], f8[::1], f8[::1], "
                       "f8[::1], i8, f8, i8)"),
    "sweep": (redundant_kernel.sweep,
              f"Tuple((f8[:, :, ::1], f8[:, ::1]))(f8[::1], f8[:, ::1], i8, b1, i8[::1], i8, "
              f"{_FIXED}, f8[:, :, ::1], f8[::1], f8, f8[::1], f8[::1], f8[::1], f8, f8)"),
}


def module_path() -> Path:
    """Where setup puts the compiled module: in the directory of the current kernel
    sources, named by the exports (names, kernels, signatures) and the versions of numba
    and NumPy it was compiled with."""
    exports = sorted((name, f"{kernel.__module__}.{kernel.__name__}", signature)
                     for name, (kernel, signature) in _EXPORTS.items())
    key = hashlib.sha256(repr((exports, numba.__version__, np.__version__)).encode())
    name = f"{MODULE}-{key.hexdigest()[:12]}{sysconfig.get_config_var('EXT_SUFFIX')}"
    return kernel_cache.kernel_cache_dir() / name


def _entry(kernel):
    """A one-line function calling ``kernel``, to export in its place: pycc compiles an
    exported body with Python's error model (a division by zero raises), whatever the
    kernel's decorator says, while the kernels it calls keep their own flags. A parallel
    kernel is the exception: called, it would link numba's threading layer, which the
    module does not carry; its own body is exported, compiled serially (``prange`` is
    ``range`` there), and divides only by ``chunks`` on the parallel branch, which the
    functions below never send it."""
    if kernel.targetoptions.get("parallel"):
        return kernel.py_func
    arguments = ", ".join(inspect.signature(kernel.py_func).parameters)
    namespace = {"kernel": kernel}
    exec(f"def entry({arguments}):\n    return kernel({arguments})\n", namespace)
    return namespace["entry"]


def build() -> Path:
    """Compile the module (a few seconds); replaces an older build of the same sources
    atomically, so a process loading it meanwhile sees the old file or the new one."""
    from numba.pycc import CC  # the compiler only here: loading the module needs none

    target = module_path()
    target.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".aot-", dir=target.parent))
    try:
        cc = CC(MODULE)
        cc.output_dir = str(work)
        cc.verbose = False
        for name, (kernel, signature) in _EXPORTS.items():
            cc.export(name, signature)(_entry(kernel))
        cc.compile()
        built = work / (MODULE + sysconfig.get_config_var("EXT_SUFFIX"))
        os.replace(built, target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target


def _load():
    path = module_path()
    if not path.is_file():
        return None
    loader = importlib.machinery.ExtensionFileLoader(MODULE, str(path))
    spec = importlib.util.spec_from_file_location(MODULE, path, loader=loader)
    try:
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except ImportError as error:  # built for another NumPy, say: the JIT serves
        log.warning("the IK kernels built ahead of time do not load (%s); using the JIT", error)
        return None
    return module


def loads() -> bool:
    """Whether a fresh process loads the build (this one loaded, or failed to load, the
    file that was there at its import)."""
    code = "from kinematics import ik_kernels; raise SystemExit(not ik_kernels.AHEAD_OF_TIME)"
    return subprocess.run([sys.executable, "-c", code], cwd=kernel_cache.ROOT,
                          timeout=120).returncode == 0


# What the functions below call: the compiled module's functions, or the JIT kernels.
_active = types.SimpleNamespace()


def _bind(module) -> None:
    for name, (jit, _) in _EXPORTS.items():
        setattr(_active, name, jit if module is None else getattr(module, name))


@contextlib.contextmanager
def jit_kernels():
    """The JIT kernels inside the block, whether or not a build was loaded, for every
    thread of the process (the warm-up compiles them all, and the benchmarks compare):
    setup and measurement, not for a process that solves on other threads meanwhile."""
    before = dict(vars(_active))
    _bind(None)
    try:
        yield
    finally:
        vars(_active).update(before)


def _array(x, ndim: int, dtype=np.float64) -> np.ndarray:
    """``x`` as the C-ordered array of ``dtype`` and ``ndim`` dimensions a compiled
    function reads (the wrong number of dimensions would be misread too: refused)."""
    x = np.ascontiguousarray(x, dtype)
    if x.ndim != ndim:
        raise ValueError(f"an IK kernel takes a {ndim}-D array here, got shape {x.shape}")
    return x


def _labels(x, ndim: int) -> np.ndarray:
    return _array(x, ndim, np.int64)


def _chain(geometry) -> tuple:
    *vectors, pre, post = geometry
    return (*(_array(v, 1) for v in vectors), _array(pre, 2), _array(post, 2))


_compiled = _load()
AHEAD_OF_TIME = _compiled is not None  # False: no build, or one that did not load
_bind(_compiled)


def solve_packed(packed, target, respect_limits: bool):
    """:func:`kinematics.analytic.batch.solve_packed`: (q, status) of one (4, 4) target.

    The one function here that converts nothing, for the single call's speed (the two
    conversions cost a sixth of it): ``packed`` comes from ``pack_single``, and
    :func:`kinematics.ik.all_solutions` calls it only for a C-ordered float64 (4, 4) array."""
    return _active.solve_packed(packed, target, respect_limits)


def solve_single(geometry, target, ref, branch, ranges, respect_limits, capacity):
    """:func:`kinematics.analytic.batch.solve_single`: (q, labels, within, status, left out)."""
    return _active.solve_single(_array(geometry, 1), _array(target, 2), _array(ref, 1),
                                int(branch), _array(ranges, 2), bool(respect_limits),
                                int(capacity))


def solve_batch(geometry, targets, ref, branch, ranges, respect_limits, capacity, chunks):
    """:func:`kinematics.analytic.batch.solve_batch`: (q, labels, within, counts, left out)."""
    kernel = _active.solve_batch if chunks <= 1 else analytic.solve_batch
    return kernel(_array(geometry, 1), _array(targets, 3), _array(ref, 1), int(branch),
                  _array(ranges, 2), bool(respect_limits), int(capacity), int(chunks))


def expand_batch(theta, labels, ref, ranges, respect_limits, capacity):
    """:func:`kinematics.joint_ranges.expand_batch`: (q, labels, within, counts, left out)."""
    return _active.expand_batch(_array(theta, 3), _labels(labels, 2), _array(ref, 1),
                                _array(ranges, 2), bool(respect_limits), int(capacity))


def solve_seeds(geometry, target, seeds, lower, upper, rows, tolerance, seed_iterations,
                budget):
    """:func:`kinematics.numeric_kernel.solve_seeds`: (q, status, tried, used, error)."""
    return _active.solve_seeds(_chain(geometry), _array(target, 2), _array(seeds, 2),
                               _array(lower, 1), _array(upper, 1), int(rows), float(tolerance),
                               int(seed_iterations), int(budget))


def polish_all(geometry, targets, q, labels, lower, upper, rows, tolerance, iterations):
    """:func:`kinematics.numeric_kernel.polish_all`, in place: ``q`` (N, m, n) and ``labels``
    (N, m) must be C-ordered float64 and int64 already (a copy would take the results)."""
    if not (q.dtype == np.float64 and q.flags.c_contiguous and q.ndim == 3
            and labels.dtype == np.int64 and labels.flags.c_contiguous and labels.ndim == 2):
        raise TypeError("polish_all refines q and labels in place: C-ordered float64 (N, m, n) "
                        "and int64 (N, m)")
    _active.polish_all(_chain(geometry), _array(targets, 3), q, labels, _array(lower, 1),
                       _array(upper, 1), int(rows), float(tolerance), int(iterations))


def solve_each(geometry, targets, seed, lower, upper, rows, tolerance, iterations):
    """:func:`kinematics.numeric_kernel.solve_each`: q (N, n), NaN where not converged."""
    return _active.solve_each(_chain(geometry), _array(targets, 3), _array(seed, 1),
                              _array(lower, 1), _array(upper, 1), int(rows), float(tolerance),
                              int(iterations))


def solve_sequence(geometry, targets, start, lower, upper, rows, tolerance, iterations):
    """:func:`kinematics.numeric_kernel.solve_sequence`: (q (N, n), first unsolved index)."""
    return _active.solve_sequence(_chain(geometry), _array(targets, 3), _array(start, 1),
                                  _array(lower, 1), _array(upper, 1), int(rows),
                                  float(tolerance), int(iterations))


def sweep(geometry, ranges, capacity, respect_limits, joints, frozen, fixed, targets, grid,
          step, ref_inner, q_ref, weight, lower_f, upper_f):
    """:func:`kinematics.redundant_kernel.sweep`: (q (N, 8, 7), cost (N, 8))."""
    left, right, outer, d_f, offset_f = fixed
    return _active.sweep(_array(geometry, 1), _array(ranges, 2), int(capacity),
                         bool(respect_limits), _labels(joints, 1), int(frozen),
                         (_array(left, 2), _array(right, 2), _array(outer, 2), float(d_f),
                          float(offset_f)),
                         _array(targets, 3), _array(grid, 1), float(step),
                         _array(ref_inner, 1), _array(q_ref, 1), _array(weight, 1),
                         float(lower_f), float(upper_f))
