"""Start the operator's window: ``python main.py`` (no arguments) or ``python -m er50_gui``.

The window appears before the robot is loaded: the model (numpy FK, the closed form's C
export; not the toolbox since issue 21), the planner's warm-up and the output are
prepared by the controller's worker thread while Tk draws the first screen, and the form
becomes usable when they are ready.
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import signal
import sys
import time

DEFAULT_ROBOT = "er50"
FREEZE_CHECK_MS = 250
KEEP_LOGS = 20  # program log files kept, the newest


DESCRIPTION = "The operator's window of the ER50 controller."


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m er50_gui", description=DESCRIPTION)
    add_arguments(parser)
    return parser


def add_arguments(parser) -> None:
    """The window's options, on its own parser and on ``python main.py window``'s."""
    from er50_gui.controllers.motion_runner import DEFAULT_OUTPUT

    parser.add_argument("--robot", default=DEFAULT_ROBOT,
                        help="robot name in config/robots or a YAML path (default: er50)")
    parser.add_argument("--output", default=DEFAULT_OUTPUT, choices=("none", "sim", "ros", "ros2"),
                        help="where motions go (default: sim, PyBullet without a window)")
    parser.add_argument("--mode", default=None, choices=("t1", "t2", "auto"),
                        help="the operating mode (default: t1 on ros and ros2, which drive a "
                             "robot; auto on sim and none); t1 and t2 run automatic motions "
                             "only while F12 or the Hold to run button is held")
    parser.add_argument("--poses", default=None, metavar="FILE",
                        help="named poses file (default: config/poses.json)")
    parser.add_argument("--scene", default=None, metavar="FILE",
                        help="the cell's scene (a YAML file or a name in config/scenes): what "
                             "the output simulates and checks collisions against, parts "
                             "displaced by their actual: poses (default: the floor)")
    parser.add_argument("--sim-pace", default=None, choices=("real", "fast"),
                        help="sim: real (default: motions in real time) or fast (as fast as "
                             "the simulation computes: offline checking)")
    parser.add_argument("--path", default=None, metavar="CSV",
                        help="open this weld or foot path once the robot is loaded")
    parser.add_argument("--state-file", default=None, metavar="FILE",
                        help="keep the window's state in this JSON file (for supervisors and "
                             "scripts); refreshed 4 times a second and on close")
    from monitor.launch import add_monitor_argument

    add_monitor_argument(parser)


def run(argv=None) -> int:
    """Open the window with the options in ``argv`` and run it until it is closed."""
    return run_window(build_parser().parse_args([] if argv is None else argv))


def run_window(args) -> int:
    """Open the window with parsed options and run it until it is closed; the exit code."""
    started = time.perf_counter()
    sim_pace = getattr(args, "sim_pace", None)
    if sim_pace is not None and args.output != "sim":  # never silently dropped
        print(f"error: --sim-pace applies to --output sim, not --output {args.output}",
              file=sys.stderr)
        return 2
    log_file = _log_to_file()
    try:
        import tkinter
    except ImportError:
        print("error: this Python has no tkinter; install Tk to open the window", file=sys.stderr)
        return 2
    from er50_gui.controllers.motion_runner import output_names
    from er50_gui.controllers.operator_state import OperatorState

    # Before the worker starts: it may import the toolbox (a numeric robot's first IK, the
    # kinematics lab), which imports matplotlib too, and
    # two threads importing matplotlib at once can meet inside its circular imports
    # ("cannot import name 'Path' from partially initialized module"). The imports take
    # the same time either way: they hold the interpreter lock.
    from er50_gui.views.window import OperatorWindow
    from kinematics.spec import robot_names

    state = OperatorState(args.robot, args.output, poses_file=args.poses, scene=args.scene,
                          sim_pace=sim_pace or "real")
    if args.mode is not None:
        from motion.speed_cap import OperatingMode

        state.runner.set_mode(OperatingMode(args.mode))
    state.start()  # the robot loads in the worker while the window is made and drawn
    try:
        root = tkinter.Tk()
    except tkinter.TclError as exc:
        state.close()
        print(f"error: cannot open the window ({exc}); set DISPLAY or use the command line "
              "(python main.py --help)", file=sys.stderr)
        return 2
    _log_to_terminal()  # only now: without a window the one line above is all it says

    window = OperatorWindow(root, state, robot_names(), output_names(),
                            state_file=args.state_file, started_s=started, path_file=args.path)
    logging.getLogger(__name__).info("program log with details: %s", log_file)
    if args.monitor is not None:
        from monitor.window_source import attach

        attach(root, state, args.monitor)
    # SIGTERM (a supervisor, a test) closes the window as its close button does.
    signal.signal(signal.SIGTERM, lambda *_: root.after_idle(window.close))
    root.after(FREEZE_CHECK_MS, _freeze_when_loaded, root, window)
    try:
        root.mainloop()
    finally:
        window.close()  # idempotent: after the window's own close it does nothing
        gc.unfreeze()  # let the exit free the toolbox's C objects (nanobind warns otherwise)
        gc.collect()
    return 0


def _log_to_file() -> str:
    """Details (tracebacks included) to the program log file, whose path is logged at start.

    An operator's terminal never shows a traceback (:func:`_log_to_terminal`: sentences only);
    an engineer finds it in the file.
    """
    from user_cache import cache_dir

    directory = cache_dir("logs")  # this user's 0700 directory, checked
    for old in sorted(directory.glob("window-*.log"), key=os.path.getmtime)[:-KEEP_LOGS]:
        old.unlink(missing_ok=True)
    path = directory / f"window-{os.getpid()}.log"
    details = logging.FileHandler(path, encoding="utf-8")
    details.setLevel(logging.DEBUG)
    details.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.setLevel(logging.DEBUG)
    root.addHandler(details)
    for noisy in ("matplotlib", "PIL", "numba"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    return str(path)


def _log_to_terminal() -> None:
    terminal = logging.StreamHandler()
    terminal.setLevel(logging.INFO)
    terminal.setFormatter(_NoTraceback("%(asctime)s %(name)s: %(message)s"))
    logging.getLogger().addHandler(terminal)


class _NoTraceback(logging.Formatter):
    def format(self, record):
        saved = record.exc_info, record.exc_text, record.stack_info
        record.exc_info = record.exc_text = record.stack_info = None
        try:
            return super().format(record)
        finally:
            record.exc_info, record.exc_text, record.stack_info = saved


def _freeze_when_loaded(root, window) -> None:
    """Once the robot is loaded, move what start-up created out of the collector's reach.

    The toolbox, matplotlib and the model leave some 200,000 objects; a full
    collection of them takes over 100 ms (``bench/gui_bench.py`` measures it)
    and would pause a stream being played by the worker thread. Frozen, a
    collection only sees what is new.
    """
    if window.usable_after_s is None:
        root.after(FREEZE_CHECK_MS, _freeze_when_loaded, root, window)
        return
    gc.collect()
    gc.freeze()
