"""``robots``, ``fk`` and ``solve``: the kinematics core, in mm and degrees.

These answer at once (docs/cli.md, "Scripting"): ``fk`` needs only the robot file and
numpy (:meth:`kinematics.chain.MdhChain.fk`), ``solve`` adds the compiled IK: a closed
form's C export through ctypes (:mod:`kinematics.c_export.library`; no numba), the numba
kernels for numeric and redundant robots or without a C compiler. Neither imports the
Robotics Toolbox, SciPy, SymPy or matplotlib, except that an unreachable target's
explanation takes SciPy's least squares. ``solve --file`` is :mod:`cli.solve_file`.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from cli.common import (
    EXIT_CANNOT,
    EXIT_OK,
    add_json_argument,
    add_robot_argument,
    check_joints_deg,
    finite_float,
    load_robot_arg,
    print_json,
    rounded,
)
from units import deg_to_rad, pose_from_operator, pose_to_operator, rad_to_deg


def register(subparsers) -> None:
    robots = subparsers.add_parser("robots", help="list the robots in config/robots")
    add_json_argument(robots)
    robots.set_defaults(handler=run_robots)

    fk = subparsers.add_parser("fk", help="TCP pose of joint angles [deg]")
    add_robot_argument(fk)
    fk.add_argument("--joints", nargs="+", type=finite_float, required=True, metavar="DEG")
    add_json_argument(fk)
    fk.set_defaults(handler=run_fk)

    solve = subparsers.add_parser("solve", help="every IK solution of a target pose, or a "
                                                "file of targets (--file)")
    add_robot_argument(solve)
    what = solve.add_mutually_exclusive_group(required=True)
    what.add_argument("--pose", nargs="+", type=finite_float,
                      metavar="V", help="X Y Z [mm] and, for an arm, ROLL PITCH YAW [deg]")
    what.add_argument("--file", metavar="TARGETS.csv",
                      help="a CSV of targets, one per line (docs/cli.md: solve --file)")
    solve.add_argument("--out", metavar="OUT.csv",
                       help="with --file: write the results here, atomically (default: stdout)")
    solve.add_argument("--current", nargs="+", type=finite_float, metavar="DEG",
                       help="current joints [deg] (default: home)")
    add_json_argument(solve)
    solve.set_defaults(handler=run_solve)


def run_robots(args) -> int:
    from kinematics.spec import load_spec, robot_names

    rows = []
    for name in robot_names():
        spec = load_spec(name)
        rows.append({"name": name, "title": spec.name, "kind": spec.kind.value, "joints": spec.n})
    if args.json:
        print_json(rows)
    else:
        for row in rows:
            print(f"{row['name']:<12} {row['title']:<16} {row['kind']:<4} {row['joints']} joints")
    return EXIT_OK


def run_fk(args) -> int:
    from kinematics.chain import MdhChain
    from kinematics.spec import load_spec
    from motion.plan_checks import outside_ranges  # here: a solve without --current skips it

    spec = load_spec(args.robot)  # FK needs no model: the chain's numpy product
    joints = deg_to_rad(check_joints_deg(args.joints, spec.n, "--joints"))
    outside = outside_ranges(spec, joints)
    if outside:  # FK answers anyway: the operator may be checking a pose beyond the ranges
        print(f"warning: joints outside the joint ranges: {'; '.join(outside)}", file=sys.stderr)
    xyz_mm, rpy_deg = pose_to_operator(MdhChain.from_spec(spec).fk(joints))
    if args.json:
        print_json({"xyz_mm": rounded(xyz_mm), "rpy_deg": rounded(rpy_deg)})
    else:
        print("xyz_mm  " + "  ".join(f"{v:.3f}" for v in rounded(xyz_mm, 3)))
        print("rpy_deg " + "  ".join(f"{v:.4f}" for v in rounded(rpy_deg, 4)))
    return EXIT_OK


def parse_target(model, values):
    """Operator target values -> an SI target for ``model.ik``."""
    from errors import InputError

    if model.position_only:
        if len(values) != 3:
            raise InputError(f"--pose: {model.name} takes X Y Z [mm], got {len(values)} values")
        return pose_from_operator(values)
    if len(values) not in (3, 6):
        raise InputError(f"--pose: {model.name} takes X Y Z [mm] ROLL PITCH YAW [deg], "
                         f"got {len(values)} values")
    if len(values) == 3:
        # Position only for an arm: keep the orientation of the home pose.
        target = model.fk(model.home)
        target[:3, 3] = pose_from_operator(values)
        return target
    return pose_from_operator(values[:3], values[3:])


def current_joints(model, values, what: str = "--current"):
    """``--current`` [deg] -> [rad], None when not given; InputError outside the ranges
    (``serve``'s ``current_deg`` too: ``what`` names it)."""
    from errors import InputError

    if values is None:
        return None
    from motion.plan_checks import outside_ranges

    current = deg_to_rad(check_joints_deg(values, model.n, what))
    outside = outside_ranges(model, current)
    if outside:
        raise InputError(f"{what} outside the joint ranges: {'; '.join(outside)}")
    return current


def run_solve(args) -> int:
    from errors import InputError

    if args.out is not None and args.file is None:
        raise InputError("--out goes with --file (a single --pose prints its solutions)")
    if args.file is not None:
        from cli.solve_file import solve_file

        return solve_file(args)
    model = load_robot_arg(args, toolbox=False, ik_in_c=True)
    target = parse_target(model, args.pose)
    result = model.ik(target, current_joints(model, args.current))
    code = model.ik_code
    if os.environ.get("ER50_DEBUG") == "1":
        print(f"debug: IK by {code.backend.value}: {code.reason}", file=sys.stderr)
    if args.json:
        payload = solve_payload(result)
        payload["ik_code"] = {"backend": code.backend.value, "reason": code.reason}
        print_json(payload)
    else:
        print(result.message)
        for i, s in enumerate(result.solutions):
            mark = "*" if i == result.best else " "
            joints = " ".join(f"{v + 0.0:9.3f}" for v in np.round(rad_to_deg(s.q), 3))
            note = "ok" if s.within_limits else "blocked by " + ", ".join(s.blocked_by)
            print(f"{mark} {i:2d} {joints}  {s.configuration:<22} {note}")
        if result.not_listed:
            print(f"  ({result.not_listed} more 2*pi-equivalents not listed: at most "
                  f"{len(result.solutions)} are)")
    return EXIT_OK if result.status.has_solution else EXIT_CANNOT


def solve_payload(result, digits: int | None = 6) -> dict:
    """An IKResult as ``solve --json`` (joints to 6 decimals of a degree) and ``serve``
    (``digits=None``: every digit, so that FK of the answer meets the target) print it.
    An infinite condition number (exactly singular) is null: JSON has no infinity."""
    joints = (rad_to_deg(np.array([s.q for s in result.solutions])) + 0.0).tolist()  # no -0.0
    if digits is not None:
        joints = [rounded(row, digits) for row in joints]
    condition = result.condition_number
    return {
        "status": result.status.value,
        "message": result.message,
        "solutions": [
            {"joints_deg": degrees, "within_limits": s.within_limits,
             "blocked_by": list(s.blocked_by), "configuration": s.configuration,
             "distance_s": round(s.distance, 6)}
            for s, degrees in zip(result.solutions, joints, strict=True)
        ],
        "best": result.best,
        "manipulability": result.manipulability,
        "condition_number": condition if condition is None or math.isfinite(condition) else None,
        "singularities": list(result.singularities),
        "not_listed": result.not_listed,  # solutions beyond the listing's cap
    }
