"""Shared pieces of the CLI: number parsing, robot loading, output."""

from __future__ import annotations

import argparse
import json
import re
import sys

from cli.option_numbers import finite_float, whole_number  # noqa: F401 (the options' types)
from errors import InputError
from quoting import quoted

EXIT_OK = 0
EXIT_CANNOT = 1  # valid request the robot cannot carry out
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3  # a bug, not the operator's input
# argparse's messages quote what was typed whole; the types here quote 80 characters of it
MAX_USAGE_ERROR_CHARS = 300


class ArgumentParser(argparse.ArgumentParser):
    """argparse that raises InputError (one line, exit 2) instead of printing usage.

    A negative number in any form (-1e1, -.5) is a value, never an option:
    argparse's own pattern knows only -1 and -1.5. So are -inf and -nan, which
    the number type then refuses by name.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(
            r"^-(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)$",
            re.IGNORECASE)

    def error(self, message):
        if len(message) > MAX_USAGE_ERROR_CHARS:  # argparse's own, 'unrecognized arguments: ...'
            message = f"{message[:MAX_USAGE_ERROR_CHARS]}... ({len(message)} characters)"
        raise InputError(message)

    def _check_value(self, action, value):
        """A value outside ``choices``, quoted briefly (argparse quotes all of it)."""
        if action.choices is not None and value not in action.choices:
            raise argparse.ArgumentError(action, f"invalid choice: {quoted(value)} (choose "
                                                 f"from {', '.join(map(repr, action.choices))})")


def one_line(text: str) -> str:
    """``text`` with line breaks and other unprintable characters escaped (\\r, \\x1b):
    an error quoting what the operator typed stays one line on the terminal."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)


def add_robot_argument(parser) -> None:
    parser.add_argument("--robot", default="er50",
                        help="robot name in config/robots or a path to a YAML file (default: er50)")


def add_json_argument(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")


def load_robot_arg(args, toolbox: bool = True, *, ik_in_c: bool = False):
    """The model of ``--robot``; ``toolbox=False`` for commands that only solve (no import of
    the toolbox), ``ik_in_c`` for a one-shot solve (no numba): see robot_model.load_robot."""
    from robot_model import load_robot

    return load_robot(args.robot, toolbox, ik_in_c=ik_in_c)


def check_count(values, expected: int, what: str) -> list[float]:
    if values is None:
        return None
    if len(values) != expected:
        raise InputError(f"{what}: expected {expected} values, got {len(values)}")
    return values


def check_joints_deg(values, expected: int, what: str) -> list[float]:
    """Joint angles as an operator gives them [deg]: ``expected`` of them, each within
    +-units.MAX_ANGLE_DEG (beyond a few turns is a typing error, as for a pose's angles)."""
    from units import MAX_ANGLE_DEG

    values = check_count(values, expected, what)
    for i, value in enumerate(values or ()):
        if not -MAX_ANGLE_DEG <= value <= MAX_ANGLE_DEG:
            raise InputError(f"{what}[{i}] {value:g} deg: allowed -{MAX_ANGLE_DEG:g} <= angle "
                             f"<= {MAX_ANGLE_DEG:g} deg")
    return values


def print_json(payload) -> None:
    json.dump(payload, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def rounded(values, digits: int = 6) -> list[float]:
    return [round(float(v), digits) + 0.0 for v in values]  # + 0.0 turns -0.0 into 0.0


# The options that write a file, and the arguments that name a file a command reads (its
# program, seam, target file, cell, poses, scene, URDF, robot file): none may be another.
WRITTEN_FILES = ("export", "plot", "trace", "record", "out", "cell_out", "state_file")
READ_FILES = {"program": "the program", "seam": "the seam or module",
              "file": "the path or targets",
              "path": "the path the window opens",
              "cell": "the cell file", "poses_file": "the poses file",
              "scene": "the scene file", "urdf": "the URDF", "robot": "the robot file"}


def refuse_writing_over_inputs(args) -> None:
    """An output option that names a file the command reads is refused before any work (a
    link to it too): ``run P.weld --export P.weld`` would replace the program with a CSV."""
    import os

    for option in WRITTEN_FILES:
        written = getattr(args, option, None)
        if not isinstance(written, str) or written in ("", "-"):
            continue
        for name, what in READ_FILES.items():
            read = getattr(args, name, None)
            if not isinstance(read, (str, os.PathLike)) or not read:
                continue
            try:
                same = os.path.samefile(written, read)
            except (OSError, ValueError):
                continue  # one of them is not there: a new output cannot be an input
            if same:
                flag = option.replace("_", "-")
                raise InputError(f"--{flag} {written} is the file it reads as {what} "
                                 f"({read}); give another file")

