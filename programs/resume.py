"""Pause and resume of a running program, display-free: shared by the window and ``run``.

A pause brings the robot to rest along its path and remembers where
(:class:`PausePoint`): the line to go on from, the TCP pose to go on from and, on
a MoveC, a via point on the rest of its arc. On a MoveL or MoveC that pose is on the
programmed path: a weave's offset is left out (the weave fades in again from the
seam's centre line), and when the arc was burning it lies ``restart`` mm back along
the seam from where the arc went out (``arc on restart=MM``, default 5 mm; at most
back to the line's start), so the re-strike overlaps the weld. Resume first regains
that pose when the robot is not there (:func:`regain_plan`: a slow MoveL back; it
decelerated past it, or the operator jogged),
then plans the rest of the program from that line, from where the robot is
(:func:`rest_of_program`): the TCP goes on along the same line, or on the same
circle (the rest of the arc's samples give the new via point).

A tracked motion (``track on``) paused on the seam pauses on the corrected path: the
point (and its re-strike overlap) is the programmed one moved by the correction the
torch had there (:class:`TrackedRegain`), the regain goes to it, and the rest is
planned from the programmed path there while seam tracking goes on from the pause's
state, the robot held off the plan by that correction (``SeamCorrection.resume``). A
correction not trusted (the seam not seen at the pause, the robot jogged while paused:
:func:`trusted_at_resume`) is left: the programmed path, tracking from zero, said so.

``--from-line N`` (:func:`starting_at`) first goes to where line N's move starts (the point
of the move before it) by a MoveJ without weave, so that a modal weave starts where the
program's own line starts and never in the air.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from programs.plan import Motion
from programs.resolve import Move, MoveKind
from units import m_to_mm, mm_to_m

# The regain's TCP speed at most [mm/s].
REGAIN_SPEED_MM_S = 25.0
# Closer than this to the stop pose [m] (and turned less than ON_PATH_RAD) needs no regain.
ON_PATH_M = 1e-6
ON_PATH_RAD = 1e-6


@dataclass(frozen=True)
class TrackedRegain:
    """A tracked motion's pause point on the corrected path: what seam tracking goes on
    from after the regain (``SeamCorrection.resume``)."""

    state: object  # outputs.tracking.TrackedPause: the tracker as the pause left it
    nominal_pose: np.ndarray  # (4, 4) world -> TCP: the point on the programmed path
    correction: np.ndarray  # (3,) [m, world]: the correction there (stop_pose - nominal)
    s_m: float  # the point's arc length along the tracked path [m]
    rest_pose: np.ndarray  # (4, 4) where the robot came to rest: moved since, not trusted


@dataclass(frozen=True)
class PausePoint:
    line: int | None  # the line to go on from; None: nothing left
    stop_pose: np.ndarray  # (4, 4) world -> TCP where it stopped; (3,) [m] for a leg
    via: tuple[int, np.ndarray] | None = None  # (line, via [m]) for a MoveC stopped mid-arc
    # (along its chain, along its move) [m] of the point: where the rest's path events are
    along_m: tuple[float, float] | None = None
    # on the corrected path of a tracked motion; None: on the programmed one (not tracked,
    # or the correction not trusted: ``untracked`` says why, for the operator)
    tracked: TrackedRegain | None = None
    untracked: str | None = None


def paused_in_motion(model, program, item: Motion, rest_index: int, q,
                     rest_time_s: float | None = None,
                     arc_off: tuple[int, float] | None = None,
                     tracked=None) -> PausePoint:
    """Come to rest at joints q [rad] past sample ``rest_index`` of ``item`` (-1: before
    its first), at ``rest_time_s`` on its plan [s] (default: that sample's time).
    ``arc_off``: (the sample the arc went out at, the overlap [m]) when it was burning.
    ``tracked``: seam tracking's state at rest when ``item`` was tracked
    (``outputs.tracking.TrackedPause``): the point is then on the corrected path, where
    the torch was on the seam, unless the correction is not trusted (the seam lost)."""
    k = max(min(rest_index, len(item.lines) - 1), 0)
    line = int(item.lines[k])
    pose = model.fk(q)
    via = rest_of_arc(program, item, k, line)
    if item.centre is None:
        return PausePoint(line, _target(model, pose), via)
    # on the programmed path, the weave left out
    times = np.asarray(item.trajectory.times, dtype=float)
    at = float(times[k]) if rest_time_s is None else float(rest_time_s)
    offsets, untracked = _trusted_offsets(tracked, k if arc_off is None else arc_off[0])
    if offsets is None:
        pose = _on_programmed_path(model, program, line, q, [
            np.interp(at, times, item.centre[:, axis]) for axis in range(3)])
        if arc_off is not None:
            pose = restart_pose(model, program, item, line, *arc_off)
        return PausePoint(line, _target(model, pose), via, untracked=untracked)
    if arc_off is None:  # at rest, the correction held there
        correction = np.asarray(tracked.tracker.correction, dtype=float)
        nominal = _on_programmed_path(model, program, line, q, [
            np.interp(at, times, item.centre[:, axis]) for axis in range(3)])
        s_m = float(np.interp(at, times, tracked.s))
    else:  # back along the corrected path, where the torch welded
        sample, f = _walked_back(item, line, arc_off[0], arc_off[1], offsets)
        correction = _at_fraction(offsets, f)
        nominal = _on_programmed_path(model, program, line, item.trajectory.q[sample],
                                      _at_fraction(item.centre, f))
        s_m = float(_at_fraction(tracked.s, f))
    corrected = nominal.copy()
    corrected[:3, 3] += correction
    regain = TrackedRegain(tracked, nominal, correction, s_m, model.fk(q))
    return PausePoint(line, corrected, via, tracked=regain)


def _trusted_offsets(tracked, last: int):
    """(each plan sample's correction (N, 3) [m] up to ``last``, None) when the tracking at
    rest can be gone on from; else (None, why not: for the operator; None: not tracked)."""
    if tracked is None:
        return None, None
    if not tracked.trusted:
        return None, (f"The seam was lost at the pause ({tracked.message}): its correction "
                      "is not trusted; the regain goes to the programmed path and tracking "
                      "starts again from zero there.")
    offsets = np.asarray(tracked.offsets, dtype=float)
    if not np.isfinite(offsets[:last + 1]).all():
        return None, ("Seam tracking did not correct every sample before the pause: the "
                      "regain goes to the programmed path and tracking starts again from "
                      "zero there.")
    return offsets, None


def _on_programmed_path(model, program, line: int, q, position) -> np.ndarray:
    """The robot's target (its model's TCP, world -> TCP) whose programmed tool's TCP lies at
    ``position`` [m, world] with the orientation joints q give: the programmed path (the
    centre, a re-strike point) is the programmed tool's, which need not be the robot
    file's (the cell's torch is 250 mm longer)."""
    move = move_at(program, line)
    flange_from_tcp = np.eye(4) if move is None else move.flange_from_tcp
    tcp = model.fk(q) @ np.linalg.inv(flange_from_tcp)
    tcp[:3, 3] = position
    return tcp @ flange_from_tcp


def restart_pose(model, program, item: Motion, line: int, arc_off: int, overlap_m: float):
    """The pose ``overlap_m`` back along ``line``'s programmed path from sample ``arc_off``
    (where the arc went out), at most back to the line's first sample: the re-strike's."""
    sample, f = _walked_back(item, line, arc_off, overlap_m)
    # the plan's orientation there
    return _on_programmed_path(model, program, line, item.trajectory.q[sample],
                               _at_fraction(item.centre, f))


def _walked_back(item: Motion, line: int, arc_off: int, overlap_m: float,
                 offsets: np.ndarray | None = None) -> tuple[int, float]:
    """The point ``overlap_m`` back along ``line``'s path from sample ``arc_off``, at most
    back to the line's first sample: (the sample whose orientation it takes, its place as
    a fractional sample index). The path is the programmed one (the weave's centre),
    moved by ``offsets`` (N, 3) [m] when given: the corrected path, as tracking made it."""
    k = max(min(arc_off, len(item.lines) - 1), 0)
    first = k
    while first > 0 and item.lines[first - 1] == line:
        first -= 1
    path = item.centre if offsets is None else item.centre + offsets
    path = path[first:k + 1][::-1]  # from the arc-off point backwards
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    walked = np.concatenate([[0.0], np.cumsum(steps)])
    j = int(np.searchsorted(walked, overlap_m))
    if j >= len(walked):  # shorter than the overlap: back to the line's start
        return first, float(first)
    if j == 0:
        return k, float(k)
    share = (overlap_m - walked[j - 1]) / max(steps[j - 1], 1e-15)
    return k - j, float(k - j + 1 - share)


def _at_fraction(values: np.ndarray, f: float) -> np.ndarray:
    """``values`` (N, ...) linearly between the samples either side of index ``f``."""
    i = min(int(np.floor(f)), len(values) - 1)
    if i + 1 >= len(values) or f == i:
        return np.array(values[i], dtype=float)
    return (1 - (f - i)) * values[i] + (f - i) * values[i + 1]


def paused_before(model, line: int | None, q) -> PausePoint:
    """Paused between items, before ``line`` (None: after the last)."""
    return PausePoint(line, _target(model, model.fk(q)))


def _target(model, pose) -> np.ndarray:
    """A pose as the robot's targets are: (4, 4), or the position (3,) of a position-only
    robot (a leg's foot), whose orientation no motion keeps."""
    return pose[:3, 3].copy() if model.position_only else pose


def rest_of_arc(program, item: Motion, k: int, line: int):
    """A via point on the rest of a MoveC stopped at sample k: keeps the circle."""
    move = move_at(program, line)
    if move is None or move.kind is not MoveKind.MOVEC:
        return None
    rest = np.flatnonzero(item.lines[k:] == line) + k
    if len(rest) < 3:
        return None
    on_path = item.trajectory.tcp if item.centre is None else item.centre  # the weave left out
    return line, np.asarray(on_path[rest[len(rest) // 2]])


def move_at(program, line):
    """The move on ``line`` (None: none there)."""
    if program is None:
        return None
    return next((s for s in program.steps if getattr(s, "line", None) == line and
                 hasattr(s, "flange_from_tcp")), None)


# A regain goes to a PausePoint, or to a pose of its own: (4, 4) world -> TCP, or a leg's
# foot position (3,) [m] (a path replay's stop point).


def off_path(model, q, point) -> bool:
    """Whether joints q [rad] put the TCP away from where the motion paused."""
    goal = _goal(point)
    here = model.fk(q)
    if np.linalg.norm(here[:3, 3] - goal[:3, 3] if goal.shape == (4, 4)
                      else here[:3, 3] - goal) > ON_PATH_M:
        return True
    if goal.shape != (4, 4):
        return False
    turn = np.clip((np.trace(here[:3, :3].T @ goal[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return bool(np.arccos(turn) > ON_PATH_RAD)


def trusted_at_resume(model, q, point: PausePoint) -> PausePoint:
    """``point`` as a resume with the robot at joints q [rad] goes to it: a point on the
    corrected path is left for the programmed one when the robot was moved while paused
    (the operator jogged; the correction was the torch's on the seam where it rested)."""
    tracked = point.tracked
    if tracked is None or not off_path(model, q, tracked.rest_pose):
        return point
    return dataclasses.replace(point, stop_pose=tracked.nominal_pose, tracked=None, untracked=(
        "The robot was moved while paused: seam tracking's correction at the pause is not "
        "trusted there; the regain goes to the programmed path and tracking starts again "
        "from zero there."))


def held_by_regain(model, q, point: PausePoint) -> PausePoint:
    """``point`` once its regain stopped short with the robot at joints q [rad] (a pause
    during it): the robot rests there, not moved by the operator."""
    if point.tracked is None:
        return point
    return dataclasses.replace(point, tracked=dataclasses.replace(point.tracked,
                                                                  rest_pose=model.fk(q)))


def regain_notice(point: PausePoint) -> str:
    """What the operator hears of the regain's goal beyond its distance ("" for a point on
    an untracked motion's programmed path)."""
    if point.tracked is not None:
        size = m_to_mm(float(np.linalg.norm(point.tracked.correction)))
        return (f" Seam tracking's correction at the pause ({size:.1f} mm) is kept: the "
                "regain goes to the corrected path, on the seam, and tracking goes on from "
                "there.")
    return "" if point.untracked is None else " " + point.untracked


def regain_distance_mm(model, q, point) -> float:
    goal = _goal(point)
    position = goal[:3, 3] if goal.shape == (4, 4) else goal
    return float(m_to_mm(np.linalg.norm(model.fk(q)[:3, 3] - position)))


def regain_plan(model, q, point, speed_mm_s: float, speed_override: float = 1.0):
    """A MoveL from joints q [rad] back to where the motion paused at ``speed_mm_s`` (at most
    :data:`REGAIN_SPEED_MM_S`): a PlanResult."""
    from trajectory_planner import plan_movel

    speed = min(REGAIN_SPEED_MM_S, speed_mm_s)
    return plan_movel(model, q, _goal(point).copy(), float(mm_to_m(speed)),
                      speed_override=speed_override)


def _goal(point) -> np.ndarray:
    return np.asarray(point.stop_pose if isinstance(point, PausePoint) else point, float)


def rest_of_program(program, point: PausePoint | None = None, fine: bool = False):
    """The program to plan on from a pause (a MoveC stopped mid-arc through the rest of its
    arc), every move fine when ``fine`` (stepping); plan it ``from_line=point.line``."""
    if point is not None and point.via is not None:
        line, via = point.via
        program = dataclasses.replace(program, steps=tuple(
            dataclasses.replace(s, via=via) if getattr(s, "line", None) == line and
            getattr(s, "via", None) is not None else s for s in program.steps))
    if point is not None and point.along_m is not None:
        from programs.path_events import rest_along

        program = rest_along(program, point.line, *point.along_m)
    if fine:
        program = dataclasses.replace(program, steps=tuple(
            dataclasses.replace(s, zone_m=0.0) if hasattr(s, "zone_m") else s
            for s in program.steps))
    return program


def starting_at(program, line: int | None):
    """The program as run from ``line`` on (None: all of it): the steps on or after it, led
    by an approach to the point its first move starts from, the point of the last move
    before ``line`` (when one is before it and one follows). The approach is a fine MoveJ
    without weave carrying that move's line, tool and speed (a MoveL's or MoveC's speed as
    its TCP speed bound), not its triggers (they belong to a move not run). Plan the result
    whole (``from_line`` None); a pause in the approach goes on from its line with the
    approach again."""
    if line is None:
        return program
    kept = tuple(s for s in program.steps if s.line >= line)
    before = [s for s in program.steps if s.line < line and isinstance(s, Move)]
    if not before or not any(isinstance(s, Move) for s in kept):
        return dataclasses.replace(program, steps=kept)
    last = before[-1]
    bound = last.tcp_speed_m_s if last.kind is MoveKind.MOVEJ else last.speed_m_s
    approach = dataclasses.replace(last, kind=MoveKind.MOVEJ, via=None, zone_m=0.0,
                                   weave=None, tcp_speed_m_s=bound, triggers=())
    return dataclasses.replace(program, steps=(approach, *kept))
