"""The robot controller: ``python main.py`` opens the window; ``python main.py CMD`` runs the CLI.

``python main.py window [options]`` opens the window with its options (a window option
first, ``python main.py --state-file X``, means the same).

Operator units on the command line: millimetres and degrees. Exit codes: 0
done, 1 the robot cannot do it (unreachable, infeasible), 2 bad input, with
one line on stderr and never a traceback; 3 an internal error (a bug: one line
naming it, and the traceback only with ER50_DEBUG=1); 130 interrupted (Ctrl-C where a
command has no stop of its own, or a second Ctrl-C).
"""

from __future__ import annotations

import importlib
import os
import sys
import traceback

from cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    ArgumentParser,
    one_line,
    refuse_writing_over_inputs,
)
from errors import ControllerError

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it

# The module of each command: a command imports only its own module (a one-shot fk must
# not wait for aiohttp, ROS or the planner). tests/test_cli_scripting.py keeps this in step
# with what the modules register; --help and unknown words build every command.
COMMANDS = {
    "robots": "cli.kinematics_commands", "fk": "cli.kinematics_commands",
    "solve": "cli.kinematics_commands", "serve": "cli.serve_commands",
    "replay": "cli.motion_commands", "step": "cli.motion_commands",
    "poses": "cli.motion_commands", "urdf": "cli.urdf_commands", "derive": "cli.lab_commands",
    "monitor": "cli.monitor_commands", "run": "cli.program_commands",
    "convert": "cli.program_commands", "record": "cli.record_commands",
    "ros2-ik-server": "cli.ros2_commands", "window": "cli.window_commands",
    "export-c": "cli.c_export_commands", "guide": "cli.guide_commands",
}
# Each module adds its commands through register(subparsers), in this order.
COMMAND_MODULES = tuple(dict.fromkeys(COMMANDS.values()))


def build_parser(command: str | None = None) -> ArgumentParser:
    """Every command's parser, or only the module of ``command`` when it is one."""
    parser = ArgumentParser(prog="main.py", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", parser_class=ArgumentParser)
    modules = (COMMANDS[command],) if command in COMMANDS else COMMAND_MODULES
    for name in modules:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        return open_window()
    if _is_window_option(argv[0]):
        argv = ["window", *argv]
    try:
        args = build_parser(argv[0]).parse_args(argv)
        if args.command is None:
            raise ControllerError("no command given; try 'python main.py --help'")
        refuse_writing_over_inputs(args)
        return args.handler(args)
    except ControllerError as exc:
        print(f"error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug: say so in one line, keep the traceback for developers
        if os.environ.get("ER50_DEBUG") == "1":
            traceback.print_exc()
        print(f"error: internal error ({exc.__class__.__name__}: {one_line(str(exc))}); "
              "run with ER50_DEBUG=1 for the traceback", file=sys.stderr)
        return EXIT_INTERNAL


def _is_window_option(word: str) -> bool:
    """``--state-file`` (or ``--state-file=X``) before any command: the window's option."""
    if not word.startswith("--") or word == "--help":
        return False
    from er50_gui.app import build_parser as window_parser

    return word.split("=", 1)[0] in window_parser()._option_string_actions


def open_window() -> int:
    from er50_gui.app import run

    return run()


if __name__ == "__main__":
    sys.exit(main())
