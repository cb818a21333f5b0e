"""The ``none`` output: a preview. Samples are gate-checked and paced, then go nowhere."""

from __future__ import annotations

from outputs.base import Output


class NoneOutput(Output):
    """Drives nothing; useful to preview a trajectory in real time (``on_sample`` draws it)."""

    name = "none"

    def _deliver(self, time_s, q, first) -> None:
        pass
