"""Path events planned: each trigger, stitch edge and blended schedule change at a sample.

Distances are the arc length of the motion's programmed path (its TCP samples, a weave's
offset left out), summed sample to sample. A move's path runs over its own samples,
from the sample before its first (where it leaves the previous move: the start of the
zone before it, whose blend belongs to the move it leads into) to its last (where its own
zone begins, or its end point). An event at distance d is at the first sample at or after
d, so it comes within one sample of d. The arc along a chain under ``arc on``: the
schedule in force (changed at a blended corner, at the first sample of the move after
it), switched off in a stitch's gaps; each change is an ``arc`` event at its sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from programs.path_events import SAME_M
from programs.resolve import Event, EventKind
from programs.syntax import ProgramError
from units import m_to_mm

# A trigger's distance may pass the move's sampled length by this much [m] (rounding).
LENGTH_TOLERANCE_M = 1e-6


@dataclass(frozen=True)
class ArcState:
    """The arc as the program has it at a point while it is planned."""

    schedule: int  # the schedule in force (0: the arc is off)
    restart_m: float  # its re-strike overlap [m]
    torch: int  # what the torch has there: the schedule, or 0 in a stitch's gap


@dataclass(frozen=True)
class PathEvent:
    sample: int  # of the motion
    event: Event
    along_m: float  # from its move's start [m] (a corner's: the move it leads into; a
    # trigger's on the rest after a pause: from the whole move's start)
    chain_m: float  # along the motion's path, as programmed [m]


def distances(centre) -> np.ndarray:
    """(N,) arc length [m] of the path from its first sample."""
    steps = np.linalg.norm(np.diff(np.asarray(centre, float), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def move_spans(lines, moves) -> list[tuple[int, int]]:
    """(start sample, end sample) of each move's path (see the module's docstring)."""
    spans, previous_end = [], 0
    lines = np.asarray(lines)
    # every line's first and last sample in one pass (a scan per move was quadratic in a
    # chain of thousands of moves)
    values, firsts = np.unique(lines, return_index=True)
    lasts = len(lines) - 1 - np.unique(lines[::-1], return_index=True)[1]
    # every move's line looked up at once (a search per move cost a few µs each)
    if not len(values):
        return [(0, 0)] * len(moves)
    keys = np.array([move.line for move in moves], dtype=values.dtype)
    at = np.searchsorted(values, keys)
    inside = np.minimum(at, len(values) - 1)
    present = (at < len(values)) & (values[inside] == keys)
    for found, first, last in zip(present.tolist(), firsts[inside].tolist(),
                                  lasts[inside].tolist(), strict=True):
        if not found:  # went nowhere: a point where the previous one ended
            spans.append((previous_end, previous_end))
            continue
        spans.append((max(first - 1, 0), last))
        previous_end = last
    return spans


def sample_at(path, position_m: float, start: int, end: int) -> int:
    """The first sample in start..end at or after ``position_m`` along the path."""
    k = start + int(np.searchsorted(path[start:end + 1], position_m - SAME_M, side="left"))
    return min(k, end)


def chain_events(source, moves, corners, lines, centre, arc: ArcState, where=str):
    """(the path events of one planned chain in sample order, its arc length (N,), the arc
    after it). ``corners``: {index of a move in ``moves``: the schedule changes written
    before it}. ProgramError at a trigger's line when its distance passes its move (its key;
    ``where(key)`` names a move's line in the message)."""
    path = distances(centre)
    spans = move_spans(lines, moves)
    found = []  # (sample, chain position, order, PathEvent)
    for move, (start, end) in zip(moves, spans, strict=True):
        length = float(path[end] - path[start])
        for trigger in move.triggers:
            resumed = trigger.skipped_m is not None
            if trigger.at_m > length + LENGTH_TOLERANCE_M and not resumed:
                raise ProgramError(source, trigger.line, trigger.column,
                                   f"at={m_to_mm(trigger.at_m):g} mm beyond the move's path "
                                   f"of {m_to_mm(length):.3f} mm (line {where(move.line)})",
                                   "a distance up to the length of the move it applies to, "
                                   "measured along its planned path")
            along = length - trigger.at_m if trigger.from_end else trigger.at_m
            if resumed and along <= SAME_M:
                continue  # passed before the pause: the engine restores its state
            along = min(max(along, 0.0), length)
            k = sample_at(path, path[start] + along, start, end)
            found.append((k, path[start] + along, len(found), PathEvent(
                k, Event(EventKind.SET, trigger.line, trigger.name, trigger.value),
                along + (trigger.skipped_m or 0.0), float(path[start] + along))))
    if arc.schedule:
        arc = _arc_along(moves, corners, spans, lines, path, arc, found)
    found.sort(key=lambda f: (f[0], f[1], f[2]))
    return [f[3] for f in found], path, arc


def _arc_along(moves, corners, spans, lines, path, arc: ArcState, found) -> ArcState:
    """The arc's changes along a chain under the arc, added to ``found``; the arc after."""
    stitch = moves[0].stitch
    changes = []  # (chain position, the corner's schedule event or None, its move)
    for j, events in sorted(corners.items()):
        start, end = spans[j]
        at = start + 1 if end > start else start
        changes += [(float(path[at]), event, j) for event in events]
    if stitch is not None:
        changes += [(s, None, None) for s in stitch.changes(float(path[-1]))]
    changes.sort(key=lambda c: c[0])
    schedule, restart, torch = arc.schedule, arc.restart_m, arc.torch
    for s, event, j in [(0.0, None, None), *changes]:
        if event is not None:
            schedule, restart = event.value, event.restart_m
        value = schedule if stitch is None or stitch.on_at(s) else 0
        if value == torch:
            continue
        k = sample_at(path, s, 0, len(path) - 1)
        line = event.line if event is not None else int(lines[k])
        j = _span_of(spans, k) if j is None else j
        along = float(s - path[spans[j][0]]) + (stitch.skipped_m if stitch and j == 0 else 0.0)
        found.append((k, s, len(found), PathEvent(
            k, Event(EventKind.ARC, line, "arc", value, restart_m=restart), along, float(s))))
        torch = value
    return ArcState(schedule, restart, torch)


def _span_of(spans, k: int) -> int:
    """The index of the move whose path holds sample k."""
    for j, (_, end) in enumerate(spans):
        if k <= end:
            return j
    return len(spans) - 1
