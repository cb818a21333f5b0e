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


def load_motion_robot(name_or_path):
    """The model of a command that plans or runs motion (run, convert, replay, step, guide,
    poses), built as the window builds it: FK and Jacobians by numpy, a closed form's IK in
    the robot's C export. Such a process imports no toolbox (seconds per command) and no
    numba until a path kernel needs it; the toolbox's ``robot`` and ``ets`` are still built
    on first use. The joints planned are the toolbox model's to roundoff
    (tests/test_lean_run.py).

    A robot without a closed form (the Panda) keeps the toolbox's FK: its IK iterates to a
    tolerance, so FK's roundoff moved its joints by up to that (1e-7 deg, a sample more at
    the end of a MoveL), and it imports numba anyway."""
    from kinematics.ik_method import structure_problem
    from robot_model import RobotModel, load_robot

    model = load_robot(name_or_path, toolbox=False, ik_in_c=True)
    if structure_problem(model) is not None:
        return RobotModel(model.spec)
    return model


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


def refuse_writing_over_inputs(args, inputs=None) -> None:
    """An output option that names a file the command reads, or the file of another output
    option, is refused before any work (a link to it too): ``run P.weld --export P.weld``
    would replace the program with a CSV, ``--export T.csv --trace T.csv`` one output with
    the other. ``inputs``: (path, what) of inputs the arguments do not name (a program's
    includes); by default the arguments' own (:data:`READ_FILES`)."""
    import os

    if inputs is None:
        inputs = [(read, f"the file it reads as {what}") for name, what in READ_FILES.items()
                  if isinstance(read := getattr(args, name, None), (str, os.PathLike)) and read]
    written = [(option.replace("_", "-"), path) for option in WRITTEN_FILES
               if isinstance(path := getattr(args, option, None), str) and path not in ("", "-")]
    for flag, path in written:
        for read, what in inputs:
            if _same_file(path, read, new_ok=False):
                raise InputError(f"--{flag} {path} is {what} ({read}); give another file")
    for k, (flag, path) in enumerate(written):
        for other_flag, other in written[k + 1:]:
            if _same_file(path, other, new_ok=True):
                raise InputError(f"--{other_flag} {other} is the file of --{flag} ({path}); "
                                 "give each output a file of its own")


def check_written_files(args, stdout: tuple[str, ...] = ()) -> None:
    """Refuse, before any planning, an --export, --trace or --plot that cannot be written:
    ``-`` (standard output) but for the options in ``stdout``; a plot's format from its
    name; a path that is no regular file nor a new one (atomic_file.writable_target)."""
    from atomic_file import writable_target

    for option in ("export", "trace", "plot"):
        path = getattr(args, option, None)
        if not path:
            continue
        if path == "-":
            if option in stdout:
                continue
            what = "an image" if option == "plot" else "this CSV"
            raise InputError(f"--{option} -: {what} does not go to standard output here; "
                             "give a file")
        if option == "plot":
            from programs.trajectory_plot import plot_format

            plot_format(path)
        writable_target(path)


def _same_file(a, b, new_ok: bool) -> bool:
    """Whether two paths name one file, through links (device and inode). Two outputs not
    written yet (``new_ok``) are one file when they resolve to one path."""
    import os

    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        if not new_ok:
            return False  # an input that is not there: nothing to overwrite
        try:
            return os.path.realpath(a) == os.path.realpath(b)
        except (OSError, ValueError):
            return False

