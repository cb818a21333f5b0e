"""The kinematics lab: time to derive (cold and from the cache) and the generated Jacobian
against the toolbox's ``jacob0``, for the ER50 and the leg, in one run.

* cold: a new, empty cache directory and SymPy's own cache cleared, so
  everything is derived (FK, Jacobian, factored determinant, generated sources);
* from disk: a new cache object on that directory, as a new process would see it
  (read the JSON, rebuild the SymPy matrices);
* per call: 2000 random configurations, one call each, median of 7 runs, for the
  generated straight-line Python (math on floats), the compiled C through
  ctypes, the generated numpy batch function (all 2000 in one call, per
  configuration) and ``model.jacobian`` (``ets().jacob0``, C++).

    .venv/bin/python bench/lab_bench.py
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from lab.cache import DerivationCache  # noqa: E402
from lab.codegen import compile_c  # noqa: E402
from lab.derivation import derive  # noqa: E402
from robot_model import load_robot  # noqa: E402

CALLS = 2000
REPEATS = 7


def seconds(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def interleaved_us(runs: dict, configurations) -> dict:
    """Median time per configuration [us] of each run; the runs take turns in every
    repeat, so load from other processes on the machine hits them alike."""
    times = {name: [] for name in runs}
    for _ in range(REPEATS):
        for name, run in runs.items():
            times[name].append(seconds(lambda r=run: r(configurations)))
    return {name: statistics.median(t) / len(configurations) * 1e6 for name, t in times.items()}


def one_by_one(function):
    def run(configurations):
        for q in configurations:
            function(q)
    return run


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory(prefix="lab-bench-") as directory:
        for name in ("leg", "er50"):
            model = load_robot(name)
            cache_dir = Path(directory) / name
            sympy.core.cache.clear_cache()
            cold = seconds(lambda m=model, d=cache_dir: derive(m, DerivationCache(d)))
            sympy.core.cache.clear_cache()
            derivation = derive(model, DerivationCache(cache_dir))
            assert derivation.from_cache
            q = np.random.default_rng(0).uniform(model.limits[:, 0], model.limits[:, 1],
                                                 (CALLS, model.n))
            generated = derivation.jacobian_function
            batch = derivation.batch_jacobian_function
            compiled = compile_c(derivation.c_source(), (6, model.n), Path(directory) / f"{name}-c")
            error = max(np.abs(generated(x) - model.jacobian(x)).max() for x in q[:200])
            timed = interleaved_us({"jacob0": one_by_one(model.jacobian),
                                    "python": one_by_one(generated), "c": one_by_one(compiled),
                                    "batch": batch}, q)
            rows.append({"robot": model.name, "cold_s": cold, "disk_ms": derivation.load_s * 1e3,
                         "error": error, **timed})
    print(f"{'robot':<10} {'derive cold':>12} {'from disk':>10} {'jacob0':>9} {'generated':>10} "
          f"{'C ctypes':>9} {'numpy batch':>12} {'jacob0/gen':>11} {'jacob0/batch':>13} "
          f"{'max |diff|':>10}")
    print(f"{'':<10} {'[s]':>12} {'[ms]':>10} {'[us]':>9} {'[us]':>10} {'[us]':>9} "
          f"{'[us/config]':>12} {'':>11} {'':>13} {'':>10}")
    for r in rows:
        print(f"{r['robot']:<10} {r['cold_s']:>12.2f} {r['disk_ms']:>10.1f} {r['jacob0']:>9.2f} "
              f"{r['python']:>10.2f} {r['c']:>9.2f} {r['batch']:>12.3f} "
              f"{r['jacob0'] / r['python']:>10.1f}x {r['jacob0'] / r['batch']:>12.1f}x "
              f"{r['error']:>10.1e}")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
