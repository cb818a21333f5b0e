"""Where a planned trajectory goes: ``--output`` and its options, shared by the motion commands.

``none`` only plans (and returns as soon as the plan exists); ``sim`` plays
the trajectory in PyBullet (collision-checked against ``--scene`` first),
``ros`` publishes it as sensor_msgs/JointState. Ctrl-C while it plays is the
operator's stop: the stream ends within one sample period, holding position.
"""

from __future__ import annotations

import signal
import threading

from cli.common import rounded
from units import rad_to_deg


def output_names() -> tuple[str, ...]:
    try:
        from outputs import OUTPUT_NAMES
    except ImportError:
        return ("none",)
    return tuple(OUTPUT_NAMES)


def add_output_argument(parser) -> None:
    names = output_names()
    parser.add_argument("--output", choices=names, default="none",
                        help=f"where the trajectory is played: {', '.join(names)} "
                             "(default: none, plan only)")
    parser.add_argument("--scene", metavar="SCENE",
                        help="sim: obstacles for the collision check, a YAML file or a name in "
                             "config/scenes (default: the floor at z = 0 for an arm)")
    parser.add_argument("--sim-gui", action="store_true",
                        help="sim: show PyBullet's window (default: no window)")
    parser.add_argument("--ros-topic", default="/joint_states", metavar="TOPIC",
                        help="ros: the JointState topic (default /joint_states; the master "
                             "is ROS_MASTER_URI)")
    parser.add_argument("--urdf", metavar="PATH",
                        help="sim, ros: the robot's URDF, a path or package://PKG/PATH "
                             "(default: urdf/<robot>.urdf)")


def output_options(args) -> dict:
    """Constructor options of the chosen output, from the command line."""
    options = {}
    if args.output == "sim":
        options = {"gui": args.sim_gui, "scene": args.scene}
    elif args.output == "ros":
        options = {"topic": args.ros_topic}
    if args.output in ("sim", "ros") and args.urdf:
        options["urdf"] = args.urdf
    return options


def execute(args, model, trajectory) -> dict:
    """Plays the trajectory on the chosen output (blocking, real time) and summarises it.

    The summary holds the StreamResult's fields, angles in degrees.
    """
    if args.output == "none":
        return {"output": "none", "executed": False}
    from outputs import make_output

    output = make_output(args.output, model, **output_options(args))
    try:
        result = _stream_stoppable(output, trajectory)
    finally:
        output.close()
    return {
        "output": args.output,
        "executed": True,
        "status": result.status.value,
        "message": result.message,
        "samples_sent": result.samples_sent,
        "last_q_deg": None if result.last_q is None else rounded(rad_to_deg(result.last_q)),
        "max_tracking_error_deg": (None if result.max_tracking_error_rad is None
                                   else float(rad_to_deg(result.max_tracking_error_rad))),
    }


def _stream_stoppable(output, trajectory):
    """Stream with Ctrl-C (SIGINT) mapped to ``output.stop()`` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        return output.stream(trajectory)
    previous = signal.signal(signal.SIGINT, lambda signum, frame: output.stop())
    try:
        return output.stream(trajectory)
    finally:
        signal.signal(signal.SIGINT, previous)
