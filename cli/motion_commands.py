"""``replay``, ``step`` and ``poses``: paths, foot steps and named poses, in mm and degrees."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from cli.common import (
    EXIT_CANNOT,
    EXIT_OK,
    add_json_argument,
    add_robot_argument,
    check_count,
    check_written_files,
    finite_float,
    load_motion_robot,
    print_json,
    rounded,
    whole_number,
)
from cli.output_options import add_output_argument, output_options
from cli.recording_option import check_record_target, finish_recording, recording
from errors import InputError
from monitor.launch import add_monitor_argument
from motion.plan_checks import DEFAULT_RATE_HZ
from units import deg_to_rad, mm_to_m, pose_to_operator, rad_to_deg

STDOUT = "-"  # --export - writes the CSV to standard output


def register(subparsers) -> None:
    replay = subparsers.add_parser("replay", help="check and replay a weld or foot path CSV")
    replay.add_argument("file", metavar="FILE.csv",
                        help="x_mm,y_mm,z_mm[,roll_deg,pitch_deg,yaw_deg] per row")
    add_robot_argument(replay)
    replay.add_argument("--speed", type=finite_float, required=True, metavar="MM_S",
                        help="TCP speed along the path [mm/s]")
    _add_motion_arguments(replay)
    replay.add_argument("--allow-partial", action="store_true",
                        help="execute the feasible part of a path that cannot be completed")
    replay.set_defaults(handler=run_replay)

    step = subparsers.add_parser("step", help="a leg's step: swing forward, push back")
    add_robot_argument(step)
    step.add_argument("--length", type=finite_float, required=True, metavar="MM",
                      help="stride along x [mm]")
    step.add_argument("--height", type=finite_float, required=True, metavar="MM",
                      help="lift of the swing [mm]")
    step.add_argument("--duration", type=finite_float, required=True, metavar="S",
                      help="one step, swing and stance [s], 0.001 to 600")
    step.add_argument("--steps", type=whole_number, default=1, metavar="K", help="number of steps")
    step.add_argument("--swing-fraction", type=finite_float, default=0.5, metavar="F",
                      help="share of a step spent in the air, 0.01 to 0.99 (default 0.5)")
    _add_motion_arguments(step)
    step.set_defaults(handler=run_step)

    poses = subparsers.add_parser("poses", help="named poses: list, save, show, rename, delete")
    actions = poses.add_subparsers(dest="action", required=True, parser_class=type(poses))
    listing = actions.add_parser("list", help="the robot's saved poses")
    _add_store_arguments(listing)
    listing.set_defaults(handler=run_poses_list)
    save = actions.add_parser("save", help="save joints, or the IK solution of a pose")
    save.add_argument("name")
    source = save.add_mutually_exclusive_group(required=True)
    source.add_argument("--joints", nargs="+", type=finite_float, metavar="DEG")
    source.add_argument("--pose", nargs="+", type=finite_float, metavar="V",
                        help="X Y Z [mm] and, for an arm, ROLL PITCH YAW [deg]")
    save.add_argument("--current", nargs="+", type=finite_float, metavar="DEG",
                      help="with --pose: the solution nearest these joints [deg] (default: home)")
    save.add_argument("--overwrite", action="store_true", help="replace a pose of the same name")
    _add_store_arguments(save)
    save.set_defaults(handler=run_poses_save)
    show = actions.add_parser("show", help="joints and TCP pose of a saved pose")
    show.add_argument("name")
    _add_store_arguments(show)
    show.set_defaults(handler=run_poses_show)
    rename = actions.add_parser("rename", help="rename a saved pose")
    rename.add_argument("old")
    rename.add_argument("new")
    _add_store_arguments(rename)
    rename.set_defaults(handler=run_poses_rename)
    delete = actions.add_parser("delete", help="delete a saved pose")
    delete.add_argument("name")
    _add_store_arguments(delete)
    delete.set_defaults(handler=run_poses_delete)


def _add_motion_arguments(parser) -> None:
    parser.add_argument("--rate", type=finite_float, default=DEFAULT_RATE_HZ, metavar="HZ",
                        help=f"trajectory sample rate [Hz] (default {DEFAULT_RATE_HZ:g})")
    parser.add_argument("--start-joints", nargs="+", type=finite_float, metavar="DEG",
                        help="joints at the start [deg] (default: home)")
    parser.add_argument("--override", type=finite_float, default=100.0, metavar="PCT",
                        help="speed override, 1 to 100 %% (default 100)")
    add_output_argument(parser)
    add_monitor_argument(parser)
    parser.add_argument("--export", metavar="OUT.csv",
                        help="write the trajectory: t_s, then each joint [deg]; the part of a "
                             "plan that cannot be completed starts with a '# partial:' line; "
                             "'-' writes it to standard output (the summary then goes to "
                             "standard error)")
    parser.add_argument("--plot", metavar="OUT.png",
                        help="draw joint positions and velocities against time, with limits "
                             "(the suffix names the image format: .png, .svg, .pdf, ...)")
    add_json_argument(parser)


def _add_store_arguments(parser) -> None:
    add_robot_argument(parser)
    parser.add_argument("--poses-file", metavar="PATH",
                        help="pose file (default: config/poses.json)")
    add_json_argument(parser)


# ------------------------------------------------------------------ replay, step
def run_replay(args) -> int:
    from programs.weld_path import check_path, load_path_csv

    _check_output_files(args)
    output_options(args)  # a wrong output option is refused before anything is planned
    model = load_motion_robot(args.robot)
    with recording(args, model, _program(args)) as recorder:
        q_start = _start_joints(model, args.start_joints)
        override = _override(args.override)
        waypoints = load_path_csv(args.file, model, reference_pose=model.fk(q_start))
        check = check_path(model, waypoints, q_start, float(mm_to_m(args.speed)), args.rate,
                           speed_override=override)
        _reject_invalid(check.status, check.message)
        plan = check.plan
        summary = {
            "status": check.status.value,
            "message": check.message,
            "fraction": round(plan.fraction if plan else 0.0, 6),
            "points": len(waypoints),
            "samples": len(plan.trajectory) if plan and plan.trajectory else 0,
            "duration_s": round(plan.trajectory.duration, 6) if plan and plan.trajectory else 0.0,
            "failed_row": check.failed_row,
            "slowed": bool(plan and plan.slowed),
        }
        return _finish(args, model, check.ok, plan.trajectory if plan else None, override,
                       summary, recorder)


def run_step(args) -> int:
    from programs.foot_steps import make_gait, plan_steps

    _check_output_files(args)
    output_options(args)
    model = load_motion_robot(args.robot)
    with recording(args, model, _program(args)) as recorder:
        q_start = _start_joints(model, args.start_joints)
        override = _override(args.override)
        gait = make_gait(model, float(mm_to_m(args.length)), float(mm_to_m(args.height)),
                         args.duration, args.steps, args.swing_fraction,
                         neutral_m=model.fk(q_start)[:3, 3])
        plan = plan_steps(model, q_start, gait, args.rate, override)
        _reject_invalid(plan.status, plan.message)
        trajectory = plan.trajectory
        summary = {
            "status": plan.status.value,
            "message": plan.message,
            "fraction": round(plan.fraction, 6),
            "steps": args.steps,
            "samples": len(trajectory) if trajectory else 0,
            "duration_s": round(trajectory.duration, 6) if trajectory else 0.0,
            "slowed": plan.slowed,
        }
        return _finish(args, model, plan.ok, trajectory, override, summary, recorder)


def _finish(args, model, feasible, trajectory, override, summary, recorder) -> int:
    """Export, plot, execute (only a feasible plan, or any with --allow-partial), record, print."""
    from monitor.cli_source import execute_monitored

    if trajectory is not None and args.export:
        from programs.trajectory_csv import export_trajectory_csv, trajectory_to_csv

        partial = None if feasible else (f"{summary['fraction'] * 100:.1f} % of the path, "
                                         f"status {summary['status']}")
        if args.export == STDOUT:
            sys.stdout.write(trajectory_to_csv(trajectory, partial))
        else:
            export_trajectory_csv(trajectory, args.export, partial)
        summary["export"] = args.export
    if trajectory is not None and args.plot:
        from programs.trajectory_plot import plot_trajectory

        plot_trajectory(trajectory, model, args.plot, override)
        summary["plot"] = args.plot
    run_it = trajectory is not None and (feasible or getattr(args, "allow_partial", False))
    summary["execution"] = (execute_monitored(args, model, trajectory, _program(args), recorder)
                            if run_it else {"output": args.output, "executed": False})
    if recorder is not None:
        if not run_it and trajectory is not None:
            recorder.on_plan(trajectory)
        execution = summary["execution"]
        summary["recording"] = finish_recording(recorder, {
            **execution, "status": execution.get("status", summary["status"]),
            "message": execution.get("message", summary["message"])})
    # The CSV on standard output stays a CSV: the summary goes beside it, to standard error.
    with contextlib.redirect_stdout(sys.stderr if args.export == STDOUT else sys.stdout):
        _print_summary(args, summary)
    execution = summary["execution"]
    if execution.get("executed") and execution.get("status") != "completed":
        return EXIT_CANNOT  # stopped, rejected by the safety gate, or the output failed
    if execution.get("status") == "rejected":
        return EXIT_CANNOT  # --output none: the safety gate would refuse it
    return EXIT_OK if feasible else EXIT_CANNOT


def _print_summary(args, summary) -> None:
    if args.json:
        print_json(summary)
        return
    print(summary["message"])
    print(f"{summary['samples']} samples, {summary['duration_s']:.2f} s, "
          f"{summary['fraction'] * 100:.1f} % of the path")
    for key in ("export", "plot"):
        if key in summary:
            print(f"{key}: {summary[key]}")
    if "recording" in summary:
        print(f"record: {summary['recording']['message']}")
    if summary["execution"].get("executed"):
        print(f"output {summary['execution']['output']}: {summary['execution']['message']}")


def _check_output_files(args) -> None:
    """Refuse an --export or --plot path that cannot be written before any planning."""
    check_record_target(args)
    check_written_files(args, stdout=("export",))


def _program(args) -> str:
    """What the monitor page names the motion."""
    if args.command == "replay":
        return f"replay {Path(args.file).name}"
    return f"step: {args.steps} x {args.length:g} mm"


def _reject_invalid(status, message) -> None:
    from trajectory_planner import PlanStatus

    if status is PlanStatus.INVALID:
        raise InputError(message)


def _start_joints(model, values):
    if values is None:
        return model.home.copy()
    return deg_to_rad(check_count(values, model.n, "--start-joints"))


def _override(percent: float) -> float:
    if not 1.0 <= percent <= 100.0:
        raise InputError(f"--override {percent:g} %: allowed 1 <= override <= 100 %")
    return percent / 100.0


# ------------------------------------------------------------------ poses
def _store(args):
    from programs.pose_store import POSES_FILE, PoseStore

    path = POSES_FILE if args.poses_file is None else Path(args.poses_file)
    return PoseStore(path, notify=lambda message: print(f"warning: {message}", file=sys.stderr))


def _robot_name(args) -> tuple[str, int]:
    """The robot's name and joint count from its file, without building the model."""
    from kinematics.spec import load_spec

    spec = load_spec(args.robot)
    return spec.name, spec.n


def _pose_payload(robot, pose) -> dict:
    xyz_mm, rpy_deg = pose_to_operator(pose.tcp)
    return {"robot": robot, "name": pose.name, "joints_deg": rounded(rad_to_deg(pose.joints)),
            "tcp": {"xyz_mm": rounded(xyz_mm), "rpy_deg": rounded(rpy_deg)}}


def _pose_line(pose) -> str:
    joints = " ".join(f"{v:9.3f}" for v in rad_to_deg(pose.joints))
    xyz_mm, _ = pose_to_operator(pose.tcp)
    return f"{pose.name:<24} {joints}   at {' '.join(f'{v:.1f}' for v in xyz_mm)} mm"


def _warn_drift(args, poses) -> dict[str, bool]:
    """Warn (stderr) of every pose whose joints no longer reach its stored TCP: name -> drifted.

    Builds the robot model (FK); a pose with another joint count is left to the caller.
    """
    from programs.pose_store import drift_texts

    model = load_motion_robot(args.robot)
    fitting = [pose for pose in poses if len(pose.joints) == model.n]
    texts = dict(zip((p.name for p in fitting), drift_texts(model, fitting), strict=True))
    drifted = {}
    for pose in poses:
        text = texts.get(pose.name)
        drifted[pose.name] = text is not None
        if text:
            print(f"warning: {text}", file=sys.stderr)
    return drifted


def run_poses_list(args) -> int:
    robot, _ = _robot_name(args)
    poses = _store(args).list(robot)
    drifted = _warn_drift(args, poses)
    if args.json:
        print_json([{**_pose_payload(robot, p), "tcp_changed": drifted[p.name]} for p in poses])
    elif not poses:
        print(f"no poses saved for {robot}")
    else:
        for pose in poses:
            print(_pose_line(pose) + ("   (TCP changed)" if drifted[pose.name] else ""))
    return EXIT_OK


def run_poses_save(args) -> int:
    from cli.kinematics_commands import current_joints, parse_target
    from motion.plan_checks import outside_ranges

    model = load_motion_robot(args.robot)
    if args.joints is not None:
        if args.current is not None:
            raise InputError("--current goes with --pose only (it picks among the IK "
                             "solutions); --joints saves exactly the joints given")
        joints = deg_to_rad(check_count(args.joints, model.n, "--joints"))
        outside = outside_ranges(model, joints)
        if outside:
            raise InputError(f"--joints outside the joint ranges: {'; '.join(outside)}")
    else:
        result = model.ik(parse_target(model, args.pose), current_joints(model, args.current))
        if result.q is None:
            print(f"cannot save {args.name!r}: {result.message}", file=sys.stderr)
            return EXIT_CANNOT
        joints = result.q
    pose = _store(args).save(model.name, args.name, joints, model.fk(joints), args.overwrite)
    if args.json:
        print_json(_pose_payload(model.name, pose))
    else:
        print(f"saved {_pose_line(pose)}")
    return EXIT_OK


def run_poses_show(args) -> int:
    robot, n = _robot_name(args)
    pose = _store(args).get(robot, args.name)
    if len(pose.joints) != n:
        raise InputError(f"pose {args.name!r} has {len(pose.joints)} joints; {robot} has {n}")
    drifted = _warn_drift(args, [pose])
    if args.json:
        print_json({**_pose_payload(robot, pose), "tcp_changed": drifted[pose.name]})
    else:
        xyz_mm, rpy_deg = pose_to_operator(pose.tcp)
        print(f"{pose.name} ({robot})")
        print("joints_deg " + "  ".join(f"{v:.4f}" for v in rad_to_deg(pose.joints)))
        print("xyz_mm     " + "  ".join(f"{v:.3f}" for v in xyz_mm))
        print("rpy_deg    " + "  ".join(f"{v:.4f}" for v in rpy_deg))
    return EXIT_OK


def run_poses_rename(args) -> int:
    robot, _ = _robot_name(args)
    pose = _store(args).rename(robot, args.old, args.new)
    if args.json:
        print_json(_pose_payload(robot, pose))
    else:
        print(f"renamed {args.old!r} to {args.new!r}")
    return EXIT_OK


def run_poses_delete(args) -> int:
    robot, _ = _robot_name(args)
    _store(args).delete(robot, args.name)
    if args.json:
        print_json({"robot": robot, "deleted": args.name})
    else:
        print(f"deleted {args.name!r}")
    return EXIT_OK
