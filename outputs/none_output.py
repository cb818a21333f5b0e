"""The ``none`` output: a preview. Samples are gate-checked (and collision-checked when
given a scene) and paced, then go nowhere. It assumes the robot at ``model.home`` unless
opened with ``start_q``. ``pace="fast"`` paces them on a virtual clock, as fast as they are
checked (:class:`~outputs.streaming.Pace`)."""

from __future__ import annotations

from pathlib import Path

from outputs.base import Output
from outputs.pybullet.checks import PYBULLET_CHECKS
from outputs.safety_gate import SPEED_MARGIN


class NoneOutput(Output):
    """Drives nothing; useful to preview a trajectory in real time (``on_sample`` draws it)."""

    name = "none"

    def __init__(self, model, speed_margin: float = SPEED_MARGIN, *, scene=None,
                 urdf: str | Path | None = None, pace: str = "real"):
        super().__init__(model, speed_margin, scene=scene, urdf=urdf, checks=PYBULLET_CHECKS,
                         pace=pace)

    def _deliver(self, time_s, q, first) -> None:
        pass
