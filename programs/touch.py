"""Touch sensing while a program runs: which outputs can sense, and where the wire touched.

A search's move (:class:`programs.resolve.SearchSpec`) runs through the engine like every
motion; at each sample delivered the engine asks a sensor whether the wire touches:

* on ``sim`` (:class:`SimTouch`) the wire tip's contact points with a ``weldable`` part of
  the simulated world (:meth:`outputs.pybullet.sim_output.SimOutput.wire_contact`), at the
  joints measured there;
* on ``ros``/``ros2`` (:class:`InputTouch`) the search's digital input (``di=NAME``) at 1,
  at the joints last sent;
* ``none`` senses nothing: a program with a search is refused (:func:`check_sensing`).

The found point is the TCP where the wire first touched: the sample's TCP moved back
along the search by the overlap the contact reports (the distance to a face falls
linearly along a straight search, so this is exact for a flat face and removes the
sample spacing). The nominal point is the same search against the planner's model (the
scene's nominal poses, :class:`NominalTouch`), found the same way; the shift is measured
between the two (:mod:`programs.touch_shift`). The part the nominal search meets is the
part a shift moves in the planner's collision model (:func:`corrected_scene`).
"""

from __future__ import annotations

import numpy as np

from errors import InputError
from programs.language.structure import where
from units import m_to_mm

SENSING = ("sim", "ros", "ros2")
# A contact whose normal is this square to the search [cos] is not backed off along it.
NORMAL_EPS = 1e-6


def searches(program) -> list:
    """The program's search moves (their :class:`~programs.resolve.SearchSpec` set)."""
    return [s for s in program.steps if getattr(s, "search", None) is not None]


def check_sensing(program, output: str) -> None:
    """InputError, naming the first search the output cannot carry out."""
    for move in searches(program):
        spec, line = move.search, where(program, move.line)
        if output not in SENSING:
            raise InputError(f"line {line}: search {spec.name} needs an output that senses the "
                             f"touch: --output sim (the wire tip's contact) or ros/ros2 with "
                             f"di=NAME (the touch as a digital input); --output {output} "
                             "senses none")
        if output in ("ros", "ros2") and spec.signal is None:
            raise InputError(f"line {line}: search {spec.name} on --output {output} senses the "
                             "touch by a digital input; allowed a search with di=NAME")
        if spec.tool is None:
            raise InputError(f"line {line}: search {spec.name} without a cell tool; allowed "
                             "a search after 'tool NAME' (the wire's tip is its TCP)")
    tools = {m.search.tool for m in searches(program)}
    if len(tools) > 1:
        raise InputError(f"searches with the tools {', '.join(sorted(tools))}; allowed one "
                         "tool for every search (the torch the robot carries)")


def search_tool(program, cell) -> np.ndarray | None:
    """The cell tool (flange -> TCP, (4, 4) [m]) the program's searches use, or None."""
    found = searches(program)
    return None if not found else cell.tools.get(found[0].search.tool)


def unmet_search(plan, nominal: NominalTouch, program) -> tuple[int, str] | None:
    """(line, sentence) of the first planned search that meets no weldable part of the
    planner's model (its shift would have nothing to be measured from), or None."""
    for item in plan.items:
        spec = getattr(item, "search", None)
        if spec is not None and nominal.point(item) is None:
            line = int(item.lines[-1])
            return line, (f"Line {where(program, line)}: search {spec.name} meets no weldable "
                          f"part of the scene {nominal.scene.source} within "
                          f"{m_to_mm(spec.distance_m):g} mm (the planner's model, which its "
                          "touch is measured from); allowed a search toward a part marked "
                          "weldable: true; nothing was executed.")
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
    part to the wire)."""
    approach = -float(normal @ direction)  # the overlap grows this much per metre along it
    if distance_m >= 0 or approach < NORMAL_EPS:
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

    def point(self, item) -> tuple[np.ndarray, str] | None:
        """(the TCP [m] where ``item``'s planned search (a Motion) first touches a weldable
        part of the nominal model, that part's name), or None (it touches none)."""
        from outputs.pybullet.collision import CollisionChecker

        if self._checker is None:
            self._checker = CollisionChecker(self.model, self.urdf_path, self.scene)
        spec = item.search
        for q in item.trajectory.q:
            contact = self._checker.wire_contact_at(q)
            if contact is not None:
                tcp = self.model.fk(q) @ np.linalg.inv(spec.flange_from_tcp)
                return touch_point(tcp[:3, 3], spec.direction, *contact[:2]), contact[2]
        return None


class _Sensor:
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

    def touched(self, item) -> np.ndarray | None:
        contact = self.output.wire_contact()
        if contact is None:
            return None
        spec = item.search  # the joints of the reading: the same instant, where it was read
        tcp = self.model.fk(contact.q) @ np.linalg.inv(spec.flange_from_tcp)
        return touch_point(tcp[:3, 3], spec.direction, contact.distance_m, contact.normal)


class InputTouch(_Sensor):
    """ros/ros2: the search's digital input at 1, the TCP of the joints last sent (a real
    cell senses the wire's touch as a voltage; the sample's spacing is the resolution)."""

    def __init__(self, model, output, io, nominal: NominalTouch):
        self.model, self.output, self.io, self.nominal = model, output, io, nominal

    def touched(self, item) -> np.ndarray | None:
        spec = item.search
        if self.io.read_input(spec.signal) != 1:
            return None
        q = self.output.measured_q()
        return (self.model.fk(q) @ np.linalg.inv(spec.flange_from_tcp))[:3, 3].copy()
