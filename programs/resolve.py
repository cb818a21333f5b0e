"""Instructions resolved into moves and events: the cell, the pose store and modal state applied.

The modal state (tool, work object, speed, zone, weave) is carried from line
to line; every move comes out in the world frame and SI units with its own
copy of it. Names the cell or the pose store does not define are
:class:`programs.syntax.ProgramError` at their column.

A ``search`` is two MoveLs of its line, fine and unwoven: to ``p`` at the modal speed,
then along ``dir`` for ``dist`` at the search's speed, the second carrying its
:class:`SearchSpec` (the engine stops it at the touch). ``wobj W shift NAMES`` corrects
W by what those searches found (:mod:`programs.touch_shift`) and selects it; before
they ran (the pre-check) W stays nominal. :attr:`Program.again` resolves the program
once more with the touches found so far.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from errors import InputError
from gc_pause import without_collection
from motion.movec import ArcMode
from motion.movel import DEFAULT_ORIENTATION_SPEED_RAD_S
from motion.seam_tracking import DEFAULT_LIMITS, TrackingLimits
from programs import path_events
from programs.syntax import DEFAULT_CONTACT_MM, DEFAULT_RESTART_MM, Instruction, ProgramError
from programs.weave_form import weave_of
from quoting import quoted, shortened
from trajectory_planner import Weave
from units import deg_to_rad, m_to_mm, mm_to_m, pose_from_operator

DEFAULT_SPEED_MM_S = 100.0


class MoveKind(enum.Enum):
    MOVEJ = "movej"
    MOVEL = "movel"
    MOVEC = "movec"


class EventKind(enum.Enum):
    ARC = "arc"  # value: the schedule, 0 = off
    SET = "set"  # name: the digital output, value 0 or 1
    WAITDI = "waitdi"  # name: the digital input, value awaited, timeout_s
    WAIT = "wait"  # duration_s
    TRACK = "track"  # name: the cell's seam sensor, value 1 on / 0 off, tracking (limits)
    CONTACT = "contact"  # value 1 on / 0 off, contact (the force, its direction, its bound)


@dataclass(frozen=True)
class ContactSpec:
    """``contact force=N dir=[..] max_mm=MM``, SI: what the following MoveLs hold."""

    force_n: float
    direction: np.ndarray  # (3,) world, unit: into the surface
    max_offset_m: float  # how far from the path the correction may go


@dataclass(frozen=True)
class SearchSpec:
    """What a search move looks for: the wire's touch along its direction."""

    name: str
    direction: np.ndarray  # (3,) world, unit
    distance_m: float
    signal: str | None  # di=: the input that says the wire touches (ros, ros2)
    tool: str | None  # the cell tool whose TCP is the wire's tip
    flange_from_tcp: np.ndarray  # (4, 4): as Move's, TCP pose @ this = the model's target
    wobj: str | None = None  # the work object p and dir are in (None: the world)
    wobj_frame: np.ndarray | None = None  # (4, 4) world -> that work object, as it was then


@dataclass(frozen=True)
class Found:
    """A search's touch [m], world: the TCP where the real part was touched, and where the
    nominal part is (the same search in the planner's model)."""

    found: np.ndarray  # (3,)
    nominal: np.ndarray  # (3,)
    part: str | None = None  # the scene's part the nominal search meets
    # (3,) world, unit: the nominal face's normal where it is touched (from the part to the
    # wire); the shift takes the face square to it. None: square to the search's direction.
    normal: np.ndarray | None = None
    # (3,) world: the points of the wire that touched the real and the nominal face (off
    # its tip on a face leaning toward it), which the shift's equations take; None (a
    # digital input says no more than the TCP): the TCPs above.
    found_face: np.ndarray | None = None
    nominal_face: np.ndarray | None = None


@dataclass(frozen=True)
class AppliedShift:
    """A ``wobj W shift NAMES`` line, with the frames before and after its correction."""

    wobj: str
    line: int
    searches: tuple[str, ...]
    nominal: np.ndarray  # (4, 4) world -> W as taught (a shift replaces an earlier one)
    frame: np.ndarray  # (4, 4) world -> W after it (the nominal until its searches ran)
    applied: bool  # its searches ran: ``frame`` is W as they found it


@dataclass(frozen=True)
class Move:
    kind: MoveKind
    line: int
    target: np.ndarray | None  # (4, 4) world -> TCP [m]; None for a joint target
    joints: np.ndarray | None  # (n,) [rad] for movej joints= / pose=
    via: np.ndarray | None  # (3,) world [m], movec
    speed_m_s: float  # TCP speed (movel, movec)
    joint_share: float  # movej: share of the joint speeds, 0 < share <= 1
    zone_m: float  # 0: fine
    tool: str | None  # cell tool name (None: the robot file's tool)
    flange_from_tcp: np.ndarray  # (4, 4): TCP pose @ this = the model's target
    wobj: str | None
    weave: Weave | None
    column: int = 1  # of the target argument (for errors found while planning)
    arc_mode: ArcMode = ArcMode.PATH  # movec: the orientation along the arc
    via_pose: np.ndarray | None = None  # (4, 4) world [m], movec: the via with its orientation
    ori_speed_rad_s: float = DEFAULT_ORIENTATION_SPEED_RAD_S  # movel, movec
    ori_zone_m: float | None = None  # orientation zone; None: 1.5 zone_m (motion.orientation_zones)
    tcp_speed_m_s: float | None = None  # movej speed=MM_S: its TCP speed at most
    conf: int | None = None  # conf=: the closed form's branch label it must end on
    triggers: tuple[path_events.Trigger, ...] = ()  # outputs set along it (movel, movec)
    stitch: path_events.Stitch | None = None  # modal: the arc's pattern along it, under the arc
    search: SearchSpec | None = None  # the search part of a search (stopped at the touch)


@dataclass(frozen=True)
class Event:
    kind: EventKind
    line: int
    name: str
    value: int
    duration_s: float = 0.0
    timeout_s: float | None = None
    restart_m: float = 0.0  # arc on: a re-strike after a pause overlaps this far back [m]
    tracking: TrackingLimits | None = None  # track on: gain= and max_mm= (SI)
    contact: ContactSpec | None = None  # contact force=: the force held
    sensor: object = None  # track on: the cell's SensorConfig (outputs.seam_sensor)


@dataclass(frozen=True)
class Program:
    source: str
    robot: str | None  # the program's robot line, when given
    steps: tuple  # Move | Event
    lines: dict[int, str]  # line -> its text (the listing)
    # Loops, calls or includes: steps keyed by their place in the unrolled program, and where
    # each comes from (programs.language.structure); None: keyed by their source lines.
    structure: object = None
    # again({search name: Found}): the program resolved once more with those touches (its
    # shifted work objects corrected); None: it has no search.
    again: object = None
    # The parts its shifts moved: {scene part: (4, 4) world -> world}, the correction of the
    # planner's collision model (programs.touch.corrected_scene).
    moved: dict = field(default_factory=dict)
    shifts: tuple[AppliedShift, ...] = ()  # its wobj W shift lines, in order


def program_robot(instructions) -> str | None:
    """The name on the program's ``robot`` line, if any."""
    for ins in instructions:
        if ins.keyword == "robot":
            return ins.args[""].value
    return None


def check_robot(instructions, source, robot_arg: str | None, model) -> None:
    """A ``robot`` line must name the robot the program runs on (--robot or the file's name)."""
    for ins in instructions:
        if ins.keyword != "robot":
            continue
        name = ins.args[""].value.lower()
        known = {model.name.lower(), Path(str(model.spec.source)).stem.lower()}
        if robot_arg is not None:
            known.add(Path(robot_arg).stem.lower())
        if name not in known:
            raise ProgramError(source, ins.line, ins.args[""].column, f"robot {quoted(name)}",
                               f"the robot it runs on: {' or '.join(sorted(known))}")


@without_collection  # its objects made without the collector's walks (gc_pause)
def resolve(instructions: list[Instruction], source: str, model, cell, pose_store=None,
            robot_arg: str | None = None, touches=None) -> Program:
    """Moves and events of a parsed program for ``model`` in ``cell``; an error at an
    unrolled instruction names its source line and call stack. ``touches``: {search name:
    :class:`Found`} of the searches made (their shifts applied; others stay nominal)."""
    from programs.language.structure import relocated

    structure = getattr(instructions, "structure", None)
    try:
        program = _resolve(instructions, source, model, cell, pose_store, robot_arg,
                           touches or {}, structure)
    except ProgramError as exc:
        raise relocated(structure, exc) from None
    again = None
    if any(isinstance(s, Move) and s.search is not None for s in program.steps):
        def again(found):
            return resolve(instructions, source, model, cell, pose_store, robot_arg, found)
    return replace(program, structure=structure, again=again)


def _resolve(instructions, source, model, cell, pose_store, robot_arg, touches,
             structure=None) -> Program:
    if model.position_only:
        raise ProgramError(source, 1, 1, f"robot {model.name} (position only)",
                           "an arm with a full TCP pose for weld programs")
    check_robot(instructions, source, robot_arg, model)
    tool_model = model.spec.tool
    # The modal state, kept as a move: each move instruction copies it with its own target.
    state = Move(MoveKind.MOVEL, 0, None, None, None, float(mm_to_m(DEFAULT_SPEED_MM_S)), 1.0,
                 0.0, None, np.eye(4), None, None)
    wobj_frame = np.eye(4)
    steps = []
    struck = None  # the line of the 'arc on' in force (None: the arc is off)
    tools, wobjs = dict(cell.tools), dict(cell.wobjs)  # with the program's inline ones
    pending = []  # triggers written before the next move
    searches = {}  # name -> (SearchSpec, start [m] world, key) of the searches so far
    moved = {}  # part -> world correction, of the shifts made
    poses = {}  # the poses written, by their values: a loop writes the same ones again
    sensing = {}  # "track" / "contact" -> the line that turned it on, while on
    shifts = []  # AppliedShift of each shift line
    taught = {}  # work object -> its frame before its first shift (world -> W)
    for ins in instructions:
        a = ins.args
        word = a[""].value if "" in a else None
        _check_sensing(ins, word, sensing, source)
        if ins.keyword in ("tool", "wobj") and ("xyz" in a or "rpy" in a):
            _define(tools if ins.keyword == "tool" else wobjs, cell, ins, source)
            if ins.keyword == "wobj":
                taught.pop(word, None)  # defined again: its shifts start from the new frame
        if ins.keyword == "tool":
            tool = _named(tools, word, "tool", ins, source, cell.source)
            state = replace(state, tool=word,
                            flange_from_tcp=np.linalg.inv(tool) @ tool_model)
        elif ins.keyword == "wobj":
            wobj_frame = np.eye(4) if word == "world" else \
                _named(wobjs, word, "work object", ins, source, cell.source, "world")
            if "shift" in a and word == "world":
                raise ProgramError(source, ins.line, a["shift"].column, "wobj world shift",
                                   "a shift of a work object of the cell file or the program "
                                   "(world is the robot's base frame, never moved)")
            if "shift" in a:
                # Every shift corrects W as taught (the touches are measured against the
                # taught part): a later shift of W replaces an earlier one, never adds to it.
                base = taught.setdefault(word, wobj_frame)
                wobj_frame = _shifted(base, wobj_frame, ins, searches, touches, source)
                correction = wobj_frame @ np.linalg.inv(base)  # world -> world
                for part in {touches[n].part for n in a["shift"].value if n in touches}:
                    if part is not None:
                        moved[part] = correction
                wobjs[word] = wobj_frame
                names = tuple(a["shift"].value)
                shifts.append(AppliedShift(word, ins.line, names, base, wobj_frame,
                                           all(n in touches for n in names)))
            state = replace(state, wobj=word)
        elif ins.keyword == "search":
            if struck is not None:
                raise ProgramError(source, ins.line, 1,
                                   f"search while the arc is on (struck at line {struck})",
                                   "a search with the arc off: 'arc off' before it")
            if pending:
                raise ProgramError(source, ins.line, 1, "a trigger before a search",
                                   "triggers before a movel or movec")
            if word in searches:
                raise ProgramError(source, ins.line, a[""].column,
                                   f"search {quoted(word)} already made at line "
                                   f"{_where(structure, searches[word][2])}",
                                   "a name of its own for each search (a shift names the "
                                   "searches it uses)")
            approach, probe = _search_moves(ins, state, wobj_frame)
            searches[word] = (probe.search, approach.target[:3, 3].copy(), ins.line)
            steps += [approach, probe]
        elif ins.keyword == "speed":  # a whole speeddata: an orientation speed left off resets
            state = replace(state, speed_m_s=float(mm_to_m(word)),
                            ori_speed_rad_s=_ori_speed(a.get("ori")))
        elif ins.keyword == "zone":
            state = replace(state, zone_m=float(mm_to_m(word)), ori_zone_m=_ori_zone(a.get("ori")))
        elif ins.keyword == "weave":
            state = replace(state, weave=None if word == "off" else weave_of(a))
        elif ins.keyword in ("movej", "movel", "movec"):
            if ins.keyword == "movej" and struck is not None:
                raise ProgramError(source, ins.line, 1,
                                   f"movej while the arc is on (struck at line {struck})",
                                   "movel or movec under the arc (a joint move leaves the "
                                   "seam), or 'arc off' before the movej")
            steps.append(path_events.attach_triggers(
                pending, _move(ins, state, wobj_frame, model, pose_store, source, poses), source))
            pending = []
        elif ins.keyword == "trigger":
            pending.append(path_events.trigger_of(ins))
        elif ins.keyword == "stitch":
            state = replace(state, stitch=path_events.stitch_of(ins))
        elif ins.keyword == "arc":
            struck = (ins.line if struck is None else struck) if word == "on" else None
            steps.append(Event(EventKind.ARC, ins.line, "arc",
                               a["schedule"].value if word == "on" and "schedule" in a
                               else (1 if word == "on" else 0),
                               restart_m=float(mm_to_m(a["restart"].value if "restart" in a
                                                       else DEFAULT_RESTART_MM))
                               if word == "on" else 0.0))
        elif ins.keyword == "set":
            steps.append(Event(EventKind.SET, ins.line, a["do"].value, a["value"].value))
        elif ins.keyword == "waitdi":
            steps.append(Event(EventKind.WAITDI, ins.line, a["di"].value, a["value"].value,
                               timeout_s=a["timeout"].value if "timeout" in a else None))
        elif ins.keyword == "wait":
            steps.append(Event(EventKind.WAIT, ins.line, "wait", 0, duration_s=word))
        elif ins.keyword == "track":
            steps.append(_track_event(ins, word, cell, source))
        elif ins.keyword == "contact":
            steps.append(_contact_event(ins, word, wobj_frame))
    path_events.check_no_pending(pending, source)
    if "contact" in sensing:
        raise ProgramError(source, sensing["contact"], 1,
                           "a 'contact' that no 'contact off' follows",
                           "a 'contact off' after the pressed moves: a program never ends "
                           "pressing")
    if struck is not None:
        raise ProgramError(source, struck, 1, "an 'arc on' that no 'arc off' follows",
                           "an 'arc off' after the weld: a program never ends with the torch "
                           "burning")
    return Program(source, program_robot(instructions), tuple(steps),
                   {ins.line: ins.text for ins in instructions}, moved=moved,
                   shifts=tuple(shifts))


def _search_moves(ins, state, wobj_frame) -> tuple[Move, Move]:
    """A search's two MoveLs: to p at the modal speed, then along dir (p and dir in the
    work object's frame), both fine, unwoven, without a stitch."""
    a = ins.args
    start = wobj_frame @ _pose(a["p"].value)
    direction = wobj_frame[:3, :3] @ np.asarray(a["dir"].value, dtype=float)
    direction /= np.linalg.norm(direction)
    distance = float(mm_to_m(a["dist"].value))
    end = start.copy()
    end[:3, 3] += distance * direction
    plain = replace(state, kind=MoveKind.MOVEL, line=ins.line, joints=None, via=None,
                    via_pose=None, zone_m=0.0, ori_zone_m=None, weave=None, stitch=None,
                    triggers=(), conf=None, tcp_speed_m_s=None, column=a["p"].column)
    spec = SearchSpec(a[""].value, direction, distance,
                      a["di"].value if "di" in a else None, state.tool, state.flange_from_tcp,
                      state.wobj, wobj_frame.copy())
    return (replace(plain, target=start),
            replace(plain, target=end, speed_m_s=float(mm_to_m(a["speed"].value)),
                    search=spec, column=a["dir"].column))


def _shifted(frame, current, ins, searches, touches, source) -> np.ndarray:
    """``wobj W shift NAMES``: W as taught (``frame``, world -> W) corrected by the touches
    of the searches named; ``current`` (W as an earlier shift left it, else as taught)
    while they have not all run (the pre-check). A set that
    does not determine its shift is refused here, from the searches' directions and starts;
    touches whose equations leave a residual over MAX_RESIDUAL_M, too."""
    from programs.touch_shift import MAX_ITERATIONS, MAX_RESIDUAL_M, ShiftError, Touch, shift_of

    value = ins.args["shift"]
    unknown = [n for n in value.value if n not in searches]
    if unknown:
        made = ", ".join(searches) or "none"
        raise ProgramError(source, ins.line, value.column, f"search {quoted(unknown[0])}",
                           f"searches made before this line: {made}")
    inverse = np.linalg.inv(frame)

    def local(point):
        return inverse[:3, :3] @ point + inverse[:3, 3]

    designs, measured = [], []
    for name in value.value:
        spec, start, _ = searches[name]
        direction = inverse[:3, :3] @ spec.direction
        designs.append(Touch(name, direction, local(start), local(start)))
        if name in touches:
            touch = touches[name]
            face = direction if touch.normal is None else -(inverse[:3, :3] @ touch.normal)
            on_faces = touch.found_face is not None and touch.nominal_face is not None
            measured.append(Touch(name, face, local(touch.nominal_face if on_faces else
                                                    touch.nominal),
                                  local(touch.found_face if on_faces else touch.found)))
    try:
        shift_of(designs)  # the same equations' rank as the touches will give
        if len(measured) < len(designs):
            return current
        shift = shift_of(measured)
        if not shift.residual_m <= MAX_RESIDUAL_M:
            raise ShiftError(
                f"searches {', '.join(value.value)} whose touches no rigid motion of the part "
                f"explains ({m_to_mm(shift.residual_m):.3g} mm left after {MAX_ITERATIONS} "
                "Newton steps)",
                f"touches within {m_to_mm(MAX_RESIDUAL_M):g} mm of one shift of the part "
                "(each search square to its face, the part rigid)")
        return frame @ shift.correction
    except ShiftError as exc:
        raise ProgramError(source, ins.line, value.column, exc.found, exc.allowed) from None


def _where(structure, key) -> str:
    """An unrolled instruction's key as an error names it: its line (and call stack)."""
    return str(key) if structure is None else structure.where(key)


def _track_event(ins, word, cell, source) -> Event:
    """``track on [sensor=NAME] [gain=G] [max_mm=MM]`` (a cell's sensor, default laser) or
    ``track off``, as an event of its own between the moves."""
    if word == "off":
        return Event(EventKind.TRACK, ins.line, "", 0)
    a = ins.args
    name = a["sensor"].value if "sensor" in a else "laser"
    sensors = getattr(cell, "sensors", {})
    if name not in sensors:
        column = a["sensor"].column if "sensor" in a else ins.column
        raise ProgramError(source, ins.line, column, f"sensor {quoted(name)}",
                           f"a sensor of the cell file {cell.source}: "
                           f"{', '.join(sorted(sensors)) or 'none defined'}")
    limits = replace(DEFAULT_LIMITS,
                     **({"gain": a["gain"].value} if "gain" in a else {}),
                     **({"max_offset": float(mm_to_m(a["max_mm"].value))}
                        if "max_mm" in a else {}))
    return Event(EventKind.TRACK, ins.line, name, 1, tracking=limits, sensor=sensors[name])


def _check_sensing(ins, word, sensing, source) -> None:
    """One online correction at a time (seam tracking or contact force), and only MoveLs
    while pressing: a joint move, an arc or a search would leave the surface."""
    keyword = ins.keyword
    if keyword in ("track", "contact"):
        on = word != "off"
        other = "contact" if keyword == "track" else "track"
        if on and other in sensing:
            raise ProgramError(source, ins.line, ins.column,
                               f"{keyword} while {other} is on (line {sensing[other]})",
                               f"'{other} off' first: one of seam tracking and contact "
                               "force at a time")
        if on:
            sensing.setdefault(keyword, ins.line)
        else:
            sensing.pop(keyword, None)
    elif keyword == "search" and "track" in sensing:
        raise ProgramError(source, ins.line, 1,
                           f"search while tracking is on (track on at line {sensing['track']})",
                           "a search with tracking off: 'track off' before it")
    elif keyword == "movej" and "track" in sensing:
        raise ProgramError(source, ins.line, 1,
                           f"movej while tracking is on (track on at line {sensing['track']})",
                           "movel or movec under tracking (the seam is followed along a path), "
                           "or 'track off' before the movej")
    elif keyword in ("movej", "movec", "search") and "contact" in sensing:
        raise ProgramError(source, ins.line, ins.column,
                           f"{keyword} while pressing (contact at line {sensing['contact']})",
                           "movel along the surface under contact, or 'contact off' first")


def _contact_event(ins, word, wobj_frame) -> Event:
    """``contact force=N dir=[..] [max_mm=MM]`` (dir in the work object's frame) or
    ``contact off``, as an event of its own between the moves."""
    if word == "off":
        return Event(EventKind.CONTACT, ins.line, "contact", 0)
    a = ins.args
    direction = wobj_frame[:3, :3] @ np.asarray(a["dir"].value, dtype=float)
    spec = ContactSpec(float(a["force"].value), direction / np.linalg.norm(direction),
                       float(mm_to_m(a["max_mm"].value if "max_mm" in a
                                     else DEFAULT_CONTACT_MM)))
    return Event(EventKind.CONTACT, ins.line, "contact", 1, contact=spec)


def _define(frames, cell, ins, source) -> None:
    """An inline tool (flange -> TCP) or work object (world -> it): a name of its own."""
    from units import transform_from_xyz_rpy

    a, what = ins.args, "tool" if ins.keyword == "tool" else "work object"
    name = a[""].value
    in_cell = cell.tools if ins.keyword == "tool" else cell.wobjs
    if name in in_cell or name == "world" and ins.keyword == "wobj":
        where = "the world frame" if name == "world" else f"defined in {cell.source}"
        raise ProgramError(source, ins.line, a[""].column,
                           f"an inline {what} {quoted(name)}, {where}",
                           f"an inline {what} by a name the cell file does not define (and "
                           "not world); or select the cell's by its name alone")
    xyz = a["xyz"].value if "xyz" in a else (0.0, 0.0, 0.0)
    rpy = a["rpy"].value if "rpy" in a else (0.0, 0.0, 0.0)
    frames[name] = transform_from_xyz_rpy(mm_to_m(np.asarray(xyz, float)),
                                          deg_to_rad(np.asarray(rpy, float)))


def _named(frames, name, what, ins, source, cell_source, extra=None):
    if name in frames:
        return frames[name]
    names = sorted(frames) + ([extra] if extra else [])
    raise ProgramError(source, ins.line, ins.args[""].column, f"{what} {quoted(name)}",
                       f"a {what} of {cell_source}: {_listed(names) or 'none defined'}")


def _listed(names, most: int = 20) -> str:
    """The first ``most`` names, and how many more: an error line stays a line."""
    shown = ", ".join(shortened(name) for name in names[:most])
    return shown if len(names) <= most else f"{shown} and {len(names) - most} more"


def _move(ins, state, wobj_frame, model, pose_store, source, poses) -> Move:
    a = ins.args
    kind = MoveKind(ins.keyword)
    speed = float(mm_to_m(a["speed"].value)) if "speed" in a and kind is not MoveKind.MOVEJ \
        else state.speed_m_s
    by_share = "speed" in a and kind is MoveKind.MOVEJ and a["speed"].text.endswith("%")
    share = a["speed"].value / 100.0 if by_share else 1.0
    tcp_bound = float(mm_to_m(a["speed"].value)) if "speed" in a and kind is MoveKind.MOVEJ \
        and not by_share else None
    zone = float(mm_to_m(a["zone"].value)) if "zone" in a else state.zone_m
    ori_zone = _ori_zone(a["ori_zone"]) if "ori_zone" in a else \
        (None if "zone" in a else state.ori_zone_m)
    if "ori_zone" in a and zone == 0.0:  # the modal zone is fine: the move stops
        raise ProgramError(source, ins.line, a["ori_zone"].column, "ori_zone= on a move with "
                           "zone fine", "an orientation zone on a move with a zone MM, none "
                           "at a fine point")
    ori_speed = _ori_speed(a["ori_speed"]) if "ori_speed" in a else state.ori_speed_rad_s
    mode = ArcMode(a["mode"].value) if "mode" in a else ArcMode.PATH
    via_pose = None
    target = joints = via = None
    column = ins.column
    if kind is MoveKind.MOVEJ and "joints" in a:
        column = a["joints"].column
        values = a["joints"].value
        if len(values) != model.n:
            raise ProgramError(source, ins.line, column, f"{len(values)} joint values",
                               f"{model.n} joint angles [deg] for {model.name}")
        joints = deg_to_rad(values)
    elif kind is MoveKind.MOVEJ and "pose" in a:
        column = a["pose"].column
        joints = _pose_joints(a["pose"].value, model, pose_store, source, ins)
    else:
        key = "to" if kind is MoveKind.MOVEC else "p"
        column = a[key].column
        target = wobj_frame @ _pose(a[key].value, poses)
        if kind is MoveKind.MOVEC:
            via_pose = wobj_frame @ _pose(a["via"].value, poses)
            via = via_pose[:3, 3].copy()
    return _copied(state, kind=kind, line=ins.line, target=target, joints=joints, via=via,
                   speed_m_s=speed, joint_share=share, zone_m=zone, column=column,
                   arc_mode=mode, via_pose=via_pose, ori_speed_rad_s=ori_speed,
                   ori_zone_m=ori_zone, tcp_speed_m_s=tcp_bound,
                   conf=_configuration(a, model, source, ins))


def _ori_speed(value) -> float:
    return DEFAULT_ORIENTATION_SPEED_RAD_S if value is None else float(deg_to_rad(value.value))


def _ori_zone(value) -> float | None:
    return None if value is None else float(mm_to_m(value.value))


def _configuration(a, model, source, ins) -> int | None:
    """The branch label conf= names (its own, or its target's), checked against the
    robot's closed form (programs.configuration)."""
    given = a.get("conf")
    if given is None:
        return None
    from programs import configuration  # only then (an import statement per move is measurable)

    label = configuration.label(model, given.value)
    if label is not None:
        return label
    found = f"conf={given.value}"
    if given.written_at:  # carried by a target
        found += f" (the configuration of {shortened(given.text)}, at {given.written_at})"
    known = configuration.branches(model)
    words, wanted = given.value.count("/") + 1, len(next(iter(known), "").split("/"))
    if known and words != wanted:
        found += f", {words} word{'s' if words > 1 else ''} ({model.name}'s have {wanted})"
    raise ProgramError(source, ins.line, given.column, found, configuration.allowed(model))


def _copied(state: Move, **changes) -> Move:
    """dataclasses.replace(state, **changes): every field of a Move is an argument of its
    __init__, so its __dict__ is its arguments (replace's loop over the fields, per move,
    was a third of resolving an unrolled program)."""
    return Move(**{**state.__dict__, **changes})


def _pose(values, poses: dict | None = None) -> np.ndarray:
    """The (4, 4) pose of operator values (mm, deg), made once per distinct values in
    ``poses`` (keyed by their bits: -0.0 is not 0.0 there); read only (every use makes a
    new array of it)."""
    if poses is None:
        return pose_from_operator(values[:3], values[3:])
    key = struct.pack(f"{len(values)}d", *values)
    pose = poses.get(key)
    if pose is None:
        pose = poses[key] = pose_from_operator(values[:3], values[3:])
        pose.flags.writeable = False
    return pose


def _pose_joints(name, model, pose_store, source, ins) -> np.ndarray:
    try:
        if pose_store is not None:
            return pose_store.get(model.name, name).joints
    except InputError:
        pass
    if name == "home":
        return model.home.copy()
    names = [] if pose_store is None else [p.name for p in pose_store.list(model.name)]
    raise ProgramError(source, ins.line, ins.args["pose"].column, f"pose {quoted(name)}",
                       f"home or a pose saved for {model.name}: "
                       f"{_listed(names) or 'none saved'}")
