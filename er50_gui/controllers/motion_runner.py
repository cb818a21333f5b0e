"""The robot, its output and every motion: load, plan, stream, stop, and the joints held now.

No tkinter here. Work that takes time (loading a robot, opening an output,
planning, streaming) runs on one worker thread (:mod:`.jobs`); the window
calls :meth:`MotionRunner.poll` from its periodic tick, which takes the
worker's events and never blocks. Only the worker opens, streams on and closes
the output; the window's thread calls only what the Output contract makes
thread-safe and non-blocking: ``stop()``, ``prepare()`` and ``status()``.

Every output, ``none`` (a preview: checked and paced, sent nowhere) included,
streams against the runner's injected clock and sleep, so a test drives time
by hand and the window animates the robot in real time.

A motion's ``on_finish`` runs in :meth:`poll` once the worker is free, so it
may start the next motion at once (a regain followed by the rest of a path,
jog presses merged into one motion). A Stop pressed while a motion ran, or after
it ended but before its ``on_finish`` ran, still counts: no motion starts
from that ``on_finish``.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from er50_gui.controllers.deadman import Deadman
from er50_gui.controllers.jobs import JobDone, JobFailed, JobRunner
from er50_gui.controllers.operator_log import Level, OperatorLog
from errors import ControllerError
from motion.speed_cap import T1_JOINT_SHARE, T1_TCP_SPEED_M_S, OperatingMode, cap_speed
from motion.stopping import StopKind, StopReport
from outputs.interface import MotionOutput
from units import m_to_mm

log = logging.getLogger(__name__)

PREVIEW_OUTPUT = "none"
DEFAULT_OUTPUT = "sim"
HARDWARE_OUTPUTS = ("ros", "ros2")  # they drive a robot: the window starts them in T1
ENABLING_KEY = "F12"  # held, it enables automatic motions in T1 and T2
ENABLING_HOLD = "the enabling key"  # its name in the deadman's words
TRACE_LENGTH = 20000  # TCP trace points kept for the 3D view
STATUS_EVERY_SAMPLES = 10  # the worker reads the output status this often while streaming


class Activity(enum.Enum):
    LOADING = "loading"  # robot or output being prepared
    IDLE = "idle"
    PLANNING = "planning"
    MOVING = "moving"


class MotionStatus(enum.Enum):
    COMPLETED = "completed"
    STOPPED = "stopped"
    REJECTED = "rejected"  # planning or the output refused it; nothing or part moved
    FAILED = "failed"


@dataclass(frozen=True)
class MotionOutcome:
    label: str  # "MoveJ", "jog joint_2 +", "replay path", ...
    status: MotionStatus
    message: str
    samples_done: int  # the plan's samples passed (up to where the robot came to rest)
    trajectory: object | None  # the planned trajectory_planner.Trajectory
    delivered_q: np.ndarray | None = None  # (M, n) [rad] every sample sent, a stop's too
    delivered_tcp: np.ndarray | None = None  # (M, 3) [m] their TCP positions
    stop: StopReport | None = None  # how a stop along the path came to rest

    @property
    def executed(self):
        """What was delivered, as a trajectory (None when nothing was): the plan's samples up
        to a stop and the samples that brought the robot to rest along the path."""
        from motion.trajectory import Trajectory, central_velocities

        trajectory, q = self.trajectory, self.delivered_q
        if trajectory is None or q is None or len(q) == 0:
            return None
        dt = 1.0 / trajectory.rate_hz
        return Trajectory(np.arange(len(q)) * dt, q, central_velocities(q, dt),
                          trajectory.joint_names, trajectory.rate_hz, self.delivered_tcp)


# Events posted by the worker thread.
@dataclass(frozen=True)
class _RobotLoaded:
    choice: str
    model: object
    output: object | None
    output_name: str


@dataclass(frozen=True)
class _OutputReady:
    output: object | None
    output_name: str


@dataclass(frozen=True)
class _Planned:
    run_id: int
    plan: object  # PlanResult


@dataclass(frozen=True)
class _Sample:
    run_id: int
    index: int
    q: np.ndarray


@dataclass(frozen=True)
class _OutputStatus:
    status: object  # OutputStatus


@dataclass(frozen=True)
class _Say:
    level: Level
    text: str


@dataclass(frozen=True)
class _TaskDone:
    value: object
    on_done: Callable[[object], None]
    plan_of: Callable[[object], object] | None


@dataclass(frozen=True)
class _Then:
    """Run ``callback()`` once the worker is free (after the job that posted it)."""

    callback: Callable[[], None]


@dataclass(frozen=True)
class _Reading:
    run_id: int
    reading: object  # what a steered motion reports beside its joints


@dataclass(frozen=True)
class _Steered:
    run_id: int
    status: MotionStatus
    message: str


@dataclass(frozen=True)
class _Streamed:
    run_id: int
    result: object | None  # StreamResult; None when stopped before the stream began


@dataclass
class _Run:
    """The motion in progress."""

    run_id: int
    label: str
    on_finish: Callable[[MotionOutcome], None] | None
    trajectory: object | None = None
    samples_done: int = 0
    accept_partial: bool = False
    stop_requested: bool = False
    stopped_as: str = "stopped"  # how the operator hears of a stop: "stopped", "paused"
    stops_before: int = 0  # the runner's stop count when it began
    finished: bool = False
    automatic: bool = True  # not a jog: hold-to-run in T1 and T2
    senses: bool = False  # a touch search: the output stops it at the wire's touch
    touched: bool = False  # stopped by stop_at_touch (the search's input, ros/ros2)
    watched: bool = False  # held to run (T1/T2, a held jog, guiding): the deadman watches
    stalled_s: float | None = None  # the worker stopped it: the window was gone this long
    expired: bool = False  # its holds were released for a stall
    steered: bool = False  # run_steered's (guiding): its output's child watches the beat
    release_kind: StopKind = StopKind.STOP  # how its release stops it
    delivered_q: list = field(default_factory=list)  # every sample delivered [rad]
    delivered_tcp: list = field(default_factory=list)  # and its TCP position [m]
    stop: StopReport | None = None  # the output's report of a stop along the path
    on_reading: Callable[[object], None] | None = None  # a steered motion's readings


def _within_the_cap(model, result, mode: OperatingMode):
    """The plan with its trajectory within the mode's speed cap, and the sentence that says
    how much slower it plays (None: as planned)."""
    if result is None or result.trajectory is None:
        return result, None
    capped = cap_speed(model, result.trajectory, mode)
    if not capped.capped:
        return result, None
    return dataclasses.replace(result, trajectory=capped.trajectory), (
        f"{mode.title}: takes {capped.slowdown:.2f}x as long (the TCP at most "
        f"{m_to_mm(T1_TCP_SPEED_M_S):.0f} mm/s, each joint at most "
        f"{T1_JOINT_SHARE:.0%} of its speed).")


class IsolatedOutputs:
    """The window's outputs, each in its own process: the window's drawing holds this
    interpreter's lock. ``start`` begins the process from the robot file alone, so its
    start-up overlaps the toolbox's import; ``__call__`` gives it the model."""

    def start(self, name, spec, **options):
        from outputs.process_output import ProcessOutput

        return ProcessOutput.for_spec(name, spec, **options)

    def __call__(self, name, model, started=None, **options):
        if started is not None:  # its options were given at its start
            started.attach(model)
            return started
        from outputs import make_output

        return make_output(name, model, isolated=True, **options)


default_make_output = IsolatedOutputs()


def output_names() -> tuple[str, ...]:
    """The outputs an operator can choose; ``none`` previews without sending anything."""
    from outputs import OUTPUT_NAMES

    return tuple(OUTPUT_NAMES)


class MotionRunner:
    """The robot model, the output, the held joints and the motion in progress."""

    def __init__(self, log: OperatorLog, robot: str = "er50", output: str = DEFAULT_OUTPUT, *,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep,
                 make_output: Callable[[str, object], object] = default_make_output,
                 scene=None, sim_pace: str = "real"):
        self.log = log
        # The outputs' scene (a file, as --scene gives it; None: their default) and the cell
        # tool the sim's robot carries (flange -> TCP (4, 4) [m], its torch and wire tip:
        # carry_tool), both given to the output as it opens.
        self.scene, self.tool = scene, None
        # the sim's pace (outputs.streaming.Pace): "fast" streams as fast as it computes
        self.sim_pace = sim_pace
        self._clock = clock
        self._sleep = sleep
        self._make_output = make_output
        self._jobs = JobRunner()
        self.robot_choice = str(robot)
        self.output_name = output
        # The operating mode: T1 on outputs that drive hardware, Auto on the others.
        self.mode = OperatingMode.T1 if output in HARDWARE_OUTPUTS else OperatingMode.AUTO
        self.enabled = False  # the enabling key or button is held (hold-to-run)
        self.on_release: Callable[[], None] | None = None  # what a released hold stops
        # The stop a release makes of the motion starting now (read as it starts, in the
        # loop; the streaming worker makes the same stop when the heartbeat stops).
        self.release_kind: Callable[[], StopKind] = lambda: StopKind.STOP
        # Called in the worker as it stops a held stream for the heartbeat, before the stop
        # (thread-safe work only: a program's arc put out at once, as a release does).
        self.on_stalled: Callable[[], None] | None = None
        self.deadman = Deadman(log, clock)  # every hold-to-run control's heartbeat
        self.output: MotionOutput | None = None
        self.output_status = None
        self.model = None
        self.q: np.ndarray | None = None  # the joints held now [rad] (as commanded)
        self.last_trajectory = None  # the last planned trajectory (plots, export)
        self.planned_path: np.ndarray | None = None  # (N, 3) [m] TCP of the last plan
        self._tcp_offset = np.zeros(3)  # the plan's TCP in the model's TCP frame [m]
        self.trace: list[np.ndarray] = []  # TCP positions [m] of the motion so far
        self.revision = 0  # bumps on every change the window should re-render
        self.trace_revision = 0
        self.robot_listeners: list[Callable[[object], None]] = []  # called with a new model
        self.motion_listeners: list[Callable[[MotionOutcome], None]] = []  # every motion's end
        self.output_listeners: list[Callable[[object], None]] = []  # a new output is in use
        self._activity = Activity.LOADING
        self._run: _Run | None = None
        self._run_ids = 0
        self._finished: list[tuple[Callable[[MotionOutcome], None], MotionOutcome, int]] = []
        self._stops = 0  # every stop() counts, with or without a motion running
        self._following_a_stop = False  # an on_finish runs after a Stop: it starts nothing
        self._closed = False

    # ------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Load the robot and open the output in the worker thread."""
        self._load(self.robot_choice, self.output_name)

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop any motion, wait for the worker, close the output."""
        if self._closed:
            return
        self._closed = True
        self.stop()
        self._jobs.join(timeout_s)
        for event in self._jobs.drain():  # an output opened by a job nobody took
            if isinstance(event, _RobotLoaded | _OutputReady) and event.output is not None:
                _close_quietly(event.output)
        _close_quietly(self.output)
        self.output = None

    def wait_idle(self, timeout_s: float = 30.0) -> bool:
        """Run the worker's jobs (and the motions they chain) to their end (scripts, tests)."""
        deadline = time.monotonic() + timeout_s
        while True:
            done = self._jobs.join(max(deadline - time.monotonic(), 0.0))
            self.poll()
            if not self._jobs.busy:
                return True
            if not done and time.monotonic() >= deadline:
                return False

    @property
    def activity(self) -> Activity:
        return self._activity

    @property
    def ready(self) -> bool:
        return self.model is not None and self._activity is Activity.IDLE

    @property
    def moving(self) -> bool:
        return self._run is not None and not self._run.finished

    @property
    def busy(self) -> bool:
        """Moving, or the worker is loading, planning or checking."""
        return self.moving or self._jobs.busy

    @property
    def samples_passed(self) -> int | None:
        """The running trajectory's samples passed so far (None when nothing streams)."""
        run = self._run
        if run is None or run.finished or run.trajectory is None:
            return None
        return run.samples_done

    @property
    def progress(self) -> float | None:
        """0..1 of the running trajectory, None when nothing streams."""
        run = self._run
        if run is None or run.finished or run.trajectory is None:
            return None
        return run.samples_done / max(len(run.trajectory), 1)

    @property
    def running_label(self) -> str | None:
        return None if not self.moving else self._run.label

    # ------------------------------------------------------------ robot and output
    def choose_robot(self, name_or_path: str) -> bool:
        """Switch to another robot (``er50``, ``leg`` or a YAML path); False if busy."""
        if not self.idle_or_refuse("switch robots"):
            return False
        self._load(str(name_or_path), self.output_name)
        return True

    def set_mode(self, mode: OperatingMode) -> bool:
        """The operating mode (the pendant's key switch): changed only while nothing moves."""
        if mode is self.mode:
            return True
        if self.moving:
            self.log.say(Level.ERROR, f"Cannot switch to {mode.title} while moving: wait or "
                         "press Stop.")
            return False
        self.mode = mode
        self.log.say(Level.INFO, f"Mode {mode.title}.")
        self.revision += 1
        return True

    def enable(self, held: bool) -> None:
        """The enabling key or button pressed (True) or released: in T1 and T2 an automatic
        motion runs only while it is held; a release tells ``on_release`` (which stops it,
        or pauses the program or replay it belongs to, between its motions too). A jog is
        steered by its own key: a release leaves it alone."""
        self.enabled = bool(held)
        if held:
            self.deadman.hold(ENABLING_HOLD, lambda: self.enable(False))
        else:
            self.deadman.let_go(ENABLING_HOLD)
        run = self._run
        jogging = run is not None and not run.finished and not run.automatic
        if not held and self.mode.hold_to_run and not jogging and self.on_release is not None:
            self.on_release()

    def choose_output(self, name: str) -> bool:
        if not self.idle_or_refuse("change the output"):
            return False
        if name == self.output_name and self.output is not None:
            return True
        if name in HARDWARE_OUTPUTS and self.mode is OperatingMode.AUTO:
            self.mode = OperatingMode.T1  # hardware is first moved at reduced speed
            self.log.say(Level.INFO, f"Mode {self.mode.title}: the {name} output drives a "
                         "robot.")
        model, old = self.model, self.output
        start = self.q.copy()  # the new output starts where the robot is held now
        self._activity = Activity.LOADING
        self.log.say(Level.INFO, f"Opening the output {name}...")

        def work(post):
            _close_quietly(old)
            post(_OutputReady(*self._open_output(name, model, post, start)))

        self.output = None
        self._jobs.start("output", work)
        return True

    def _load(self, robot: str, output_name: str) -> None:
        """Load in the worker; the old robot and output stay until the new robot is loaded."""
        old = self.output
        self.tool = None  # a new robot carries no torch until a program's search needs it
        self._activity = Activity.LOADING
        self.log.say(Level.INFO, f"Loading the robot {robot}...")

        def work(post):
            from kinematics.spec import load_spec

            spec = load_spec(robot)  # a bad file is said before anything starts
            started = None
            if hasattr(self._make_output, "start") and output_name != PREVIEW_OUTPUT:
                started = self._make_output.start(output_name, spec,  # beside the import
                                                  **self._options(output_name))
            try:
                from robot_model import RobotModel

                # FK by numpy and a closed form's IK in its C export: the window imports
                # neither the toolbox nor, until a path is tracked, numba.
                model = RobotModel(spec, toolbox=False, ik_in_c=True)
            except BaseException:
                _close_quietly(started)
                raise
            _close_quietly(old)
            post(_RobotLoaded(robot, model, *self._open_output(output_name, model, post,
                                                               model.home, started)))

        self._jobs.start("robot", work)

    def _open_output(self, name, model, post, start_q, started=None):
        """Runs in the worker: (the output opened at start_q, its name); ``none`` if that fails.

        A new robot starts at home; an output opened for the current robot starts where the
        robot is held. Outputs refuse any trajectory that does not start there. ``started``:
        the output's process, begun by the factory's ``start`` before the model was built.
        """
        options = {} if started is not None else self._options(name)
        try:
            output = (self._make_output(name, model, **options) if started is None
                      else self._make_output(name, model, started))
            output.open(start_q=start_q)
            return output, name
        except ControllerError as exc:
            if name == PREVIEW_OUTPUT:
                raise
            post(_Say(Level.WARNING, f"The output {name} cannot be opened ({exc}); "
                      "using none instead (preview only, nothing is sent)."))
            return self._open_output(PREVIEW_OUTPUT, model, post, start_q)

    def _options(self, name) -> dict:
        """The output's options: the scene for every output, the tool and the pace (when not
        real time) for the sim's robot."""
        options = {} if self.scene is None else {"scene": self.scene}
        if name == "sim" and self.tool is not None:
            options["tool"] = self.tool
        if name == "sim" and self.sim_pace != "real":
            options["pace"] = self.sim_pace
        return options

    def carry_tool(self, tool, on_ready: Callable[[], None]) -> bool:
        """The sim's robot carries the cell tool ``tool`` (flange -> TCP (4, 4) [m]: its
        torch and the wire tip touch sensing reads, :mod:`outputs.pybullet.torch`): the
        output is opened anew with it where the robot is held, then ``on_ready()`` runs at
        a poll. At once when it carries that tool already; False when it cannot start."""
        if self.tool is not None and np.allclose(self.tool, tool, atol=1e-12):
            on_ready()
            return True
        if not self.idle_or_refuse("mount the tool"):
            return False
        self.tool = np.array(tool, dtype=float)
        model, old, name, start = self.model, self.output, self.output_name, self.q.copy()
        self._activity = Activity.LOADING
        self.log.say(Level.INFO, f"The {name} output's robot takes the torch (touch "
                     "sensing)...")

        def work(post):
            _close_quietly(old)
            post(_OutputReady(*self._open_output(name, model, post, start)))
            post(_Then(on_ready))

        self.output = None
        self._jobs.start("output", work)
        return True

    def warm_up(self) -> None:
        """Plan once, in the background, what the operator plans first, so the compiled
        kernels are in this process before the first press (the window calls it once it is
        usable: earlier, the loading would compete with drawing the first screen)."""
        if self.model is not None:
            threading.Thread(target=_warm_planner, args=(self.model,), name="er50-warm-up",
                             daemon=True).start()

    # ------------------------------------------------------------ motions
    def run_motion(self, label: str, plan: Callable[[], object],
                   on_finish: Callable[[MotionOutcome], None] | None = None,
                   accept_partial: bool = False, check_ahead: bool = False,
                   automatic: bool = True, senses: bool = False, held: bool = False) -> bool:
        """Plan in the worker, then stream on the output, within the mode's speed cap.

        ``plan()`` runs in the worker and returns a PlanResult; nothing moves
        unless it is OK or, with ``accept_partial``, has a feasible part.
        ``on_finish(outcome)`` runs in :meth:`poll` when the worker is free.
        ``check_ahead``: the output checks collisions ahead of the stream instead of
        before it (jogs start at once; see ``Output.stream``). ``automatic``: a motion the
        operator does not steer (all but a jog): in T1 and T2 it starts only while the
        enabling key is held, and its release stops it. ``senses``: a touch search; on sim
        the output reads the wire's touch at every sample and stops at it (ProcessOutput).
        ``held``: steered by a held control of its own (a held jog). A held motion (this
        or an automatic one in T1 and T2) is watched by the deadman at every sample: the
        window's heartbeat gone, the output is stopped as the release stops it.
        """
        if not self.idle_or_refuse("move"):
            return False
        if automatic and self.mode.hold_to_run and not self.enabled:
            self.log.say(Level.ERROR, f"{label}: not started; in {self.mode.title} hold the "
                         f"enabling key ({ENABLING_KEY}) or the Hold to run button.")
            return False
        if self._following_a_stop:
            self.log.say(Level.INFO, f"{label}: not started, STOP was pressed.")
            return False
        self._run_ids += 1
        # Only the sim reads the wire's touch where it streams; ros and ros2 sense it by a
        # digital input, which the engine reads at its polls.
        senses = senses and self.output_name == "sim" and hasattr(self.output, "stream_sensing")
        run = _Run(self._run_ids, label, on_finish, accept_partial=accept_partial,
                   stops_before=self._stops, automatic=automatic, senses=senses,
                   watched=held or (automatic and self.mode.hold_to_run),
                   release_kind=self.release_kind())
        self._run = run
        self._activity = Activity.PLANNING
        self.trace, self._tcp_offset = [], np.zeros(3)
        self.trace_revision += 1
        output = self.output
        # Armed now, on the operator's press: a Stop before the stream begins is kept.
        token = output.prepare() if output is not None else None
        self.log.say(Level.DETAIL, f"{label}: planning...")

        mode, model, deadman = self.mode, self.model, self.deadman

        def work(post):
            result, slower = _within_the_cap(model, plan(), mode)
            if slower is not None:
                post(_Say(Level.INFO, f"{label}: {slower}"))
            post(_Planned(run.run_id, result))
            usable = result.trajectory is not None and (
                result.ok or (accept_partial and result.fraction > 0))
            if not usable:
                return
            if run.stop_requested:
                post(_Streamed(run.run_id, None))
                return
            counter = {"n": 0}
            streaming_since = deadman.now()

            def on_sample(index, t, q):
                post(_Sample(run.run_id, index, np.array(q, dtype=float)))
                if run.watched and run.stalled_s is None:
                    stalled = deadman.stalled_s(streaming_since)
                    if stalled is not None:  # the window stopped answering: released
                        if self.on_stalled is not None:
                            self.on_stalled()  # the torch first, as a release does
                        output.stop(run.release_kind)  # as the release would, from here
                        run.stalled_s = stalled
                counter["n"] += 1
                if counter["n"] % STATUS_EVERY_SAMPLES == 0:
                    post(_OutputStatus(output.status()))

            stream = output.stream_sensing if senses else output.stream  # the sim's process
            streamed = stream(result.trajectory, on_sample=on_sample, clock=self._clock,
                              sleep=self._sleep, token=token, check_ahead=check_ahead)
            post(_OutputStatus(output.status()))
            post(_Streamed(run.run_id, streamed))

        self._jobs.start("motion", work)
        return True

    def run_steered(self, label: str, work: Callable, on_reading=None,
                    on_finish: Callable[[MotionOutcome], None] | None = None) -> bool:
        """A motion the operator steers as it goes (hand guiding), not planned ahead.

        ``work(output, token, report)`` runs in the worker and blocks while the robot
        moves; it calls ``report(q, reading)`` for each sample sent (``reading`` goes to
        ``on_reading`` in :meth:`poll`) and returns (MotionStatus, sentence). As a jog, it
        is steered by its own control (hold-to-run leaves it alone); :meth:`stop` reaches
        it through the output's ``stop()``, as it reaches a stream.
        """
        if not self.idle_or_refuse("move"):
            return False
        if self._following_a_stop:
            self.log.say(Level.INFO, f"{label}: not started, STOP was pressed.")
            return False
        self._run_ids += 1
        run = _Run(self._run_ids, label, on_finish, stops_before=self._stops, automatic=False,
                   on_reading=on_reading, watched=True, steered=True)
        self._run = run
        self._activity = Activity.MOVING
        self.trace, self._tcp_offset = [], np.zeros(3)
        self.trace_revision += 1
        output = self.output
        token = output.prepare()  # armed on the press: a Stop before the work begins is kept
        self.log.say(Level.INFO, f"{label}: moving.")

        def job(post):
            count = {"n": 0}

            def report(q, reading=None):
                post(_Sample(run.run_id, count["n"], np.array(q, dtype=float)))
                if reading is not None:
                    post(_Reading(run.run_id, reading))
                count["n"] += 1
                if count["n"] % STATUS_EVERY_SAMPLES == 0:
                    post(_OutputStatus(output.status()))

            status, message = work(output, token, report)
            post(_OutputStatus(output.status()))
            post(_Steered(run.run_id, status, message))

        self._jobs.start("motion", job)
        return True

    def run_task(self, name: str, work: Callable[[], object],
                 on_done: Callable[[object], None],
                 plan_of: Callable[[object], object] | None = None) -> bool:
        """Run ``work()`` in the worker (checking a long path, ...); ``on_done(value)`` at poll.

        ``plan_of(value)``: the PlanResult the task made, shown as the last plan (3D view, plots).
        """
        if not self.idle_or_refuse(name):
            return False
        self._activity = Activity.PLANNING
        self.log.say(Level.INFO, f"{name[0].upper()}{name[1:]}...")

        def job(post):
            post(_TaskDone(work(), on_done, plan_of))

        self._jobs.start(name, job)
        return True

    def stop(self, reason: str = "STOP pressed", stopped_as: str = "stopped",
             kind: StopKind = StopKind.STOP) -> None:
        """Halt: the output brings its stream to rest along the path (``kind``: a pause
        within the joints' acceleration limits, a stop the quickest they allow), holding there.

        ``stopped_as`` is the word the operator hears ("paused" for a pause).
        """
        self._stops += 1
        run = self._run
        if run is None or run.finished:
            return
        run.stop_requested = True
        run.stopped_as = stopped_as
        if self.output is not None:
            self.output.stop(kind)  # thread-safe by the Output contract
        self.log.say(Level.DETAIL, f"{run.label}: {reason}.")

    def stop_at_touch(self) -> None:
        """A search's own stop where its digital input said the wire touched (ros/ros2; the
        sim's output stops at the contact itself): the quickest stop along the path, as
        :meth:`stop`, but not counted as the operator's (the program goes on from the
        touch, and the operator hears it was the touch)."""
        run = self._run
        if run is None or run.finished:
            return
        run.stop_requested = run.touched = True
        if self.output is not None:
            self.output.stop(StopKind.STOP)  # thread-safe by the Output contract
        self.log.say(Level.DETAIL, f"{run.label}: the search's input says the wire touched.")

    # ------------------------------------------------------------ polling
    def poll(self) -> None:
        """Take the worker's results; called from the window's periodic tick, never blocks."""
        self._take_stall()
        samples = []
        for event in self._jobs.drain():
            if isinstance(event, _Sample):
                if self._run is not None and event.run_id == self._run.run_id:
                    samples.append(event)
                continue
            if samples:
                self._take_samples(samples)
                samples = []
            self._handle(event)
        if samples:
            self._take_samples(samples)
        while self._finished and not self._jobs.busy:
            callback, outcome, stops = self._finished.pop(0)
            self._following_a_stop = stops != self._stops
            try:
                callback(outcome)
            finally:
                self._following_a_stop = False
            self.revision += 1

    def _take_stall(self) -> None:
        """Back after a stall, before what the worker did meanwhile: the held controls are
        released when the mover let go (the worker stopped the stream; a guiding's child
        lets go by the same beat and timeout), and stay so."""
        gap, run = self.deadman.take_stall(), self._run
        if run is None or run.finished or not run.watched or run.expired:
            return
        if run.stalled_s is not None or (run.steered and gap is not None):
            run.expired = True
            self.deadman.expire(max(gap or 0.0, run.stalled_s or 0.0))

    def _handle(self, event) -> None:
        if isinstance(event, _RobotLoaded):
            self.robot_choice = event.choice
            self._set_model(event.model)
            self._set_output(event.output, event.output_name)
            for listener in self.robot_listeners:
                listener(event.model)
        elif isinstance(event, _OutputReady):
            self._set_output(event.output, event.output_name)
        elif isinstance(event, _Planned):
            self._take_plan(event)
        elif isinstance(event, _OutputStatus):
            self.output_status = event.status
        elif isinstance(event, _Streamed):
            self._take_stream_result(event)
        elif isinstance(event, _Reading):
            run = self._run
            if run is not None and run.run_id == event.run_id and run.on_reading is not None:
                run.on_reading(event.reading)
        elif isinstance(event, _Steered):
            run = self._run
            if run is not None and run.run_id == event.run_id:
                status, message = event.status, event.message
                if run.stop_requested and status is MotionStatus.COMPLETED:
                    status = MotionStatus.STOPPED
                    message = f"{run.label}: {run.stopped_as}; the robot holds its position."
                self._finish_run(run, status, message)
        elif isinstance(event, _Say):
            self.log.say(event.level, event.text)
        elif isinstance(event, _Then):
            self._finished.append((lambda _: event.callback(), None, self._stops))
        elif isinstance(event, _TaskDone):
            self._activity = Activity.IDLE
            plan = None if event.plan_of is None else event.plan_of(event.value)
            if plan is not None and plan.trajectory is not None:
                self._show_plan(plan.trajectory)
            event.on_done(event.value)
        elif isinstance(event, JobFailed):
            self._take_failure(event)
        elif isinstance(event, JobDone):
            if self._activity is Activity.LOADING:
                self._activity = Activity.IDLE if self.model is not None else Activity.LOADING
        self.revision += 1

    def _set_model(self, model) -> None:
        self.model = model
        self.q = model.home.copy()
        self.last_trajectory = self.planned_path = None
        self.trace, self._tcp_offset = [], np.zeros(3)
        self.trace_revision += 1

    def _set_output(self, output, name) -> None:
        self.output, self.output_name = output, name
        self.output_status = output.status()
        for listener in self.output_listeners:
            listener(output)
        self._activity = Activity.IDLE
        self.log.say(Level.DETAIL, f"Output: {self.output_text()}.")

    def _take_plan(self, event: _Planned) -> None:
        run = self._run
        if run is None or event.run_id != run.run_id:
            return
        plan = event.plan
        trajectory = plan.trajectory
        if trajectory is not None:
            self._show_plan(trajectory)
        partial = run.accept_partial and trajectory is not None and plan.fraction > 0
        if not plan.ok and not partial:
            self._finish_run(run, MotionStatus.REJECTED,
                             f"{run.label}: not moved. {plan.message}")
            return
        if plan.ok and getattr(plan, "slowed", False):
            self.log.say(Level.INFO, f"{run.label}: the TCP is slowed locally to respect the "
                         "joint speeds.")
        if not plan.ok:
            self.log.say(Level.WARNING, f"{run.label}: only {plan.fraction:.0%} of it can be "
                         f"done: {plan.message}")
        run.trajectory = trajectory
        self._activity = Activity.MOVING
        if not run.stop_requested:  # else "stopped before moving" follows at once
            self.log.say(Level.INFO, f"{run.label}: moving for {trajectory.duration:.2f} s.")

    def _show_plan(self, trajectory) -> None:
        self.last_trajectory = trajectory
        tcp = trajectory.tcp
        self.planned_path = (np.asarray(tcp) if tcp is not None
                             else self.model.fk(trajectory.q)[:, :3, 3])
        # the program's TCP in the model's TCP frame (a cell tool the model does not carry),
        # so the trace is the TCP as executed beside the planned path (seam tracking moves
        # the joints delivered off the plan: the trace shows the corrected path)
        self._tcp_offset = np.zeros(3)
        if tcp is not None and len(trajectory.q):
            start = self.model.fk(trajectory.q[0])
            self._tcp_offset = start[:3, :3].T @ (np.asarray(tcp[0]) - start[:3, 3])

    def _take_samples(self, samples: list[_Sample]) -> None:
        run = self._run
        q = np.array([s.q for s in samples])
        self.q = q[-1].copy()
        run.samples_done = max(run.samples_done, samples[-1].index + 1)
        poses = self.model.fk(q)
        tcp = poses[:, :3, 3]
        run.delivered_q.extend(q)
        run.delivered_tcp.extend(tcp)
        self.trace.extend(tcp + poses[:, :3, :3] @ self._tcp_offset)  # the program's TCP
        if len(self.trace) > TRACE_LENGTH:
            del self.trace[: len(self.trace) - TRACE_LENGTH]
        self.trace_revision += 1

    def _take_stream_result(self, event: _Streamed) -> None:
        run = self._run
        if run is None or event.run_id != run.run_id:
            return
        result = event.result
        if result is None:
            self._finish_run(run, MotionStatus.STOPPED,
                             f"{run.label}: {run.stopped_as} before moving.")
            return
        if result.last_q is not None:
            self.q = np.array(result.last_q, dtype=float)
        if result.rest_index is not None:  # the plan's samples passed (a stop rests past some)
            run.samples_done = max(run.samples_done, result.rest_index + 1)
        run.stop = result.stop
        status = MotionStatus.__members__.get(result.status.name, MotionStatus.FAILED)
        self.log.say(Level.DETAIL, f"{run.label}: {result.message}")
        output = self.output
        if status is MotionStatus.STOPPED and (run.touched or run.senses and output is not None
                                               and output.wire_contact() is not None):
            # the search's own stop, where it touched (its input, or the sim's contact)
            self._finish_run(run, status, f"{run.label}: stopped at the wire's touch.",
                             Level.INFO)
            return
        why = getattr(output, "stop_reason", lambda: None)() if output is not None else None
        if status is MotionStatus.STOPPED and why:  # the seam or the contact lost: said
            self._finish_run(run, status, f"{run.label}: stopped ({why}); the robot holds "
                             "its position.")
            return
        self._finish_run(run, status, _operator_sentence(run, status, result))

    def _take_failure(self, event: JobFailed) -> None:
        error = event.error
        if isinstance(error, ControllerError):
            text = str(error)
        else:
            text = (f"Unexpected problem while {_doing(event.name)} ({type(error).__name__}: "
                    f"{error}); details are in the program log.")
        if event.name == "motion" and self._run is not None and not self._run.finished:
            self._finish_run(self._run, MotionStatus.FAILED, f"{self._run.label}: {text}")
        else:
            self.log.say(Level.ERROR, text)
        if event.name == "output":
            self.output_status = None  # the old output's status no longer applies
        if event.name == "robot" and self.model is None:
            self._activity = Activity.LOADING
            self.log.say(Level.ERROR, "No robot is loaded: choose another robot file.")
        elif event.name == "robot":
            self._activity = Activity.IDLE
            self.log.say(Level.WARNING, f"Still working with {self.model.name}.")
        else:
            self._activity = Activity.IDLE

    def _finish_run(self, run: _Run, status: MotionStatus, message: str,
                    level: Level | None = None) -> None:
        if run.finished:
            return
        run.finished = True
        self._activity = Activity.IDLE
        level = level or {MotionStatus.COMPLETED: Level.INFO,
                          MotionStatus.STOPPED: Level.WARNING}.get(status, Level.ERROR)
        self.log.say(level, message)
        outcome = MotionOutcome(run.label, status, message, run.samples_done, run.trajectory,
                                np.array(run.delivered_q) if run.delivered_q else None,
                                np.array(run.delivered_tcp) if run.delivered_tcp else None,
                                run.stop)
        for listener in self.motion_listeners:
            listener(outcome)
        if run.on_finish is not None:
            self._finished.append((run.on_finish, outcome, run.stops_before))
        self.revision += 1

    # ------------------------------------------------------------ helpers
    def output_text(self) -> str:
        status = self.output_status
        if status is None:
            return f"{self.output_name}: not open"
        text = f"{self.output_name}: {status.state.value}"
        if status.rate_hz:
            text += f", {status.rate_hz:g} Hz"
        if self.output_name == PREVIEW_OUTPUT:
            text += " (preview only, nothing is sent)"
        return text

    def model_or_refuse(self) -> bool:
        if self.model is None:
            self.log.say(Level.ERROR, "The robot is still loading; try again in a moment.")
            return False
        return True

    def idle_or_refuse(self, what: str) -> bool:
        if self._closed or not self.model_or_refuse():
            return False
        if self.busy:
            doing = "moving" if self.moving else _doing(self._jobs.current or "working")
            self.log.say(Level.ERROR, f"Cannot {what} while {doing}: wait or press Stop.")
            return False
        return True


def _operator_sentence(run: _Run, status: MotionStatus, result) -> str:
    """The stream's result in the operator's words (the output's own text goes to DETAIL)."""
    if status is MotionStatus.COMPLETED:
        text = f"{run.label}: done"
        if result.max_tracking_error_rad is not None:
            text += f" (the robot followed within {np.degrees(result.max_tracking_error_rad):.2f}"\
                    " deg)"
        text += "."
        delay = result.shifted_s  # stalls shift the rest of the schedule
        if delay >= 0.05:
            text += (f" It took {delay:.1f} s longer than planned because the computer was "
                     "busy.")
        return text
    if status is MotionStatus.STOPPED:
        return f"{run.label}: {run.stopped_as}; the robot holds its position."
    return f"{run.label}: {result.message}"


def _warm_planner(model) -> None:
    """A short and a long MoveL and a MoveJ, planned and dropped (see MotionRunner.warm_up)."""
    from trajectory_planner import plan_movej, plan_movel

    try:
        here = model.fk(model.home)
        for lift_m in (0.01, 0.3):  # one serial, one parallel batch of IK
            target = here.copy()
            target[2, 3] += lift_m
            plan_movel(model, model.home, target[:3, 3] if model.position_only else target,
                       0.05)
        plan_movej(model, model.home, model.home)
    except ControllerError as exc:  # a robot whose home cannot move up: nothing to warm
        log.debug("planner warm-up: %s", exc)


def _doing(job: str) -> str:
    return {"robot": "loading the robot", "output": "opening the output",
            "motion": "moving"}.get(job, job)


def _close_quietly(output) -> None:
    if output is None:
        return
    try:
        output.close()
    except ControllerError as exc:
        log.warning("closing the output: %s", exc)
