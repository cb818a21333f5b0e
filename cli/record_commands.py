"""``record show`` and ``record repair``: what a recording holds; a cut-off one made whole.

``show`` is read-only: exit 0 for a complete recording, 1 for one cut off or
damaged (summarised up to its last complete chunk), 2 for a file that is not
MCAP or declares more than a recording may hold (:mod:`recording.bounds`).
``repair`` writes a new file with every complete message (exit 0), or refuses
in one line (exit 2): an output that exists, an input that is not MCAP.
"""

from __future__ import annotations

from cli.common import EXIT_CANNOT, EXIT_OK, add_json_argument, print_json


def register(subparsers) -> None:
    record = subparsers.add_parser("record", help="recordings of executed motions (MCAP)")
    actions = record.add_subparsers(dest="action", required=True, parser_class=type(record))
    show = actions.add_parser("show", help="summarise a recording: robot, duration, channels, "
                                           "the run's status, events")
    show.add_argument("file", metavar="FILE.mcap")
    add_json_argument(show)
    show.set_defaults(handler=run_show)
    repair = actions.add_parser("repair", help="rewrite a recording cut short (a kill, a full "
                                               "disk) as a complete file every reader opens")
    repair.add_argument("file", metavar="FILE.mcap")
    repair.add_argument("--out", metavar="FIXED.mcap",
                        help="the new file (default FILE.repaired.mcap; never an existing one)")
    add_json_argument(repair)
    repair.set_defaults(handler=run_repair)


def run_show(args) -> int:
    from recording.summary import RecordingState, summarise

    summary = summarise(args.file)
    if args.json:
        print_json(summary.as_dict())
    else:
        _print(summary)
    return EXIT_OK if summary.state is RecordingState.COMPLETE else EXIT_CANNOT


def run_repair(args) -> int:
    from recording.repair import repair

    result = repair(args.file, args.out)
    if args.json:
        print_json(result.as_dict())
    else:
        print(result.message)
    return EXIT_OK


def _print(summary) -> None:
    print(summary.message)
    if not summary.ours:
        print("(not made by this controller: no er50_recording metadata)")
    print(f"robot {summary.robot or '?'}, output {summary.output or '?'}"
          + (f", {summary.label}" if summary.label else ""))
    print(f"run: {summary.run_status or 'not recorded'}"
          + (f": {summary.run_message}" if summary.run_message else ""))
    for channel in summary.channels:
        print(f"  {channel.topic:<22} {channel.type:<40} {channel.messages:8d}")
    if summary.events:
        print("events:")
    for event in summary.events:
        print(f"  {event['t_s']:9.3f} s  {event['kind']:<8} {event['name']:<12} {event['text']}")
    if summary.events_not_listed:
        print(f"  ... and {summary.events_not_listed} more")
