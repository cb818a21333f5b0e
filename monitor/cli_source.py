"""The monitor's state from a CLI motion (``replay``, ``step``; ``run``'s is
:mod:`.program_source`).

:func:`execute_monitored` is the one call a command makes in place of
:func:`cli.output_options.execute`: without ``--monitor`` it is that call;
with it the stream's samples are published (at most 30 a second, from the
stream's callback, never waiting) with the robot, the program, its
progress and the stream's timing, the joints the output reads back beside
them (:mod:`.readings`), and the outcome as the last message.
"""

from __future__ import annotations

import logging
import time
from collections import deque

import numpy as np

from cli.output_options import execute
from monitor.readings import Observers, Readings
from monitor.snapshot import MAX_PATH_POINTS, StateSource, path_row

log = logging.getLogger(__name__)

TRACE_KEPT = 20000  # TCP positions published so far (the page gets at most 400)


class MotionSource:
    def __init__(self, publisher, model, trajectory, program: str, output: str,
                 clock=time.monotonic, waypoints_m=None):
        self.source = StateSource(publisher, "cli", clock=clock)
        self.model, self.trajectory, self.program, self.output = model, trajectory, program, output
        self._clock = clock
        self._times = np.asarray(trajectory.times, dtype=float)
        # Each sample's lateness against its deadline. The deadlines are anchored on the
        # earliest sample seen (no sample is early, so an earlier one shows the anchor was
        # late) and re-anchored after a stall of more than one period, as the stream's
        # pacing does (outputs/streaming.py).
        self._lateness_s = np.full(len(self._times), np.nan)
        self._worst_recent_s = 0.0  # the worst lateness since the last state published
        self._period_s = 1.0 / float(trajectory.rate_hz)
        self._anchor: tuple[float, float] | None = None  # (clock, trajectory time)
        self._trace: deque[np.ndarray] = deque(maxlen=TRACE_KEPT)
        self._k = 0
        step = max(1, len(trajectory.q) // MAX_PATH_POINTS)
        self._path_m = model.fk(np.asarray(trajectory.q)[::step])[:, :3, 3]  # the planned TCP
        self._waypoints_m = waypoints_m  # (M, 3) the path file's rows [m], or None
        self.readings = Readings(output, model.n, clock)

    def on_sample(self, k: int, t: float, q) -> None:
        """The stream's callback; its lateness is taken before anything else is done."""
        now = self._clock()
        if self._anchor is None:
            self._anchor = (now, t)
        lateness = now - self._anchor[0] - (t - self._anchor[1])
        if lateness < 0.0 or lateness > self._period_s:  # the anchor itself was late; a stall
            self._anchor = (now, t)
        self._lateness_s[k] = max(lateness, 0.0)
        self._worst_recent_s = max(self._worst_recent_s, self._lateness_s[k])
        self._k = k
        if self.source.publisher.due():
            self._publish(q, "moving")

    def started(self) -> None:
        self.source.say("info", f"{self.program}: {len(self._times)} samples at "
                        f"{self.trajectory.rate_hz:g} Hz on the {self.output} output")
        self._publish(self.trajectory.q[0], "loading", force=True)  # the output opens

    def finished(self, execution: dict) -> None:
        status = execution.get("status", "")
        level = "info" if status in ("completed", "checked") else "error"
        self.source.say(level, execution.get("message", status))
        last = execution.get("last_q_deg")
        q = np.radians(last) if last is not None else self.trajectory.q[self._k]
        activity = {"completed": "idle", "checked": "idle", "stopped": "stopped"}.get(status,
                                                                                     "error")
        self._publish(q, activity, force=True)

    def lateness_p95_ms(self) -> float | None:
        seen = self._lateness_s[~np.isnan(self._lateness_s)]
        return None if len(seen) == 0 else float(np.percentile(seen, 95) * 1000.0)

    def _publish(self, q, activity: str, force: bool = False) -> None:
        """Never raises: the page is a monitor's, the motion it watches goes on regardless."""
        try:
            self._publish_state(q, activity, force)
        except Exception:  # noqa: BLE001 - logged; publishing stops being worth a stream
            log.warning("the monitor's state could not be published", exc_info=True)

    def _publish_state(self, q, activity: str, force: bool) -> None:
        tcp = self.model.fk(q)[:3, 3]
        self._trace.append(tcp)
        total = len(self._times)
        # In the stream's callback no pass over every sample: the p95 comes at the end,
        # the worst lateness since the last state meanwhile.
        moving = activity == "moving"
        p95 = None if moving else self.lateness_p95_ms()
        recent, self._worst_recent_s = self._worst_recent_s * 1000.0, 0.0
        state = {"robot": self.model.name, "robot_name": self.model.name,
                 "output": self.output, "output_text": f"{self.output}: "
                 f"{self.trajectory.rate_hz:g} Hz",
                 **self.source.activity(activity), **self.source.kinematics(self.model, q),
                 **self.readings.state(self.model, q),
                 "program": {"name": self.program, "line": self._line(tcp),
                             "progress": round((self._k + 1) / total, 4)},
                 "stream": {"samples": self._k + 1,
                            "lateness_p95_ms": None if p95 is None else round(p95, 4),
                            "lateness_recent_max_ms": round(recent, 4)}}
        self.source.publish(state, force=force, path_m=self._path_m, trace_m=self._trace)

    def _line(self, tcp_m) -> str:
        sample = f"sample {self._k + 1} of {len(self._times)}"
        row = path_row(self._waypoints_m, tcp_m)
        if row is None:
            return sample
        return f"row {row} of {len(self._waypoints_m)}, {sample}"


def _waypoint_positions(args, model):
    """The rows of ``replay``'s path file [m], read again (None for other commands)."""
    if getattr(args, "file", None) is None:
        return None
    from programs.weld_path import load_path_csv

    rows = load_path_csv(args.file, model)
    return np.array([row[:3, 3] if np.shape(row) == (4, 4) else row for row in rows])


def execute_monitored(args, model, trajectory, program: str, recorder=None) -> dict:
    """:func:`~cli.output_options.execute`, published to ``args.monitor``'s page if given."""
    port = getattr(args, "monitor", None)
    if port is None:
        return execute(args, model, trajectory, recorder=recorder)
    from monitor.launch import open_publisher

    publisher = open_publisher(port)
    watch = MotionSource(publisher, model, trajectory, program, args.output,
                         waypoints_m=_waypoint_positions(args, model))
    try:
        watch.started()
        execution = execute(args, model, trajectory, on_sample=watch.on_sample,
                            recorder=Observers(recorder, watch.readings))
        watch.finished(execution)
    finally:
        publisher.close()
    return execution
