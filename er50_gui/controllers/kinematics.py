"""The Kinematics tab: the chosen robot's Jacobian, its singular conditions, a manipulability slice.

No tkinter here. The window calls :meth:`KinematicsController.poll` from its
``after()`` tick and renders ``lines`` (the Jacobian and its singular
conditions as text), ``slice`` (a grid in operator units) and
:meth:`KinematicsController.marker` (where the current joints lie on it).

Nothing is derived until the tab is first shown (:meth:`tab_shown`); from
then on every robot the operator chooses is derived as soon as it is loaded.
The derivation (SymPy: seconds the first time for a robot file, then about
50 ms from the disk cache, :mod:`lab.cache`) runs on this controller's own
worker thread, so the operator can solve, move and stop meanwhile; the same
job then switches the model to the generated Jacobian
(``RobotModel.use_jacobian(lab.fast_jacobian(...))``: the same matrix, faster), which the
window's manipulability and condition numbers use from then on. The slice is
recomputed when a joint has moved more than :data:`REFRESH_AFTER_DEG` from
where it was computed, once the robot stands still (a recomputation never starts during
a stream),
or on :meth:`refresh`; the marker follows the joints at every render.

SI inside; the slice's axes are converted through :mod:`units` to degrees
(the arm's J2 x J3) or millimetres (the leg's sagittal plane).
"""

from __future__ import annotations

import enum
import logging
import time
from dataclasses import dataclass

import numpy as np

from er50_gui.controllers.jobs import JobDone, JobFailed, JobRunner
from er50_gui.controllers.motion_runner import MotionRunner
from er50_gui.controllers.operator_log import Level, OperatorLog
from errors import ControllerError
from units import deg_to_rad, m_to_mm, rad_to_deg

log = logging.getLogger(__name__)

SLICE_RESOLUTION = 61  # grid points per axis of the slice
REFRESH_AFTER_DEG = 5.0  # recompute the slice once a joint has moved this far from it [deg]
JACOBIAN_ROWS = ("vx", "vy", "vz", "wx", "wy", "wz")
DERIVE_JOB = "kinematics"
SLICE_JOB = "slice"


class KinematicsState(enum.Enum):
    INACTIVE = "inactive"  # the tab has not been shown: nothing is derived
    WAITING = "waiting"  # no robot is loaded yet
    DERIVING = "deriving"
    READY = "ready"
    FAILED = "failed"


class LineStyle(enum.Enum):
    HEADING = "heading"
    BODY = "body"
    FORMULA = "formula"
    DETAIL = "detail"  # where a condition holds, under it
    MEANING = "meaning"
    NOTE = "note"


@dataclass(frozen=True)
class TextLine:
    text: str
    style: LineStyle


@dataclass(frozen=True)
class SliceView:
    """``values[i, j]`` at ``(x[j], y[i])`` in operator units; NaN where the robot cannot be."""

    title: str
    x_label: str  # with its unit: "joint_2 [deg]", "x [mm]"
    y_label: str
    unit: str  # "deg" or "mm", the same on both axes
    x: np.ndarray  # (nx,)
    y: np.ndarray  # (ny,)
    values: np.ndarray  # (ny, nx) manipulability sqrt(det(J J^T)), SI
    value_label: str
    q: np.ndarray  # the joints it was computed around [rad]
    reachable_fraction: float  # share of the grid with an in-limit configuration


@dataclass(frozen=True)
class Marker:
    """The current configuration on the slice."""

    x: float  # operator units, as the slice's axes
    y: float
    manipulability: float  # model.manipulability(q)
    condition_number: float


# Events posted by the worker thread; ``model`` says which robot they belong to.
@dataclass(frozen=True)
class _Derived:
    model: object
    summary: object  # lab.LabSummary
    elapsed_s: float


@dataclass(frozen=True)
class _Sliced:
    model: object
    slice: object  # lab.ManipulabilitySlice
    q: np.ndarray


class KinematicsController:
    """What the Kinematics tab shows for the operator's robot, without the window."""

    def __init__(self, log: OperatorLog, runner: MotionRunner, cache=None, *,
                 resolution: int = SLICE_RESOLUTION, refresh_after_deg: float = REFRESH_AFTER_DEG):
        self.log = log
        self.runner = runner
        self._cache = cache  # a lab.DerivationCache; None: the user's cache directory
        self._resolution = int(resolution)
        self._refresh_after_rad = float(deg_to_rad(refresh_after_deg))
        self._jobs = JobRunner()
        self.state = KinematicsState.INACTIVE
        self.message = "Open this tab to derive the robot's Jacobian."
        self.summary = None  # lab.LabSummary of the shown robot
        self.lines: tuple[TextLine, ...] = ()
        self.slice: SliceView | None = None
        self.revision = 0  # bumps whenever state, message, lines or slice change
        self._model = None  # the robot the state is about
        self._pending: str | None = None  # DERIVE_JOB or SLICE_JOB, started when the worker is free
        self._running_for = None  # the model of the job on the worker
        self._marker: Marker | None = None
        self._marker_key = None
        self._derived_text = ""  # how the summary was obtained, for the message
        self._auto_refresh = True  # False after a slice failed, until the button is pressed
        self._closed = False
        self._derive_started: float | None = None  # when the running derivation began
        self._shown_seconds = 0
        self._deriving_text = ""

    # ------------------------------------------------------------ operator's actions
    def tab_shown(self) -> None:
        """The operator looks at the tab: derive the current robot if nothing is derived yet."""
        if self.state is KinematicsState.INACTIVE and not self._closed:
            self.state = KinematicsState.WAITING
            self._set_message("Waiting for the robot to load...")
        self.poll()

    def refresh(self) -> bool:
        """The button: recompute the slice now, or derive again after a failure."""
        model = self.runner.model
        if self.state is KinematicsState.INACTIVE:
            self.tab_shown()
            return True
        if model is None or self.state in (KinematicsState.WAITING, KinematicsState.DERIVING):
            self.log.say(Level.INFO, "Kinematics: the robot is still loading or being "
                              "derived; the slice follows by itself.")
            return False
        if self.state is KinematicsState.FAILED:
            self._model = None  # poll() derives the current robot again
        else:
            self._pending = SLICE_JOB
            self._auto_refresh = True
            self._set_message(f"{self._derived_text}. Recomputing the manipulability slice...")
        self.poll()
        return True

    # ------------------------------------------------------------ polling
    def poll(self) -> None:
        """Take the worker's results and start what is due; never blocks."""
        for event in self._jobs.drain():
            self._handle(event)
        if self.state is KinematicsState.INACTIVE or self._closed:
            return
        model = self.runner.model
        if model is None:
            return
        if model is not self._model:
            self._begin(model)
        elif self._slice_is_stale():
            self._pending = SLICE_JOB
        self._start_pending()
        self._show_progress()

    def _show_progress(self) -> None:
        """While deriving, the message counts the seconds (the operator sees it is working)."""
        if self.state is not KinematicsState.DERIVING or self._derive_started is None:
            return
        seconds = int(time.monotonic() - self._derive_started)
        if seconds >= 1 and seconds != self._shown_seconds:
            self._shown_seconds = seconds
            self._set_message(f"{self._deriving_text} {seconds} s so far; the other tabs work "
                              "meanwhile.")

    def marker(self) -> Marker | None:
        """Where the operator's current joints lie on the slice (recomputed when they move)."""
        model = self.runner.model
        if self.slice is None or model is not self._model or self.runner.q is None:
            return None
        q = np.asarray(self.runner.q, dtype=float)
        key = (id(model), q.tobytes())
        if key != self._marker_key:
            x, y = _slice_point(model, q)
            self._marker = Marker(x, y, model.manipulability(q), model.condition_number(q))
            self._marker_key = key
        return self._marker

    @property
    def busy(self) -> bool:
        return self._jobs.busy or self._pending is not None

    def wait_idle(self, timeout_s: float = 60.0) -> bool:
        """Run the due jobs to their end and take their results (scripts and tests)."""
        deadline = time.monotonic() + timeout_s
        self.poll()
        while self.busy:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self._jobs.join(remaining)
            self.poll()
        return True

    def close(self, timeout_s: float = 1.0) -> None:
        """Start nothing more; a derivation cannot be interrupted, its daemon thread is left."""
        self._closed = True
        self._pending = None
        self._jobs.join(timeout_s)

    # ------------------------------------------------------------ jobs
    def _begin(self, model) -> None:
        """A new robot: forget the old one's results, derive this one."""
        self._model = model
        self.summary, self.lines, self.slice = None, (), None
        self._marker = self._marker_key = None
        self._derived_text = ""
        self._auto_refresh = True
        self.state = KinematicsState.DERIVING
        self._pending = DERIVE_JOB
        self._derive_started, self._shown_seconds = None, 0
        self._deriving_text = (f"Deriving the Jacobian of {model.name} with SymPy (seconds the "
                               "first time for a robot file, then from the cache)...")
        self._set_message(self._deriving_text)

    def _slice_is_stale(self) -> bool:
        due = (self.state is KinematicsState.READY and self.slice is not None
               and self._auto_refresh and self._pending is None and not self._jobs.busy
               and not self.runner.moving)  # never during a stream: it keeps its timing
        if not due:
            return False
        moved = np.max(np.abs(np.asarray(self.runner.q, dtype=float) - self.slice.q))
        return bool(moved > self._refresh_after_rad)

    def _start_pending(self) -> None:
        if self._pending is None or self._jobs.busy:
            return
        job, self._pending = self._pending, None
        if job == DERIVE_JOB:
            self._derive_started = time.monotonic()
        model, q = self._model, np.array(self.runner.q, dtype=float)
        cache, resolution = self._cache, self._resolution
        self._running_for = model

        def derive(post):
            import lab

            started = time.perf_counter()
            if not _cached(model, cache):
                # SymPy holds the interpreter lock for seconds: derive in a process of its
                # own (into the disk cache), so the window keeps drawing meanwhile.
                _derive_in_child(model, cache)
            summary = lab.summary(model, cache)
            model.use_jacobian(lab.fast_jacobian(model, cache))  # from memory
            post(_Derived(model, summary, time.perf_counter() - started))
            post(_Sliced(model, lab.manipulability_slice(model, q, resolution, cache), q))

        def recompute(post):
            import lab

            post(_Sliced(model, lab.manipulability_slice(model, q, resolution, cache), q))

        self._jobs.start(job, derive if job == DERIVE_JOB else recompute)

    def _handle(self, event) -> None:
        if isinstance(event, _Derived) and event.model is self._model:
            self._take_summary(event)
        elif isinstance(event, _Sliced) and event.model is self._model:
            self.slice = _slice_view(event.model, event.slice, event.q)
            self._marker_key = None
            self._set_message(self._ready_message())
        elif isinstance(event, JobFailed):
            if self._running_for is self._model and self._model is not None:
                self._take_failure(event)
            self._running_for = None
        elif isinstance(event, JobDone):
            self._running_for = None

    def _take_summary(self, event: _Derived) -> None:
        summary = event.summary
        self.summary = summary
        self.lines = summary_lines(summary, event.model.position_only)
        self.state = KinematicsState.READY
        took = (f"{event.elapsed_s:.1f} s" if event.elapsed_s >= 1.0
                else f"{event.elapsed_s * 1000:.0f} ms")
        self._derived_text = (f"{summary.robot}: Jacobian ready after {took}"
                              + (" (from the cache)" if summary.from_cache else ""))
        self.log.say(Level.INFO, f"Kinematics: {self._derived_text}; the window now uses "
                          "the generated Jacobian.")
        self._set_message(self._ready_message())

    def _ready_message(self) -> str:
        if self.slice is None:
            return f"{self._derived_text}. Computing the manipulability slice..."
        return (f"{self._derived_text}. Slice: {self.slice.reachable_fraction:.0%} reachable "
                f"(grey: not); recomputed after {rad_to_deg(self._refresh_after_rad):g} deg of "
                "motion.")

    def _take_failure(self, event: JobFailed) -> None:
        name = self._model.name
        deriving = self.state is KinematicsState.DERIVING  # else the slice failed
        what = (f"The kinematics of {name} could not be derived" if deriving
                else f"The manipulability slice of {name} could not be computed")
        error = event.error
        if isinstance(error, ControllerError):
            text = f"{what}: {str(error).rstrip('.')}."
        else:
            text = (f"{what} ({type(error).__name__}: {error}); details are in the program "
                    "log.")
        if deriving:
            self.state = KinematicsState.FAILED
            text += " Press Derive again to retry."
        else:
            self._auto_refresh = False  # not again at every tick; the button retries
            text += " Press Recompute slice to retry."
        self.log.say(Level.ERROR, text)
        self._set_message(text)

    def _set_message(self, text: str) -> None:
        self.message = text
        self.revision += 1


# ---------------------------------------------------------------- the derivation's process
DERIVE_TIMEOUT_S = 600.0  # the lab bounds its own simplification; this bounds the process


def _cached(model, cache) -> bool:
    from lab.cache import content_key
    from lab.derivation import default_cache

    cache = cache if cache is not None else default_cache()
    key = content_key(model.spec)
    return cache.remembered(key) is not None or cache.load(key) is not None


def _derive_in_child(model, cache) -> None:
    """``lab.derive`` of the model's robot file in a spawned process, into the disk cache."""
    import multiprocessing

    directory = None if cache is None else str(cache.directory)
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        result = pool.apply_async(_derive_file, (str(model.spec.source), directory))
        result.get(DERIVE_TIMEOUT_S)  # re-raises the child's error here


def _derive_file(robot_file: str, cache_dir: str | None) -> None:
    import lab
    from robot_model import load_robot

    lab.derive(load_robot(robot_file), None if cache_dir is None else lab.DerivationCache(
        cache_dir))


# ---------------------------------------------------------------- text and units
def role_name(role, position_only: bool) -> str:
    """A singular factor's name for the robot it belongs to: a leg has a knee and a hip."""
    if position_only:
        return {"elbow": "knee", "shoulder": "hip"}.get(role.value, role.value)
    return role.value


def summary_lines(summary, position_only: bool = False) -> tuple[TextLine, ...]:
    """The singular conditions (what an operator needs first), the det factors, the Jacobian."""
    n = len(summary.symbols)
    lines = [TextLine(f"{summary.robot}: singular conditions", LineStyle.HEADING)]
    for condition in summary.singularities:
        lines.append(TextLine(f"{role_name(condition.role, position_only)}: "
                              f"{condition.condition}", LineStyle.FORMULA))
        lines.append(TextLine(condition.solution, LineStyle.DETAIL))
        lines.append(TextLine(condition.meaning, LineStyle.MEANING))
    lines.append(TextLine(f"Determinant: {summary.determinant_of}", LineStyle.HEADING))
    lines.append(TextLine("det = " + " * ".join(f"({f})" for f in summary.det_factors),
                          LineStyle.FORMULA))
    if summary.note:
        lines.append(TextLine(summary.note, LineStyle.NOTE))
    lines += [
        TextLine(f"Geometric Jacobian J(q), 6 x {n}, world frame", LineStyle.HEADING),
        TextLine("Rows vx vy vz: TCP velocity [m/s] per joint rate [rad/s]; rows wx wy wz: "
                 "angular velocity [rad/s] per joint rate. Lengths in m, angles in rad.",
                 LineStyle.NOTE),
        TextLine("Joints: " + ", ".join(f"{s} = {name}" for s, name in summary.symbols),
                 LineStyle.BODY),
        TextLine("Simplified completely." if summary.fully_simplified else
                 "Some entries are left unsimplified (the simplification is time-bounded); "
                 "they are still exact.", LineStyle.NOTE),
    ]
    symbols = [s for s, _name in summary.symbols]
    for row, entries in zip(JACOBIAN_ROWS, summary.jacobian, strict=True):
        for symbol, entry in zip(symbols, entries, strict=True):
            lines.append(TextLine(f"J[{row}, {symbol}] = {entry}", LineStyle.FORMULA))
    return tuple(lines)


def _slice_view(model, found, q) -> SliceView:
    """``found`` (lab.ManipulabilitySlice, SI) in operator units."""
    if found.unit == "rad":
        unit, convert = "deg", rad_to_deg
        title = f"{found.x_label} x {found.y_label}, the other joints as now"
    else:
        unit, convert = "mm", m_to_mm
        plane_y = float(m_to_mm(model.fk(q)[1, 3]))
        title = f"Sagittal plane through the foot, y = {plane_y:.1f} mm"
    values = np.asarray(found.values, dtype=float)
    return SliceView(title, f"{found.x_label} [{unit}]", f"{found.y_label} [{unit}]", unit,
                     convert(found.x), convert(found.y), values,
                     "manipulability", np.array(q, dtype=float),
                     float(np.mean(np.isfinite(values))))


def _slice_point(model, q) -> tuple[float, float]:
    """Where ``q`` [rad] lies on its robot's slice, in the slice's operator units."""
    if model.position_only:
        foot_mm = m_to_mm(model.fk(q)[:3, 3])
        return float(foot_mm[0]), float(foot_mm[2])
    joints_deg = rad_to_deg(q)
    return float(joints_deg[1]), float(joints_deg[2])


__all__ = ["KinematicsController", "KinematicsState", "LineStyle", "Marker", "SliceView",
           "TextLine", "summary_lines"]
