"""Named poses: list, save the current pose, go to, rename, delete (no tkinter here).

The poses live in the motion layer's :class:`motion.pose_store.PoseStore`
(a file in mm and degrees, written atomically); this controller only turns
the operator's clicks into store calls and store errors into sentences.
"""

from __future__ import annotations

import numpy as np

from er50_gui.operator_controller import Level, OperatorController
from errors import ControllerError


class PosesController:
    def __init__(self, operator: OperatorController, store):
        self.operator = operator
        self.store = store  # a motion.pose_store.PoseStore
        self.revision = 0

    @classmethod
    def with_file(cls, operator: OperatorController, path) -> PosesController:
        from motion.pose_store import PoseStore

        return cls(operator, PoseStore(path, notify=lambda text: operator.say(Level.WARNING, text)))

    def _robot(self) -> str | None:
        model = self.operator.model
        return None if model is None else model.name

    def names(self) -> list[str]:
        """The saved poses of the current robot, in the store's order."""
        robot = self._robot()
        if robot is None:
            return []
        try:
            return [pose.name for pose in self.store.list(robot)]
        except ControllerError as exc:
            self.operator.say(Level.ERROR, f"Named poses: {exc}")
            return []

    def save(self, name: str) -> bool:
        """Save the current joints and TCP pose under ``name`` (replacing a pose of that name)."""
        operator = self.operator
        name = name.strip()
        if not name:
            operator.say(Level.ERROR, "Type a name for the pose first.")
            return False
        if operator.model is None or operator.moving:
            operator.say(Level.ERROR, "Save a pose when the robot is loaded and standing still.")
            return False
        q = operator.q.copy()
        return self._call(lambda: self.store.save(self._robot(), name, q, operator.model.fk(q)),
                          f"Saved the current pose as {name!r}.")

    def go_to(self, name: str) -> bool:
        """MoveJ to a saved pose at the speed override."""
        operator = self.operator
        try:
            pose = self.store.get(self._robot(), name)
        except ControllerError as exc:
            operator.say(Level.ERROR, f"Named poses: {exc}")
            return False
        joints = np.asarray(pose.joints, float)
        model = operator.model
        outside = [n for n, v, (lo, hi) in zip(model.joint_names, joints, model.limits,
                                                strict=True) if not lo <= v <= hi]
        if outside:
            operator.say(Level.ERROR, f"The pose {name!r} puts {', '.join(outside)} outside "
                         "the joint ranges of this robot; not moved.")
            return False
        return operator.move_to_joints(joints, f"go to {name!r}")

    def rename(self, old: str, new: str) -> bool:
        new = new.strip()
        if not new:
            self.operator.say(Level.ERROR, "Type the new name first.")
            return False
        return self._call(lambda: self.store.rename(self._robot(), old, new),
                          f"Renamed {old!r} to {new!r}.")

    def delete(self, name: str) -> bool:
        return self._call(lambda: self.store.delete(self._robot(), name),
                          f"Deleted the pose {name!r}.")

    def _call(self, action, done: str) -> bool:
        try:
            action()
        except ControllerError as exc:
            self.operator.say(Level.ERROR, f"Named poses: {exc}")
            return False
        self.revision += 1
        self.operator.say(Level.INFO, done)
        return True
