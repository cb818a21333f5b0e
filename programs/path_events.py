"""Events on the path of a MoveL/MoveC: ``trigger`` outputs and ``stitch`` welds, as resolved.

A :class:`Trigger` sets a digital output where the TCP has travelled ``at`` along the
next MoveL/MoveC (from its start, or before its end); a :class:`Stitch` switches the arc
on for ``weld`` and off for ``gap`` along the moves under the arc, the pattern continuing
across the blended moves of one chain. Both are planned into events at samples of the
motion by :mod:`programs.path_timing`. After a pause, :func:`rest_along` shifts them onto
the rest of the move, so that nothing already passed fires again and the stitch pattern
keeps its phase.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from programs.syntax import ProgramError
from units import mm_to_m

# Positions closer than this [m] are one (the samples' arc length is summed in floats).
SAME_M = 1e-9


@dataclass(frozen=True)
class Trigger:
    line: int
    column: int  # of at= (for the error of a distance beyond the move)
    name: str  # the digital output
    value: int  # 0 or 1
    at_m: float  # distance along the move [m]
    from_end: bool = False  # measured back from the move's end
    # on the rest of a paused move: how far along it the rest begins [m] (a position before
    # the rest is past, not an error); None: the whole move
    skipped_m: float | None = None


@dataclass(frozen=True)
class Stitch:
    weld_m: float  # the arc on for this far [m]
    gap_m: float  # then off for this far [m]
    line: int = field(default=0, compare=False)
    # the pattern's position at the chain's start [m]: 0, or where a pause's rest begins
    phase_m: float = field(default=0.0, compare=False)
    skipped_m: float = field(default=0.0, compare=False)  # of the rest's first move, done

    def on_at(self, s_m: float) -> bool:
        """Whether the arc burns at chain distance s [m] (just after it)."""
        period = self.weld_m + self.gap_m
        return (self.phase_m + s_m + SAME_M) % period < self.weld_m

    def changes(self, length_m: float) -> list[float]:
        """Chain distances in (0, length] [m] where the arc goes off or on again."""
        period, out = self.weld_m + self.gap_m, []
        start = self.phase_m - self.phase_m % period  # the period the chain begins in
        while start - self.phase_m <= length_m + SAME_M:
            for edge in (start, start + self.weld_m):
                s = edge - self.phase_m
                if SAME_M < s <= length_m + SAME_M:
                    out.append(min(s, length_m))
            start += period
        return out


def trigger_of(ins) -> Trigger:
    a = ins.args
    return Trigger(ins.line, a["at"].column, a["do"].value, a["value"].value,
                   float(mm_to_m(a["at"].value)),
                   "from" in a and a["from"].value == "end")


def stitch_of(ins) -> Stitch | None:
    a = ins.args
    if "" in a:
        return None
    return Stitch(float(mm_to_m(a["weld"].value)), float(mm_to_m(a["gap"].value)), ins.line)


def attach_triggers(pending: list[Trigger], move, source):
    """``move`` with the triggers written before it; ProgramError when it is a MoveJ."""
    if not pending:
        return move
    if move.kind.value == "movej":
        first = pending[0]
        raise ProgramError(source, first.line, 1, "a trigger whose next move is a movej",
                           "a trigger before a movel or movec (the move it applies to)")
    return dataclasses.replace(move, triggers=tuple(pending))


def check_no_pending(pending: list[Trigger], source) -> None:
    if pending:
        first = pending[0]
        raise ProgramError(source, first.line, 1, "a trigger that no move follows",
                           "a trigger before the movel or movec it applies to")


def rest_along(program, line: int, chain_m: float, move_m: float):
    """The program whose move at ``line`` goes on from ``move_m`` [m] along it (``chain_m``
    along its chain): its triggers shifted onto the rest (those passed left out: the
    engine restores the state they made), its stitch pattern continued from ``chain_m``."""

    def rest(move):
        triggers = []
        for trigger in move.triggers:
            at = trigger.at_m if trigger.from_end else trigger.at_m - move_m
            if trigger.from_end or at > SAME_M:
                triggers.append(dataclasses.replace(trigger, at_m=at, skipped_m=move_m))
        stitch = None if move.stitch is None else dataclasses.replace(
            move.stitch, phase_m=chain_m, skipped_m=move_m)
        return dataclasses.replace(move, triggers=tuple(triggers), stitch=stitch)

    return dataclasses.replace(program, steps=tuple(
        rest(s) if getattr(s, "line", None) == line and hasattr(s, "triggers") else s
        for s in program.steps))
