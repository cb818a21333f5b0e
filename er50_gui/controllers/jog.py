"""A teach pendant's jog: hold to move, release to stop; or one step per press.

No tkinter here. The window calls :meth:`JogController.press` when a jog
button (or its key) goes down and :meth:`JogController.release` when it
comes up.

* **Continuous** (the default, as on ABB, KUKA and Fanuc pendants): a press
  starts a motion toward the soft limit of the joint (or, for the TCP, a line
  or turn far along the axis) at the jog speed; the release decelerates it
  from the next sample. Where a limit, the workspace boundary or a singularity
  comes first, the motion is planned up to there and ends at rest, with a
  message.
* **Incremental**: each press moves by the step. Presses of the same button
  while a step runs are merged: their steps are added up and moved as one
  motion when the running one ends (another button waits until they are
  done, saying so). A step that would pass a limit stops at the limit, saying
  so. STOP drops the queued steps.

One held jog at a time: while one runs, other jog presses are refused until
it is released (so a release always stops what its press started).

Joint jogs run at ``jog_percent`` of each joint's maximum speed with the
joint's full acceleration, so they reach the jog speed within a few
samples (in T1 at the speed it allows: :func:`motion.speed_cap.joint_jog_speed`); TCP
jogs run at ``jog_linear_mm_s`` (at most 250 mm/s) or ``jog_angular_deg_s`` in the base or
the tool frame (:mod:`.jog_goals`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

from er50_gui.controllers import jog_goals
from er50_gui.controllers.active_frames import WORLD, ActiveFrames
from er50_gui.controllers.jog_goals import Frame
from er50_gui.controllers.motion_runner import MotionOutcome, MotionRunner, MotionStatus
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.settings import SettingsForm
from errors import InputError
from motion.speed_cap import joint_jog_speed
from units import deg_to_rad, mm_to_m

# A held TCP jog is planned this far ahead at the jog speed, at most a line of
# CONTINUOUS_LINE_M or a turn of CONTINUOUS_TURN_RAD; still held at its end, it goes on with
# the next stretch. (Planning is about linear in the samples: 30 s plan in ~0.1 s.)
CONTINUOUS_AHEAD_S = 30.0
CONTINUOUS_LINE_M = 2.0
CONTINUOUS_TURN_RAD = math.radians(170.0)  # less than half a turn: SLERP's way is unique
JOG_HOLD = "the held jog"  # a held jog's name in the deadman's words


class JogMode(enum.Enum):
    CONTINUOUS = "continuous"  # hold to move
    INCREMENTAL = "incremental"  # one step per press


@dataclass(frozen=True)
class JogAxis:
    """A joint (``joint`` its index) or a TCP axis (``tcp`` one of x y z roll pitch yaw)."""

    joint: int | None = None
    tcp: str | None = None

    def label(self, model) -> str:
        return model.joint_names[self.joint] if self.joint is not None else self.tcp


class JogController:
    def __init__(self, log: OperatorLog, runner: MotionRunner, settings: SettingsForm):
        self.log = log
        self.runner = runner
        self.settings = settings
        self.mode = JogMode.CONTINUOUS
        self.frame = Frame.BASE
        self.frames: Callable[[], ActiveFrames] = lambda: WORLD  # the tool and wobj in force
        self.revision = 0
        self._held: tuple[JogAxis, int] | None = None  # the continuous jog in progress
        self._pending: tuple[JogAxis, int, int] | None = None  # (axis, direction, presses)
        self._in_flight = False  # a jog of ours started and its end not yet taken

    def robot_changed(self, _model) -> None:
        self._held = self._pending = None

    def set_mode(self, mode: JogMode) -> None:
        self.mode = JogMode(mode)
        self.revision += 1

    def set_frame(self, frame: Frame) -> None:
        self.frame = Frame(frame)
        self.revision += 1

    # ------------------------------------------------------------ press and release
    def press(self, axis: JogAxis, direction: int) -> bool:
        """A jog button went down (a key's auto-repeat presses again: merged)."""
        direction = 1 if direction > 0 else -1
        if self.mode is JogMode.CONTINUOUS:
            if self._held is not None and self.runner.moving:
                if self._held == (axis, direction):
                    return True  # the key repeats while held: the jog runs on
                self.log.say(Level.WARNING, "One jog at a time: release the held one first.")
                return False
            self._held = None
            if not self._start(axis, direction, None):
                return False
            self._held = (axis, direction)
            # watched: the window's heartbeat gone, it is released as by its key
            self.runner.deadman.hold(JOG_HOLD, lambda: self.release(axis, direction))
            return True
        if self._pending is not None or self._jogging():
            return self._merge(axis, direction)
        return self._start(axis, direction, 1)

    def stop(self) -> None:
        """STOP: no queued step and no held jog survive it (the runner halts the motion)."""
        self._held = self._pending = None
        self.runner.deadman.let_go(JOG_HOLD)
        self.revision += 1

    def release(self, axis: JogAxis, direction: int) -> None:
        """A jog button came up: a continuous jog stops within one sample period."""
        direction = 1 if direction > 0 else -1
        if self._held == (axis, direction):
            self._held = None
            self.runner.deadman.let_go(JOG_HOLD)
            self.runner.stop("jog released")

    # ------------------------------------------------------------ motions
    def _jogging(self) -> bool:
        """A step of ours runs, or has ended and its end is not yet taken (the runner's worker
        still finishing): a press now is merged into the next step, never refused."""
        return self._in_flight

    def _merge(self, axis: JogAxis, direction: int) -> bool:
        if self.runner.busy and not self._jogging():
            return self._start(axis, direction, 1)  # refused with the runner's reason
        if self._pending is None or self._pending[:2] == (axis, direction):
            presses = 0 if self._pending is None else self._pending[2]
            self._pending = (axis, direction, presses + 1)
            self.revision += 1
            return True
        self.log.say(Level.WARNING, "Steps of another jog button are still queued; press this "
                     "one when they are done.")
        return False

    def _next(self) -> None:
        """A jog ended: move the merged presses as one motion."""
        if self._pending is None:
            return
        axis, direction, presses = self._pending
        self._pending = None
        self._start(axis, direction, presses)

    def _start(self, axis: JogAxis, direction: int, steps: int | None) -> bool:
        """Jog ``steps`` increments, or continuously (``steps`` None)."""
        runner = self.runner
        if not runner.idle_or_refuse("jog"):
            return False
        settings = self.settings.settings("jogged")
        if settings is None:
            return False
        model, q = runner.model, runner.q.copy()
        try:
            if axis.joint is not None:
                plan, text, clamped = self._joint_plan(model, q, axis.joint, direction, steps,
                                                       settings)
            else:
                plan, text = self._tcp_plan(model, q, axis.tcp, direction, steps, settings)
                clamped = None
        except InputError as exc:
            self.log.say(Level.ERROR, str(exc))
            return False
        sign = "+" if direction > 0 else "-"
        label = f"jog {axis.label(model)} {sign}{text}"
        stops = {}  # why the motion ends before the release, filled by the plan

        def planned():
            result = plan()
            if not result.ok and result.trajectory is not None and result.fraction > 0:
                stops["reason"] = result.message  # moves up to there, at rest
                from motion.plan_result import PlanStatus  # brings the toolbox: not at start-up

                result = dataclasses.replace(result, status=PlanStatus.OK, fraction=1.0)
            return result

        def finished(outcome: MotionOutcome) -> None:
            self._in_flight = False
            held = steps is None and self._held == (axis, direction)
            if outcome.status is MotionStatus.COMPLETED and held and axis.joint is None \
                    and "reason" not in stops:
                self._start(axis, direction, None)  # still held: the next stretch
                return
            if steps is None and self._held == (axis, direction):  # held no longer
                self._held = None
                self.runner.deadman.let_go(JOG_HOLD)
            if outcome.status is MotionStatus.COMPLETED and steps is None:
                self.log.say(Level.WARNING, f"{label}: stopped at the end of the jog range. "
                             + stops.get("reason", "The joint is at its soft limit."))
            elif outcome.status is MotionStatus.COMPLETED and "reason" in stops:
                self.log.say(Level.WARNING, f"{label}: moved only part of the step. "
                             + stops["reason"])
            elif outcome.status is MotionStatus.COMPLETED and clamped:
                self.log.say(Level.WARNING, f"{label}: {clamped}")
            if outcome.status is MotionStatus.COMPLETED:
                self._next()
            else:  # stopped, refused or failed: the queued presses go with it
                self._pending = None

        self._in_flight = runner.run_motion(label, planned, finished, check_ahead=True,
                                            automatic=False, held=steps is None)
        return self._in_flight

    def _joint_plan(self, model, q, joint, direction, steps, settings):
        lower, upper = model.limits[joint]
        if steps is None:  # held: as far as the soft limit, the release stops it
            step = direction * (upper - lower)
            text = f" at {settings.jog_percent:g} %"
        else:
            step = direction * float(deg_to_rad(settings.joint_step_deg)) * steps
            text = f"{settings.joint_step_deg * steps:g} deg"
        goal, stopped = jog_goals.joint_goal(model, q, joint, step)
        clamped = None
        if steps is not None and stopped:
            clamped = (f"{model.joint_names[joint]} stopped at the end of its range, short of "
                       "the step.")
        speed = joint_jog_speed(model, q, joint, model.max_speed[joint] * settings.jog_percent
                                / 100.0, self.runner.mode)
        accel = model.max_accel[joint]

        def plan():
            from motion.jog_motion import plan_joint_jog

            return plan_joint_jog(model, q, goal, joint, speed, accel)

        return plan, text, clamped

    def _tcp_plan(self, model, q, axis, direction, steps, settings):
        linear = axis in jog_goals.LINEAR_AXES
        if steps is None:
            amount = float(min(CONTINUOUS_LINE_M, mm_to_m(settings.jog_linear_mm_s) *
                               CONTINUOUS_AHEAD_S) if linear else
                           min(CONTINUOUS_TURN_RAD, deg_to_rad(settings.jog_angular_deg_s) *
                               CONTINUOUS_AHEAD_S))
            text = (f" at {settings.jog_linear_mm_s:g} mm/s" if linear
                    else f" at {settings.jog_angular_deg_s:g} deg/s")
        elif linear:
            amount = float(mm_to_m(settings.linear_step_mm)) * steps
            text = f"{settings.linear_step_mm * steps:g} mm"
        else:
            amount = min(float(deg_to_rad(settings.angular_step_deg)) * steps,
                         CONTINUOUS_TURN_RAD)
            text = f"{math.degrees(amount):g} deg"
        frames = self.frames()
        text += f" ({self.frame.value} frame)" if frames.default else \
            f" ({self.frame.value} frame; {frames.text})"
        target = jog_goals.tcp_goal(model, q, axis, direction * amount, self.frame, frames)
        speed = float(mm_to_m(settings.jog_linear_mm_s))
        omega = float(deg_to_rad(settings.jog_angular_deg_s))

        def plan():
            from trajectory_planner import plan_movel

            return plan_movel(model, q, target, speed, orientation_speed_rad_s=omega)

        return plan, text


__all__ = ["Frame", "JogAxis", "JogController", "JogMode"]
