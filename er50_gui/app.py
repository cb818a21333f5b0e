"""Start the operator's window: ``python main.py`` (no arguments) or ``python -m er50_gui``.

The window appears before the robot is loaded: the toolbox (about 1.6 s to
import) and the output are prepared by the controller's worker thread while
Tk draws the first screen, and the form becomes usable when they are ready.
"""

from __future__ import annotations

import argparse
import gc
import logging
import signal
import sys
import time

DEFAULT_ROBOT = "er50"
FREEZE_CHECK_MS = 250


def build_parser() -> argparse.ArgumentParser:
    from er50_gui.operator_controller import DEFAULT_OUTPUT

    parser = argparse.ArgumentParser(prog="python -m er50_gui",
                                     description="The operator's window of the ER50 controller.")
    parser.add_argument("--robot", default=DEFAULT_ROBOT,
                        help="robot name in config/robots or a YAML path (default: er50)")
    parser.add_argument("--output", default=DEFAULT_OUTPUT, choices=("none", "sim", "ros"),
                        help="where motions go (default: sim, PyBullet without a window)")
    parser.add_argument("--poses", default=None, metavar="FILE",
                        help="named poses file (default: config/poses.json)")
    parser.add_argument("--state-file", default=None, metavar="FILE",
                        help="keep the window's state in this JSON file (for supervisors and "
                             "scripts); refreshed 4 times a second and on close")
    return parser


def run(argv=None) -> int:
    """Open the window and run it until it is closed; returns the exit code."""
    started = time.perf_counter()
    args = build_parser().parse_args([] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    try:
        import tkinter
    except ImportError:
        print("error: this Python has no tkinter; install Tk to open the window", file=sys.stderr)
        return 2
    try:
        root = tkinter.Tk()
    except tkinter.TclError as exc:
        print(f"error: cannot open the window ({exc}); set DISPLAY or use the command line "
              "(python main.py --help)", file=sys.stderr)
        return 2
    from er50_gui.operator_controller import OperatorController, output_names

    operator = OperatorController(args.robot, args.output)
    operator.start()  # the toolbox loads in the worker while the widgets are built

    from er50_gui.tk_window import OperatorWindow
    from kinematics.spec import robot_names

    if args.poses is None:
        from motion.pose_store import POSES_FILE as poses_file
    else:
        poses_file = args.poses
    window = OperatorWindow(root, operator, poses_file, robot_names(), output_names(),
                            state_file=args.state_file, started_s=started)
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
