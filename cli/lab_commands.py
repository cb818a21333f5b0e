"""``derive``: the kinematics lab's symbolic Jacobian and singular conditions of a robot."""

from __future__ import annotations

from pathlib import Path

from cli.common import EXIT_OK, add_json_argument, add_robot_argument, finite_float, print_json
from errors import InputError

# A cold derivation takes seconds for the shipped robots (30 s for a 7-joint arm here);
# beyond this it is stopped rather than left to SymPy for many minutes.
DEFAULT_TIMEOUT_S = 90.0
MAX_TIMEOUT_S = 3600.0


def register(subparsers) -> None:
    derive = subparsers.add_parser(
        "derive", help="symbolic Jacobian, its determinant's factors and the singular conditions")
    add_robot_argument(derive)
    add_json_argument(derive)
    derive.add_argument("--latex", action="store_true", help="also give the Jacobian in LaTeX")
    derive.add_argument("--c", dest="c_dir", metavar="DIR",
                        help="write the Jacobian as C source (NAME.c, NAME.h) into DIR")
    derive.add_argument("--timeout", type=finite_float, default=DEFAULT_TIMEOUT_S, metavar="S",
                        help="stop a derivation that is not in the cache after S seconds "
                             f"(default {DEFAULT_TIMEOUT_S:g})")
    derive.set_defaults(handler=run_derive)


def run_derive(args) -> int:
    from kinematics.spec import load_spec
    from lab.codegen import write_c_source
    from lab.derivation import derive, summary

    if not 0 < args.timeout <= MAX_TIMEOUT_S:
        raise InputError(f"--timeout {args.timeout:g} s: allowed 0 < timeout <= "
                         f"{MAX_TIMEOUT_S:g} s")
    spec = load_spec(args.robot)  # the lab needs the file only, not the toolbox model
    lab = summary(spec, deadline_s=args.timeout)
    written = []
    if args.c_dir is not None:
        written = write_c_source(derive(spec).c_source(), Path(args.c_dir))
    if args.json:
        payload = lab.to_json()
        if args.latex:
            payload["latex"] = lab.jacobian_latex
        if written:
            payload["c_files"] = [str(p) for p in written]
        print_json(payload)
        return EXIT_OK
    print(f"{lab.robot}: joint symbols "
          + ", ".join(f"{symbol} = {name}" for symbol, name in lab.symbols) + " [rad]")
    print("Geometric Jacobian in the world frame (rows vx vy vz [m/rad], wx wy wz [rad/rad]):")
    rows = ("vx", "vy", "vz", "wx", "wy", "wz")
    for row, entries in zip(rows, lab.jacobian):
        for column, entry in enumerate(entries, start=1):
            print(f"  J[{row}, q{column}] = {entry}")
    if not lab.fully_simplified:
        print("  (simplification stopped at its time budget; the entries are exact)")
    if lab.det_factors:
        print(f"{lab.determinant_of}:")
        print("  " + " * ".join(f"({f})" for f in lab.det_factors))
    if lab.note:
        print(f"Singularities not analysed: {lab.note}.")
    for condition in lab.singularities:
        print(f"- {condition.meaning}")
        print(f"    {condition.condition}: {condition.solution}")
    if args.latex:
        print("LaTeX:")
        print(lab.jacobian_latex)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK
