"""Touch sensing while a program runs: which outputs can sense, and where the wire touched.

A search's move (:class:`programs.resolve.SearchSpec`) runs through the engine like every
motion; at each sample delivered the engine asks a sensor whether the wire touches:

* on ``sim`` (:class:`SimTouch`) the wire tip's contact points with a ``weldable`` part of
  the simulated world (:meth:`outputs.pybullet.sim_output.SimOutput.wire_contact`), at the
  joints measured there;
* on ``ros``/``ros2`` (:class:`InputTouch`) the search's digital input (``di=NAME``) at 1,
  at the joints last sent moved back by the last sample's travel;
* ``none`` senses nothing: a program with a search is refused (:func:`check_sensing`).

The found point is the TCP where the wire first touched: the sample's TCP moved back
along the search by the overlap the contact reports (the distance to a face falls
linearly along a straight search, so this is exact for a flat face and removes the
sample spacing). The nominal point is the same search against the planner's model (the
scene's nominal poses, :class:`NominalTouch`), found the same way; the shift is measured
between the two (:mod:`programs.touch_shift`). Where the contact says which point of the
wire touched (sim, and the nominal model) that point, backed off the same way, is the point
of the face the shift's equations take: on a face leaning toward the wire (a part turned
about x or y, searched from the side) the wire touches above its tip, by the height times
the lean (5 mm up and 1.5 deg: 0.13 mm), which the TCP alone would put into the shift.
The part the nominal search meets is the
part a shift moves in the planner's collision model (:func:`corrected_scene`). A contact
further than MAX_OBLIQUE_DEG from square to the search, on the taught part or the real
one, is refused (:func:`oblique`): the shift takes every search as square to its face.
"""

from __future__ import annotations

import numpy as np

from errors import InputError
from programs.language.structure import relocated, where
from programs.syntax import ProgramError
from units import m_to_mm

SENSING = ("sim", "ros", "ros2")
# A search is taken as square to the face it touches (programs.touch_shift): a contact whose
# normal is more than this from the search's reverse direction is refused, on the taught part
# (before anything moves) and on the real one (when it touched) [deg].
MAX_OBLIQUE_DEG = 5.0
_MIN_APPROACH = float(np.cos(np.radians(MAX_OBLIQUE_DEG)))  # [cos]


def searches(program) -> list:
    """The program's search moves (their :class:`~programs.resolve.SearchSpec` set)."""
    return [s for s in program.steps if getattr(s, "search", None) is not None]


def _refused(program, move, found: str, allowed: str) -> ProgramError:
    """A search that cannot run, named ``file:line:col:`` (at its source line)."""
    return relocated(getattr(program, "structure", None),
                     ProgramError(program.source, move.line, move.column, found,
                                  f"{allowed}; nothing was executed"))


def check_sensing(program, output: str) -> None:
    """ProgramError, naming the first search the output cannot carry out."""
    for move in searches(program):
        spec = move.search
        if output not in SENSING:
            raise _refused(program, move, f"search {spec.name} on --output {output}, which "
                           "senses no touch", "--output sim (the wire tip's contact) or "
                           "ros/ros2 with di=NAME (the touch as a digital input)")
        if output in ("ros", "ros2") and spec.signal is None:
            raise _refused(program, move, f"search {spec.name} without di= on --output "
                           f"{output}, which senses the touch by a digital input",
                           "a search with di=NAME")
        if spec.tool is None:
            raise _refused(program, move, f"search {spec.name} without a cell tool",
                           "a search after 'tool NAME' (the wire's tip is its TCP)")
    tools = {m.search.tool for m in searches(program)}
    if len(tools) > 1:
        raise InputError(f"{program.source}: searches with the tools "
                         f"{', '.join(sorted(tools))}; allowed one tool for every search (the "
                         "torch the robot carries); nothing was executed")


def correction_refused(program, output: str) -> tuple[int, str] | None:
    """``track on`` needs a sensor's rays, ``contact force=`` a flange force/torque sensor:
    the sim output's. The first line asking for one on another output and the sentence
    saying so (refused before anything is planned, in the CLI and the window), or None."""
    from programs.resolve import Event, EventKind

    for step in program.steps:
        if not (isinstance(step, Event) and step.value) or output == "sim":
            continue
        if step.kind is EventKind.TRACK:
            return step.line, (f"{program.source}:{step.line}: track on needs --output sim "
                               "(the seam sensor casts its rays in the simulation), not "
                               f"{output}")
        if step.kind is EventKind.CONTACT:
            return step.line, (f"{program.source}:{step.line}: contact needs --output sim "
                               "(its force is read by the simulation's flange sensor), not "
                               f"{output}")
    return None


def oblique(spec, normal, part: str) -> str | None:
    """Why a search's contact (``normal`` from the part to the wire, world) is too far from
    square to be measured (a clause naming the search and ``part``), or None."""
    if normal is None:
        return None
    approach = float(np.clip(-(np.asarray(normal, float) @ spec.direction), -1.0, 1.0))
    if approach >= _MIN_APPROACH:
        return None
    angle = float(np.degrees(np.arccos(approach)))
    return (f"search {spec.name} meets {part} {angle:.1f} deg from square (the face's normal "
            f"against the search's direction); allowed a search within {MAX_OBLIQUE_DEG:g} "
            "deg of square to the face it touches (the shift takes it square)")


def search_tool(program, cell) -> np.ndarray | None:
    """The cell tool (flange -> TCP, (4, 4) [m]) the program's searches use, or None."""
    found = searches(program)
    return None if not found else cell.tools.get(found[0].search.tool)


def contact_tool(program, cell) -> np.ndarray | None:
    """The cell tool (flange -> TCP, (4, 4) [m]) of the first move pressed by a
    ``contact force=`` (what presses, beyond the flange's sensor), or None (no contact, or
    the robot file's own tool)."""
    from programs.resolve import Event, EventKind, Move

    pressing = False
    for step in program.steps:
        if isinstance(step, Event) and step.kind is EventKind.CONTACT:
            pressing = bool(step.value)
        elif pressing and isinstance(step, Move):
            return cell.tools.get(step.tool)
    return None


def unmet_search(plan, nominal: NominalTouch, program) -> tuple[int, str] | None:
    """(line, sentence) of the first planned search that meets no weldable part of the
    planner's model (its shift would have nothing to be measured from), or meets it further
    than MAX_OBLIQUE_DEG from square; None when every search can be measured."""
    for item in plan.items:
        spec = getattr(item, "search", None)
        if spec is None:
            continue
        line = int(item.lines[-1])
        seen = nominal.point(item)
        if seen is None:
            return line, (f"Line {where(program, line)}: search {spec.name} meets no weldable "
                          f"part of the scene {nominal.scene.source} within "
                          f"{m_to_mm(spec.distance_m):g} mm (the planner's model, which its "
                          "touch is measured from); allowed a search toward a part marked "
                          "weldable: true; nothing was executed.")
        why = oblique(spec, seen[2], f"the taught {seen[1]}")
        if why is not None:
            return line, f"Line {where(program, line)}: {why}; nothing was executed."
    return None


def corrected_scene(scene, program):
    """The planner's model as sensing found it: every part a shift's searches touched
    moved by that shift (``program.moved``: {part: world -> world correction}); ``scene``
    itself when nothing was."""
    moved = getattr(program, "moved", None) or {}
    if scene is None or not moved:
        return scene
    from dataclasses import replace

    return replace(scene, obstacles=tuple(
        replace(o, pose=moved[o.name] @ o.pose) if o.name in moved else o
        for o in scene.obstacles))


def touch_point(tcp: np.ndarray, direction: np.ndarray, distance_m: float,
                normal: np.ndarray) -> np.ndarray:
    """Where the TCP was when the wire first touched: ``tcp`` [m] (overlapping the part by
    ``-distance_m``) moved back along ``direction`` (the contact's ``normal`` points from the
    part to the wire). A contact further than MAX_OBLIQUE_DEG from square is not backed off:
    it is refused (:func:`oblique`), and a grazing one would be divided by almost 0."""
    approach = -float(normal @ direction)  # the overlap grows this much per metre along it
    if distance_m >= 0 or approach < _MIN_APPROACH:
        return np.array(tcp, dtype=float)
    return tcp - direction * (-distance_m / approach)


class NominalTouch:
    """Where searches touch the planner's model (the scene's nominal poses)."""

    def __init__(self, model, scene, urdf_path):
        self.model, self.scene, self.urdf_path = model, scene, urdf_path
        self._checker = None

    def close(self) -> None:
        if self._checker is not None:
            self._checker.close()
        self._checker = None

    def point(self, item) -> tuple[np.ndarray, str, np.ndarray, np.ndarray] | None:
        """(the TCP [m] where ``item``'s planned search (a Motion) first touches a weldable
        part of the nominal model, that part's name, the contact's normal from the part to
        the wire, the point of the wire that touched it then [m]), or None (it touches
        none)."""
        from outputs.pybullet.collision import CollisionChecker

        if self._checker is None:
            self._checker = CollisionChecker(self.model, self.urdf_path, self.scene)
        spec = item.search
        for q in item.trajectory.q:
            contact = self._checker.wire_contact_at(q)
            if contact is not None:
                tcp = self.model.fk(q) @ np.linalg.inv(spec.flange_from_tcp)
                distance, normal, part, on_wire = contact
                return (touch_point(tcp[:3, 3], spec.direction, distance, normal), part, normal,
                        touch_point(on_wire, spec.direction, distance, normal))
        return None


class _Sensor:
    def searching(self, active: bool) -> None:
        """The engine streams a search's move (True) or another (False): the output's
        collision check lets the wire go deep into a weldable part along a search only."""
        search = getattr(self.output, "search", None)
        if search is not None:
            search(active)

    def use_program(self, program) -> None:
        """The program resolved again after a touch: the output's collision model gets the
        parts its shifts moved (the nominal scene otherwise)."""
        self.output.correct_scene(corrected_scene(self.nominal.scene, program))


class SimTouch(_Sensor):
    """The sim's touch: the wire tip's contact with a weldable part, at the measured joints.

    ``output`` is the sim (:class:`~outputs.pybullet.sim_output.SimOutput`, the CLI) or the
    sim in its own process (:class:`~outputs.process_output.ProcessOutput`, the window):
    there the child reads the contact at every sample of a search's stream and stops it at
    the first, and the parent's ``wire_contact()`` gives that reading."""

    def __init__(self, model, output, nominal: NominalTouch):
        self.model, self.output, self.nominal = model, output, nominal

    def touched(self, item, k: int) -> tuple[np.ndarray, np.ndarray | None,
                                              np.ndarray | None] | None:
        """(the found point [m], the contact's normal, the point of the wire that touched
        then [m] or None) at sample ``k`` of the search, or None (no touch)."""
        contact = self.output.wire_contact()
        if contact is None:
            return None
        spec = item.search  # the joints of the reading: the same instant, where it was read
        tcp = self.model.fk(contact.q) @ np.linalg.inv(spec.flange_from_tcp)
        normal = np.asarray(contact.normal, float)
        on_wire = getattr(contact, "point_m", None)
        return (touch_point(tcp[:3, 3], spec.direction, contact.distance_m, normal), normal,
                None if on_wire is None else
                touch_point(np.asarray(on_wire, float), spec.direction, contact.distance_m,
                            normal))


class InputTouch(_Sensor):
    """ros/ros2: the search's digital input at 1 (a real cell senses the wire's touch as a
    voltage). The input read 0 at the sample before: the wire touched after the TCP left
    that sample, so the found point is the TCP of the joints last sent moved back along the
    search by the last sample's travel (at most speed x period early). What stays unknown
    is the input's latency: the touch is found up to speed x latency late along the search
    (docs/weld-programs.md, "Touch sensing")."""

    def __init__(self, model, output, io, nominal: NominalTouch):
        self.model, self.output, self.io, self.nominal = model, output, io, nominal

    def touched(self, item, k: int) -> tuple[np.ndarray, None, None] | None:
        spec = item.search
        if self.io.read_input(spec.signal) != 1:
            return None
        tool = np.linalg.inv(spec.flange_from_tcp)
        tcp = (self.model.fk(self.output.measured_q()) @ tool)[:3, 3]
        q = item.trajectory.q
        travel = 0.0
        if 0 < k < len(q):  # the planned step from sample k - 1 to k, along the search
            step = (self.model.fk(q[k]) @ tool)[:3, 3] - (self.model.fk(q[k - 1]) @ tool)[:3, 3]
            travel = float(step @ spec.direction)
        return tcp - spec.direction * travel, None, None  # where on the wire: unknown
