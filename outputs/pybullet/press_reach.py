"""What a contact force presses: the first part of the planner's model along its direction.

A ``contact force=N dir=[..] max_mm=MM`` moves the TCP off its path along ``dir`` until
the surface pushes back, at most ``max_mm``; the part it presses is the first body a ray
from the TCP along ``dir`` meets within that reach (programs.press_check). The rays are
cast in a DIRECT client of their own holding the scene only (the floor, the obstacles at
their nominal poses, the seams): in the collision checker's client they would meet the
robot's own tool first. A ray starts :data:`BACK_M` behind the TCP, so a wire already on
the surface (or the WIRE_PENETRATION_M it may be in it) still finds it.
"""

from __future__ import annotations

import numpy as np

from outputs.pybullet import bullet
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.collision import WIRE_PENETRATION_M, create_obstacle
from outputs.pybullet.seam_bodies import create_seam
from outputs.scene import Scene

BACK_M = WIRE_PENETRATION_M + 0.001  # a ray starts this far behind the TCP [m]
FLOOR = "floor"


class PartsAlong:
    """The scene in a client of its own, for ray casts; ``close()`` when done."""

    def __init__(self, scene: Scene):
        self.client = bullet.connect(gui=False)
        try:
            self._names: dict[int, tuple[str, bool]] = {}  # body -> (name, weldable)
            if scene.floor_z is not None:
                floor = bullet.create_floor(self.client, scene.floor_z)
                self._names[floor] = (FLOOR, False)
            for obstacle in scene.obstacles:
                body = create_obstacle(self.client, obstacle, visual=False)
                self._names[body] = (obstacle.name, obstacle.weldable)
            for seam in scene.seams:  # a groove: where the wire welds, pressed by nothing
                self._names[create_seam(self.client, seam)] = (seam.name, False)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        if self.client is not None:
            bullet.disconnect(self.client)
        self.client = None

    def __enter__(self) -> PartsAlong:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def first(self, origins, direction, reach_m: float) -> list[tuple[str, bool] | None]:
        """Per origin (N, 3) [m]: (name, weldable) of the first body along ``direction``
        (unit) within ``reach_m`` of it (from BACK_M behind), or None."""
        origins = np.asarray(origins, dtype=float).reshape(-1, 3)
        direction = np.asarray(direction, dtype=float)
        starts = origins - BACK_M * direction
        ends = origins + reach_m * direction
        found = []
        with bullet.errors_as_output_error("the contact's reach check"):
            for a in range(0, len(starts), pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE):
                b = a + pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE
                hits = pybullet.rayTestBatch(starts[a:b].tolist(), ends[a:b].tolist(),
                                             physicsClientId=self.client)
                found += [self._names.get(hit[0]) if hit[0] >= 0 else None for hit in hits]
        return found
