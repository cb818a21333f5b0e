"""``export-c``: a closed-form robot's IK as portable C (NAME.h and NAME.c)."""

from __future__ import annotations

from cli.common import EXIT_OK, add_robot_argument


def register(subparsers) -> None:
    command = subparsers.add_parser(
        "export-c", help="write a closed-form robot's FK and IK as C99 (DIR/NAME.h, DIR/NAME.c)")
    add_robot_argument(command)
    command.add_argument("--out", metavar="DIR", required=True,
                         help="an existing directory; NAME.h and NAME.c are written into it "
                              "(a file there that export-c did not write is left alone)")
    command.add_argument("--precision", choices=("double", "float"), default="double",
                         help="the C type of every value (float: an MCU's single-precision "
                              "FPU; default: double)")
    command.add_argument("--prefix", metavar="NAME",
                         help="the files' and functions' prefix (default: the robot file's "
                              "name, e.g. er50)")
    command.set_defaults(handler=run_export_c)


def run_export_c(args) -> int:
    from kinematics.c_export.generate import (
        check_directory,
        check_prefix,
        export,
        write_export,
    )
    from kinematics.c_export.prelude import Precision
    from robot_model import load_robot

    if args.prefix is not None:  # both before the robot is loaded and its IK chosen
        check_prefix(args.prefix)
    check_directory(args.out)
    model = load_robot(args.robot, toolbox=False)
    made = export(model, Precision(args.precision), args.prefix)
    for path in write_export(made, args.out):
        print(f"wrote {path}")
    return EXIT_OK
