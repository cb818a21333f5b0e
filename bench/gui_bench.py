"""The operator's window: start-up time, Solve-to-table time, 3D view frame rate, stream timing.

Runs on a virtual screen (Xvfb, started here on a free display and stopped by
its PID). Each figure is compared with a reference measured in the same run,
so the ratios hold on a loaded machine:

* start-up: ``python main.py`` until the window reports itself usable (its log
  line "window usable after"), against ``python -c "import roboticstoolbox"``;
* Solve: the Solve button's handler until the table is rendered
  (``update_idletasks``), against ``model.ik`` alone and the toolbox's ``ikine_LM``;
* 3D view: frames drawn per second during a 3 s MoveJ on PyBullet, and the
  lateness of each delivered sample with the window drawing, the output in its
  own process (the window's default) and on a thread of the window's process,
  against the same move with no window at all;
* the first MoveL after a fresh setup: the kernel cache emptied
  (``NUMBA_CACHE_DIR`` pointed at an empty directory, so the real cache is
  kept), the setup's warm-up run in one process, then a fresh process plans
  one MoveL and a second one; against the setup before the warm-up existed
  (loading the robots only).

Run: ``.venv/bin/python bench/gui_bench.py`` (about three minutes).
"""

from __future__ import annotations

import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from display_fixtures import start_xvfb, stop_process  # noqa: E402

POSES_FILE = Path(tempfile.mkdtemp(prefix="gui_bench_")) / "poses.json"  # never the operator's
STARTS = 5
SOLVES = 200
SEED = 5


def startup_times(display, runs: int) -> list[float]:
    """Wall seconds from spawning ``python main.py`` to its 'window usable' log line."""
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        process = subprocess.Popen([sys.executable, "main.py"], cwd=ROOT, env=display.env(),
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            for line in process.stderr:
                if "window usable after" in line:
                    times.append(time.perf_counter() - started)
                    break
        finally:
            process.terminate()
            process.wait(timeout=20)
    return times


def import_times(runs: int) -> list[float]:
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import roboticstoolbox"], check=True, cwd=ROOT)
        times.append(time.perf_counter() - started)
    return times


def in_window(display):
    """A window in this process (output none), its robot loaded."""
    os.environ["DISPLAY"] = display.name
    import tkinter

    from er50_gui.controllers.operator_state import OperatorState
    from er50_gui.views.window import OperatorWindow

    root = tkinter.Tk()
    operator = OperatorState("er50", "none", poses_file=POSES_FILE)
    operator.start()
    window = OperatorWindow(root, operator, ["er50", "leg"], ["none", "sim"])
    deadline = time.monotonic() + 60
    while window.usable_after_s is None and time.monotonic() < deadline:
        root.update()
        time.sleep(0.01)
    return root, operator, window


def solve_times(root, operator, window, model, count: int):
    from units import pose_to_operator

    rng = np.random.default_rng(SEED)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(count, model.n))
    shown, solver, toolbox = [], [], []
    for qk in q:
        xyz, rpy = pose_to_operator(model.fk(qk))
        for key, value in zip(("x", "y", "z", "roll", "pitch", "yaw"), [*xyz, *rpy],
                              strict=True):
            window.target_view.rows[key].set_text(f"{value:.6f}")
        start = time.perf_counter()
        window.solve()  # the Solve button's command: the table is rendered in it
        root.update_idletasks()
        shown.append(time.perf_counter() - start)
        target = operator.target.target
        start = time.perf_counter()
        model.ik(target, operator.runner.q)
        solver.append(time.perf_counter() - start)
    from spatialmath import SE3

    for qk in q[:50]:
        target = SE3(model.fk(qk), check=False)
        start = time.perf_counter()
        model.robot.ikine_LM(target)
        toolbox.append(time.perf_counter() - start)
    return np.array(shown) * 1e3, np.array(solver) * 1e3, np.array(toolbox) * 1e3


WARM_UP = ("-m", "motion.warm_kernels")
LOAD_ONLY = ("-c", "from robot_model import load_robot; load_robot('er50'); load_robot('leg')")
# Two MoveLs of 6-7 s at 100 mm/s (over PARALLEL_FROM samples: the parallel batch IK),
# planning time of each [s].
TWO_MOVELS = (
    "import time\n"
    "from robot_model import load_robot\n"
    "from trajectory_planner import plan_movel\n"
    "model = load_robot('er50')\n"
    "for dx, dy, dz in ((-0.3, 0.5, -0.3), (-0.2, -0.6, -0.2)):\n"
    "    target = model.fk(model.home)\n"
    "    target[:3, 3] += (dx, dy, dz)\n"
    "    started = time.perf_counter()\n"
    "    plan = plan_movel(model, model.home, target, 0.1)\n"
    "    assert plan.ok and len(plan.trajectory) > 512, plan.message\n"
    "    print(time.perf_counter() - started)\n"
)


def first_movel(setup) -> tuple[float, float, float]:
    """(setup [s], first MoveL's planning [s], second's [s]) from an empty kernel cache."""
    cache = tempfile.mkdtemp(prefix="gui_bench_numba_")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    try:
        started = time.perf_counter()
        subprocess.run([sys.executable, *setup], cwd=ROOT, env=env, check=True,
                       stdout=subprocess.DEVNULL)
        setup_s = time.perf_counter() - started
        done = subprocess.run([sys.executable, "-c", TWO_MOVELS], cwd=ROOT, env=env,
                              check=True, capture_output=True, text=True)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    first, second = (float(v) for v in done.stdout.split()[-2:])
    return setup_s, first, second


class DeliveryClock:
    """Records when each sample reaches PyBullet, to measure lateness against the schedule."""

    def __init__(self):
        self.times: list[float] = []

    def wrap(self, output):
        deliver = output._deliver

        def recorded(time_s, q, first):
            self.times.append(time.monotonic())
            deliver(time_s, q, first)

        output._deliver = recorded  # benchmark instrumentation only
        return output


def move_and_measure(pump, operator, delivered, q_goal):
    """Run a MoveJ to q_goal: (frames drawn per second or None, lateness [ms] per sample,
    |interval - period| [ms] per sample).

    ``delivered()``: when each sample of the move reached the output (monotonic [s]).
    Lateness is against the trajectory's schedule anchored at its earliest sample (a late
    first sample does not make the others look early); after a stall the pacer shifts the
    rest of the schedule, and each later sample counts that shift. The interval figure
    counts a stall once.
    """
    from trajectory_planner import plan_movej

    runner = operator.runner
    start_q = runner.q.copy()
    override = float(operator.settings.texts["speed_percent"]) / 100.0
    assert runner.run_motion("bench move",
                             lambda: plan_movej(runner.model, start_q, q_goal, override))
    frames_before = started = None
    while runner.busy:
        pump()
        if frames_before is None and runner.activity.value == "moving":
            frames_before = pump.frames()
            started = time.perf_counter()
        time.sleep(0.001)
    elapsed = time.perf_counter() - started
    fps = None if pump.frames() is None else (pump.frames() - frames_before) / elapsed
    trajectory = runner.last_trajectory
    times = np.asarray(delivered())
    offset = times - trajectory.times[: len(times)]
    intervals = np.abs(np.diff(times) - 1.0 / trajectory.rate_hz)
    return fps, (offset - offset.min()) * 1e3, intervals * 1e3


def stream_timing(display, model):
    """The same 3 s move: window drawing with the output in its own process, window drawing
    with the output on a thread of the window's process, no window (own process)."""
    import tkinter

    from er50_gui.controllers.operator_state import OperatorState
    from er50_gui.views.window import OperatorWindow
    from outputs import make_output

    q_goal = model.home + np.radians([60, 20, -30, 90, -40, 120])
    results = {}
    for with_view, isolated in ((True, True), (True, False), (False, True)):
        recorder = DeliveryClock()
        if isolated:
            def factory(name, m):
                return make_output(name, m, isolated=True)
        else:
            def factory(name, m, recorder=recorder):
                return recorder.wrap(make_output(name, m))
        operator = OperatorState("er50", "sim", make_output=factory, poses_file=POSES_FILE)
        operator.start()
        if with_view:
            root = tkinter.Tk()
            window = OperatorWindow(root, operator, ["er50"], ["sim"])
            while window.usable_after_s is None or operator.runner.output is None:
                root.update()
                time.sleep(0.01)

            def pump(root=root):
                root.update()
            pump.frames = lambda window=window: window.scene.frames_drawn
        else:
            operator.wait_idle()

            def pump(operator=operator):
                operator.poll()
                time.sleep(0.033)
            pump.frames = lambda: None
        operator.settings.set_text("speed_percent", "30")
        if isolated:
            def delivered(operator=operator):
                return operator.runner.output.delivery_times
        else:
            def delivered(recorder=recorder):
                return recorder.times
        measured = []
        for goal in (q_goal, model.home):  # there and back
            recorder.times.clear()
            measured.append(move_and_measure(pump, operator, delivered, goal))
        results[with_view, isolated] = (
            None if measured[0][0] is None else float(np.mean([m[0] for m in measured])),
            np.concatenate([m[1] for m in measured]), np.concatenate([m[2] for m in measured]))
        if with_view:
            window.close()
        else:
            operator.close()
    return results


def headless_draw_times(model, frames: int = 60):
    """Full draw against blit of the 3D view on matplotlib's Agg canvas (no display)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from er50_gui.scene_artist import SceneArtist

    figure = Figure(figsize=(5.4, 4.2), dpi=80)
    canvas = FigureCanvasAgg(figure)
    artist = SceneArtist(figure)
    artist.attach(canvas)
    artist.set_robot(model)
    q = model.home + np.linspace(0, 1, frames)[:, None] * np.radians([60, 20, -30, 90, -40, 120])
    full, blit = [], []
    for qk in q:
        artist.update(qk)
        start = time.perf_counter()
        canvas.draw()
        full.append(time.perf_counter() - start)
    for qk in q:
        artist.update(qk)
        start = time.perf_counter()
        artist.draw()
        blit.append(time.perf_counter() - start)
    return np.array(full) * 1e3, np.array(blit) * 1e3


def collection_times(runs: int = 5) -> tuple[float, float]:
    """A full garbage collection [ms] with the window's modules and a model loaded, before and
    after freezing them (er50_gui.app freezes start-up objects once the window is usable)."""
    code = (
        "import gc, statistics, time\n"
        "import er50_gui.views.window, er50_gui.controllers.operator_state, outputs, lab\n"
        "from robot_model import load_robot\n"
        "load_robot('er50')\n"
        "def median_ms():\n"
        "    times = []\n"
        f"    for _ in range({runs}):\n"
        "        start = time.perf_counter(); gc.collect()\n"
        "        times.append(time.perf_counter() - start)\n"
        "    return statistics.median(times) * 1000\n"
        "full = median_ms(); gc.freeze(); frozen = median_ms(); gc.unfreeze(); gc.collect()\n"
        "print(full, frozen)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          check=True)
    full, frozen = (float(v) for v in done.stdout.split()[-2:])
    return full, frozen


def row(name, values, unit):
    values = np.asarray(values, float)
    print(f"{name:<44} {np.median(values):9.2f} {np.percentile(values, 95):9.2f} {unit}")


def main() -> int:
    from robot_model import load_robot

    print(f"# gui_bench on {platform.node()}, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.2f}")
    model = load_robot("er50")
    display = start_xvfb()
    try:
        starts = startup_times(display, STARTS)
        imports = import_times(STARTS)
        print(f"\n{'start-up (wall, spawn to usable)':<44} {'median':>9} {'p95':>9}")
        row("python main.py -> window usable", starts, "s")
        row("python -c 'import roboticstoolbox'", imports, "s")
        ratio = statistics.median(starts) / statistics.median(imports)
        print(f"ratio window / toolbox import: {ratio:.2f}")

        root, operator, window = in_window(display)
        shown, solver, toolbox = solve_times(root, operator, window, model, SOLVES)
        window.close()
        print(f"\n{'Solve, ER50, ' + str(SOLVES) + ' random in-limit poses':<44} {'median':>9} "
              f"{'p95':>9}")
        row("Solve pressed -> table rendered", shown, "ms")
        row("model.ik alone (all branches, explained)", solver, "ms")
        row("toolbox ikine_LM (one solution, 50 poses)", toolbox, "ms")
        print(f"ratio table / toolbox ikine_LM: {np.median(shown) / np.median(toolbox):.2f}; "
              f"max {shown.max():.1f} ms")

        full, blit = headless_draw_times(model)
        print(f"\n{'3D view frame cost (Agg, no display)':<44} {'median':>9} {'p95':>9}")
        row("full redraw (canvas.draw)", full, "ms")
        row("blit of the moving artists", blit, "ms")
        print(f"ratio full / blit: {np.median(full) / np.median(blit):.1f}")

        collect, frozen = collection_times()
        print(f"\n{'garbage collection, window modules loaded':<44} {'median':>9}")
        print(f"{'full collection':<44} {collect:9.1f} ms")
        print(f"{'after gc.freeze() (what the window does)':<44} {frozen:9.3f} ms")

        timing = stream_timing(display, model)
        print(f"\n{'2 MoveJs on PyBullet at 100 Hz, 30 % override':<62} {'median':>9} "
              f"{'p95':>9} {'max':>9}")
        configurations = (("window, output in its own process", (True, True)),
                          ("window, output on the window's thread", (True, False)),
                          ("no window, output in its own process", (False, True)))
        for figure, column in (("lateness", 1), ("|interval - period|", 2)):
            for name, key in configurations:
                values = timing[key][column]
                print(f"{figure + ', ' + name:<62} {np.median(values):9.2f} "
                      f"{np.percentile(values, 95):9.2f} {values.max():9.2f} ms")
        for name, key in configurations[:2]:
            fps, late, _ = timing[key]
            print(f"3D view during the moves, {name}: {fps:.1f} frames per second "
                  f"({len(late)} samples sent)")

        print(f"\n{'first MoveL from an empty kernel cache':<44} {'setup':>9} {'1st':>9} "
              f"{'2nd':>9}")
        for name, setup in (("after make setup (motion.warm_kernels)", WARM_UP),
                            ("after loading the robots only (before)", LOAD_ONLY)):
            setup_s, first, second = first_movel(setup)
            print(f"{name:<44} {setup_s:8.1f}s {first:8.3f}s {second:8.3f}s")
    finally:
        stop_process(display.pid)
        shutil.rmtree(POSES_FILE.parent, ignore_errors=True)
    return 0


if __name__ == "__main__":
    import bench_report  # --markdown PATH: what it prints into its section of PATH

    sys.exit(bench_report.run(main, __file__))
