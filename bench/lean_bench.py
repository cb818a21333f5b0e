"""Lean processes (issue 21 item 6): a one-shot solve against ``import numpy``; the window's
memory summed over its processes.

The one-shot rows time each command beside ``python -c "import numpy"`` in the same run,
interleaved round by round (the ratio holds on a loaded machine), max RSS from the
kernel's accounting of each child (``os.wait4``). ``--bytecode none`` runs the children with
``PYTHONDONTWRITEBYTECODE=1`` as the test runs have it (our modules compiled from source at
every start: numpy's are in its install); the default ``cached`` lets them write and read
``__pycache__`` as an installed checkout does (one unmeasured run first).

``--window`` starts ``python main.py`` under ``xvfb-run`` (output ``sim``), waits for the
line "window usable after" and a settling time, and sums the resident memory (VmRSS, and
PSS from ``smaps_rollup``) over its Python processes: the window, the output's child, the
multiprocessing resource tracker. ``--exercise`` measures it again after it has worked, on
an Xvfb of its own driven by xdotool as tests/test_gui_window.py drives it: a three-waypoint
seam replayed (F9: the planner, the held branch's tracking, the 3D view's path) and a MoveJ
to the solved form (Alt+S, Alt+M).
Run: ``.venv/bin/python bench/lean_bench.py [--rounds 15] [--window] [--exercise]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
ANCHOR = 'python -c "import numpy"'
COMMANDS = {
    'python -c "pass"': ["-c", "pass"],
    ANCHOR: ["-c", "import numpy"],
    "main.py fk": ["main.py", "fk", "--joints", "0", "-90", "180", "0", "0", "0"],
    "main.py solve (ER50)": ["main.py", "solve", "--pose", "1443.5", "0", "1663", "0", "90", "0"],
    "main.py solve --robot leg": ["main.py", "solve", "--robot", "leg", "--pose", "0", "0",
                                  "-350"],
}
WINDOW_USABLE = "window usable after"
EXERCISE_TIMEOUT_S = 120.0
SEAM_CSV = ("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n"
            "1500,-300,1000,180,0,180\n1500,0,1000,180,0,180\n1500,300,1000,180,0,180\n")


def child_env(bytecode: str) -> dict:
    env = dict(os.environ)
    if bytecode == "none":
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    else:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def timed_process(argv, env) -> tuple[float, float]:
    """Wall time [s] and max RSS [MB] of one child process."""
    started = time.perf_counter()
    child = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    seconds = time.perf_counter() - started
    if os.waitstatus_to_exitcode(status) not in (0, 1):
        raise SystemExit(f"{argv} failed: {child.stderr.read().decode()}")
    return seconds, usage.ru_maxrss / 1024


def one_shot_rows(rounds: int, bytecode: str) -> None:
    env = child_env(bytecode)
    for argv in COMMANDS.values():  # warm the page cache and, if cached, __pycache__
        timed_process([PY, *argv], env)
    load_before = os.getloadavg()[0]
    runs = {name: [] for name in COMMANDS}
    for _ in range(rounds):
        for name, argv in COMMANDS.items():
            runs[name].append(timed_process([PY, *argv], env))
    anchor = median(s for s, _ in runs[ANCHOR])
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; load average {load_before:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after; {rounds} rounds interleaved; bytecode {bytecode}")
    print("| process | median [s] | min [s] | median / numpy's | max RSS [MB] |")
    print("|---|---|---|---|---|")
    for name, done in runs.items():
        seconds = [s for s, _ in done]
        print(f"| {name} | {median(seconds):.3f} | {min(seconds):.3f} | "
              f"{median(seconds) / anchor:.2f} | {max(m for _, m in done):.0f} |")


def _children(pid: int) -> list[int]:
    found = []
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            found += [int(c) for c in Path(f"/proc/{pid}/task/{task}/children").read_text()
                      .split()]
        except OSError:
            pass
    return found


def _tree(pid: int) -> list[int]:
    return [pid] + [p for child in _children(pid) for p in _tree(child)]


def _kib(pid: int, name: str, path: str = "status") -> int:
    text = Path(f"/proc/{pid}/{path}").read_text()
    return int(text.split(name + ":")[1].split()[0])


def _end_group(window: subprocess.Popen) -> None:
    """SIGTERM to the window's process group (the window closes on it), SIGKILL after 15 s."""
    for sig, wait_s in ((signal.SIGTERM, 15.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(window.pid, sig)
        except ProcessLookupError:
            return
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            try:
                os.killpg(window.pid, 0)
            except ProcessLookupError:
                return
            window.poll()  # reap xvfb-run
            time.sleep(0.2)


# What a process has loaded, by the shared libraries it maps: numba brings llvmlite's LLVM,
# the toolbox its C extensions.
HEAVY_LIBRARIES = {"numba": "libllvmlite.so", "toolbox": "/roboticstoolbox/"}


def _python_rows(root_pid: int) -> list[tuple[float, float, str, str]]:
    """(RSS [MB], PSS [MB], heavy libraries mapped, command) of each Python process in the
    tree under the pid."""
    rows = []
    for pid in _tree(root_pid):
        try:
            command = Path(f"/proc/{pid}/cmdline").read_text().replace("\0", " ")
            if "python" in command.split(" ")[0]:
                maps = Path(f"/proc/{pid}/maps").read_text()
                heavy = ", ".join(n for n, lib in HEAVY_LIBRARIES.items() if lib in maps)
                rows.append((_kib(pid, "VmRSS") / 1024, _kib(pid, "Pss", "smaps_rollup") / 1024,
                             heavy or "neither", command[:100]))
        except (OSError, IndexError):
            pass
    return rows


def _print_rows(title: str, rows) -> None:
    print(title)
    print("| process | RSS [MB] | PSS [MB] | numba, toolbox mapped |")
    print("|---|---|---|---|")
    for rss, pss, heavy, command in rows:
        print(f"| `{command.replace(PY, 'python').strip()}` | {rss:.0f} | {pss:.0f} | {heavy} |")
    print(f"| the window's Python processes together | {sum(r[0] for r in rows):.0f} | "
          f"{sum(r[1] for r in rows):.0f} | |")


def window_rows(settle_s: float, extra: list[str]) -> None:
    load_before = os.getloadavg()[0]
    # A session of its own: xvfb-run's exit leaves the window and Xvfb running, so the whole
    # group (xvfb-run, Xvfb, the window and its children) is ended by its id at the end.
    window = subprocess.Popen(["xvfb-run", "-a", PY, "main.py", "--output", "sim", *extra],
                              cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True, start_new_session=True)
    try:
        for line in window.stderr:
            if WINDOW_USABLE in line:
                break
        else:
            raise SystemExit("the window ended before it was usable")
        time.sleep(settle_s)
        rows = _python_rows(window.pid)
    finally:
        _end_group(window)
    _print_rows(f"\nthe window (`python main.py --output sim`, {settle_s:.0f} s after it was "
                f"usable); load average {load_before:.2f} before", rows)


def _wait_state(path: Path, predicate, what: str, window: subprocess.Popen) -> dict:
    deadline = time.monotonic() + EXERCISE_TIMEOUT_S
    while time.monotonic() < deadline:
        if window.poll() is not None:
            raise SystemExit(f"the window exited ({window.returncode}) waiting for {what}")
        try:
            state = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            state = None
        if state is not None and predicate(state):
            return state
        time.sleep(0.2)
    raise SystemExit(f"timed out waiting for {what}")


def exercised_rows(settle_s: float) -> None:
    """The window's memory after a replayed seam and a MoveJ (see the module's text)."""
    import tempfile

    sys.path.insert(0, str(ROOT / "tests"))
    from display_fixtures import start_xvfb, stop_process

    load_before = os.getloadavg()[0]
    display = start_xvfb()
    try:
        with tempfile.TemporaryDirectory(prefix="lean-bench-") as work:
            work = Path(work)
            (work / "seam.csv").write_text(SEAM_CSV)
            state_file = work / "state.json"
            window = subprocess.Popen(
                [PY, "main.py", "--output", "sim", "--state-file", str(state_file), "--poses",
                 str(work / "poses.json"), "--path", str(work / "seam.csv")],
                cwd=ROOT, env=display.env(), stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL)
            try:
                _wait_state(state_file, lambda s: s["window"]["usable_after_s"] is not None
                            and s["path"]["waypoints"] == 3, "the window", window)
                x_window = display.run("xdotool", "search", "--sync", "--name",
                                       "ER50 Controller").split()[0]
                display.run("xdotool", "mousemove", "--window", x_window, "700", "500")
                display.run("xdotool", "key", "F9")
                _wait_state(state_file, lambda s: s["path"]["progress"] == 1.0
                            and not s["moving"] and s["activity"] == "idle",
                            "the seam's replay", window)
                display.run("xdotool", "key", "alt+s")
                _wait_state(state_file, lambda s: s["solutions"], "the form's IK", window)
                display.run("xdotool", "key", "alt+m")
                done = _wait_state(state_file, lambda s: s["status_line"].startswith("MoveJ")
                                   and "done" in s["status_line"], "the MoveJ", window)
                time.sleep(settle_s)
                rows = _python_rows(window.pid)
            finally:
                window.terminate()  # SIGTERM: the window closes as with its close button
                try:
                    window.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    window.kill()
                    window.wait()
    finally:
        stop_process(display.pid)
    _print_rows(f"\nthe window after a replayed seam and a MoveJ (\"{done['status_line']}\"), "
                f"{settle_s:.0f} s later; load average {load_before:.2f} before", rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15, help="0 skips the one-shot rows")
    parser.add_argument("--bytecode", choices=("cached", "none"), default="cached")
    parser.add_argument("--window", action="store_true", help="also the window's memory")
    parser.add_argument("--exercise", action="store_true",
                        help="also the window's memory after a replayed seam and a MoveJ")
    parser.add_argument("--settle", type=float, default=8.0,
                        help="seconds after the window is usable before it is measured")
    args = parser.parse_args()
    if args.rounds:
        one_shot_rows(args.rounds, args.bytecode)
    if args.window:
        window_rows(args.settle, [])
    if args.exercise:
        exercised_rows(args.settle)


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
