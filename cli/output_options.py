"""Where a planned trajectory goes: ``--output`` and its options, shared by the motion commands.

``none`` plans and checks the trajectory against the safety gate, without
waiting in real time and without sending it anywhere; ``sim`` plays
the trajectory in PyBullet, ``ros`` publishes it as sensor_msgs/JointState
(ROS 1), ``ros2`` sends it to a ros2_control joint trajectory controller
(``--ros2-mode state``: JointState samples). All are collision-checked first
(against ``--scene``, else the robot's default floor) and start from the
joints the trajectory was planned from (its first sample), declared to the
output when it opens (``ros2`` controller mode measures them on /joint_states
and refuses a trajectory that does not start there). An option given with an
output that does not use it is an error, never silently dropped. Ctrl-C while
it plays is the operator's stop: the stream ends within one sample period,
holding position. ``--sim-pace fast`` plays the sim "as fast as possible" (offline
checking): the same samples, not in real time.
"""

from __future__ import annotations

import signal

from cli.common import rounded
from errors import InputError
from motion.speed_cap import OperatingMode, cap_speed
from ros_interface import DEFAULT_TOPIC
from units import m_to_mm, rad_to_deg

# option attribute -> (its flag, the outputs that use it)
_OPTION_OUTPUTS = {
    "scene": ("--scene", ("sim", "ros", "ros2")),
    "sim_gui": ("--sim-gui", ("sim",)),
    "sim_pace": ("--sim-pace", ("sim",)),
    "ros_topic": ("--ros-topic", ("ros",)),
    "ros2_topic": ("--ros2-topic", ("ros2",)),
    "ros2_mode": ("--ros2-mode", ("ros2",)),
    "ros2_controller": ("--ros2-controller", ("ros2",)),
    "urdf": ("--urdf", ("sim", "ros", "ros2")),
}


def output_names() -> tuple[str, ...]:
    from outputs import OUTPUT_NAMES

    return tuple(OUTPUT_NAMES)


def add_output_argument(parser) -> None:
    names = output_names()
    parser.add_argument("--output", choices=names, default="none",
                        help=f"where the trajectory is played: {', '.join(names)} "
                             "(default: none, plan only)")
    parser.add_argument("--scene", metavar="SCENE",
                        help="sim, ros, ros2: obstacles for the collision check, a YAML file or a "
                             "name in config/scenes (default: the floor at z = 0 for an arm)")
    parser.add_argument("--sim-gui", action="store_true",
                        help="sim: show PyBullet's window (default: no window)")
    parser.add_argument("--sim-pace", choices=("real", "fast"),
                        help="sim: real (default: each sample at its time) or fast (as fast "
                             "as the simulation computes, the same samples at the same "
                             "stream times: offline checking; a program's waits pass at once)")
    parser.add_argument("--ros-topic", metavar="TOPIC",
                        help=f"ros: the JointState topic (default {DEFAULT_TOPIC}; the "
                             "master is ROS_MASTER_URI)")
    parser.add_argument("--ros2-topic", metavar="TOPIC",
                        help=f"ros2 state mode: the JointState topic (default {DEFAULT_TOPIC})")
    parser.add_argument("--ros2-mode", choices=("controller", "state"),
                        help="ros2: controller (default: the trajectory to a ros2_control "
                             "joint_trajectory_controller, progress read from /joint_states) or "
                             "state (JointState samples); the domain is ROS_DOMAIN_ID")
    parser.add_argument("--ros2-controller", metavar="NAME",
                        help="ros2 controller mode: the controller's name, the trajectory goes "
                             "to /NAME/joint_trajectory (default joint_trajectory_controller)")
    parser.add_argument("--mode", choices=("auto", "t1"), default="auto",
                        help="auto (default: as planned) or t1, manual reduced speed: every "
                             "motion played slower where needed, the TCP at most 250 mm/s and "
                             "each joint at most 25 %% of its speed (hold-to-run is the "
                             "window's)")
    from cli.recording_option import add_record_argument

    add_record_argument(parser)
    parser.add_argument("--urdf", metavar="PATH",
                        help="sim, ros, ros2: the robot's URDF, a path or package://PKG/PATH, "
                             "checked against the robot's FK (default: urdf/<robot>.urdf if "
                             "current)")


def output_options(args) -> dict:
    """Constructor options of the chosen output; InputError for an option it does not use."""
    for attribute, (flag, outputs) in _OPTION_OUTPUTS.items():
        if getattr(args, attribute, None) and args.output not in outputs:
            allowed = " or ".join(outputs) if len(outputs) < 3 else \
                f"{', '.join(outputs[:-1])} or {outputs[-1]}"
            raise InputError(f"{flag} applies to --output {allowed}, not --output {args.output}")
    options = {}
    if args.output == "sim":
        options = {"gui": args.sim_gui}
        if getattr(args, "sim_pace", None):
            options["pace"] = args.sim_pace
        if args.sim_gui:  # asked before planning: bad input, not a failed output
            from outputs.pybullet.bullet import display_problem

            problem = display_problem()
            if problem is not None:
                raise InputError(f"--sim-gui: {problem}")
    elif args.output == "ros":
        options = {"topic": args.ros_topic or DEFAULT_TOPIC}
    elif args.output == "ros2":
        mode = getattr(args, "ros2_mode", None) or "controller"
        topic = getattr(args, "ros2_topic", None)
        controller = getattr(args, "ros2_controller", None)
        if topic and mode != "state":
            raise InputError("--ros2-topic applies to --ros2-mode state (controller mode reads "
                             "/joint_states and sends to /NAME/joint_trajectory)")
        if controller and mode != "controller":
            raise InputError("--ros2-controller applies to --ros2-mode controller")
        options = {"mode": mode}
        if controller:
            options["controller"] = controller
        if topic:
            options["topic"] = topic
    if args.output in ("sim", "ros", "ros2"):
        if args.scene:
            options["scene"] = args.scene
        if args.urdf:
            options["urdf"] = args.urdf
    return options


def execute(args, model, trajectory, on_sample=None, recorder=None) -> dict:
    """Plays the trajectory on the chosen output (blocking, real time) and summarises it.

    The output opens at the trajectory's first sample, the joints it was
    planned from. ``on_sample(k, t, q)`` is the stream's callback; ``recorder``
    observes the output (``none``: it gets the plan, nothing is sent). The
    summary holds the StreamResult's fields, angles in degrees.
    """
    options = output_options(args)
    capped = cap_speed(model, trajectory, OperatingMode(args.mode))
    trajectory = capped.trajectory
    if args.output == "none":
        if recorder is not None:
            recorder.on_plan(trajectory)
        return {**_checked_only(model, trajectory), **mode_fields(capped, args.mode)}
    from outputs import OutputError, make_output

    output = make_output(args.output, model, **options)
    output.observe(recorder)
    try:
        try:
            output.open(start_q=trajectory.q[0])
        except OutputError as exc:
            return _summary(args.output, "failed", str(exc), 0, None, None)
        result = _stream_stoppable(output, trajectory, on_sample)
    finally:
        output.close()
    summary = _summary(args.output, result.status.value, result.message, result.samples_sent,
                       result.last_q, result.max_tracking_error_rad)
    if result.stop is not None:
        summary["stop"] = stop_fields(result.stop)
    return {**summary, **mode_fields(capped, args.mode)}


def mode_fields(capped, mode: str) -> dict:
    """The operating mode and what its cap did, for the JSON summary."""
    return {"mode": mode, "slowdown": round(capped.slowdown, 6),
            "max_tcp_speed_mm_s": round(float(m_to_mm(capped.tcp_speed_m_s)), 3)}


def stop_fields(stop) -> dict:
    """A StopReport for the operator's JSON: how the robot came to rest [s, mm]."""
    return {"kind": stop.kind.value, "duration_s": round(stop.duration_s, 6),
            "distance_mm": round(float(m_to_mm(stop.tcp_distance_m)), 6),
            "samples": stop.samples}


def _checked_only(model, trajectory) -> dict:
    """The safety gate's verdict on the whole trajectory, as an output would see it."""
    from outputs.safety_gate import SafetyError, SafetyGate

    gate = SafetyGate(model)
    # Held at the start one period before the first sample, as an output holds it.
    gate.start_at(trajectory.q[0], float(trajectory.times[0]) - 1.0 / trajectory.rate_hz)
    try:
        gate.check_trajectory(trajectory.joint_names, trajectory.times, trajectory.q)
    except SafetyError as exc:
        return {"output": "none", "executed": False, "checked": True, "status": "rejected",
                "message": f"The safety gate refuses this trajectory: {exc}"}
    return {"output": "none", "executed": False, "checked": True, "status": "checked",
            "message": "Checked by the safety gate, not executed (--output none)."}


def _summary(output, status, message, sent, last_q, tracking_error) -> dict:
    return {
        "output": output,
        "executed": True,
        "status": status,
        "message": message,
        "samples_sent": sent,
        "last_q_deg": None if last_q is None else rounded(rad_to_deg(last_q)),
        "max_tracking_error_deg": (None if tracking_error is None
                                   else float(rad_to_deg(tracking_error))),
    }


def _stream_stoppable(output, trajectory, on_sample):
    """Stream with Ctrl-C (SIGINT) relayed to ``output.stop()`` on a helper thread (never from
    the handler: it may run inside the output's lock); a second Ctrl-C interrupts."""
    from cli.signal_relay import SignalRelay

    with SignalRelay({signal.SIGINT: output.stop}):
        return output.stream(trajectory, on_sample=on_sample)
