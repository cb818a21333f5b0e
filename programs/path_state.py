"""The state the path events of a paused motion leave at the point a resume goes on from.

A pause (or a stop) asked mid-motion fires no path event from the request on: the process
is off while the robot slows and holds. The resume goes on from a point on the path (where
it came to rest, or ``restart`` mm behind where the arc went out): there every output and
the arc are what the program would have there, whatever fired before the request. So an
event at or before the point is in force (its value, fired or not), and one after it that
had fired is undone (the value before it); the rest of the move fires the others at their
own positions (:func:`programs.path_events.rest_along` shifts them onto it).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from programs.path_events import SAME_M


def at_point(item, fired, along_m: float) -> dict:
    """{(kind, name): (value, line)} at chain distance ``along_m`` [m] of motion ``item``;
    ``fired``: its events that happened, with the value before each, in order."""
    wanted = {}
    for timed in item.events:
        if timed.chain_m <= along_m + SAME_M:
            wanted[(timed.event.kind, timed.event.name)] = (timed.event.value, timed.event.line)
    undone = {}
    for timed, before in fired:
        key = (timed.event.kind, timed.event.name)
        if timed.chain_m > along_m + SAME_M and key not in undone:
            undone[key] = (before, timed.event.line)
    for key, value in undone.items():
        wanted.setdefault(key, value)
    return wanted


def resume_point(item, point, rest_index: int, stop, arc_off, fired):
    """(``point`` with how far along it lies, the state to restore there): the chain
    distance [m] of the resume point, found as :func:`programs.resume.paused_in_motion`
    places it (the rest, or ``restart`` back from where the arc went out, at most back
    to the line's first sample), and that along its move."""
    path, lines = item.path_m, item.lines
    times = np.asarray(item.trajectory.times, dtype=float)
    k = max(min(rest_index, len(lines) - 1), 0)
    line = int(lines[k])
    if arc_off is not None:
        at, overlap = max(min(arc_off[0], len(lines) - 1), 0), arc_off[1]
        first = at
        while first > 0 and lines[first - 1] == line:
            first -= 1
        along = max(float(path[at]) - overlap, float(path[first]))
    else:
        rest_s = float(times[k]) if stop is None or stop.rest_path_time_s is None \
            else float(stop.rest_path_time_s)
        along = float(np.interp(rest_s, times, path))
    own = np.flatnonzero(lines == line)
    start = float(path[max(int(own[0]) - 1, 0)]) if len(own) else 0.0
    point = dataclasses.replace(point, along_m=(along, max(along - start, 0.0)))
    return point, at_point(item, fired, along)
