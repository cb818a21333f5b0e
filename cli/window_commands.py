"""``window``: the operator's window with its options (``python main.py`` alone opens it too).

The options are the window's own (:func:`er50_gui.app.add_arguments`), so
``python main.py window --help`` lists what ``python -m er50_gui`` takes.
"""

from __future__ import annotations


def register(subparsers) -> None:
    from er50_gui.app import DESCRIPTION, add_arguments

    window = subparsers.add_parser("window", help="open the operator's window (the default)",
                                   description=DESCRIPTION)
    add_arguments(window)
    window.set_defaults(handler=run_window_command)


def run_window_command(args) -> int:
    from er50_gui.app import run_window

    return run_window(args)
