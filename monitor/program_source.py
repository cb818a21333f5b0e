"""The monitor's state from ``run``: the weld program's line and instruction, its motions.

``run --monitor`` wraps its run in :func:`watch_program`'s :class:`ProgramWatch`:
the run's callbacks (``hooks``: every sample delivered with its line, the
pause and resume sentences, the program's events) and the output's readings
(``observer``, beside the recording's) only keep the latest; a thread of its
own publishes at the channel's rate (a wait or a pause delivers no samples,
and the page must not go stale meanwhile), never holding up the stream. The
state has the keys ``replay`` publishes: the robot, the joints commanded and
read back, the planned TCP path of the whole program and the trace, the
activity (``loading`` until the first sample, ``moving``, ``paused``,
``stopped``, then ``idle``, ``stopped`` or ``error``), ``program`` (``name``,
``line`` "line N: the instruction (motion k of M)", ``line_number``,
``progress`` by samples), ``seam_offsets`` (the seam sensor's readings while a
tracked motion runs, :class:`monitor.readings.SeamOffsets`) and the run's messages.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

from monitor.readings import Observers, Readings, SeamOffsets
from monitor.snapshot import MAX_PATH_POINTS, StateSource, touch_rows
from programs.language.structure import listing_line, where

log = logging.getLogger(__name__)

TRACE_KEPT = 20000
INSTRUCTION_CHARS = 90  # of an instruction's text on the page
END_STATES = {"completed": ("idle", "info"), "checked": ("idle", "info"),
              "stopped": ("stopped", "warning")}


def _both(first, second):
    """One callback calling ``first`` (if any), then ``second``."""
    if first is None:
        return second

    def both(*args):
        first(*args)
        second(*args)
    return both


def _instructions(path: Path) -> dict[int, str]:
    """Each line's text, as the page shows it (the file was just read and planned)."""
    try:
        lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return {}
    texts = {}
    for number, text in enumerate(lines, start=1):
        shown = " ".join(text.split())
        if shown:
            texts[number] = shown if len(shown) <= INSTRUCTION_CHARS \
                else shown[:INSTRUCTION_CHARS - 3] + "..."
    return texts


class ProgramWatch:
    def __init__(self, publisher, model, plan, name: str, program_path, output: str,
                 output_text: str, control, clock=time.monotonic, program=None):
        self.source = StateSource(publisher, "cli", clock=clock)
        self.readings = Readings(output, model.n, clock)
        self.seam = SeamOffsets()  # the seam sensor's readings (track on), for the plot
        self.model, self.plan, self.name = model, plan, name
        self.program = program  # keys of an unrolled program named with their stacks
        self.output, self.output_text, self.control = output, output_text, control
        self._texts = _instructions(program_path)
        motions = plan.motions
        self._motion_of = {}  # line -> the first motion with samples of it (from 1)
        for k, motion in reversed(list(enumerate(motions, start=1))):
            self._motion_of.update(dict.fromkeys(np.unique(motion.lines).tolist(), k))
        self._motions = len(motions)
        self._total = max(sum(len(m.trajectory.q) for m in motions), 1)
        timeline, _ = plan.timeline(model)
        self._path_m = None
        if timeline is not None:
            step = max(1, len(timeline.q) // MAX_PATH_POINTS)
            self._path_m = model.fk(np.asarray(timeline.q)[::step])[:, :3, 3]
        start = plan.start_q if plan.start_q is not None else \
            (motions[0].trajectory.q[0] if motions else model.home)
        self._latest = (None, np.array(start, dtype=float))  # (line, q commanded)
        self._samples = 0
        self._outcome: tuple[str, str, float | None] | None = None  # (status, message, share)
        self._trace: deque[np.ndarray] = deque(maxlen=TRACE_KEPT)
        self._searched: list = []  # the run's search events (their touches)
        self._lock = threading.Lock()  # the messages, added and published from two threads
        self._done = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------ the run's callbacks
    def hooks(self, on_sample=None, say=None, on_event=None) -> dict:
        """``run_program``'s ``on_sample``, ``say`` and ``on_event``, each calling the one
        given (if any) and then this watch."""
        return {"on_sample": _both(on_sample, self.on_sample), "say": _both(say, self.say),
                "on_event": _both(on_event, self.on_event)}

    def observer(self, recorder) -> Observers:
        """The output's observer: the recorder's (None: no recording), the readings and the
        seam sensor's."""
        return Observers(recorder, self.readings, self.seam)

    def on_sample(self, line: int, q) -> None:
        self._latest = (line if line >= 0 else self._latest[0], np.array(q, dtype=float))
        self._samples += 1

    def say(self, text: str) -> None:
        with self._lock:
            self.source.say("warning" if text.lower().startswith("pause") else "info", text)

    def on_event(self, event, _started_ns=None) -> None:
        value = f"{event.value:g}" if isinstance(event.value, float) else str(event.value)
        name = "" if event.name in ("", event.kind) else f" {event.name}"
        self._latest = (event.line, self._latest[1])
        if event.kind == "search":
            self._searched.append(event)
        with self._lock:
            self.source.say("info", f"line {where(self.program, event.line)}: {event.kind}"
                            f"{name} {value}".strip())

    def ended(self, result):
        """The run's result (a RunResult, or the dict of a refusal before it moved),
        returned as it is; published when the watch closes."""
        if isinstance(result, dict):
            self._outcome = (result.get("status", "failed"), result.get("message", ""), None)
        else:
            self._outcome = (result.status.value, result.message, result.fraction)
        return result

    # ------------------------------------------------------------ publishing
    def __enter__(self):
        count = f"{self._motions} motion{'s' if self._motions != 1 else ''}"
        with self._lock:
            self.source.say("info", f"{self.name}: {count}, cycle time "
                            f"{self.plan.cycle_time_s:.2f} s, on the {self.output} output")
            for text in self.plan.warnings:
                self.source.say("warning", text)
        self._publish(force=True)
        self._thread = threading.Thread(target=self._tick, name="monitor", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, _type, exc, _traceback):
        self._done.set()
        if self._thread is not None:
            self._thread.join()
        if self._outcome is None:
            self._outcome = ("failed", f"the run ended: {exc.__class__.__name__}"
                             if exc is not None else "the run ended", None)
        status, message, _ = self._outcome
        level = END_STATES.get(status, ("error", "error"))[1]
        with self._lock:
            self.source.say(level, message or status)
        self._publish(force=True)
        self.source.publisher.close()
        return False

    def _tick(self) -> None:
        period = self.source.publisher.period_s
        while not self._done.wait(period):
            self._publish()

    def _activity(self) -> str:
        if self._outcome is not None:
            return END_STATES.get(self._outcome[0], ("error", "error"))[0]
        if self.control.stop_requested:
            return "stopped"
        if self.control.paused or self.control.pause_pending:
            return "paused"
        return "moving" if self._samples else "loading"

    def _publish(self, force: bool = False) -> None:
        """Never raises: the page is a monitor's, the run goes on regardless."""
        try:
            self._publish_state(force)
        except Exception:  # noqa: BLE001 - logged; the run matters more than its page
            log.warning("the monitor's state could not be published", exc_info=True)

    def _publish_state(self, force: bool) -> None:
        line, q = self._latest
        if self._outcome is not None and self._outcome[0] in ("completed", "checked") \
                and not self._samples and self.plan.motions:
            q = self.plan.motions[-1].trajectory.q[-1]  # checked on a virtual clock: its end
        self._trace.append(self.model.fk(q)[:3, 3])
        share = self._samples / self._total
        if self._outcome is not None and self._outcome[2] is not None:
            share = self._outcome[2]
        state = {"robot": self.model.name, "robot_name": self.model.name,
                 "output": self.output, "output_text": self.output_text,
                 **self.source.activity(self._activity()),
                 **self.source.kinematics(self.model, q), **self.readings.state(self.model, q),
                 "program": {"name": self.name, "line": self._line_text(line),
                             "line_number": listing_line(self.program, line),
                             "progress": round(min(share, 1.0), 4)},
                 "touches": touch_rows(self._searched), **self.seam.state()}
        with self._lock:
            self.source.publish(state, force=force, path_m=self._path_m, trace_m=self._trace)

    def _line_text(self, line: int | None) -> str:
        if line is None:
            return f"{self._motions} motions planned"
        text = (f"line {where(self.program, line)}: "
                f"{self._texts.get(listing_line(self.program, line), '')}").rstrip(": ")
        motion = self._motion_of.get(line)
        return text if motion is None else f"{text} (motion {motion} of {self._motions})"


class _NoWatch:
    """Without ``--monitor``: every hook is the caller's own, nothing is published."""

    def hooks(self, on_sample=None, say=None, on_event=None) -> dict:
        return {"on_sample": on_sample, "on_event": on_event,
                **({} if say is None else {"say": say})}

    def observer(self, recorder):
        return recorder

    def ended(self, result):
        return result

    def __enter__(self):
        return self

    def __exit__(self, *_):
        return False


NO_WATCH = _NoWatch()


def watch_program(args, model, plan, control, program=None):
    """``run``'s watch: a :class:`ProgramWatch` publishing to ``args.monitor``'s page (a
    monitor started if none serves it), else one that does nothing."""
    port = getattr(args, "monitor", None)
    if port is None:
        return NO_WATCH
    from monitor.launch import open_publisher

    mode = (getattr(args, "ros2_mode", None) or "controller") if args.output == "ros2" else None
    realtime = " in real time" if getattr(args, "realtime", False) else \
        " on a virtual clock" if args.output == "none" else ""
    text = f"{args.output}{f' ({mode} mode)' if mode else ''}{realtime}: {args.rate:g} Hz"
    return ProgramWatch(open_publisher(port), model, plan, f"run {Path(args.program).name}",
                        args.program, args.output, text, control, program=program)
