"""``urdf``: the URDF of a robot, generated from its YAML file."""

from __future__ import annotations

import sys

from cli.common import EXIT_OK, add_robot_argument


def register(subparsers) -> None:
    urdf = subparsers.add_parser(
        "urdf", help="write the URDF of a robot (default: urdf/<robot>.urdf)")
    add_robot_argument(urdf)
    urdf.add_argument("--out", metavar="PATH",
                      help="file to write (default: urdf/<robot file name>.urdf); '-' writes "
                           "it to standard output")
    urdf.set_defaults(handler=run_urdf)


def run_urdf(args) -> int:
    from kinematics.spec import load_spec
    from kinematics.urdf_export import urdf_text, write_urdf

    spec = load_spec(args.robot)
    if args.out == "-":
        sys.stdout.write(urdf_text(spec))
        return EXIT_OK
    print(f"wrote {write_urdf(spec, args.out)}")
    return EXIT_OK
