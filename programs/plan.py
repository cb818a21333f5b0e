"""The pre-check: a whole program planned before anything moves.

Moves are grouped into motions: consecutive MoveJs with zones into one motion
whose corners are blended in joint space (:mod:`motion.joint_blend`);
consecutive MoveL/MoveC with one tool and one weave state into one chain whose
corners are blended by their zones (:mod:`motion.blend`, :mod:`motion.chain_plan`).
A MoveJ next to a MoveL or MoveC stops at its point. A move before an
event, a weave, stitch or tool change, or at the end is fine (stops exactly). Events
(arc, set, waitdi, wait) sit between motions on the timeline; an arc schedule changed
between two blended moves under the arc, the triggers and the stitch pattern are events
on the path, at samples of their motion (:mod:`programs.path_timing`). The first line
that cannot be planned is named with the reason; the plan keeps the motions
before it (``--allow-partial`` runs those).

Bounded before it is sampled: the whole program is one timeline of at most
:data:`motion.trajectory.MAX_DURATION_S` (and as many samples at the rate), so
the waits are added up from the instructions before anything is planned (a
wait is a segment here; its samples exist only in :meth:`ProgramPlan.timeline`)
and the running total is checked after every motion, before the next one is
planned. Over it is a TrajectoryTooLongError naming the line.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace

import numpy as np

from gc_pause import without_collection
from motion.movej_tcp import joint_share
from motion.plan_checks import check_rate
from motion.trajectory import check_length, within_length, within_lengths
from programs.language.structure import relocated, where
from programs.path_events import SAME_M
from programs.path_timing import ArcState, chain_events
from programs.resolve import Event, EventKind, Move, MoveKind, Program, SearchSpec
from programs.slowdowns import SlowDown, find_slow_downs, slow_down_sentence
from programs.syntax import ProgramError
from trajectory_planner import (
    DEFAULT_RATE_HZ,
    ArcError,
    CartesianMove,
    JointMove,
    Trajectory,
    concatenate,
    plan_blended_joint_moves,
    plan_blended_moves,
    plan_movej,
)
from units import m_to_mm, s_to_ms


class ProgramStatus(enum.Enum):
    OK = "ok"
    INFEASIBLE = "infeasible"  # a line cannot be carried out (reach, limits, singularity, ...)


@dataclass(frozen=True)
class Motion:
    """A planned motion: its trajectory and the program line of every sample."""

    trajectory: Trajectory
    lines: np.ndarray  # (N,) int
    t0_s: float  # its start on the program's timeline
    centre: np.ndarray | None = None  # (N, 3) [m] the programmed TCP path (MoveL, MoveC),
    # the weave left out: where a pause regains and a re-strike overlaps
    path_m: np.ndarray | None = None  # (N,) [m] arc length of ``centre`` from its first sample
    events: tuple = ()  # TimedEvent on the path (``sample`` set), in sample order
    search: SearchSpec | None = None  # a search's move: the engine stops it at the touch
    tool: np.ndarray | None = None  # (4, 4) the model's tool frame -> the program's TCP
    # (MoveL, MoveC: fk(q) @ tool is the TCP ``centre`` follows); None: the model's own


@dataclass(frozen=True)
class TimedEvent:
    event: Event
    t_s: float  # planned time on the timeline (waits for inputs count 0 s here)
    path_m: float | None = None  # on the path: from its move's start [m]; None: between motions
    sample: int | None = None  # on the path: the motion's sample at which it happens
    chain_m: float | None = None  # on the path: along its motion's path [m], as programmed


# The rule for a zone: the TCP keeps above this share of the lower programmed speed.
ZONE_SPEED_SHARE = 0.5
# Tries at each suggestion of a slow zone (each one replans the zone's motion).
SUGGESTION_TRIES = 5
# Slow zones whose suggestions are checked by replanning, per program; the rest get the first
# guesses only, said as estimates (each check replans the zone's whole motion).
MAX_CHECKED_ZONES = 8


@dataclass(frozen=True)
class SlowZone:
    """A zone the TCP takes below half the lower programmed speed (the joints' accelerations
    take its curve no faster): a warning, the plan is still safe. Speeds are as programmed
    (before the override), radii in the program's units."""

    line: int  # the move whose point the zone rounds
    zone_mm: float  # as planned (clamped to half the shorter move)
    programmed_mm_s: float  # the lower of the two moves' programmed speeds
    lowest_mm_s: float  # the lowest TCP speed in the zone (with the override)
    override: float
    zone_for_half_mm: float | None  # the smallest zone found that keeps half the speed
    speed_for_zone_mm_s: float | None  # a programmed speed at which this zone keeps half
    estimated: bool = False  # the suggestions are first guesses, not replanned
    where: str | None = None  # the line with its call stack (an unrolled program's)

    @property
    def share(self) -> float:
        return self.lowest_mm_s / (self.programmed_mm_s * self.override)

    @property
    def message(self) -> str:
        text = (f"Line {self.where or self.line}: the {self.zone_mm:.3g} mm zone is taken at "
                f"{self.lowest_mm_s:.0f} mm/s, {self.share * 100:.0f} % of the programmed "
                f"{self.programmed_mm_s * self.override:.0f} mm/s (allowed at least half: the "
                "joints' accelerations take this corner no faster)")
        fixes = []
        about = "about " if self.estimated else ""
        if self.zone_for_half_mm is not None:
            fixes.append(f"{about}zone={self.zone_for_half_mm:.0f} keeps half the speed")
        else:
            fixes.append("no zone within half the shorter move keeps half the speed")
        if self.speed_for_zone_mm_s is not None:
            fixes.append(f"{about}speed={self.speed_for_zone_mm_s:.0f} (both moves) does with "
                         "this zone")
        estimate = (f" (estimated: only the first {MAX_CHECKED_ZONES} slow zones are replanned)"
                    if self.estimated else "")
        return f"{text}; {', or '.join(fixes)}{estimate}."


@dataclass(frozen=True)
class ScheduleStop:
    """An arc schedule changed between two moves that were to blend: events run between
    motions, so the robot stops at the point with the arc burning (a crater in the seam). A
    warning: the plan is safe, the weld may not be what was meant."""

    line: int  # the schedule's line
    move_line: int  # the move before it, whose zone is not taken
    zone_mm: float
    where: tuple[str, str] | None = None  # both lines with their call stacks (unrolled)

    @property
    def message(self) -> str:
        line, move_line = self.where or (self.line, self.move_line)
        return (f"Line {line}: the schedule change stops the robot at the end of line "
                f"{move_line} with the arc on (its {self.zone_mm:g} mm zone is not "
                "taken: events run between motions); change the schedule where the robot "
                "stops anyway, or move the 'arc on' after a fine point.")


@dataclass(frozen=True)
class ProgramPlan:
    status: ProgramStatus
    message: str
    line: int | None  # the first line that fails
    items: tuple  # Motion | TimedEvent, in order
    fraction: float  # share of the moves planned
    rate_hz: float
    start_q: np.ndarray | None = None  # [rad]: where a wait before the first motion holds
    slow_zones: tuple[SlowZone, ...] = ()  # warnings: zones below half the programmed speed
    schedule_stops: tuple[ScheduleStop, ...] = ()  # warnings: schedule changes that stop
    slow_downs: tuple[SlowDown, ...] = ()  # warnings: moves below 80 % of their speed

    @property
    def warnings(self) -> list[str]:
        return [w.message for w in (*self.slow_zones, *self.schedule_stops, *self.slow_downs)]

    @property
    def ok(self) -> bool:
        return self.status is ProgramStatus.OK

    @property
    def motions(self) -> list[Motion]:
        return [item for item in self.items if isinstance(item, Motion)]

    @property
    def events(self) -> list[TimedEvent]:
        return [item for item in self.items if isinstance(item, TimedEvent)]

    @property
    def timeline_events(self) -> list[TimedEvent]:
        """Every event, between motions and on the path, in time order."""
        out = []
        for item in self.items:
            out += list(item.events) if isinstance(item, Motion) else [item]
        return out

    @property
    def cycle_time_s(self) -> float:
        end = 0.0
        for item in self.items:
            end = item.t0_s + item.trajectory.duration if isinstance(item, Motion) \
                else item.t_s + item.event.duration_s
        return end

    def timeline(self, model) -> tuple[Trajectory | None, np.ndarray | None]:
        """The whole program as one trajectory (waits held in place) and each sample's line."""
        parts, lines = [], []
        for item in self.items:
            if isinstance(item, Motion):
                parts.append(item.trajectory)
                lines.append(item.lines if not parts[:-1] else item.lines[1:])
            elif item.event.duration_s > 0 and (parts or self.start_q is not None):
                q = parts[-1].q[-1] if parts else self.start_q
                hold = held(model, q, item.event.duration_s, self.rate_hz)
                lines.append(np.full(len(hold) - (1 if parts else 0), item.event.line))
                parts.append(hold)
        if not parts:
            return None, None
        return concatenate(parts), np.concatenate(lines)


def capped_motion(model, motion: Motion, mode) -> Motion:
    """``motion`` within the operating mode's speed cap (:mod:`motion.speed_cap`), each
    sample keeping the line of the path point it plays."""
    from motion.speed_cap import cap_speed

    capped = cap_speed(model, motion.trajectory, mode)
    if not capped.capped:
        return motion
    times = np.asarray(motion.trajectory.times, dtype=float)
    index = np.searchsorted(times, capped.path_times + 1e-12, side="right") - 1
    centre = None if motion.centre is None else np.column_stack(
        [np.interp(capped.path_times, times, motion.centre[:, axis]) for axis in range(3)])
    path = None if motion.path_m is None else np.interp(capped.path_times, times,
                                                        motion.path_m)
    last = len(capped.trajectory.q) - 1  # each event again at the first sample past it
    events = tuple(replace(e, sample=min(int(np.searchsorted(
        path, e.chain_m - SAME_M)), last)) for e in motion.events)
    return Motion(capped.trajectory, motion.lines[np.clip(index, 0, len(times) - 1)],
                  motion.t0_s, centre, path, events, motion.search, motion.tool)


def held(model, q, duration_s, rate_hz) -> Trajectory:
    """Standing at q [rad] for ``duration_s``, sampled at ``rate_hz``."""
    count = max(int(round(duration_s * rate_hz)), 1)
    q = np.repeat(np.asarray(q, float)[None, :], count + 1, axis=0)
    return Trajectory(np.arange(count + 1) / rate_hz, q, np.zeros_like(q), model.joint_names,
                      rate_hz, np.repeat(model.fk(q[:1])[:, :3, 3], count + 1, axis=0))


def _latency_refusal(steps, i, tracked, override) -> tuple[int, str] | None:
    """(line, why) when the move at ``steps[i]``, tracked, is so fast that its sensor's
    readings come after the torch has passed the points they saw: speed x latency at
    least the look-ahead (motion.seam_tracking keys readings by where they looked)."""
    step = steps[i]
    sensor = None if tracked is None else tracked.sensor
    if sensor is None or step.kind is MoveKind.MOVEJ or sensor.latency <= 0:
        return None
    speed = step.speed_m_s * override
    if speed * sensor.latency < sensor.lookahead:
        return None
    return step.line, (
        f"tracked at {m_to_mm(speed):g} mm/s, the torch goes "
        f"{m_to_mm(speed * sensor.latency):.1f} mm in the {sensor.name} sensor's latency of "
        f"{s_to_ms(sensor.latency):g} ms, at least its look-ahead of "
        f"{m_to_mm(sensor.lookahead):g} mm: each reading would come after the torch passed "
        f"what it saw; allowed below {m_to_mm(sensor.lookahead / sensor.latency):g} mm/s")


@without_collection  # its objects made without the collector's walks (gc_pause)
def plan_program(model, program: Program, q_start, rate_hz=DEFAULT_RATE_HZ, speed_override=1.0,
                 from_line: int | None = None) -> ProgramPlan:
    """Plan every step of ``program`` from joints q_start [rad] (from ``from_line`` on)."""
    rate = check_rate(rate_hz)
    dt = 1.0 / rate
    override = float(speed_override)
    steps = [s for s in program.steps if from_line is None or s.line >= from_line]
    _check_waits(steps, dt, program, override)
    moves_total = sum(isinstance(s, Move) for s in steps) or 1
    q = q_start = np.asarray(q_start, float)
    # The start checked as every MoveJ checks it (rate and override too).
    invalid = plan_movej(model, q, q, override, rate)
    if not invalid.ok:
        return ProgramPlan(ProgramStatus.INFEASIBLE, invalid.message, None, (), 0.0, rate)
    items, t, done, i, slow, downs = [], 0.0, 0, 0, [], []
    arc, blended = _arc_before(program.steps, from_line), set()
    tracked = None  # the track on in force (an Event), whose sensor's latency counts
    while i < len(steps):
        step = steps[i]
        if isinstance(step, Event):
            items.append(TimedEvent(step, t))
            if step.kind is EventKind.ARC:
                arc = ArcState(step.value, step.restart_m, step.value)
            if step.kind is EventKind.TRACK:
                tracked = step if step.value else None
            t += step.duration_s
            if step.duration_s > 0 and not within_length(t, dt):
                check_length(t, dt, f"line {where(program, step.line)}: the program up to it")
            i += 1
            continue
        corners = None
        late = _latency_refusal(steps, i, tracked, override)
        if late is not None:
            return ProgramPlan(ProgramStatus.INFEASIBLE, f"Line {where(program, late[0])}: "
                               f"{late[1]}", late[0], tuple(items), done / moves_total, rate,
                               q_start)
        if step.kind is MoveKind.MOVEJ:
            group = _movej_group(steps, i)
            consumed = len(group)
            motion, failure = _movej(model, step, q, override, dt) if len(group) == 1 \
                else _movej_chain(model, group, q, override, dt)
        else:
            group, corners, consumed = _chain_group(steps, i, arc.schedule > 0)
            try:
                motion, failure = _chain(model, program.source, group, q, override, dt, slow,
                                         downs)
            except ProgramError as exc:
                raise relocated(program.structure, exc) from None
        if failure is not None:
            line, reason = failure
            return ProgramPlan(ProgramStatus.INFEASIBLE, f"Line {where(program, line)}: "
                               f"{reason}", line, tuple(items), done / moves_total, rate,
                               q_start, _located(program, slow),
                               slow_downs=_located(program, downs))
        trajectory, lines, *centre = motion
        path, events = None, ()
        if corners is not None:
            try:
                found, path, arc = chain_events(program.source, group, corners, lines,
                                                centre[0], arc, lambda k: where(program, k))
            except ProgramError as exc:
                raise relocated(program.structure, exc) from None
            events = tuple(TimedEvent(e.event, t + float(trajectory.times[e.sample]),
                                      e.along_m, e.sample, e.chain_m) for e in found)
            blended.update(e.line for c in corners.values() for e in c)
        items.append(Motion(trajectory, lines, t, centre[0] if centre else None, path, events,
                            group[0].search, np.linalg.inv(group[0].flange_from_tcp)))
        t += trajectory.duration
        if not within_length(t, dt):  # the message made only when it fails
            check_length(t, dt, f"line {where(program, group[-1].line)}: the program up to it")
        q = trajectory.q[-1]
        done += len(group)
        i += consumed
    message = (f"Program of {moves_total if done else 0} moves and "
               f"{sum(isinstance(x, TimedEvent) for x in items)} events planned: cycle time "
               f"{t:.2f} s.")
    if slow:
        message += (f" {len(slow)} zone{'s' if len(slow) > 1 else ''} below half the "
                    f"programmed speed (line{'s' if len(slow) > 1 else ''} "
                    f"{', '.join(where(program, z.line) for z in slow)}).")
    downs = _located(program, downs)
    message += slow_down_sentence(downs)
    return ProgramPlan(ProgramStatus.OK, message, None, tuple(items), 1.0, rate, q_start,
                       _located(program, slow),
                       _located(program, schedule_stops(steps, blended)), downs)


def _located(program, warnings) -> tuple:
    """Warnings of an unrolled program with their lines' call stacks."""
    if program.structure is None:
        return tuple(warnings)
    from dataclasses import replace

    return tuple(replace(w, where=where(program, w.line))
                 if isinstance(w, (SlowZone, SlowDown)) else
                 replace(w, where=(where(program, w.line), where(program, w.move_line)))
                 for w in warnings)


def _check_waits(steps, dt: float, program=None, override: float = 1.0) -> None:
    """TrajectoryTooLongError at the first step by which the program exceeds the timeline's
    bounds, before anything is planned: its waits added up as segments (never sampled),
    and each MoveL and MoveC at least its chord at its programmed speed."""
    # One pass gathers each step's share; the chords and the running total are then
    # found over arrays (a norm per step cost a few µs each), the message made only for
    # the step that fails.
    counted, waits, chords, starts, ends, speeds, at = [], [], [], [], [], [], None
    for step in steps:
        if isinstance(step, Event) and step.duration_s > 0:
            counted.append(step)
            waits.append(len(counted) - 1)
        elif isinstance(step, Move) and step.target is not None:
            if at is not None and step.kind is not MoveKind.MOVEJ:
                counted.append(step)
                chords.append(len(counted) - 1)
                starts.append(at)
                ends.append(step.target[:3, 3])
                speeds.append(step.speed_m_s)
            at = step.target[:3, 3]
        elif isinstance(step, Move):
            at = None  # a joint target: where it ends is known once planned
    if not counted:
        return
    shares = np.zeros(len(counted))
    shares[waits] = [counted[k].duration_s for k in waits]
    if chords:
        shares[chords] = np.linalg.norm(np.array(ends) - np.array(starts), axis=1) / (
            np.array(speeds) * override)
    totals = np.cumsum(shares)  # in order, as a running sum
    fine = within_lengths(totals, dt)
    if fine.all():
        return
    k = int(np.argmin(fine))
    step = counted[k]
    what = f"line {where(program, step.line)}: " + (
        "the program's waits up to it" if isinstance(step, Event) else
        "the program up to it (its waits, and its moves at their programmed speeds)")
    check_length(float(totals[k]), dt, what)


def _arc_before(steps, from_line: int | None) -> ArcState:
    """The arc as the program has it before ``from_line`` (None: at its start)."""
    arc = ArcState(0, 0.0, 0)
    for step in steps:
        if from_line is None or step.line >= from_line:
            break
        if isinstance(step, Event) and step.kind is EventKind.ARC:
            arc = ArcState(step.value, step.restart_m, step.value)
    return arc


def schedule_stops(steps, blended=frozenset()) -> tuple[ScheduleStop, ...]:
    """The arc schedules changed, under the arc, right after a move with a zone and before
    another move (see :class:`ScheduleStop`), but for those on ``blended`` lines (planned
    as events at their corner)."""
    found, burning, previous = [], False, None
    for i, step in enumerate(steps):
        if isinstance(step, Move):
            previous = step
            continue
        if step.kind is not EventKind.ARC:
            continue
        if step.value and burning and previous is not None and previous.zone_m > 0 and \
                step.line not in blended and \
                steps[i - 1] is previous and any(isinstance(s, Move) for s in steps[i + 1:]):
            found.append(ScheduleStop(step.line, previous.line, previous.zone_m * 1000.0))
        burning = bool(step.value)
    return tuple(found)


def with_collision_check(model, plan: ProgramPlan, scene, urdf_path) -> ProgramPlan:
    """The plan, or INFEASIBLE naming the line of the first collision anywhere in it with
    ``scene`` (and the robot itself): the output's scene, checked before anything moves.
    A pressed segment (``contact force=``) is checked as it will press too
    (:mod:`programs.press_check`): a weldable part within its reach, the robot at every
    depth up to ``max_mm``, the pressing link's contact with that part allowed there only."""
    if scene is None or not plan.ok:
        return plan
    from outputs.pybullet.collision import CHECK_STEP_M, CollisionChecker

    trajectory, lines = plan.timeline(model)
    if trajectory is None:
        return plan
    from programs.press_check import pressed_segments

    segments = pressed_segments(plan)
    with CollisionChecker(model, urdf_path, scene) as checker:
        presses, refusal = _presses(checker, model, scene, segments)
        if refusal is None:  # the programmed path: as the output checks it before it streams
            found = checker.first_collision(trajectory.times, trajectory.q,
                                            _search_modes(plan, lines))
            if found is not None:
                line = int(lines[min(found.sample_index, len(lines) - 1)])
                refusal = line, found.message
        if refusal is None:  # the path pressed: the robot at every depth the press reaches
            from programs.press_check import pressed_collision

            for segment, press in zip(segments, presses, strict=True):
                refusal = pressed_collision(model, checker, segment, press, CHECK_STEP_M)
                if refusal is not None:
                    break
    if refusal is None:
        return plan
    line, why = refusal
    return ProgramPlan(ProgramStatus.INFEASIBLE, f"Line {line}: {why}; nothing was executed.",
                       line, (), 0.0, plan.rate_hz)


def _presses(checker, model, scene, segments):
    """(each pressed segment's Press: what its planned contact allows, None), or (None,
    (line, why)) for the first segment that presses something it may not."""
    if not segments:
        return [], None
    from outputs.pybullet.collision import WIRE_PENETRATION_M, Press
    from outputs.pybullet.press_reach import PartsAlong
    from programs.press_check import pressed_parts

    presses = []
    with PartsAlong(scene) as parts_along:
        for segment in segments:
            parts, refusal = pressed_parts(model, parts_along, segment, scene.source)
            if refusal is not None:
                return None, refusal
            presses.append(Press(checker.pressing_link, parts,
                                 segment.spec.max_offset_m + WIRE_PENETRATION_M))
    return presses, None


def _search_modes(plan: ProgramPlan, lines) -> np.ndarray | bool:
    """Each timeline sample's mode for the collision check (outputs.pybullet.collision): a
    search's samples (its line's) SEARCHING, the motion after it LEAVING (planned from the
    search's end, deep in the part: the run starts it from the touch), the rest NORMAL."""
    from outputs.pybullet.collision import LEAVING, NORMAL, SEARCHING

    motions = [item for item in plan.items if isinstance(item, Motion)]
    searched, leaving = set(), set()
    for i, item in enumerate(motions):
        if getattr(item, "search", None) is not None:
            searched.add(int(item.lines[-1]))
            if i + 1 < len(motions) and getattr(motions[i + 1], "search", None) is None:
                leaving.update(int(line) for line in motions[i + 1].lines)
    if not searched:
        return False
    keys = np.asarray(lines).astype(int)
    modes = np.full(len(keys), NORMAL)
    modes[np.isin(keys, sorted(leaving - searched))] = LEAVING
    modes[np.isin(keys, sorted(searched))] = SEARCHING
    return modes


def _chain_group(steps, i, burning: bool = False):
    """(the moves from i on that blend into one another (same tool, weave and stitch, a zone
    > 0), {index in it: the schedule changes written before that move}, the steps taken).
    Under the arc, ``arc on schedule=N`` between two such moves blends: an event at the
    corner."""
    group, corners, j = [steps[i]], {}, i
    while True:
        current, k, between = steps[j], j + 1, []
        while burning and k < len(steps) and isinstance(steps[k], Event) and \
                steps[k].kind is EventKind.ARC and steps[k].value:
            between.append(steps[k])
            k += 1
        nxt = steps[k] if k < len(steps) else None
        if not (isinstance(nxt, Move) and nxt.kind is not MoveKind.MOVEJ and current.zone_m > 0
                and nxt.tool == current.tool and nxt.weave == current.weave
                and nxt.stitch == current.stitch):
            break
        if between:
            corners[len(group)] = between
        group.append(nxt)
        j = k
    return group, corners, j + 1 - i


def _slow_zone(zone, line, cartesian, plan, override, check=True) -> SlowZone:
    """The warning for a zone below half speed, with a larger zone and a lower speed that
    keep half speed, each found by replanning the zone's motion (at most
    :data:`SUGGESTION_TRIES` times each). Through a curve the joints' accelerations bound the
    speed: v^2 * curvature, and the curvature goes as 1 / r, so v goes as sqrt(r); first
    guesses from that; with ``check`` False, only those."""
    from dataclasses import replace

    k = zone.move

    def lowest(changed) -> float | None:
        planned = plan(changed)
        if planned.trajectory is None:
            return None
        same = [z for z in planned.zones if z.move == k]
        return same[0].lowest_m_s if same else None

    ratio = ZONE_SPEED_SHARE * zone.programmed_m_s / max(zone.lowest_m_s, 1e-6)
    radius, found_radius = min(zone.radius_m * ratio**2 * 1.05, zone.max_radius_m), None
    speed = 0.97 * zone.lowest_m_s / (ZONE_SPEED_SHARE * override)
    if not check:
        return SlowZone(line, float(m_to_mm(zone.radius_m)),
                        float(m_to_mm(zone.programmed_m_s / override)),
                        float(m_to_mm(zone.lowest_m_s)), override,
                        float(m_to_mm(radius)) if radius < zone.max_radius_m else None,
                        float(m_to_mm(speed)), estimated=True)
    for _ in range(SUGGESTION_TRIES):
        changed = list(cartesian)
        changed[k] = replace(changed[k], zone_m=radius)
        got = lowest(changed)
        if got is not None and got >= ZONE_SPEED_SHARE * zone.programmed_m_s:
            found_radius = radius
            break
        if radius >= zone.max_radius_m:
            break
        radius = min(radius * 1.3, zone.max_radius_m)
    found_speed = None
    for _ in range(SUGGESTION_TRIES):
        changed = list(cartesian)
        for m in (k, k + 1):
            changed[m] = replace(changed[m], speed_m_s=min(changed[m].speed_m_s, speed))
        got = lowest(changed)
        if got is not None and got >= ZONE_SPEED_SHARE * speed * override:
            found_speed = speed
            break
        speed *= 0.85
    return SlowZone(line, float(m_to_mm(zone.radius_m)),
                    float(m_to_mm(zone.programmed_m_s / override)),
                    float(m_to_mm(zone.lowest_m_s)), override,
                    None if found_radius is None else float(m_to_mm(found_radius)),
                    None if found_speed is None else float(m_to_mm(found_speed)))


def _movej_group(steps, i) -> list[Move]:
    """The MoveJs from i on that blend into one another (a zone > 0, same tool and weave):
    a MoveJ next to a MoveL or MoveC stops at its point (docs/weld-programs.md)."""
    group = [steps[i]]
    while i + 1 < len(steps):
        current, nxt = steps[i], steps[i + 1]
        if not (isinstance(nxt, Move) and nxt.kind is MoveKind.MOVEJ and current.zone_m > 0
                and nxt.tool == current.tool and nxt.weave == current.weave):
            break
        group.append(nxt)
        i += 1
    return group


def _joint_goal(model, move: Move, q):
    """(goal joints [rad], None) or (None, the reason): a Cartesian target's in-limit IK
    solution nearest q (over its 2*pi-equivalents), on the branch conf= names when it has
    one (RAPID's ConfJ on); checked joints as given."""
    from motion.plan_checks import check_joints, invalid_joints

    q_goal = move.joints
    if q_goal is None:
        target = move.target @ move.flange_from_tcp
        found = model.ik_all_detailed(target, respect_limits=True, q_ref=q, branch=move.conf)
        if found.count == 0:
            return None, model.ik(target, q).message if move.conf is None else \
                _not_on_branch(model, move, target, q)
        return found.q[int(np.argmin(model.joint_distance(found.q, q)))], None
    invalid = invalid_joints(model, check_joints(model, q_goal, "goal joints"), "goal")
    return (None, invalid.message) if invalid is not None else (q_goal, None)


def _not_on_branch(model, move: Move, target, q) -> str:
    """Why a MoveJ with conf= has no goal: the configurations that do reach the target."""
    from programs import configuration

    programmed = configuration.name(model, move.conf)
    found = model.ik_all_detailed(target, respect_limits=True, q_ref=q)
    reachable = sorted({int(label) for label in found.labels.tolist() if label >= 0})
    if not reachable:
        return f"conf={programmed}: {model.ik(target, q).message}"
    names = ", ".join(configuration.name(model, label) for label in reachable)
    return (f"no solution within the joint limits on conf={programmed}; the target is "
            f"reachable on conf={names}")


def _conf_reached(model, moves, planned):
    """(line, reason) of the first move with conf= that its planned path does not end on
    (RAPID's ConfL on: a MoveL or MoveC keeps the branch it starts on), else None."""
    from programs import configuration

    index = np.asarray(planned.moves)
    for k, move in enumerate(moves):
        if move.conf is None:
            continue
        rows = np.flatnonzero(index == k)
        if len(rows) == 0:
            continue
        q_end = planned.trajectory.q[rows[-1]]
        if not configuration.on_branch(model, q_end, move.conf):
            reached = configuration.label_at(model, q_end)
            name = configuration.name
            return move.line, (
                f"the move ends on conf={name(model, reached) if reached >= 0 else 'none'}, "
                f"programmed conf={name(model, move.conf)} (a {move.kind.value} keeps the "
                "configuration it starts on: reach that one first, by a movej with conf=)")
    return None


def _movej_chain(model, moves, q_start, override, dt):
    joint_moves, q = [], q_start
    for move in moves:
        goal, reason = _joint_goal(model, move, q)
        if goal is None:
            return None, (move.line, reason)
        joint_moves.append(JointMove(goal, joint_share(model, move, q, goal), move.zone_m))
        q = goal
    planned = plan_blended_joint_moves(model, q_start, joint_moves, dt, override,
                                       moves[0].flange_from_tcp)
    return (planned.trajectory, np.array([moves[i].line for i in planned.moves])), None


def _movej(model, move: Move, q, override, dt):
    q_goal, reason = _joint_goal(model, move, q)
    if q_goal is None:
        return None, (move.line, reason)
    plan = plan_movej(model, q, q_goal, speed_override=move.joint_share * override,
                      rate_hz=1.0 / dt, tcp_speed_m_s=None if move.tcp_speed_m_s is None
                      else move.tcp_speed_m_s * override, flange_from_tcp=move.flange_from_tcp)
    if not plan.ok:
        return None, (move.line, plan.message)
    return (plan.trajectory, np.full(len(plan.trajectory), move.line)), None


def _chain(model, source, moves, q, override, dt, slow, downs):
    cartesian = [CartesianMove(m.target, m.speed_m_s, m.zone_m, m.via, m.arc_mode, m.via_pose,
                               m.ori_speed_rad_s, m.ori_zone_m) for m in moves]

    def plan(changed):
        return plan_blended_moves(model, q, changed, dt, override, moves[0].weave,
                                  moves[0].flange_from_tcp)

    try:
        planned = plan(cartesian)
    except ArcError as exc:
        bad = moves[exc.move]
        raise ProgramError(source, bad.line, bad.column, "three points that make no "
                           f"circle ({exc})", "a via and an end point off the line "
                           "through the start") from None
    if planned.trajectory is None:
        return None, (moves[planned.failed_move].line, planned.stop.message)
    wrong = _conf_reached(model, moves, planned)
    if wrong is not None:
        return None, wrong
    for zone in planned.zones:
        if zone.lowest_m_s < ZONE_SPEED_SHARE * zone.programmed_m_s:
            slow.append(_slow_zone(zone, moves[zone.move].line, cartesian, plan, override,
                                   check=len(slow) < MAX_CHECKED_ZONES))
    downs.extend(find_slow_downs(model, planned, moves, override,
                                 [m.ori_speed_rad_s for m in moves]))
    return (planned.trajectory, np.array([m.line for m in moves])[planned.moves],
            planned.centre), None
