"""The URDF source and collision checker in PyBullet, given to every output's base class.

:class:`~outputs.base.Output` imports none of PyBullet: each output passes
:data:`PYBULLET_CHECKS` (or another :class:`~outputs.base.OutputChecks`), so the
base, the collision check and the PyBullet plumbing import one way only.
PyBullet itself is imported when a check is first made.
"""

from __future__ import annotations

from pathlib import Path


class PyBulletChecks:
    """:class:`~outputs.base.OutputChecks` done in PyBullet (DIRECT clients of their own)."""

    def urdf_source(self, model, urdf: str | Path | None, tool=None):
        from outputs.pybullet.urdf_source import urdf_for

        return urdf_for(model, urdf, tool)

    def urdf_mismatch(self, model, path: Path) -> str | None:
        from outputs.pybullet.urdf_source import fk_mismatch

        return fk_mismatch(model, path)

    def collision_checker(self, model, urdf_path: Path, scene):
        from outputs.pybullet.collision import CollisionChecker

        return CollisionChecker(model, urdf_path, scene)


PYBULLET_CHECKS = PyBulletChecks()
