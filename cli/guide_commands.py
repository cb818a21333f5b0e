"""``guide``: hand guiding in T1 on the simulation, a simulated hand pushing the tool.

The hand pushes with ``--force-n`` (world frame) for ``--seconds``, then lets
go; the flange's force/torque sensor reads the push, the admittance law
(:mod:`motion.admittance`) moves the arm through the safety gate
(:mod:`outputs.hand_guiding`), and the TCP's pose is printed every
``--every-ms`` until the arm is at rest; ``--save NAME`` then stores where it
rests as a named pose (a target taught by hand). Only T1 guides: ``--mode auto``
is refused (exit 2), as are a push above 500 N, an offset beyond 1000 mm and
``--seconds``/``--every-ms`` out of their ranges, before the simulation starts. A push
into the scene brakes to rest before it (exit 0); a refusal or a fault ends in a
controlled stop (exit 1).
"""

from __future__ import annotations

import sys

from cli.common import (
    EXIT_CANNOT,
    EXIT_OK,
    add_json_argument,
    add_robot_argument,
    check_count,
    load_motion_robot,
    print_json,
    rounded,
)
from cli.option_numbers import finite_float


def register(subparsers) -> None:
    guide = subparsers.add_parser(
        "guide", help="hand guiding in T1 on the sim: a simulated hand pushes the TCP")
    add_robot_argument(guide)
    guide.add_argument("--force-n", nargs="+", type=finite_float, required=True,
                       metavar="N",
                       help="the hand's push on the TCP: FX FY FZ [N], world frame (|F| <= 500 N)")
    guide.add_argument("--seconds", type=finite_float, required=True, metavar="S",
                       help="how long the hand pushes [s] (0 < S <= 600); then it lets go")
    guide.add_argument("--offset-mm", nargs="+", type=finite_float, default=[0.0, 0.0, 0.0],
                       metavar="MM",
                       help="where the hand pushes: X Y Z from the TCP in the TCP frame [mm] "
                            "(default: at the TCP; at most 1000 mm from it)")
    guide.add_argument("--start-joints", nargs="+", type=finite_float, metavar="DEG",
                       help="joints at the start [deg] (default: home)")
    guide.add_argument("--mode", choices=("auto", "t1"), default="t1",
                       help="t1 (default; manual reduced speed: the only mode that guides)")
    guide.add_argument("--scene", metavar="SCENE",
                       help="obstacles for the collision check, a YAML file or a name in "
                            "config/scenes (default: the floor at z = 0)")
    guide.add_argument("--every-ms", type=finite_float, default=100.0, metavar="MS",
                       help="print the pose every MS of guiding (default 100; 10 .. 10000)")
    guide.add_argument("--save", metavar="NAME",
                       help="when the arm has come to rest, save its joints as the named pose "
                            "NAME (a taught target; checked before guiding starts)")
    guide.add_argument("--poses-file", metavar="PATH",
                       help="--save: the pose file (default: config/poses.json)")
    guide.add_argument("--overwrite", action="store_true",
                       help="--save: replace a pose of the same name")
    guide.add_argument("--real-time", action="store_true",
                       help="one period of wall time a sample (default: as fast as the "
                            "simulation computes)")
    add_json_argument(guide)
    guide.set_defaults(handler=run_guide)


def run_guide(args) -> int:
    import numpy as np

    from errors import InputError
    from motion.admittance import t1_only_refusal
    from motion.speed_cap import OperatingMode
    from outputs import make_output
    from outputs.hand_guiding import MAX_HAND_FORCE_N, MAX_OFFSET_M, PERIOD_S, guide
    from units import deg_to_rad, m_to_mm, mm_to_m, rad_to_deg

    if not 10.0 <= args.every_ms <= 10000.0:
        raise InputError(f"--every-ms {args.every_ms:g}: allowed 10 <= MS <= 10000")
    model = load_motion_robot(args.robot)
    mode = OperatingMode(args.mode)
    refusal = t1_only_refusal(mode)
    if refusal is not None:  # before the simulation starts
        raise InputError(f"{refusal}: choose --mode t1")
    store = _pose_store(args, model)
    start = model.home.copy() if args.start_joints is None else \
        deg_to_rad(check_count(args.start_joints, model.n, "--start-joints"))
    force = np.array(check_count(args.force_n, 3, "--force-n"), dtype=float)
    offset = mm_to_m(np.array(check_count(args.offset_mm, 3, "--offset-mm"), dtype=float))
    # Before the simulation starts (guide() checks them too): a hand's push, on the tool.
    if not np.linalg.norm(force) <= MAX_HAND_FORCE_N:
        raise InputError(f"--force-n {np.linalg.norm(force):.4g} N: allowed |F| <= "
                         f"{MAX_HAND_FORCE_N:g} N (a hand's push)")
    if not np.linalg.norm(offset) <= MAX_OFFSET_M:
        raise InputError(f"--offset-mm {float(m_to_mm(np.linalg.norm(offset))):.4g} mm from "
                         f"the TCP: allowed up to {m_to_mm(MAX_OFFSET_M):g} mm (on the tool)")
    if not (0 < args.seconds <= 600):
        raise InputError(f"--seconds {args.seconds:g}: allowed 0 < seconds <= 600")
    every = max(1, round(args.every_ms / 1000.0 / PERIOD_S))
    kwargs = {} if args.scene is None else {"scene": args.scene}
    output = make_output("sim", model, **kwargs)
    lines = []

    def on_sample(sample):
        index = round(sample.time_s / PERIOD_S)
        if index % every:
            return
        row = {"t_s": round(sample.time_s, 3), "xyz_mm": rounded(m_to_mm(sample.tcp_m), 3),
               "speed_mm_s": round(float(m_to_mm(sample.speed_m_s)), 2),
               "force_n": rounded(sample.force_n, 2), "pushed": sample.pushed}
        lines.append(row)
        if not args.json:
            x, y, z = row["xyz_mm"]
            fx, fy, fz = row["force_n"]
            print(f"t={row['t_s']:7.2f} s  xyz=({x:9.2f}, {y:9.2f}, {z:9.2f}) mm  "
                  f"speed={row['speed_mm_s']:7.2f} mm/s  force=({fx:7.2f}, {fy:7.2f}, "
                  f"{fz:7.2f}) N{'' if sample.pushed else '  released'}", flush=True)

    try:
        output.open(start_q=start)
        result = guide(output, model, mode, lambda t: force, args.seconds,
                       on_sample=on_sample, paced=args.real_time, offset_m=offset)
    finally:
        output.close()
    saved = None
    if store is not None and result.ok:
        q = result.samples[-1].q if result.samples else start
        saved = store.save(model.name, args.save, q, model.fk(q), args.overwrite).name
    elif store is not None:
        print(f"not saved as {args.save!r}: the arm did not come to rest", file=sys.stderr)
    if args.json:
        print_json({"status": result.status.name.lower(), "message": result.message,
                    "saved_pose": saved,
                    "max_speed_mm_s": round(float(m_to_mm(result.max_speed_m_s)), 3),
                    "travel_mm": round(float(m_to_mm(result.travel_m)), 3),
                    "stop_distance_mm": round(float(m_to_mm(result.stop_distance_m)), 3),
                    "stop_time_s": round(result.stop_time_s, 3),
                    "final_joints_deg": rounded(rad_to_deg(result.samples[-1].q), 4)
                    if result.samples else None, "poses": lines})
    else:
        print(result.message)
        if saved is not None:
            print(f"saved pose {saved!r} for {model.name}")
    return EXIT_OK if result.ok else EXIT_CANNOT


def _pose_store(args, model):
    """The pose store ``--save`` writes to, its name checked (and free unless
    ``--overwrite``) before anything moves; None without ``--save``."""
    from pathlib import Path

    from errors import InputError
    from programs.pose_store import POSES_FILE, PoseStore, check_name

    if args.save is None:
        if args.poses_file is not None or args.overwrite:
            raise InputError("--poses-file and --overwrite go with --save")
        return None
    check_name(args.save)
    path = POSES_FILE if args.poses_file is None else Path(args.poses_file)
    store = PoseStore(path, notify=lambda message: print(f"warning: {message}",
                                                          file=sys.stderr))
    if not args.overwrite and any(p.name == args.save for p in store.list(model.name)):
        raise InputError(f"a pose named {args.save!r} already exists for {model.name}; "
                         "choose another name, or --overwrite it")
    return store
