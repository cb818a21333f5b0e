"""The simulated robot's contacts with its world, after every sample: collision detection.

The planner checks a trajectory against its model of the cell (the nominal
poses, corrected by touch sensing); the simulation's world is the true one
(``actual`` poses, curved seams). A real controller's collision detection stops
the robot when it hits something nobody told it of; :class:`ContactWatch` is the
simulation's: after a sample's physics steps it reads the robot's contacts with
every body of the world, the floor included (``base_link`` stands on it).
The floor and the obstacles are read with ``getContactPoints`` (what the last
physics step found); the seams' grooves, which the physics never pushes the
robot against (:mod:`.seam_bodies`: a filter per pair, so the laser's rays
still hit them), with ``getClosestPoints``, which ignores the filter.

Every contact is a collision except the wire's tip (:mod:`.torch`) on a part it
may touch (a ``weldable`` obstacle or a seam's plates) no deeper than
:data:`~outputs.pybullet.collision.WIRE_PENETRATION_M`: touch sensing's contact.
Pressing on purpose (``contact force=`` in a weld program, :meth:`SimOutput.press`)
is a contact too: while a contact force is armed, the tool's pressing link (the wire's
tip on a torch, else ``tool0``) may be in a ``weldable`` part with ``compliance`` as
deep as the law's ``max_mm`` (:class:`Pressing`; the pre-check plans the press only
toward a weldable part, :mod:`programs.press_check`); any other link in it, the pressing
link deeper, or in a part not weldable or without ``compliance``, stays a collision.
Single samples (``Output.send``: hand guiding, jogging) are watched as streams are:
a collision refuses the sample with a SafetyError (:mod:`.sim_output`).
The cost is a few PyBullet queries per sample (docs/outputs.md has the numbers).
"""

from __future__ import annotations

from dataclasses import dataclass

from outputs.pybullet.bullet import RobotBody, create_floor, pybullet, set_joints
from outputs.pybullet.collision import WIRE_PENETRATION_M, create_obstacle
from outputs.pybullet.seam_bodies import create_seam

FLOOR = "floor"


@dataclass(frozen=True)
class WorldBody:
    """One body of the simulated world, as the watch sees it."""

    body: int  # its PyBullet body
    name: str  # "floor", an obstacle's or a seam's name
    wire_may_touch: bool  # a weldable part or a seam's plates
    physical: bool  # the physics pushes the robot against it (False: a seam's groove)
    compliant: bool = False  # a ``compliance`` part: the tool may press it (Pressing)


@dataclass(frozen=True)
class Pressing:
    """A contact force armed: ``link`` may be in a compliant part up to ``max_depth_m``."""

    link: int  # the robot's pressing link (PyBullet index)
    max_depth_m: float  # the law's max_offset_m [m]


@dataclass(frozen=True)
class WorldContact:
    """A contact of the robot with its world that is a collision."""

    time_s: float  # the sample's time [s]
    link: str  # the robot's link
    other: str  # "floor", an obstacle's or a seam's name
    depth_m: float  # how far the two overlap [m], >= 0

    @property
    def message(self) -> str:
        return (f"collision detected at t = {self.time_s:.3f} s: {self.link} hit "
                f"{self.other} ({self.depth_m * 1000:.1f} mm deep)")


class ContactWatch:
    """The robot's collisions with ``world`` (a list of :class:`WorldBody` in the robot's
    client) and, in a client of its own (``probe``: the same robot and world, never stepped),
    with the commanded pose."""

    def __init__(self, robot: RobotBody, world: list[WorldBody], probe: RobotBody,
                 probe_world: list[WorldBody]):
        self.robot, self.world = robot, list(world)
        self.probe, self.probe_world = probe, list(probe_world)

    def collision(self, time_s: float, q_commanded,
                  pressing: Pressing | None = None) -> WorldContact | None:
        """The deepest contact that is a collision, of the robot as it is or as commanded
        (``q_commanded`` [rad]), or None; ``pressing``: a contact force armed."""
        set_joints(self.probe, q_commanded)
        worst = _worst(self.robot, self.world, measured=True, pressing=pressing)
        commanded = _worst(self.probe, self.probe_world, measured=False, pressing=pressing)
        if commanded is not None and (worst is None or commanded[2] < worst[2]):
            worst = commanded
        if worst is None:
            return None
        link, name, distance = worst
        return WorldContact(float(time_s), self.robot.link_names[link], name, float(-distance))


def _worst(robot: RobotBody, world: list[WorldBody], measured: bool,
           pressing: Pressing | None = None):
    """(link, body's name, signed distance [m]) of the deepest collision, or None."""
    body, client, wire = robot.body, robot.client, robot.wire_index
    worst = None
    for other in world:
        if measured and other.physical:
            points = pybullet.getContactPoints(body, other.body, physicsClientId=client)
        else:
            points = pybullet.getClosestPoints(body, other.body, 0.0, physicsClientId=client)
        for point in points:
            link, distance = point[3], point[8]
            if distance > 0.0:  # within the contact margin, not touching
                continue
            if other.name == FLOOR and link == -1:
                continue  # base_link stands on the floor
            if link == wire and other.wire_may_touch and -distance <= WIRE_PENETRATION_M:
                continue  # the wire's touch: touch sensing, the weld
            if pressing is not None and other.wire_may_touch and other.compliant \
                    and link == pressing.link \
                    and -distance <= pressing.max_depth_m:
                continue  # the tool pressing on purpose: a contact force
            if worst is None or distance < worst[2]:
                worst = (link, other.name, distance)
    return worst


def build_world(client: int, scene, robot: RobotBody | None, visual: bool) -> tuple[
        list[WorldBody], dict[str, int]]:
    """The scene's true world in ``client``: the floor, the obstacles at their ``actual``
    poses and the seams (out of the physics' contact with ``robot``, when given); the
    bodies and the obstacles' by name."""
    world = []
    if scene.floor_z is not None:
        world.append(WorldBody(create_floor(client, scene.floor_z), FLOOR, False, True))
    bodies = {obstacle.name: create_obstacle(client, obstacle, visual=visual, actual=True)
              for obstacle in scene.obstacles}
    world += [WorldBody(bodies[obstacle.name], obstacle.name, obstacle.weldable, True,
                        obstacle.compliance is not None) for obstacle in scene.obstacles]
    world += [WorldBody(create_seam(client, seam, robot, visual=visual), seam.name, True, False)
              for seam in scene.seams]
    return world, bodies
