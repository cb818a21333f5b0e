"""CLI benchmark: one-shot fk / solve, solve --file of 10,000 targets, serve's per-request cost.

Each process is timed beside ``python -c "import roboticstoolbox"`` in the same run,
interleaved round by round, so the ratios hold on a loaded machine; max RSS comes
from the kernel's accounting of each child (``os.wait4``). The serve rows run one
``serve --stdio`` process and send requests one at a time (write, wait for the
answer), against the same calls in this process on the same model.
Run: ``.venv/bin/python bench/cli_bench.py [--rounds 5]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
PY = sys.executable
# numpy, numba and the model are imported only after the processes are timed: a child's
# max RSS counts the parent's pages until it executes (fork), so the parent stays small.
TARGETS = """
import sys
import numpy as np
from robot_model import load_robot
from units import pose_to_operator
model = load_robot("er50", toolbox=False)
q = np.random.default_rng(2026).uniform(model.limits[:, 0], model.limits[:, 1],
                                        (int(sys.argv[2]), model.n))
lines = ["x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg"]
for pose in model.fk(q):
    xyz, rpy = pose_to_operator(pose)
    lines.append(",".join(repr(float(v)) for v in (*xyz, *rpy)))
open(sys.argv[1], "w").write("\\n".join(lines) + "\\n")
"""


def timed_process(argv) -> tuple[float, float]:
    """Wall time [s] and max RSS [MB] of one child process."""
    started = time.perf_counter()
    child = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    seconds = time.perf_counter() - started
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode not in (0, 1):
        raise SystemExit(f"{argv} failed ({child.returncode}): {child.stderr.read().decode()}")
    return seconds, usage.ru_maxrss / 1024


def serve_round_trips(requests: list[bytes]):
    """Seconds per request, one at a time, through one serve --stdio process."""
    # Buffered reads: an unbuffered readline() reads a byte per system call.
    child = subprocess.Popen([PY, "main.py", "serve", "--stdio"], cwd=ROOT, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE)
    times = []

    def ask(line: bytes) -> bytes:
        child.stdin.write(line + b"\n")
        child.stdin.flush()
        return child.stdout.readline()

    try:
        for warm in requests[:20]:  # load the kernels and the IK self-check first
            ask(warm)
        for line in requests:
            started = time.perf_counter()
            answer = ask(line)
            times.append(time.perf_counter() - started)
            assert json.loads(answer)["ok"], answer
    finally:
        child.stdin.close()
        child.wait(timeout=60)
    return sorted(times)


def interleaved(function, items, server, lines) -> tuple[float, float]:
    """Median seconds of the library call and of the server's whole answer (parse, call,
    answer as JSON text) on the same request, alternated so that load hits both alike."""
    import numpy as np

    from cli.serve_commands import encode  # the server's own encoder, as serve_lines uses it

    for item, line in zip(items[:20], lines[:20], strict=True):
        function(item)
        encode(server.answer(line))
    calls, answers = [], []
    for item, line in zip(items, lines, strict=True):
        started = time.perf_counter()
        function(item)
        middle = time.perf_counter()
        encode(server.answer(line))
        calls.append(middle - started)
        answers.append(time.perf_counter() - middle)
    return float(np.median(calls)), float(np.median(answers))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--rows", type=int, default=10_000)
    parser.add_argument("--requests", type=int, default=2000)
    parser.add_argument("--serve-rounds", type=int, default=3,
                        help="serve measurements, one after the other (0 skips them)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        targets = Path(tmp) / "targets.csv"
        subprocess.run([PY, "-c", TARGETS, str(targets), str(args.rows)], cwd=ROOT, check=True)
        out = Path(tmp) / "out.csv"
        commands = {
            'python -c "pass"': [PY, "-c", "pass"],
            'python -c "import roboticstoolbox"': [PY, "-c", "import roboticstoolbox"],
            "main.py fk": [PY, "main.py", "fk", "--joints", "0", "-90", "180", "0", "0", "0"],
            "main.py solve": [PY, "main.py", "solve", "--pose", "1443.5", "0", "1663", "0", "90",
                              "0"],
            "main.py solve --robot leg": [PY, "main.py", "solve", "--robot", "leg", "--pose", "0",
                                          "0", "-350"],
            "main.py solve --robot panda": [PY, "main.py", "solve", "--robot", "panda", "--pose",
                                            "385.4", "0", "623.4", "180", "0", "-45"],
            f"main.py solve --file ({args.rows} rows)": [PY, "main.py", "solve", "--file",
                                                         str(targets), "--out", str(out)],
        }
        results = {name: [] for name in commands}
        for _ in range(args.rounds):  # --rounds 0 skips the processes
            for name, argv in commands.items():
                results[name].append(timed_process(argv))

    if args.rounds:
        print_processes(args, results)
    if args.serve_rounds:
        serve_rows(args)


def print_processes(args, results) -> None:
    from statistics import median

    anchor = median([s for s, _ in results['python -c "import roboticstoolbox"']])
    print(f"machine: {platform.platform()}, {os.cpu_count()} cores, load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}; {args.rounds} rounds")
    print(f"{'process':<40} {'median s':>9} {'min s':>7} {'/ toolbox':>9} {'max RSS MB':>10}")
    for name, runs in results.items():
        seconds = [s for s, _ in runs]
        rss = max(m for _, m in runs)
        print(f"{name:<40} {median(seconds):9.2f} {min(seconds):7.2f} "
              f"{median(seconds) / anchor:9.2f} {rss:10.0f}")


def serve_rows(args) -> None:
    import numpy as np

    from cli.serve_commands import Server
    from robot_model import load_robot
    from units import pose_from_operator, pose_to_operator

    model = load_robot("er50", toolbox=False)
    rng = np.random.default_rng(7)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], (args.requests, model.n))
    poses = [pose_to_operator(p) for p in model.fk(q)]
    solve_lines = [json.dumps({"id": k, "op": "solve", "pose": [*xyz, *rpy]}).encode()
                   for k, (xyz, rpy) in enumerate(poses)]
    fk_lines = [json.dumps({"id": k, "op": "fk", "joints_deg": np.rad2deg(row).tolist()}).encode()
                for k, row in enumerate(q)]
    targets_si = [pose_from_operator(xyz, rpy) for xyz, rpy in poses]
    server = Server(model)
    print(f"\nserve --stdio, {args.requests} requests one at a time (median per request, us), "
          f"{args.serve_rounds} rounds; load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    print(f"{'request':<8} {'the call':>9} {'answer()':>9} {'server overhead':>16} "
          f"{'round trip':>11} {'pipe and process':>17}")
    for name, lines, function, items in (
            ("solve", solve_lines, model.ik, targets_si),
            ("fk", fk_lines, model.fk, list(q))) * args.serve_rounds:
        call, answer = interleaved(function, items, server, lines)
        trip = float(np.median(serve_round_trips(lines)))
        print(f"{name:<8} {call * 1e6:9.0f} {answer * 1e6:9.0f} {(answer - call) * 1e6:16.0f} "
              f"{trip * 1e6:11.0f} {(trip - answer) * 1e6:17.0f}")


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
