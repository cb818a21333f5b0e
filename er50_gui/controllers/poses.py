"""Named poses: list, save the current pose, go to, rename, delete, undo (no tkinter here).

The poses live in the operator-input layer's :class:`programs.pose_store.PoseStore`
(a file in mm and degrees, written atomically); this controller turns the
operator's clicks into store calls and store errors into sentences.

What would lose a saved pose asks first: saving under a name that exists,
and deleting, return a :class:`Confirmation` that the window puts to the
operator as a question and carries out only on "yes". A deleted pose can be
brought back with :meth:`PosesController.undo_delete` until the next delete.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from er50_gui.controllers.motion_runner import MotionRunner
from er50_gui.controllers.operator_log import Level, OperatorLog
from er50_gui.controllers.settings import SettingsForm
from errors import ControllerError
from units import m_to_mm


@dataclass(frozen=True)
class Confirmation:
    """A question for the operator; ``confirm()`` does what it asks about."""

    question: str
    confirm: Callable[[], bool]


class PosesController:
    def __init__(self, log: OperatorLog, runner: MotionRunner, settings: SettingsForm, store):
        self.log = log
        self.runner = runner
        self.settings = settings
        self.store = store  # a programs.pose_store.PoseStore
        self.revision = 0
        self.deleted = None  # (robot, NamedPose) of the last delete, for undo

    @classmethod
    def with_file(cls, log: OperatorLog, runner: MotionRunner, settings: SettingsForm,
                  path) -> PosesController:
        from programs.pose_store import PoseStore

        return cls(log, runner, settings,
                   PoseStore(path, notify=lambda text: log.say(Level.WARNING, text)))

    def robot_changed(self, _model) -> None:
        self.deleted = None  # an undo belongs to the robot it was deleted from
        self.revision += 1

    def _robot(self) -> str | None:
        model = self.runner.model
        return None if model is None else model.name

    def names(self) -> list[str]:
        """The saved poses of the current robot, in the store's order."""
        robot = self._robot()
        if robot is None:
            return []
        try:
            return [pose.name for pose in self.store.list(robot)]
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"Named poses: {exc}")
            return []

    def save(self, name: str) -> bool | Confirmation:
        """Save the current joints and TCP pose as ``name``; a Confirmation to replace one."""
        runner = self.runner
        name = name.strip()
        if not name:
            self.log.say(Level.ERROR, "Type a name for the pose first.")
            return False
        if runner.model is None or runner.moving:
            self.log.say(Level.ERROR, "Save a pose when the robot is loaded and standing still.")
            return False
        q = runner.q.copy()
        tcp = runner.model.fk(q)
        robot = self._robot()
        if name in self.names():
            return Confirmation(
                f"A pose named {name!r} exists for {robot}. Replace it with the current pose?",
                lambda: self._call(lambda: self.store.save(robot, name, q, tcp, overwrite=True),
                                   f"Replaced the pose {name!r} with the current pose."))
        return self._call(lambda: self.store.save(robot, name, q, tcp),
                          f"Saved the current pose as {name!r}.")

    def touch_up(self, name: str) -> bool | Confirmation:
        """A Confirmation whose ``confirm()`` replaces the pose ``name`` by the current pose
        (a pose taught by hand guiding); the question says how far the pose moves."""
        runner = self.runner
        name = name.strip()
        if not name:
            self.log.say(Level.ERROR, "Choose the named pose to touch up first.")
            return False
        if runner.model is None or runner.moving:
            self.log.say(Level.ERROR, "Touch up when the robot is loaded and standing still.")
            return False
        robot = self._robot()
        try:
            old = self.store.get(robot, name)
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"Named poses: {exc}")
            return False
        q = runner.q.copy()
        tcp = runner.model.fk(q)
        moves_mm = float(m_to_mm(np.linalg.norm(tcp[:3, 3] - old.tcp[:3, 3])))
        cosine = (np.trace(old.tcp[:3, :3].T @ tcp[:3, :3]) - 1.0) / 2.0
        turns_deg = float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))
        return Confirmation(
            f"Touch up the pose {name!r} of {robot} with the current pose? It moves "
            f"{moves_mm:.1f} mm and turns {turns_deg:.1f} deg.",
            lambda: self._call(lambda: self.store.save(robot, name, q, tcp, overwrite=True),
                               f"Touched up the pose {name!r}: moved {moves_mm:.1f} mm."))

    def go_to(self, name: str) -> bool:
        """MoveJ to a saved pose at the speed override."""
        runner = self.runner
        try:
            pose = self.store.get(self._robot(), name)
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"Named poses: {exc}")
            return False
        joints = np.asarray(pose.joints, float)
        model = runner.model
        if len(joints) != model.n:
            self.log.say(Level.ERROR, f"The pose {name!r} has {len(joints)} joints; "
                         f"{model.name} has {model.n}. Not moved.")
            return False
        outside = [n for n, v, (lo, hi) in zip(model.joint_names, joints, model.limits,
                                                strict=True) if not lo <= v <= hi]
        if outside:
            self.log.say(Level.ERROR, f"The pose {name!r} puts {', '.join(outside)} outside "
                         "the joint ranges of this robot; not moved.")
            return False
        from programs.pose_store import drift_text

        drift = drift_text(model, pose)
        if drift is not None:  # the joints are what moves; say where they now lead
            self.log.say(Level.WARNING, f"Named poses: {drift}.")
        settings = self.settings.settings("moved")
        if settings is None or not runner.idle_or_refuse("move"):
            return False
        q_start, override = runner.q.copy(), settings.speed_percent / 100.0

        def plan():
            from trajectory_planner import plan_movej

            return plan_movej(model, q_start, joints, speed_override=override)

        return runner.run_motion(f"go to {name!r}", plan)

    def rename(self, old: str, new: str) -> bool:
        new = new.strip()
        if not new:
            self.log.say(Level.ERROR, "Type the new name first.")
            return False
        return self._call(lambda: self.store.rename(self._robot(), old, new),
                          f"Renamed {old!r} to {new!r}.")

    def delete(self, name: str) -> Confirmation:
        """A Confirmation whose ``confirm()`` deletes the pose (undo brings it back)."""
        robot = self._robot()

        def delete() -> bool:
            try:
                pose = self.store.get(robot, name)
            except ControllerError as exc:
                self.log.say(Level.ERROR, f"Named poses: {exc}")
                return False
            if not self._call(lambda: self.store.delete(robot, name),
                              f"Deleted the pose {name!r}; Undo brings it back."):
                return False
            self.deleted = (robot, pose)
            return True

        return Confirmation(f"Delete the pose {name!r} of {robot}?", delete)

    def undo_delete(self) -> bool:
        if self.deleted is None:
            self.log.say(Level.ERROR, "Nothing to undo: no pose was deleted.")
            return False
        robot, pose = self.deleted
        if not self._call(lambda: self.store.save(robot, pose.name, pose.joints, pose.tcp),
                          f"The pose {pose.name!r} is back."):
            return False
        self.deleted = None
        return True

    def _call(self, action, done: str) -> bool:
        try:
            action()
        except ControllerError as exc:
            self.log.say(Level.ERROR, f"Named poses: {exc}")
            return False
        self.revision += 1
        self.log.say(Level.INFO, done)
        return True
