"""``run`` and ``convert``: weld programs (``*.weld``) from the command line.

``run`` parses, resolves and plans the whole program first (the pre-check,
including the collision check against the output's scene); nothing moves
unless all of it passes, or ``--allow-partial`` runs the motions before the
first failing line. Exit 0 completed, 1 infeasible or stopped, 2 bad input.

While it runs (streaming on an output: sim, ros, or none with ``--realtime``)
the operator may pause, resume and stop it: typed on stdin (``p``, ``r``, ``s``,
each followed by Enter; not with ``--step``, which asks on stdin itself) or, for
scripts, with signals (SIGUSR1 pauses, SIGUSR2 resumes, SIGINT stops). A pause
stops the robot at once and holds it; resume regains where it stopped, then
plans and runs the rest from that line (:mod:`programs.resume`, as the window
does). Commands are typed only on a terminal: a stdin that is not one (a script's
loop, a pipe, a file) is never read, so a run leaves it to the script.
"""

from __future__ import annotations

import math
import re
import signal
import sys
from pathlib import Path

from cli.common import (
    EXIT_CANNOT,
    EXIT_OK,
    add_json_argument,
    check_written_files,
    finite_float,
    load_motion_robot,
    print_json,
    refuse_writing_over_inputs,
    whole_number,
)
from cli.output_options import add_output_argument, output_options, stop_fields
from cli.recording_option import check_record_target, finish_recording, recording
from errors import InputError
from motion.plan_checks import DEFAULT_RATE_HZ
from motion.speed_cap import OperatingMode
from programs.language.structure import listing_line, where

_INPUT = re.compile(r"([A-Za-z_][A-Za-z0-9_.-]*)=([01])\Z")


def register(subparsers) -> None:
    run = subparsers.add_parser("run", help="check and run a weld program (*.weld)")
    run.add_argument("program", metavar="PROGRAM.weld")
    run.add_argument("--robot", help="robot name in config/robots or a YAML file (default: the "
                                     "program's robot line, else er50)")
    run.add_argument("--cell", metavar="FILE", help="tools and work objects "
                                                   "(default: config/cell.yaml)")
    run.add_argument("--poses-file", metavar="PATH", help="named poses (default: "
                                                          "config/poses.json)")
    run.add_argument("--step", action="store_true",
                     help="ask on stdin before each instruction (Enter runs it, q stops)")
    run.add_argument("--from-line", type=whole_number, metavar="N",
                     help="start at the first instruction on or after line N")
    run.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                     help="a digital input's value, 0 or 1, for none and sim (repeatable)")
    run.add_argument("--start-joints", nargs="+", type=finite_float, metavar="DEG",
                     help="joints at the start [deg] (default: home)")
    run.add_argument("--rate", type=finite_float, default=DEFAULT_RATE_HZ, metavar="HZ",
                     help=f"trajectory sample rate [Hz] (default {DEFAULT_RATE_HZ:g})")
    run.add_argument("--override", type=finite_float, default=100.0, metavar="PCT",
                     help="speed override, 1 to 100 %% (default 100)")
    run.add_argument("--allow-partial", action="store_true",
                     help="run the motions before the first line that cannot be planned")
    add_output_argument(run)
    from monitor.launch import add_monitor_argument  # the option alone: no aiohttp

    add_monitor_argument(run)
    run.add_argument("--realtime", action="store_true",
                     help="none: play in real time (pausable) instead of on a virtual clock")
    run.add_argument("--trace", metavar="OUT.csv",
                     help="write every sample as the output delivered it (monotonic clock "
                          "[s], line, joints [deg]); needs sim, ros or none --realtime")
    run.add_argument("--export", metavar="OUT.csv", help="write the program's trajectory")
    run.add_argument("--plot", metavar="OUT.png", help="draw the program's joints against time")
    add_json_argument(run)
    run.set_defaults(handler=run_program_command)

    convert = subparsers.add_parser("convert", help="turn a seam CSV or a RAPID module "
                                                    "(*.mod) into a weld program")
    convert.add_argument("seam", metavar="SEAM.csv|MODULE.mod")
    convert.add_argument("--out", required=True, metavar="SEAM.weld")
    convert.add_argument("--robot", default="er50", help="robot the seam is for (default er50)")
    convert.add_argument("--speed", type=finite_float, default=None, metavar="MM_S",
                         help="TCP speed along the seam [mm/s] (default 20; CSV only)")
    from cli.rapid_convert import add_module_arguments

    add_module_arguments(convert)
    add_json_argument(convert)
    convert.set_defaults(handler=run_convert)


def parse_inputs(items) -> dict[str, int]:
    inputs = {}
    for item in items:
        match = _INPUT.match(item)
        if match is None:
            raise InputError(f"--input {item!r}: allowed NAME=0 or NAME=1")
        inputs[match.group(1)] = int(match.group(2))
    return inputs


def _check_inputs_read(inputs, instructions) -> None:
    """An --input no waitdi and no di() of the program reads is a typing error."""
    read = getattr(instructions, "inputs_read", None)
    unused = sorted(set(inputs) - set(read)) if read is not None else []
    if unused:
        raise InputError(f"--input {unused[0]}={inputs[unused[0]]}: no waitdi or di() of the "
                         f"program reads {unused[0]}; allowed the inputs it reads: "
                         f"{', '.join(sorted(read)) or 'none'}")


def _from_key(line, program):
    """The step key --from-line N plans from: N itself for a program keyed by its lines,
    else the first instruction run for a top-level line from N on (programs.language)."""
    if line is None or program.structure is None:
        return line
    return program.structure.key_for_line(line)


def _last_line(program) -> int:
    if program.structure is None:
        return max(program.lines, default=0)
    return max((o.top_line for o in program.structure.origins), default=0)


def run_program_command(args) -> int:
    from programs.syntax import read_program
    from programs.timeline import check_written_waits

    # the text's own bounds before the planner's modules and the robot are loaded: a
    # refusal costs seconds less and no toolbox
    inputs = parse_inputs(args.input)
    instructions = read_program(args.program, inputs)  # di(NAME) reads the inputs given
    _check_inputs_read(inputs, instructions)
    if args.from_line is None:  # (from a line on, the pre-check counts the waits it runs)
        check_written_waits(instructions, args.rate)  # hours of waits, before any sample

    from programs.cell import load_cell
    from programs.plan import plan_program
    from programs.pose_store import PoseStore
    from programs.resolve import program_robot, resolve
    from programs.slowdowns import slow_down_sentence

    # the includes are inputs too: no output may name one
    refuse_writing_over_inputs(args, [(path, "a file the program includes")
                                      for path in getattr(instructions, "files", ())])
    if args.realtime and args.output != "none":
        raise InputError(f"--realtime applies to --output none (--output {args.output} is "
                         "real time already)")
    if args.trace and args.output == "none" and not args.realtime:
        raise InputError("--trace needs an output that streams: --output sim or ros, "
                         "or --output none --realtime")
    check_written_files(args)
    options = output_options(args)
    check_record_target(args)
    cell = load_cell(args.cell)  # a file's problems before the robot is loaded, too
    robot = args.robot or program_robot(instructions) or "er50"
    model = load_motion_robot(robot)
    with recording(args, model, f"run {Path(args.program).name}") as recorder:
        store = PoseStore(args.poses_file) if args.poses_file else PoseStore()
        program = resolve(instructions, args.program, model, cell, store,
                          robot_arg=args.robot)
        from programs.touch import (
            check_sensing,
            contact_tool,
            correction_refused,
            search_tool,
            searches,
        )

        touching = bool(searches(program))
        if touching:  # before the robot moves: an output that cannot sense is refused
            check_sensing(program, args.output)
            if args.output == "sim":
                options = {**options, "tool": search_tool(program, cell)}
        refused = correction_refused(program, args.output)
        if refused is not None:
            raise InputError(refused[1])
        pressing_tool = contact_tool(program, cell)
        if args.output == "sim" and pressing_tool is not None and "tool" not in options:
            options = {**options, "tool": pressing_tool}  # the torch presses, beyond the sensor
        if args.step:  # one instruction a step: a blended corner becomes fine, as on a pendant
            from programs.resume import rest_of_program

            program = rest_of_program(program, fine=True)
        q_start = _start(model, args.start_joints)
        if not 1.0 <= args.override <= 100.0:
            raise InputError(f"--override {args.override:g} %: allowed 1 to 100 %")
        from_key = _from_key(args.from_line, program)
        if args.from_line is not None and (
                from_key is None or not any(s.line >= from_key for s in program.steps)):
            raise InputError(f"--from-line {args.from_line}: allowed a line up to the last "
                             f"instruction's, {_last_line(program)}")
        from programs.resume import starting_at

        program = starting_at(program, from_key)  # led by an unwoven approach
        plan = plan_program(model, program, q_start, args.rate, args.override / 100.0)
        trajectory, _ = plan.timeline(model)
        summary = {"status": plan.status.value, "message": plan.message,
                   "line": listing_line(program, plan.line),
                   "fraction": round(plan.fraction, 6), "duration_s": 0.0, "events": [],
                   "cycle_time_s": round(plan.cycle_time_s, 6),
                   "warnings": [_warning_fields(zone, program) for zone in plan.slow_zones]
                   + [{"kind": "schedule_stop", "line": listing_line(program, stop.line),
                       "move_line": listing_line(program, stop.move_line),
                       "zone_mm": round(stop.zone_mm, 3), "message": stop.message}
                      for stop in plan.schedule_stops]
                   + [_slow_down_fields(down, program) for down in plan.slow_downs]}
        for text in plan.warnings:  # before anything moves, whatever the output format
            print(f"warning: {text}", file=sys.stderr, flush=True)
        if trajectory is not None and args.export and not touching:  # else: as executed
            from programs.trajectory_csv import export_trajectory_csv

            partial = None if plan.ok else f"{plan.fraction * 100:.1f} % of the program"
            export_trajectory_csv(trajectory, Path(args.export), partial,
                                  plan.timeline_events, lambda key: listing_line(program, key))
        if trajectory is not None and args.plot:
            from programs.trajectory_plot import plot_trajectory

            plot_trajectory(trajectory, model, Path(args.plot), args.override / 100.0)
        summary["pauses"] = []
        if plan.ok or (args.allow_partial and plan.items):
            summary.update(_execute(args, model, plan, inputs, options, program, recorder,
                                    cell))
            if plan.slow_zones:  # the run's own sentence says the plan's warnings again
                lines = ", ".join(where(program, z.line) for z in plan.slow_zones)
                summary["message"] += (f" {len(plan.slow_zones)} zone(s) below half the "
                                       f"programmed speed (line(s) {lines}).")
            summary["message"] += slow_down_sentence(plan.slow_downs)
        if recorder is not None:
            if args.output == "none" and not args.realtime and trajectory is not None:
                recorder.on_plan(trajectory)  # checked, not executed: the plan is what there is
            summary["recording"] = finish_recording(recorder, {"output": args.output, **summary})
        return _report(args, summary, plan.ok)


def _execute(args, model, plan, inputs, options, program, recorder, cell) -> dict:
    from monitor.program_source import watch_program
    from programs.run_control import RunControl
    from programs.runner import RecordingIO, run_program

    io = RecordingIO(inputs=inputs)
    before = (lambda item: _ask(item, program)) if args.step else None
    control = RunControl()
    from programs.touch import searches

    executed = bool(args.export) and bool(searches(program))  # a search: the export as run
    trace = [] if args.trace or executed else None
    replan = _replanner(args, model)
    on_event = None if recorder is None else _event_recorder(recorder)
    traced_events = []
    if trace is not None:  # each event on the trace's clock, as it is kept
        on_event = _traced(traced_events, on_event)
    watch = watch_program(args, model, plan, control, program)  # --monitor's page, else inert
    with watch, _operator_commands(control, typed=not args.step):
        if args.output == "none" and not args.realtime:
            result = watch.ended(run_program(plan, model, None, io, before=before,
                                             control=control, program=program,
                                             replan=replan(None), mode=OperatingMode(args.mode),
                                             **watch.hooks(on_event=on_event)))
        else:
            result = watch.ended(_run_on_output(args, model, plan, io, options, before, control,
                                                program, replan, trace, recorder, on_event,
                                                watch, cell.sensors))
            if isinstance(result, dict):
                return result
    if args.trace:
        _write_trace(Path(args.trace), model, trace, traced_events, program)
    if executed:
        _write_executed(Path(args.export), model, trace, traced_events, program)
    events = [{"t_s": round(e.t_s, 6), "line": listing_line(program, e.line), "kind": e.kind,
               "name": e.name, "value": e.value, **({} if e.path_mm is None else
                                                    {"path_mm": round(e.path_mm, 6)})}
              for e in result.events]
    pauses = [{"line": listing_line(program, p.line), "t_s": round(p.t_s, 6),
               "held_s": round(p.held_s, 6),
               "regain_mm": round(p.regain_mm, 6),
               "stop": None if p.stop is None else stop_fields(p.stop)} for p in result.pauses]
    fields = {"duration_s": round(result.duration_s, 6), "events": events, "pauses": pauses,
              "fraction": round(result.fraction * plan.fraction, 6), "mode": args.mode}
    if result.stop is not None:
        fields["stop"] = stop_fields(result.stop)
    if not result.ok or plan.ok:  # a partial run that completed stays the plan's infeasible
        fields.update(status=result.status.value, message=result.message,
                      line=listing_line(program, result.line))
    return fields


def _replanner(args, model):
    """replan(scene, urdf) -> (program, point, q, fine) -> the rest of the program planned
    from a pause (every move fine when stepping)."""
    from programs.plan import plan_program, with_collision_check
    from programs.resume import rest_of_program
    from programs.touch import corrected_scene

    def with_scene(scene, urdf=None):
        def replan(program, point, q, fine=False):
            rest = plan_program(model, rest_of_program(program, point, fine), q, args.rate,
                                args.override / 100.0, point.line)
            # the parts as touch sensing found them (a program without a shift: the scene)
            return with_collision_check(model, rest, corrected_scene(scene, program), urdf)
        return replan
    return with_scene


class _operator_commands:
    """While a run executes: ``p``/``r``/``s`` + Enter on stdin (when ``typed``), SIGUSR1
    pause, SIGUSR2 resume, SIGINT stop (signals only in the main thread; a second SIGINT is
    Python's KeyboardInterrupt: :mod:`cli.signal_relay`)."""

    HELP = "while it runs: p Enter pauses, r Enter resumes, s Enter stops"

    def __init__(self, control, typed: bool):
        from cli.signal_relay import SignalRelay

        self.control, self.typed = control, typed
        self.relay = SignalRelay({signal.SIGUSR1: control.request_pause,
                                  signal.SIGUSR2: control.request_resume,
                                  signal.SIGINT: control.request_stop})

    def __enter__(self):
        import threading

        self.relay.__enter__()  # handlers only relay: the actions run on its thread
        if self.typed and _is_terminal(sys.stdin):  # a script's stdin is its own: signals
            threading.Thread(target=self._read, args=(sys.stdin,), daemon=True,
                             name="run commands").start()
        return self

    def __exit__(self, *exc):
        self.relay.__exit__(*exc)
        self.typed = False  # a line typed after the run is not a command of it
        return False

    def _read(self, stream) -> None:
        actions = {"p": self.control.request_pause, "r": self.control.request_resume,
                   "s": self.control.request_stop}
        try:
            for text in iter(stream.readline, ""):  # ends at end of file; a closed one raises
                if not self.typed:
                    return
                word = text.strip().lower()
                if word in actions:
                    actions[word]()
                elif word:
                    print(f"{word[:20]!r}: {self.HELP}", file=sys.stderr, flush=True)
        except (OSError, ValueError, UnicodeDecodeError):
            return


def _is_terminal(stream) -> bool:
    try:
        return stream is not None and stream.isatty()
    except (OSError, ValueError):  # closed
        return False


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _traced(traced_events, on_event):
    import time

    def traced(event, started_ns) -> None:
        traced_events.append((time.monotonic(), event))
        if on_event is not None:
            on_event(event, started_ns)

    return traced


def _write_trace(path, model, trace, events=(), program=None) -> None:
    from atomic_file import write_text_atomically
    from programs.trajectory_csv import event_line
    from units import rad_to_deg

    header = ",".join(["monotonic_s", "line", *(f"{n}_deg" for n in model.joint_names)])
    rows = [",".join([f"{t:.6f}", str(line), *(f"{v:.6f}" for v in rad_to_deg(q))])
            for t, line, q in trace]
    notes = "".join(event_line("monotonic_s", t, listing_line(program, e.line), e.kind, e.name,
                               e.value, e.path_mm) for t, e in events)
    write_text_atomically(path, "\n".join([header, *rows]) + "\n" + notes)


def _write_executed(path, model, trace, events=(), program=None) -> None:
    """``--export`` of a program with searches: the samples as delivered (the searches
    stopped at their touches, the rest planned from there), ``t_s`` from the first, and the
    events kept on the same clock (programs.trajectory_csv's format)."""
    from atomic_file import write_text_atomically
    from programs.trajectory_csv import event_line
    from units import rad_to_deg

    start = trace[0][0] if trace else 0.0
    rows = [",".join(["t_s", *(f"{n}_deg" for n in model.joint_names)])]
    rows += [",".join([f"{t - start:.6f}", *(f"{v:.9f}" for v in rad_to_deg(q))])
             for t, _line, q in trace]
    text = "\n".join(rows) + "\n"
    text += "".join(event_line("t_s", t - start, listing_line(program, e.line), e.kind, e.name,
                               e.value, e.path_mm) for t, e in events)
    write_text_atomically(path, text)


def _warning_fields(zone, program=None) -> dict:
    return {"kind": "slow_zone", "line": listing_line(program, zone.line),
            "zone_mm": round(zone.zone_mm, 3),
            "programmed_mm_s": round(zone.programmed_mm_s, 3),
            "lowest_mm_s": round(zone.lowest_mm_s, 3), "share": round(zone.share, 4),
            "zone_for_half_mm": None if zone.zone_for_half_mm is None
            else round(zone.zone_for_half_mm, 3),
            "speed_for_zone_mm_s": None if zone.speed_for_zone_mm_s is None
            else round(zone.speed_for_zone_mm_s, 3),
            "message": zone.message}


def _slow_down_fields(down, program=None) -> dict:
    return {"kind": "slow_down", "line": listing_line(program, down.line),
            "start_mm": round(down.start_mm, 3),
            "length_mm": round(down.length_mm, 3),
            "programmed_mm_s": round(down.programmed_mm_s, 3),
            "lowest_mm_s": round(down.lowest_mm_s, 3), "share": round(down.share, 4),
            "cause": down.cause.value, "joint": down.joint,
            "limit_share": round(down.limit_share, 4),
            "singularity": down.singularity_kind,
            "condition_number": round(down.condition_number, 1)
            if math.isfinite(down.condition_number) else None,
            "message": down.message}


def _event_recorder(recorder):
    """Each program event into the recording, at its time in the run (from its start)."""

    def on_event(event, started_ns: int) -> None:
        value = f"{event.value:g}" if isinstance(event.value, float) else str(event.value)
        recorder.on_event("info", f"line {event.line}: {event.kind} {event.name} {value}".strip(),
                          "program", {"line": event.line, "kind": event.kind,
                                      "name": event.name or event.kind, "value": event.value,
                                      "t_s": round(event.t_s, 6),
                                      **_found_field(event)},
                          stamp_ns=started_ns + int(event.t_s * 1e9))

    return on_event


def _found_field(event) -> dict:
    """A search's touch for the recording (its /touch/found point, world [m]), or nothing."""
    return {} if event.found_m is None else {"found_m": list(event.found_m)}


def _run_on_output(args, model, plan, io, options, before, control, program, replan, trace,
                   recorder=None, on_event=None, watch=None, sensors=None):
    import time

    from monitor.program_source import NO_WATCH
    from outputs import OutputError, make_output
    from programs.runner import run_program

    watch = NO_WATCH if watch is None else watch
    output = make_output(args.output, model, **options)
    output.observe(watch.observer(recorder))
    if args.output in ("ros", "ros2") and program is not None:
        from programs.ros_io import check_topic_names

        check_topic_names(program)
    if args.output == "ros":
        from programs.ros_io import RosIO

        io = RosIO(io.inputs)
    elif args.output == "ros2":  # the same topics, from a ROS 2 node of their own
        from programs.ros2_io import Ros2IO

        io = Ros2IO(io.inputs)
    nominal = None
    try:
        from programs.plan import with_collision_check

        checked = with_collision_check(model, plan, output.scene, output.urdf_path)
        if not checked.ok:
            return {"status": checked.status.value, "message": checked.message,
                    "line": checked.line}
        touch, nominal = _touch_sensor(args, model, output, io, program)
        if nominal is not None:
            from programs.touch import unmet_search

            unmet = unmet_search(plan, nominal, program)
            if unmet is not None:
                line, message = unmet
                return {"status": "infeasible", "message": message,
                        "line": listing_line(program, line)}
        try:
            output.open(start_q=plan.start_q)
        except OutputError as exc:
            return {"status": "failed", "message": str(exc), "line": None}

        def on_sample(line, q):
            trace.append((time.monotonic(), line, q.copy()))

        # said once the robot is about to move (a script waits for it before signalling)
        print(f"running {Path(args.program).name} on {args.output}: {_operator_commands.HELP}"
              " (or SIGUSR1 pause, SIGUSR2 resume, Ctrl-C stop)", file=sys.stderr, flush=True)
        return run_program(plan, model, output, io, before=before, control=control,
                           program=program, replan=replan(output.scene, output.urdf_path),
                           mode=OperatingMode(args.mode), touch=touch,
                           sensors=sensors,
                           **watch.hooks(on_sample=None if trace is None else on_sample,
                                         say=_say, on_event=on_event))
    finally:
        if nominal is not None:
            nominal.close()
        output.close()
        if hasattr(io, "close"):
            io.close()


def _touch_sensor(args, model, output, io, program):
    """(the searches' sensor, its nominal model) on this output, or (None, None) without a
    search: sim's contact points, ros/ros2's di= input (programs.touch)."""
    from programs.touch import InputTouch, NominalTouch, SimTouch, search_tool, searches

    if program is None or not searches(program):
        return None, None
    if args.output == "sim":
        nominal = NominalTouch(model, output.scene, output.urdf_path)
        return SimTouch(model, output, nominal), nominal
    from outputs.pybullet.urdf_source import urdf_for
    from programs.cell import load_cell

    torch = urdf_for(model, None, search_tool(program, load_cell(args.cell))).path
    nominal = NominalTouch(model, output.scene, torch)
    return InputTouch(model, output, io, nominal), nominal


def _ask(item, program=None) -> bool:
    from programs.plan import TimedEvent

    line = item.event.line if isinstance(item, TimedEvent) else int(item.lines[0])
    print(f"line {where(program, line)}: Enter runs it, q stops", file=sys.stderr, flush=True)
    answer = sys.stdin.readline()
    return bool(answer) and answer.strip().lower() != "q"


def _report(args, summary, planned_ok) -> int:
    if args.json:
        print_json(summary)
    else:
        print(summary["message"])
        print(f"cycle time {summary['cycle_time_s']:.2f} s, ran {summary['duration_s']:.2f} s")
        for event in summary["events"]:
            along = f" at {event['path_mm']:.1f} mm" if "path_mm" in event else ""
            print(f"  {event['t_s']:8.2f} s  line {event['line']:4d}  {event['kind']} "
                  f"{event['name']} {event['value']}{along}")
        for pause in summary.get("pauses", []):
            print(f"  paused at {pause['t_s']:.2f} s for {pause['held_s']:.2f} s, went on "
                  f"from line {pause['line']} (regained {pause['regain_mm']:.1f} mm)")
        zones = [w for w in summary["warnings"] if w["kind"] == "slow_zone"]
        if zones:
            lines = ", ".join(str(w["line"]) for w in zones)
            print(f"warnings: {len(zones)} zone(s) below half the programmed "
                  f"speed, at line(s) {lines} (said before the run)")
        downs = [w for w in summary["warnings"] if w["kind"] == "slow_down"]
        if downs:
            print(f"warnings: {len(downs)} slow-down(s) below 80 % of the programmed speed:")
            for down in downs:
                print(f"  {down['message']}")
    return EXIT_OK if summary["status"] == "completed" and planned_ok else EXIT_CANNOT


def _start(model, values):
    from units import deg_to_rad

    if values is None:
        return model.home.copy()
    if len(values) != model.n:
        raise InputError(f"--start-joints: {model.name} needs {model.n} values [deg], "
                         f"got {len(values)}")
    return deg_to_rad(values)


def run_convert(args) -> int:
    from cli.rapid_convert import check_seam_arguments, run_module_convert
    from programs.convert import seam_to_program
    from programs.rapid.importer import is_module

    if is_module(args.seam):
        return run_module_convert(args)
    check_seam_arguments(args)
    model = load_motion_robot(args.robot)
    conversion = seam_to_program(Path(args.seam), model, args.robot, args.speed)
    if not conversion.ok:  # only what run accepts is written
        print(f"cannot convert {args.seam}: {conversion.message}; nothing written",
              file=sys.stderr)
        return EXIT_CANNOT
    text = conversion.text
    from atomic_file import write_text_atomically

    write_text_atomically(Path(args.out), text)
    summary = {"status": "ok", "out": args.out, "lines": text.count("\n")}
    if args.json:
        print_json(summary)
    else:
        print(f"wrote {args.out} ({summary['lines']} lines)")
    return EXIT_OK
