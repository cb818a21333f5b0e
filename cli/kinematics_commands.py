"""``robots``, ``fk`` and ``solve``: the kinematics core, in mm and degrees."""

from __future__ import annotations

import sys

import numpy as np

from cli.common import (
    EXIT_CANNOT,
    EXIT_OK,
    add_json_argument,
    add_robot_argument,
    check_count,
    finite_float,
    load_robot_arg,
    print_json,
    rounded,
)
from motion.plan_checks import outside_ranges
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

    solve = subparsers.add_parser("solve", help="every IK solution of a target pose")
    add_robot_argument(solve)
    solve.add_argument("--pose", nargs="+", type=finite_float, required=True,
                       metavar="V", help="X Y Z [mm] and, for an arm, ROLL PITCH YAW [deg]")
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
    model = load_robot_arg(args)
    joints = deg_to_rad(check_count(args.joints, model.n, "--joints"))
    outside = outside_ranges(model, joints)
    if outside:  # FK answers anyway: the operator may be checking a pose beyond the ranges
        print(f"warning: joints outside the joint ranges: {'; '.join(outside)}", file=sys.stderr)
    xyz_mm, rpy_deg = pose_to_operator(model.fk(joints))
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


def current_joints(model, values):
    """``--current`` [deg] -> [rad], None when not given; InputError outside the ranges."""
    from errors import InputError

    if values is None:
        return None
    current = deg_to_rad(check_count(values, model.n, "--current"))
    outside = outside_ranges(model, current)
    if outside:
        raise InputError(f"--current outside the joint ranges: {'; '.join(outside)}")
    return current


def run_solve(args) -> int:
    model = load_robot_arg(args)
    target = parse_target(model, args.pose)
    result = model.ik(target, current_joints(model, args.current))
    payload = {
        "status": result.status.value,
        "message": result.message,
        "solutions": [
            {"joints_deg": rounded(rad_to_deg(s.q)), "within_limits": s.within_limits,
             "blocked_by": list(s.blocked_by), "configuration": s.configuration,
             "distance_s": round(s.distance, 6)}
            for s in result.solutions
        ],
        "best": result.best,
        "manipulability": result.manipulability,
        "condition_number": result.condition_number,
        "singularities": list(result.singularities),
    }
    if args.json:
        print_json(payload)
    else:
        print(result.message)
        for i, s in enumerate(result.solutions):
            mark = "*" if i == result.best else " "
            joints = " ".join(f"{v + 0.0:9.3f}" for v in np.round(rad_to_deg(s.q), 3))
            note = "ok" if s.within_limits else "blocked by " + ", ".join(s.blocked_by)
            print(f"{mark} {i:2d} {joints}  {s.configuration:<22} {note}")
    return EXIT_OK if result.status.has_solution else EXIT_CANNOT


