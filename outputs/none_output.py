"""The ``none`` output: a preview. Samples are gate-checked (and collision-checked when
given a scene) and paced, then go nowhere. It assumes the robot at ``model.home`` unless
opened with ``start_q``."""

from __future__ import annotations

from outputs.base import Output


class NoneOutput(Output):
    """Drives nothing; useful to preview a trajectory in real time (``on_sample`` draws it)."""

    name = "none"

    def _deliver(self, time_s, q, first) -> None:
        pass
