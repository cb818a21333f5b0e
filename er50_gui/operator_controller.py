"""The operator's controller: robot, target, solve, move, jog, stop and live state.

No tkinter here. The window forwards each event to a method of
:class:`OperatorController` and renders what it returns; :meth:`poll` is
called from a periodic ``after()`` tick. Work that takes time (loading a
robot, opening an output, planning, streaming) runs on one worker thread
(:mod:`er50_gui.jobs`). Only the worker talks to the output, except
``Output.stop()``, which is thread-safe and must act at once.

Every output, ``none`` (a preview: checked and paced, sent nowhere) included,
streams against the controller's injected clock and sleep, so a test drives
time by hand and the window animates the robot in real time.
"""

from __future__ import annotations

import enum
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from er50_gui import jog, target_form
from er50_gui.jobs import JobDone, JobFailed, JobRunner
from er50_gui.jog import Frame
from errors import ControllerError, InputError
from units import deg_to_rad, mm_to_m, rad_to_deg

log = logging.getLogger(__name__)

PREVIEW_OUTPUT = "none"
DEFAULT_OUTPUT = "sim"
TRACE_LENGTH = 20000  # TCP trace points kept for the 3D view
STATUS_EVERY_SAMPLES = 10  # the worker reads the output status this often while streaming
LOG_LENGTH = 500


class Activity(enum.Enum):
    LOADING = "loading"  # robot or output being prepared
    IDLE = "idle"
    PLANNING = "planning"
    MOVING = "moving"


class MoveMode(enum.Enum):
    MOVEJ = "MoveJ"  # joint interpolation to the selected solution
    MOVEL = "MoveL"  # straight TCP line to the target pose


class Level(enum.Enum):
    INFO = "info"
    WARNING = "warning"
    ERROR = "error"


class MotionStatus(enum.Enum):
    COMPLETED = "completed"
    STOPPED = "stopped"
    REJECTED = "rejected"  # planning or the output refused it; nothing or part moved
    FAILED = "failed"


@dataclass(frozen=True)
class LogEntry:
    time_s: float  # controller clock [s]
    level: Level
    text: str


@dataclass(frozen=True)
class SolutionRow:
    """One line of the solutions table, in operator units."""

    index: int
    joints_deg: tuple[float, ...]
    valid: bool
    note: str  # "within limits" or "blocked by joint_3"
    distance_s: float
    configuration: str


@dataclass(frozen=True)
class SolveView:
    status: str  # IKStatus value
    message: str
    rows: tuple[SolutionRow, ...]
    selected: int | None
    elapsed_s: float  # Solve pressed to table ready [s]


@dataclass(frozen=True)
class SelectionInfo:
    """What the operator needs to know about the selected solution."""

    index: int
    valid: bool
    manipulability: float
    condition_number: float
    warning: str  # "" when far from every singularity


@dataclass(frozen=True)
class MotionOutcome:
    label: str  # "MoveJ", "jog joint_2 +5 deg", "path", ...
    status: MotionStatus
    message: str
    samples_done: int
    trajectory: object | None  # trajectory_planner.Trajectory


@dataclass(frozen=True)
class LiveState:
    robot: str
    activity: Activity
    joints_deg: tuple[float, ...]
    limits_deg: tuple[tuple[float, float], ...]
    tcp_mm: tuple[float, float, float]
    tcp_rpy_deg: tuple[float, float, float] | None  # None for a position-only robot
    output: str
    output_text: str  # "sim: streaming at 100 Hz"
    tracking_error_deg: float | None
    progress: float | None  # 0..1 of the running trajectory, None when idle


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
    finished: bool = False


@dataclass(frozen=True)
class Settings:
    """Motion settings the operator types (validated like the target fields)."""

    speed_percent: float = 50.0  # override of the joint speeds and the TCP speed, 1..100 %
    tcp_speed_mm_s: float = 250.0
    joint_step_deg: float = 5.0
    linear_step_mm: float = 10.0
    angular_step_deg: float = 5.0


SETTING_FIELDS = (
    target_form.FieldSpec("speed_percent", "Speed override [%]", "%", 1.0, 100.0),
    target_form.FieldSpec("tcp_speed_mm_s", "TCP speed [mm/s]", "mm/s", 1.0, 2000.0),
    target_form.FieldSpec("joint_step_deg", "Joint step [deg]", "deg", 0.01, 90.0),
    target_form.FieldSpec("linear_step_mm", "Linear step [mm]", "mm", 0.01, 500.0),
    target_form.FieldSpec("angular_step_deg", "Angular step [deg]", "deg", 0.01, 90.0),
)


def _default_make_output(name, model):
    from outputs import make_output

    # In its own process: the window's drawing holds this interpreter's lock.
    return make_output(name, model, isolated=True)


def output_names() -> tuple[str, ...]:
    """The outputs an operator can choose; ``none`` previews without sending anything."""
    from outputs import OUTPUT_NAMES

    return tuple(OUTPUT_NAMES)


class OperatorController:
    """Everything the operator's window does, without the window."""

    def __init__(self, robot: str = "er50", output: str = DEFAULT_OUTPUT, *,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep,
                 make_output: Callable[[str, object], object] = _default_make_output):
        self._clock = clock
        self._sleep = sleep
        self.started_s = clock()  # log times are shown from here
        self._make_output = make_output
        self._jobs = JobRunner()
        self.robot_choice = str(robot)
        self.output_name = output
        self.output = None
        self.model = None
        self.fields: tuple[target_form.FieldSpec, ...] = ()
        self.texts: dict[str, str] = {}
        self.field_errors: dict[str, str] = {}
        self.setting_texts = {f.key: f"{getattr(Settings(), f.key):g}" for f in SETTING_FIELDS}
        self.setting_errors: dict[str, str] = {}
        self.mode = MoveMode.MOVEJ
        self.jog_frame = Frame.BASE
        self.q: np.ndarray | None = None  # current joints [rad] (commanded)
        self.target: np.ndarray | None = None  # the solved target, SI
        self.ik = None  # IKResult of the last solve
        self.solve_view: SolveView | None = None
        self.selected: int | None = None
        self.last_trajectory = None
        self.planned_path: np.ndarray | None = None  # (N, 3) [m]
        self.trace: list[np.ndarray] = []  # TCP positions [m] of the motion so far
        self.log_entries: list[LogEntry] = []
        self.status_line = ""
        self.output_status = None
        self.revision = 0  # bumps on every change the window should re-render
        self.trace_revision = 0
        self._activity = Activity.LOADING
        self._run: _Run | None = None
        self._run_ids = 0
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
        if self.output is not None:
            try:
                self.output.close()
            except ControllerError as exc:
                log.warning("closing the output: %s", exc)
            self.output = None

    def wait_idle(self, timeout_s: float = 30.0) -> bool:
        """Wait for the worker's job to end, then take its results (scripts, shutdown)."""
        done = self._jobs.join(timeout_s)
        self.poll()
        return done

    @property
    def activity(self) -> Activity:
        return self._activity

    @property
    def ready(self) -> bool:
        return self.model is not None and self._activity is Activity.IDLE

    @property
    def moving(self) -> bool:
        return self._run is not None and not self._run.finished

    # ------------------------------------------------------------ robot and output
    def choose_robot(self, name_or_path: str) -> bool:
        """Switch to another robot (``er50``, ``leg`` or a YAML path); False if busy."""
        if not self._idle_or_refuse("switch robots"):
            return False
        self._load(str(name_or_path), self.output_name)
        return True

    def choose_output(self, name: str) -> bool:
        if not self._idle_or_refuse("change the output"):
            return False
        if name == self.output_name and self.output is not None:
            return True
        model, old = self.model, self.output
        start = self.q.copy()  # the new output starts where the robot is held now
        self._activity = Activity.LOADING
        self._say(Level.INFO, f"Opening the output {name}...")

        def work(post):
            _close_quietly(old)
            post(_OutputReady(*self._open_output(name, model, post, start)))

        self.output = None
        self._jobs.start("output", work)
        return True

    def _load(self, robot: str, output_name: str) -> None:
        """Load in the worker; the old robot and output stay until the new robot is loaded."""
        old = self.output
        self._activity = Activity.LOADING
        self._say(Level.INFO, f"Loading the robot {robot}...")

        def work(post):
            from robot_model import load_robot

            model = load_robot(robot)
            _close_quietly(old)
            post(_RobotLoaded(robot, model,
                              *self._open_output(output_name, model, post, model.home)))

        self._jobs.start("robot", work)

    def _open_output(self, name, model, post, start_q):
        """Runs in the worker: (the output opened at start_q, its name); ``none`` if that fails.

        A new robot starts at home; an output opened for the current robot starts where the
        robot is held. Outputs refuse any trajectory that does not start there.
        """
        try:
            output = self._make_output(name, model)
            output.open(start_q=start_q)
            return output, name
        except ControllerError as exc:
            if name == PREVIEW_OUTPUT:
                raise
            post(_Say(Level.WARNING, f"The output {name} cannot be opened ({exc}); "
                      "using none instead (preview only, nothing is sent)."))
            return self._open_output(PREVIEW_OUTPUT, model, post, start_q)

    # ------------------------------------------------------------ the form
    def set_text(self, key: str, text: str) -> None:
        """One target or setting field typed by the operator."""
        if key in self.setting_texts:
            self.setting_texts[key] = text
            self.setting_errors.pop(key, None)
        else:
            self.texts[key] = text
            self.field_errors.pop(key, None)
        self.revision += 1

    def set_mode(self, mode: MoveMode) -> None:
        self.mode = MoveMode(mode)
        self.revision += 1

    def set_jog_frame(self, frame: Frame) -> None:
        self.jog_frame = Frame(frame)
        self.revision += 1

    def use_current_pose(self) -> bool:
        if not self._model_or_refuse():
            return False
        self.texts = target_form.texts_from_pose(self.model, self.model.fk(self.q))
        self.field_errors = {}
        self.revision += 1
        return True

    def settings(self) -> Settings | None:
        """The motion settings, or None with the bad ones marked in ``setting_errors``."""
        check = target_form.check_form(SETTING_FIELDS, self.setting_texts)
        self.setting_errors = dict(check.errors)
        self.revision += 1
        if not check.ok:
            self._say(Level.ERROR, _fields_sentence(SETTING_FIELDS, check.errors))
            return None
        return Settings(**check.values)

    # ------------------------------------------------------------ solve
    def solve(self) -> SolveView | None:
        """Every IK solution of the typed target; the nearest valid one selected."""
        if not self._model_or_refuse():
            return None
        started = time.perf_counter()
        check = target_form.check_form(self.fields, self.texts)
        self.field_errors = dict(check.errors)
        self.revision += 1
        if not check.ok:
            self._say(Level.ERROR, _fields_sentence(self.fields, check.errors))
            return None
        target = target_form.target_from_values(self.model, check.values)
        try:
            result = self.model.ik(target, self.q)
        except ControllerError as exc:
            self._say(Level.ERROR, str(exc))
            return None
        self.target, self.ik = target, result
        rows = tuple(
            SolutionRow(i, tuple(float(v) for v in rad_to_deg(s.q)), s.within_limits,
                        "within limits" if s.within_limits else
                        "blocked by " + ", ".join(s.blocked_by),
                        s.distance, s.configuration)
            for i, s in enumerate(result.solutions))
        self.selected = result.best
        self.solve_view = SolveView(result.status.value, result.message, rows, result.best,
                                    time.perf_counter() - started)
        level = Level.INFO if result.status.has_solution else Level.WARNING
        self._say(level, result.message)
        return self.solve_view

    def select(self, index: int) -> SelectionInfo | None:
        """Choose another solution of the table (any row; only valid ones can be moved to)."""
        if self.ik is None or not 0 <= index < len(self.ik.solutions):
            self._say(Level.ERROR, "Choose a row of the solutions table first.")
            return None
        self.selected = int(index)
        self.revision += 1
        info = self.selection_info()
        if not info.valid:
            self._say(Level.WARNING, f"Solution {index} cannot be used: "
                      f"{self.solve_view.rows[index].note}.")
        return info

    def selection_info(self) -> SelectionInfo | None:
        if self.ik is None or self.selected is None:
            return None
        solution = self.ik.solutions[self.selected]
        q = solution.q
        condition = self.model.condition_number(q)
        names = self.model.singularities_near(q)
        warning = ""
        if names or condition > _near_singular_condition():
            what = " and ".join(names) if names else "a singularity"
            warning = (f"Near {what} (condition number {condition:.0f}): "
                       "Cartesian motion there is slow or impossible.")
        return SelectionInfo(self.selected, solution.within_limits,
                             self.model.manipulability(q), condition, warning)

    # ------------------------------------------------------------ move, jog, stop
    def move(self) -> bool:
        """MoveJ or MoveL to the selected solution at the speed override."""
        if not self._idle_or_refuse("move"):
            return False
        if self.ik is None or self.selected is None:
            self._say(Level.ERROR, "Solve a target first, then move to one of its solutions.")
            return False
        solution = self.ik.solutions[self.selected]
        if not solution.within_limits:
            self._say(Level.ERROR, f"The selected solution is blocked by "
                      f"{', '.join(solution.blocked_by)}: choose one within the limits.")
            return False
        settings = self.settings()
        if settings is None:
            return False
        model, q_start, override = self.model, self.q.copy(), settings.speed_percent / 100.0
        if self.mode is MoveMode.MOVEJ:
            goal = solution.q.copy()

            def plan():
                from trajectory_planner import plan_movej
                return plan_movej(model, q_start, goal, speed_override=override)
            return self.run_motion(self.mode.value, plan)
        target = self.target.copy()
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        chosen = solution

        def plan():
            from trajectory_planner import plan_movel
            return plan_movel(model, q_start, target, speed, speed_override=override)

        def finished(outcome: MotionOutcome) -> None:
            # MoveL keeps the start's configuration; say so when that is not the chosen one.
            end = None if outcome.trajectory is None else outcome.trajectory.q[-1]
            if outcome.status is MotionStatus.COMPLETED and end is not None and \
                    np.max(np.abs(end - chosen.q)) > 1e-6:
                self._say(Level.INFO, "MoveL kept the start's configuration; it ended in "
                          f"another solution than the selected one ({chosen.configuration}).")

        return self.run_motion(self.mode.value, plan, finished)

    def jog_joint(self, joint: int, direction: int) -> bool:
        """Move one joint by the joint step, +1 or -1; refused at its limit."""
        if not self._idle_or_refuse("jog"):
            return False
        settings = self.settings()
        if settings is None:
            return False
        step = math.copysign(float(deg_to_rad(settings.joint_step_deg)), direction)
        try:
            goal = jog.joint_goal(self.model, self.q, joint, step)
        except InputError as exc:
            self._say(Level.ERROR, str(exc))
            return False
        model, q_start, override = self.model, self.q.copy(), settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_movej
            return plan_movej(model, q_start, goal, speed_override=override)

        sign = "+" if direction > 0 else "-"
        return self.run_motion(f"jog {model.joint_names[joint]} {sign}"
                               f"{settings.joint_step_deg:g} deg", plan)

    def jog_tcp(self, axis: str, direction: int) -> bool:
        """Move the TCP by a step along x/y/z or about roll/pitch/yaw, in the base or tool frame."""
        if not self._idle_or_refuse("jog"):
            return False
        settings = self.settings()
        if settings is None:
            return False
        sign = 1.0 if direction > 0 else -1.0
        if axis in jog.LINEAR_AXES:
            step, step_text = sign * float(mm_to_m(settings.linear_step_mm)), \
                f"{settings.linear_step_mm:g} mm"
        else:
            step, step_text = sign * float(deg_to_rad(settings.angular_step_deg)), \
                f"{settings.angular_step_deg:g} deg"
        try:
            target = jog.tcp_goal(self.model, self.q, axis, step, self.jog_frame)
        except InputError as exc:
            self._say(Level.ERROR, str(exc))
            return False
        model, q_start = self.model, self.q.copy()
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_movel
            return plan_movel(model, q_start, target, speed, speed_override=override)

        label = (f"jog {axis} {'+' if sign > 0 else '-'}{step_text} "
                 f"({self.jog_frame.value} frame)")
        return self.run_motion(label, plan)

    def move_to_joints(self, q_goal, label: str,
                       on_finish: Callable[[MotionOutcome], None] | None = None) -> bool:
        """MoveJ to given joints [rad] at the speed override (named poses use it)."""
        if not self._idle_or_refuse("move"):
            return False
        settings = self.settings()
        if settings is None:
            return False
        model, q_start = self.model, self.q.copy()
        goal = np.asarray(q_goal, float).copy()
        override = settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_movej
            return plan_movej(model, q_start, goal, speed_override=override)

        return self.run_motion(label, plan, on_finish)

    def run_motion(self, label: str, plan: Callable[[], object],
                   on_finish: Callable[[MotionOutcome], None] | None = None,
                   accept_partial: bool = False) -> bool:
        """Plan in the worker, then stream on the output.

        ``plan()`` runs in the worker and returns a PlanResult; nothing moves
        unless it is OK or, with ``accept_partial``, has a feasible part.
        """
        if not self._idle_or_refuse("move"):
            return False
        self._run_ids += 1
        run = _Run(self._run_ids, label, on_finish, accept_partial=accept_partial)
        self._run = run
        self._activity = Activity.PLANNING
        self.trace = []
        self.trace_revision += 1
        output = self.output
        # Armed now, on the operator's press: a Stop before the stream begins is kept.
        token = output.prepare() if output is not None else None
        self._say(Level.INFO, f"{label}: planning...")

        def work(post):
            result = plan()
            post(_Planned(run.run_id, result))
            usable = result.trajectory is not None and (
                result.ok or (accept_partial and result.fraction > 0))
            if not usable:
                return
            if run.stop_requested:
                post(_Streamed(run.run_id, None))
                return
            counter = {"n": 0}

            def on_sample(index, t, q):
                post(_Sample(run.run_id, index, np.array(q, dtype=float)))
                counter["n"] += 1
                if counter["n"] % STATUS_EVERY_SAMPLES == 0:
                    post(_OutputStatus(output.status()))

            streamed = output.stream(result.trajectory, on_sample=on_sample,
                                     clock=self._clock, sleep=self._sleep, token=token)
            post(_OutputStatus(output.status()))
            post(_Streamed(run.run_id, streamed))

        self._jobs.start("motion", work)
        return True

    def run_task(self, name: str, work: Callable[[], object],
                 on_done: Callable[[object], None]) -> bool:
        """Run ``work()`` in the worker (checking a long path, ...); ``on_done(value)`` at poll."""
        if not self._idle_or_refuse(name):
            return False
        self._activity = Activity.PLANNING
        self._say(Level.INFO, f"{name}...")

        def job(post):
            post(_TaskDone(work(), on_done))

        self._jobs.start(name, job)
        return True

    def stop(self) -> None:
        """Halt at once: the output ends its stream within one sample, holding position."""
        run = self._run
        if run is None or run.finished:
            return
        run.stop_requested = True
        if self.output is not None:
            self.output.stop()  # thread-safe by the Output contract
        self._say(Level.WARNING, f"{run.label}: STOP pressed.")

    # ------------------------------------------------------------ polling
    def poll(self) -> None:
        """Take the worker's results; called from the window's periodic tick, never blocks."""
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

    def _handle(self, event) -> None:
        if isinstance(event, _RobotLoaded):
            self.robot_choice = event.choice
            self._set_model(event.model)
            self._set_output(event.output, event.output_name)
        elif isinstance(event, _OutputReady):
            self._set_output(event.output, event.output_name)
        elif isinstance(event, _Planned):
            self._take_plan(event)
        elif isinstance(event, _OutputStatus):
            self.output_status = event.status
        elif isinstance(event, _Streamed):
            self._take_stream_result(event)
        elif isinstance(event, _Say):
            self._say(event.level, event.text)
        elif isinstance(event, _TaskDone):
            self._activity = Activity.IDLE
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
        self.fields = target_form.target_fields(model)
        self.ik = self.solve_view = self.selected = self.target = None
        self.last_trajectory = self.planned_path = None
        self.trace = []
        self.field_errors = {}
        self.texts = target_form.texts_from_pose(model, model.fk(self.q))
        what = "X Y Z only" if model.position_only else "X Y Z and roll, pitch, yaw"
        self._say(Level.INFO, f"{model.name} ready ({model.n} joints, {model.ik_method} IK, "
                  f"targets {what}); at home.")

    def _set_output(self, output, name) -> None:
        self.output, self.output_name = output, name
        self.output_status = output.status()
        self._activity = Activity.IDLE
        self._say(Level.INFO, f"Output: {self.output_text()}.")

    def _take_plan(self, event: _Planned) -> None:
        run = self._run
        if run is None or event.run_id != run.run_id:
            return
        plan = event.plan
        trajectory = plan.trajectory
        if trajectory is not None:
            self.last_trajectory = trajectory
            tcp = trajectory.tcp
            self.planned_path = (np.asarray(tcp) if tcp is not None
                                 else self.model.fk(trajectory.q)[:, :3, 3])
        partial = run.accept_partial and trajectory is not None and plan.fraction > 0
        if not plan.ok and not partial:
            self._finish_run(run, MotionStatus.REJECTED,
                             f"{run.label}: not moved. {plan.message}")
            return
        if plan.ok and getattr(plan, "slowed", False):
            self._say(Level.INFO, f"{run.label}: the TCP is slowed locally to respect the joint "
                      "speeds.")
        if not plan.ok:
            self._say(Level.WARNING, f"{run.label}: only {plan.fraction:.0%} of it can be done: "
                      f"{plan.message}")
        run.trajectory = trajectory
        self._activity = Activity.MOVING
        self._say(Level.INFO, f"{run.label}: moving for {trajectory.duration:.2f} s on "
                  f"{self.output_name}.")

    def _take_samples(self, samples: list[_Sample]) -> None:
        run = self._run
        q = np.array([s.q for s in samples])
        self.q = q[-1].copy()
        run.samples_done = max(run.samples_done, samples[-1].index + 1)
        self._extend_trace(q)

    def _extend_trace(self, q) -> None:
        self.trace.extend(self.model.fk(q)[:, :3, 3])
        if len(self.trace) > TRACE_LENGTH:
            del self.trace[: len(self.trace) - TRACE_LENGTH]
        self.trace_revision += 1

    def _take_stream_result(self, event: _Streamed) -> None:
        run = self._run
        if run is None or event.run_id != run.run_id:
            return
        result = event.result
        if result is None:
            self._finish_run(run, MotionStatus.STOPPED, f"{run.label}: stopped before moving.")
            return
        if result.last_q is not None:
            self.q = np.array(result.last_q, dtype=float)
        run.samples_done = max(run.samples_done, result.samples_sent)
        status = MotionStatus.__members__.get(result.status.name, MotionStatus.FAILED)
        text = f"{run.label}: {result.message}"  # the output's message names the tracking error
        self._finish_run(run, status, text)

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
            self._say(Level.ERROR, text)
        if event.name == "robot" and self.model is None:
            self._activity = Activity.LOADING
            self._say(Level.ERROR, "No robot is loaded: choose another robot file.")
        elif event.name == "robot":
            self._activity = Activity.IDLE
            self._say(Level.WARNING, f"Still working with {self.model.name}.")
        else:
            self._activity = Activity.IDLE

    def _finish_run(self, run: _Run, status: MotionStatus, message: str) -> None:
        if run.finished:
            return
        run.finished = True
        self._activity = Activity.IDLE
        if message:
            level = {MotionStatus.COMPLETED: Level.INFO, MotionStatus.STOPPED: Level.WARNING}.get(
                status, Level.ERROR)
            self._say(level, message)
        outcome = MotionOutcome(run.label, status, message, run.samples_done, run.trajectory)
        if run.on_finish is not None:
            run.on_finish(outcome)
        self.revision += 1

    # ------------------------------------------------------------ live state
    def live_state(self) -> LiveState | None:
        model = self.model
        if model is None:
            return None
        tcp = model.fk(self.q)
        xyz = tuple(float(v) for v in tcp[:3, 3] * 1000.0)
        rpy = None
        if not model.position_only:
            from units import matrix_to_rpy
            rpy = tuple(float(v) for v in rad_to_deg(matrix_to_rpy(tcp[:3, :3])))
        status = self.output_status
        tracking = None
        if status is not None and status.tracking_error_rad is not None:
            tracking = math.degrees(status.tracking_error_rad)
        progress = None
        run = self._run
        if run is not None and not run.finished and run.trajectory is not None:
            progress = run.samples_done / max(len(run.trajectory), 1)
        return LiveState(model.name, self._activity, tuple(float(v) for v in rad_to_deg(self.q)),
                         tuple((float(a), float(b)) for a, b in rad_to_deg(model.limits)),
                         xyz, rpy, self.output_name, self.output_text(), tracking, progress)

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

    def state_dict(self) -> dict:
        """The operator-visible state as plain JSON data (for ``--state-file``)."""
        live = self.live_state()
        view = self.solve_view
        return {
            "robot": self.robot_choice,
            "activity": self._activity.value,
            "output": self.output_name,
            "output_text": self.output_text(),
            "status_line": self.status_line,
            "target_fields": dict(self.texts),
            "field_errors": dict(self.field_errors),
            "joints_deg": None if live is None else [round(v, 6) for v in live.joints_deg],
            "tcp_mm": None if live is None else [round(v, 4) for v in live.tcp_mm],
            "tcp_rpy_deg": None if live is None or live.tcp_rpy_deg is None
            else [round(v, 5) for v in live.tcp_rpy_deg],
            "solutions": None if view is None else len(view.rows),
            "selected": self.selected,
            "moving": self.moving,
            "log_tail": [entry.text for entry in self.log_entries[-10:]],
        }

    # ------------------------------------------------------------ helpers
    def say(self, level: Level, text: str) -> None:
        """Log a sentence for the operator (status line and log pane)."""
        self._say(level, text)

    def _say(self, level: Level, text: str) -> None:
        entry = LogEntry(self._clock(), level, text)
        self.log_entries.append(entry)
        if len(self.log_entries) > LOG_LENGTH:
            del self.log_entries[: len(self.log_entries) - LOG_LENGTH]
        self.status_line = text
        self.revision += 1
        log.log({Level.INFO: logging.INFO, Level.WARNING: logging.WARNING,
                 Level.ERROR: logging.ERROR}[level], "%s", text)

    def _model_or_refuse(self) -> bool:
        if self.model is None:
            self._say(Level.ERROR, "The robot is still loading; try again in a moment.")
            return False
        return True

    def _idle_or_refuse(self, what: str) -> bool:
        if self._closed:
            return False
        if not self._model_or_refuse():
            return False
        if self.moving or self._jobs.busy:
            doing = "moving" if self.moving else _doing(self._jobs.current or "working")
            self._say(Level.ERROR, f"Cannot {what} while {doing}: wait or press Stop.")
            return False
        return True


def _near_singular_condition() -> float:
    # Imported when first needed: robot_model brings numba and the toolbox, which the
    # window's first frame does not wait for.
    from robot_model import NEAR_SINGULAR_CONDITION

    return NEAR_SINGULAR_CONDITION


def _fields_sentence(fields, errors) -> str:
    labels = {f.key: f.label for f in fields}
    parts = [f"{labels.get(key, key)}: {reason}" for key, reason in errors.items()]
    return "Not moved; fix the marked fields. " + "; ".join(parts) + "."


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


__all__ = ["Activity", "Frame", "Level", "LiveState", "MotionOutcome",
           "MotionStatus", "MoveMode", "OperatorController", "SETTING_FIELDS", "SelectionInfo",
           "Settings", "SolutionRow", "SolveView", "output_names"]
