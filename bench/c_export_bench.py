"""The C export's all-branch ER50 IK on the host, against py-opw-kinematics and EAIK (issue 21).

The ER50's export (``main.py export-c``, double) is compiled with ``-O2`` together with a
C timing loop written here: every target's ``er50_ik`` (every branch within the ranges,
each 2*pi-equivalent, as ``ik_all``), without and with a check of each solution's FK
against its target (``er50_fk``, 1e-9 m and 1e-9 rad). The targets are FK of seeded
configurations inside the ranges (seed 2026, as bench/ik_bench.py); the same targets go
through py-opw-kinematics (Rust, all branches, no limits) and EAIK (C++, no limits) in
the same run, each timed per call from Python (their call overhead included: it is how
a caller of theirs pays), so that the ratios hold on a loaded machine. Goals: <= 0.5 us a
call without the check, <= 1 us with it.

The compiled loop runs in LAUNCHES processes of its own, one after the other: on this
shared virtual machine one binary runs at 0.46 us a call in one process and at 0.62-0.70
us in the next, and keeps its speed for the process's life (measured: the same binary,
with ASLR off (setarch -R), statically linked, with other code alignments, with its passes
spread over 4 s; none of it changes the split, which follows the process, not the code).
One launch fell on the slow speed in three of eight runs. The best over the launches is
the solver's own time; the spread of the launches' bests is the machine's, printed too.
Run: ``.venv/bin/python bench/c_export_bench.py``.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import bench_report  # noqa: E402
from ik_bench import OPW_ER50, OPW_OFFSET_DEG, fk_error, print_table, time_each  # noqa: E402

from robot_model import load_robot  # noqa: E402

CHECK_M = 1e-9
CHECK_RAD = 1e-9

# The timing loop: targets (N, 16) doubles from a file, best and median of ROUNDS passes per
# mode, in ns a call; the solutions and FK misses counted so that nothing is optimised away.
TIMING_LOOP = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "er50.h"

#define CAP 512

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int compare(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Whether FK of q misses T by more than the check (position; rotation, Frobenius). */
static int misses(const double q[er50_DOF], const double *T, double tol_m, double tol_rad)
{
    double F[16], dp = 0.0, dr = 0.0;
    int i, j;
    er50_fk(q, F);
    for (i = 0; i < 3; i++) {
        double d = F[4 * i + 3] - T[4 * i + 3];
        dp += d * d;
        for (j = 0; j < 3; j++) {
            double e = F[4 * i + j] - T[4 * i + j];
            dr += e * e;
        }
    }
    return dp > tol_m * tol_m || dr > 2.0 * tol_rad * tol_rad;
}

int main(int argc, char **argv)
{
    static double q[CAP][er50_DOF];
    int n = atoi(argv[2]), rounds = atoi(argv[3]), mode, r, k, s;
    double tol_m = atof(argv[4]), tol_rad = atof(argv[5]);
    double *targets = malloc(sizeof(double) * 16 * (size_t)n);
    double *times = malloc(sizeof(double) * (size_t)rounds);
    FILE *f = fopen(argv[1], "rb");
    if (!f || fread(targets, sizeof(double) * 16, (size_t)n, f) != (size_t)n)
        return 2;
    fclose(f);
    for (mode = 0; mode < 2; mode++) {
        long solutions = 0, missed = 0;
        double checksum = 0.0;
        for (r = 0; r < rounds; r++) {
            double start = now_ns();
            for (k = 0; k < n; k++) {
                const double *T = targets + 16 * k;
                int found = er50_ik(T, q, CAP);
                solutions += found;
                if (found > 0)
                    checksum += q[0][0];
                if (mode == 1) {
                    for (s = 0; s < found; s++)
                        missed += misses(q[s], T, tol_m, tol_rad);
                }
            }
            times[r] = (now_ns() - start) / n;
        }
        qsort(times, (size_t)rounds, sizeof(double), compare);
        printf("%s %.2f %.2f %.3f %ld %.6g\n", mode ? "checked" : "plain", times[0],
               times[rounds / 2], (double)solutions / ((double)n * rounds), missed, checksum);
    }
    free(targets);
    free(times);
    return 0;
}
"""


def export(directory: Path) -> None:
    """The ER50's double export into ``directory`` (the CLI, as a user would run it)."""
    done = subprocess.run([sys.executable, "main.py", "export-c", "--robot", "er50", "--out",
                           str(directory)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    if done.returncode != 0:
        raise SystemExit(f"export-c failed: {done.stderr.strip()}")


# The goals' build, and an extra row's: this host's own instruction set (SSE4.1's roundsd
# for the ranges' floor and ceil). -std=c99 keeps -ffp-contract=off: no FMA, the same bits.
GOAL_FLAGS = ("-O2",)
NATIVE_FLAGS = ("-O3", "-march=native")


def c_timing(targets: np.ndarray, rounds: int, launches: int, compiler: str = "gcc",
             flags: tuple[str, ...] = GOAL_FLAGS) -> dict[str, tuple]:
    """mode -> (best ns, median ns, solutions a call, FK misses, each launch's best ns) of
    the compiled loop run ``launches`` times."""
    with tempfile.TemporaryDirectory() as name:
        directory = Path(name)
        export(directory)
        (directory / "bench.c").write_text(TIMING_LOOP)
        (directory / "targets.bin").write_bytes(np.ascontiguousarray(targets).tobytes())
        binary = directory / "bench"
        subprocess.run([compiler, "-std=c99", *flags, "-D_POSIX_C_SOURCE=199309L", "-o",
                        str(binary), str(directory / "bench.c"), str(directory / "er50.c"),
                        "-lm"], check=True, cwd=directory, timeout=120)
        runs = [subprocess.run([str(binary), str(directory / "targets.bin"),
                                str(len(targets)), str(rounds), repr(CHECK_M), repr(CHECK_RAD)],
                               check=True, capture_output=True, text=True, timeout=600).stdout
                for _ in range(launches)]
    found = {}
    for mode in ("plain", "checked"):
        rows = [line.split() for run in runs for line in run.splitlines()
                if line.split()[0] == mode]
        bests = [float(row[1]) for row in rows]
        found[mode] = (min(bests), float(np.median([float(row[2]) for row in rows])),
                       float(rows[0][3]), max(int(row[4]) for row in rows), bests)
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=21, help="passes of the C loop")
    parser.add_argument("--launches", type=int, default=7, help="processes of the C loop")
    args = parser.parse_args()

    import py_opw_kinematics
    from eaik.IK_HP import HPRobot

    from kinematics import analytic

    er50 = load_robot("er50", toolbox=False)
    rng = np.random.default_rng(2026)
    q = rng.uniform(er50.limits[:, 0], er50.limits[:, 1], size=(args.targets, er50.n))
    poses = er50.fk(q)
    load_before = os.getloadavg()
    c = c_timing(poses.reshape(len(poses), 16), args.rounds, args.launches)
    native = c_timing(poses.reshape(len(poses), 16), args.rounds, args.launches,
                      flags=NATIVE_FLAGS)

    opw = py_opw_kinematics.Robot(py_opw_kinematics.KinematicModel(**OPW_ER50))._robot
    opw_times, results = time_each(lambda t: opw.inverse(t, None, None), list(poses), repeats=3)
    opw_found = [np.deg2rad(np.asarray(r).reshape(-1, 6) - OPW_OFFSET_DEG) for r in results]
    H, P, R = analytic.classes.poe_of_lines(analytic.lines_of_mdh(er50._chain))
    eaik = HPRobot(H, P)
    m_inv = np.eye(4)
    m_inv[:3, :3] = R.T
    eaik_times, results = time_each(lambda t: eaik.IK(t @ m_inv), list(poses), repeats=3)
    eaik_found = [np.asarray(r.Q).reshape(-1, 6)[~np.asarray(r.is_LS, bool)] for r in results]
    load_after = os.getloadavg()

    plain_us, checked_us = c["plain"][0] / 1e3, c["checked"][0] / 1e3
    rows = [("C er50_ik (-O2, C loop), every branch in the ranges", f"{plain_us:.3f}",
             f"{c['plain'][1] / 1e3:.3f}", f"{c['plain'][2]:.2f}", "1.00", "-"),
            ("C er50_ik + er50_fk check of each solution", f"{checked_us:.3f}",
             f"{c['checked'][1] / 1e3:.3f}", f"{c['checked'][2]:.2f}",
             f"{checked_us / plain_us:.2f}", str(c["checked"][3]))]
    for mode, what in (("plain", "er50_ik"), ("checked", "er50_ik + er50_fk check")):
        best, median, per_call, missed, _ = native[mode]
        rows.append((f"extra: C {what} (-O3 -march=native)", f"{best / 1e3:.3f}",
                     f"{median / 1e3:.3f}", f"{per_call:.2f}", f"{best / 1e3 / plain_us:.2f}",
                     "-" if mode == "plain" else str(missed)))
    for name, times, found in (
            ("py-opw-kinematics inverse (Rust, from Python, all branches, no limits)",
             opw_times, opw_found),
            ("EAIK IK (C++, from Python, exact branches, no limits)", eaik_times, eaik_found)):
        worst = max(fk_error(er50, s, t)[0] for s, t in zip(found, poses, strict=True))
        rows.append((name, f"{np.min(times):.3f}", f"{np.median(times):.3f}",
                     f"{np.mean([len(s) for s in found]):.2f}",
                     f"{np.median(times) / plain_us:.1f}", f"max pos err {worst:.1e} m"))
    print(f"machine: {bench_report.cpu_model()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; load average {load_before[0]:.2f} before, "
          f"{load_after[0]:.2f} after; {args.targets} ER50 targets (seed 2026), C loop best and "
          f"median of {args.rounds} passes in each of {args.launches} processes, the others best "
          "and median per call of 3")
    print_table(rows, ("solver", "best [us]", "median [us]", "solutions/call",
                       "median / C plain best", "FK misses"))
    opw_ratio, eaik_ratio = np.median(opw_times) / plain_us, np.median(eaik_times) / plain_us
    spread = {mode: " ".join(f"{best / 1e3:.3f}" for best in c[mode][4]) for mode in c}
    print(f"the C loop's best in each process [us]: plain {spread['plain']}; checked "
          f"{spread['checked']}")
    print(f"C all-branch call: {plain_us:.3f} us (goal <= 0.5), with the FK check "
          f"{checked_us:.3f} us (goal <= 1); py-opw-kinematics / C: {opw_ratio:.1f}x, "
          f"EAIK / C: {eaik_ratio:.1f}x")


if __name__ == "__main__":  # --markdown PATH: what it prints into its section of PATH
    sys.exit(bench_report.run(main, __file__))
