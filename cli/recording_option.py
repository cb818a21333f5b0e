"""``--record FILE.mcap`` for every command that executes motion (replay, step, run).

The target is checked before anything is planned (:func:`check_record_target`)
and the file created right after the robot is loaded (:func:`recording`), so a
path that cannot be written is one line and exit 2 before anything moves. The
recording goes to a temporary file beside the target until the first sample is
sent (or the command ends): a command that fails before any motion (bad input,
exit 2) removes it and leaves the target, even one of our recordings it was to
replace, as it was; one that fails after motion keeps the recording, with its
error as the run's status. The recording
gets the plan, every sample sent, what the output reads back, the events and
the run's status (:mod:`recording.recorder`); the summary gets its result.
"""

from __future__ import annotations

import contextlib

from errors import ControllerError


def add_record_argument(parser) -> None:
    parser.add_argument("--record", metavar="FILE.mcap",
                        help="record the executed motion (ROS 2 messages in MCAP, for "
                             "Lichtblick, Foxglove or rosbags): a new file, or one of our own "
                             "recordings to replace")


def check_record_target(args) -> None:
    """OutputFileError (exit 2) for a --record path that may not be written; writes nothing."""
    if getattr(args, "record", None):
        from recording.files import check_target

        check_target(args.record)


@contextlib.contextmanager
def recording(args, model, label: str):
    """The Recorder for ``--record`` (None without it), created now; discarded when the
    command fails before any sample was sent, closed (with what is known) otherwise."""
    if not getattr(args, "record", None):
        yield None
        return
    from recording.recorder import Recorder

    recorder = Recorder(args.record, model.spec, output=args.output, label=label)
    try:
        yield recorder
    except BaseException as exc:
        if not recorder.commanded:  # nothing moved: the target stays as it was
            recorder.discard()
        elif isinstance(exc, ControllerError):
            recorder.close("failed", str(exc))
        else:
            recorder.close("failed", "the command ended with an error")
        raise
    else:
        recorder.close()


def finish_recording(recorder, execution: dict) -> dict:
    """The run's status into the recording, the file finished; its result for the summary."""
    fields = {key: execution[key] for key in ("output", "samples_sent") if key in execution}
    return recorder.close(execution.get("status", "unknown"), execution.get("message", ""),
                          fields).as_dict()
