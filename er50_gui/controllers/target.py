"""The target: the form as typed, its IK solutions, the selected one, and Move (MoveJ or MoveL).

No tkinter here. The solutions on the screen always belong to a target the
form can show: :attr:`TargetController.solved` keeps the values they were
solved for, and a command never acts on a target the screen does not show.

* **MoveJ** goes to the selected solution. When the form no longer shows the
  solved target (typed over, or never solved), Move solves the typed target,
  shows its solutions and refuses, saying so: the operator sees where the
  robot would go before it goes there.
* **MoveL** plans a straight line to the typed target (solving it first, so
  the table shows it too); its configuration is the start's.
* An invalid field refuses both and stays marked: the marks are computed from
  the texts as they are, so no key release can clear one.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass

import numpy as np

from er50_gui.controllers import target_form
from er50_gui.controllers.motion_runner import MotionOutcome, MotionRunner, MotionStatus
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.settings import SettingsForm
from errors import ControllerError
from units import mm_to_m, rad_to_deg


class MoveMode(enum.Enum):
    MOVEJ = "MoveJ"  # joint interpolation to the selected solution
    MOVEL = "MoveL"  # straight TCP line to the typed target


@dataclass(frozen=True)
class SolutionRow:
    """One line of the solutions table, in operator units."""

    index: int  # 0-based, as the IK returns them
    joints_deg: tuple[float, ...]
    valid: bool
    note: str  # "within limits" or "outside: joint_3"
    distance_s: float
    configuration: str

    @property
    def number(self) -> int:
        """As the operator counts: from 1."""
        return self.index + 1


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
class _Solved:
    values: dict  # the form's values the solutions belong to (operator units)
    target: np.ndarray  # SI: (4, 4), or (3,) for a position-only robot
    ik: object  # IKResult
    view: SolveView


class TargetController:
    def __init__(self, log: OperatorLog, runner: MotionRunner, settings: SettingsForm):
        self.log = log
        self.runner = runner
        self.settings = settings
        self.fields: tuple[target_form.FieldSpec, ...] = ()
        self.texts: dict[str, str] = {}
        self.mode = MoveMode.MOVEJ
        self.solved: _Solved | None = None
        self.selected: int | None = None
        self.revision = 0
        self._info = None  # (solved, selected, model, SelectionInfo) of the last one computed

    # ------------------------------------------------------------ robot
    def robot_changed(self, model) -> str | None:
        """A new robot: its fields, the form at its home pose; old solutions are dropped."""
        dropped = self.solved is not None
        self.fields = target_form.target_fields(model)
        self.texts = target_form.texts_from_pose(model, model.fk(self.runner.q))
        self.solved = self.selected = None
        self.revision += 1
        return "the solutions" if dropped else None

    # ------------------------------------------------------------ the form
    @property
    def errors(self) -> dict[str, str]:
        """The reason per marked field, for the texts as they are now."""
        return dict(target_form.check_form(self.fields, self.texts).errors)

    @property
    def target(self) -> np.ndarray | None:
        """The solved target (SI) the table shows, for the 3D view."""
        return None if self.solved is None else self.solved.target

    @property
    def view(self) -> SolveView | None:
        return None if self.solved is None else self.solved.view

    def shows_solved(self) -> bool:
        """Whether the form shows the target the solutions belong to."""
        return self.solved is not None and target_form.same_values(
            self.fields, self.texts, self.solved.values)

    def set_text(self, key: str, text: str) -> None:
        if self.texts.get(key) != text:
            self.texts[key] = text
            self.revision += 1

    def set_mode(self, mode: MoveMode) -> None:
        self.mode = MoveMode(mode)
        self.revision += 1

    def use_current_pose(self) -> bool:
        runner = self.runner
        if not runner.model_or_refuse():
            return False
        self.texts = target_form.texts_from_pose(runner.model, runner.model.fk(runner.q))
        self.revision += 1
        return True

    # ------------------------------------------------------------ solve
    def solve(self, doing: str = "solved") -> SolveView | None:
        """Every IK solution of the typed target; the nearest valid one selected."""
        runner = self.runner
        if not runner.model_or_refuse():
            return None
        started = time.perf_counter()
        check = target_form.check_form(self.fields, self.texts)
        if not check.ok:
            self.log.say(Level.ERROR, target_form.refusal(doing, self.fields, check.errors))
            return None
        model = runner.model
        target = target_form.target_from_values(model, check.values)
        try:
            result = model.ik(target, runner.q)
        except ControllerError as exc:
            self.log.say(Level.ERROR, str(exc))
            return None
        rows = tuple(
            SolutionRow(i, tuple(float(v) for v in rad_to_deg(s.q)), s.within_limits,
                        "within limits" if s.within_limits else
                        "outside: " + ", ".join(s.blocked_by),
                        s.distance, s.configuration)
            for i, s in enumerate(result.solutions))
        view = SolveView(result.status.value, result.message, rows, result.best,
                         time.perf_counter() - started)
        self.solved = _Solved(dict(check.values), target, result, view)
        self.selected = result.best
        self.revision += 1
        level = Level.INFO if result.status.has_solution else Level.WARNING
        self.log.say(level, result.message)
        return view

    def select(self, index: int) -> SelectionInfo | None:
        """Choose another solution of the table (any row; only valid ones can be moved to)."""
        if self.solved is None or not 0 <= index < len(self.solved.ik.solutions):
            self.log.say(Level.ERROR, "Choose a row of the solutions table first.")
            return None
        self.selected = int(index)
        self.revision += 1
        info = self.selection_info()
        if not info.valid:
            self.log.say(Level.WARNING, f"Solution {index + 1} cannot be used: "
                         f"{self.solved.view.rows[index].note}.")
        return info

    def selection_info(self) -> SelectionInfo | None:
        """Computed once per selection (the window asks at every tick)."""
        if self.solved is None or self.selected is None:
            return None
        info = self._info
        if info is None or info[0] is not self.solved or info[1] != self.selected or \
                info[2] is not self.runner.model:
            info = self._info = (self.solved, self.selected, self.runner.model,
                                 self._selection_info())
        return info[3]

    def _selection_info(self) -> SelectionInfo:
        model = self.runner.model
        solution = self.solved.ik.solutions[self.selected]
        condition = model.condition_number(solution.q)
        return SelectionInfo(self.selected, solution.within_limits,
                             model.manipulability(solution.q), condition,
                             _near_singular_text(model, solution.q, condition))

    # ------------------------------------------------------------ move
    def move(self) -> bool:
        """MoveJ to the selected solution, or MoveL to the typed target, at the speed override."""
        runner = self.runner
        if not runner.idle_or_refuse("move"):
            return False
        settings = self.settings.settings("moved")
        if settings is None:
            return False
        check = target_form.check_form(self.fields, self.texts)
        if not check.ok:
            self.log.say(Level.ERROR, target_form.refusal("moved", self.fields, check.errors))
            return False
        if self.mode is MoveMode.MOVEL:
            return self._movel(settings)
        if not self.shows_solved():
            if self.solve("moved") is not None:
                self.log.say(Level.WARNING, "Not moved: the target was changed since its "
                             "solutions were shown. They are shown now: check the selected "
                             "one and press Move again.")
            return False
        if self.selected is None:
            self.log.say(Level.ERROR, "Not moved: this target has no solution within the "
                         "joint limits.")
            return False
        solution = self.solved.ik.solutions[self.selected]
        if not solution.within_limits:
            self.log.say(Level.ERROR, f"Not moved: solution {self.selected + 1} puts "
                         f"{', '.join(solution.blocked_by)} outside the joint ranges; choose "
                         "one within the limits.")
            return False
        model, q_start, goal = runner.model, runner.q.copy(), solution.q.copy()
        override = settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_movej
            return plan_movej(model, q_start, goal, speed_override=override)

        return runner.run_motion(f"MoveJ to solution {self.selected + 1}", plan)

    def _movel(self, settings) -> bool:
        runner = self.runner
        if not self.shows_solved() and self.solve("moved") is None:
            return False
        chosen = None if self.selected is None else self.solved.ik.solutions[self.selected]
        model, q_start, target = runner.model, runner.q.copy(), self.solved.target.copy()
        speed = float(mm_to_m(settings.tcp_speed_mm_s))
        override = settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_movel
            return plan_movel(model, q_start, target, speed, speed_override=override)

        def finished(outcome: MotionOutcome) -> None:
            # MoveL keeps the start's configuration; say so when that is not the chosen one.
            end = None if outcome.trajectory is None else outcome.trajectory.q[-1]
            if outcome.status is MotionStatus.COMPLETED and end is not None and \
                    chosen is not None and np.max(np.abs(end - chosen.q)) > 1e-6:
                self.log.say(Level.INFO, "MoveL kept the start's configuration; it ended in "
                             f"another solution than the selected one ({chosen.configuration}).")

        return runner.run_motion("MoveL", plan, finished)


def _near_singular_text(model, q, condition: float) -> str:
    """A warning when q is near a singularity (by name where the model can tell), else ""."""
    from robot_model import near_singularity

    nearness = near_singularity(model, q, condition)
    if not nearness.near:
        return ""
    return (f"Near {nearness.what} (condition number {condition:.0f}): Cartesian motion there "
            "is slow or impossible.")
