"""A program's waits against the timeline's bounds, from its text alone.

A program of hours of ``wait`` is refused before its robot is loaded or anything is
resolved (issue 20: a refusal within 2 s and 300 MB; loading the toolbox alone is seconds
and 200 MB). The pre-check (:func:`programs.plan.plan_program`) adds the moves' chords to
the same total once the program is resolved.
"""

from __future__ import annotations

from motion.plan_checks import check_rate
from motion.trajectory import check_length
from programs.language.structure import where


def check_written_waits(instructions, rate_hz) -> None:
    """TrajectoryTooLongError at the first ``wait`` by which the program's waits exceed
    the timeline at ``rate_hz`` (InputError for a rate out of range)."""
    dt = 1.0 / check_rate(rate_hz)
    total = 0.0
    for instruction in instructions:
        if instruction.keyword == "wait":
            total += float(instruction.args[""].value)
            check_length(total, dt, f"line {where(instructions, instruction.line)}: the "
                         "program's waits up to it")
