"""Collision check of a planned trajectory in PyBullet, before it runs.

The robot's URDF collision shapes are tested against each other (every pair
of links except a parent and its child, which touch at their joint by
construction; frames without shapes between them, the flange, do not count),
against the floor (except ``base_link``, which stands on it) and against the
scene's obstacles (the wire's tip, :mod:`outputs.pybullet.torch`, may touch a
``weldable`` one: within :data:`WIRE_PENETRATION_M`, or as deep as it goes along a
search's samples; the pressing link as deep as a ``contact force=``'s reach along a pressed
segment's samples, :class:`Press`) and against the scene's seams, the grooves' plates
(:mod:`outputs.pybullet.seam_bodies`: the wire's tip may be in them
:data:`WIRE_PENETRATION_M` deep, nothing else may touch them). Samples are
tested at every trajectory sample and, where two samples are far apart, at
joint-space points in between,
spaced so that no point of the robot moves more than :data:`CHECK_STEP_M`
between two tests: a point's travel along a joint-space straight line is at
most ``sum_j reach_j |dq_j|``, with ``reach_j`` the distance bound of the links
beyond joint j from its axis (:func:`kinematics.urdf_export.downstream_reach`).
A joint-angle step would not do: 0.5 deg at the ER50's base moves its TCP by
~20 mm. So a motion cannot tunnel through an obstacle thicker than that. The check runs in a
PyBullet client of its own and never disturbs a running simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinematics.urdf_export import downstream_reach
from outputs.pybullet import bullet
from outputs.pybullet.bullet import pybullet
from outputs.pybullet.seam_bodies import create_seam
from outputs.pybullet.torch import WIRE_TIP_LINK
from outputs.scene import Scene, Shape

CHECK_STEP_M = 0.005
# Shapes closer than this count as touching [m]; 0 = only real contact or overlap.
CONTACT_DISTANCE_M = 0.0
# How deep the wire's tip may be in a weldable part outside a search [m]: the weld runs with
# the tip at the joint, its capsule (0.6 mm radius) across the edge, and a stickout or a
# taught point off by a millimetre or so; deeper, the move drives the wire into the part.
# A search (its samples flagged ``searching``) goes as deep as its distance. The same bound
# holds in a seam's plates and in the simulation's collision detection (contact_watch).
WIRE_PENETRATION_M = 0.002
# A sample's mode in first_collision: a move, a search's, the move that leaves a search.
NORMAL, SEARCHING, LEAVING = 0, 1, 2


@dataclass(frozen=True)
class Press:
    """A pressed segment's planned contact (``contact force=``, programs.press_check): the
    pressing ``link`` may be in the ``parts`` pressed as deep as ``depth_m``; every other
    contact stays a collision."""

    link: str  # the robot's pressing link: the wire's tip on a torch, else tool0
    parts: frozenset[str]  # the weldable parts the segment presses
    depth_m: float  # how deep it may be in them [m]

    def allows(self, contact: tuple[str, str, float]) -> bool:
        link, other, distance = contact
        return link == self.link and other in self.parts and -distance <= self.depth_m


@dataclass(frozen=True)
class Collision:
    """The first contact found along a trajectory."""

    sample_index: int  # the first sample at or after the contact
    time_s: float
    link_a: str  # a robot link
    link_b: str  # another robot link, "floor" or an obstacle's name
    distance_m: float  # signed distance, negative when the shapes overlap

    @property
    def message(self) -> str:
        return (f"sample {self.sample_index} (t = {self.time_s:.3f} s) collides: {self.link_a} "
                f"touches {self.link_b} ({-self.distance_m * 1000:.1f} mm overlap)")


class CollisionChecker:
    """A robot in a scene, in its own DIRECT PyBullet client; ``close()`` when done."""

    def __init__(self, model, urdf_path: Path, scene: Scene):
        self.model = model
        self.scene = scene
        self.reach = downstream_reach(model.spec)
        self.client = bullet.connect(gui=False)
        try:
            self.robot = bullet.load_robot_body(self.client, urdf_path, model.joint_names)
            self._obstacles = self._add_scene(scene)
            self._self_pairs = self._non_adjacent_pairs()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        if self.client is not None:
            bullet.disconnect(self.client)
        self.client = None

    def __enter__(self) -> CollisionChecker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def pressing_link(self) -> str:
        """The link a contact force presses with (the sim's too): the wire's tip, else tool0."""
        robot = self.robot
        return robot.link_names[robot.tool_index if robot.wire_index is None
                                else robot.wire_index]

    def contacts_at(self, q, searching: bool = False,
                    press: Press | None = None) -> list[tuple[str, str, float]]:
        """Every contact at one configuration: (link, other, distance [m]). The wire's tip
        in a weldable part counts when deeper than WIRE_PENETRATION_M, unless ``searching``
        (a search's move, which the touch stops); what ``press`` allows does not count."""
        with bullet.errors_as_output_error("the collision check"):
            found = self._contacts_at(q, searching)
        return found if press is None else [c for c in found if not press.allows(c)]

    def _contacts_at(self, q, searching=False) -> list[tuple[str, str, float]]:
        bullet.set_joints(self.robot, q)
        found = []
        body, client, names = self.robot.body, self.client, self.robot.link_names
        for a, b in self._self_pairs:
            points = pybullet.getClosestPoints(body, body, CONTACT_DISTANCE_M, a, b,
                                               physicsClientId=client)
            if points:
                found.append((names[a], names[b], min(p[8] for p in points)))
        for obstacle_body, label, skip, weldable in self._obstacles:
            deep = weldable and not searching  # the wire in it too, when deeper than allowed
            for point in pybullet.getClosestPoints(body, obstacle_body, CONTACT_DISTANCE_M,
                                                   physicsClientId=client):
                if point[3] not in skip or deep and point[8] < -WIRE_PENETRATION_M:
                    found.append((names[point[3]], label, point[8]))
        wire = self.robot.wire_index
        for seam_body, label in self._seams:
            for point in pybullet.getClosestPoints(body, seam_body, CONTACT_DISTANCE_M,
                                                   physicsClientId=client):
                if point[3] != wire or point[8] < -WIRE_PENETRATION_M:
                    found.append((names[point[3]], label, point[8]))
        return found

    def wire_contact_at(self, q) -> tuple[float, np.ndarray, str, np.ndarray] | None:
        """The wire tip's deepest contact with a weldable part at q [rad]: (signed distance
        [m], normal from the part to the wire, the part's name, the wire's point in it
        [m], world), or None."""
        robot, deepest, name = self.robot, None, None
        if robot.wire_index is None:
            return None
        with bullet.errors_as_output_error("the collision check"):
            bullet.set_joints(robot, q)
            for body, label in self.weldable:
                for point in pybullet.getClosestPoints(robot.body, body, 0.0,
                                                       linkIndexA=robot.wire_index,
                                                       physicsClientId=self.client):
                    if deepest is None or point[8] < deepest[8]:
                        deepest, name = point, label
        return None if deepest is None else (float(deepest[8]), np.asarray(deepest[7], float),
                                             name, np.asarray(deepest[5], float))

    def probes(self, q_from, q_to) -> np.ndarray:
        """Configurations tested from q_from (excluded) to q_to (included) [rad], (k, n):
        no point of the robot moves more than CHECK_STEP_M between two of them."""
        q_from, q_to = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)
        travel = float(self.reach @ np.abs(q_to - q_from))  # an upper bound [m]
        steps = max(1, math.ceil(travel / CHECK_STEP_M))
        fractions = np.arange(1, steps + 1)[:, None] / steps
        return q_from + fractions * (q_to - q_from)

    def first_collision(self, times, q, searching=False,
                        pressing: Press | None = None) -> Collision | None:
        """The first contact along samples (times [s], q (N, n) [rad]), or None.
        ``searching``: True (SEARCHING) for a search's samples, or (N,) of NORMAL, SEARCHING
        and LEAVING, one a sample (the probes toward sample k take k's). Along a search the
        wire's tip may go deep into a weldable part; a LEAVING run of samples (the move after
        a search, planned from the search's end) may start with it deep and must take it
        out: once the wire is within WIRE_PENETRATION_M, it is held to it again. The first
        samples are taken as LEAVING too: the robot stands where a search's touch stopped it
        (the wire that far in), and a move from there may only take the wire out.
        ``pressing``: a :class:`Press`, what a contact force's planned contact allows along
        these samples (a pressed path)."""
        q = np.asarray(q, dtype=float)
        modes = np.broadcast_to(np.asarray(searching, dtype=int), (len(q),))
        inside = True  # the wire still deep where the search (or the start) left it
        for k in range(len(q)):
            probes = q[:1] if k == 0 else self.probes(q[k - 1], q[k])
            if modes[k] == LEAVING and k > 0 and modes[k - 1] != LEAVING:
                inside = True
            for probe in probes:
                contacts = self.contacts_at(probe, bool(modes[k] == SEARCHING), pressing)
                if inside and modes[k] != SEARCHING:
                    deep = [c for c in contacts if c[0] == WIRE_TIP_LINK and c[1] in
                            self._weldable_names]
                    inside = bool(deep)
                    contacts = [c for c in contacts if c not in deep]
                if contacts:
                    a, b, distance = min(contacts, key=lambda c: c[2])
                    return Collision(k, float(times[k]), a, b, float(distance))
        return None

    # ------------------------------------------------------------ setup
    def _non_adjacent_pairs(self) -> list[tuple[int, int]]:
        with_shapes = [i for i in self.robot.link_names
                       if pybullet.getCollisionShapeData(self.robot.body, i,
                                                         physicsClientId=self.client)]
        shaped = set(with_shapes)

        def parent(link):  # the nearest ancestor with shapes: a frame (flange) is no gap
            link = self.robot.parents.get(link)
            while link is not None and link not in shaped and link != -1:
                link = self.robot.parents.get(link)
            return link

        pairs = []
        for i, a in enumerate(with_shapes):
            for b in with_shapes[i + 1:]:
                if parent(b) != a and parent(a) != b:
                    pairs.append((a, b))
        return pairs

    def _add_scene(self, scene: Scene) -> list[tuple[int, str, set[int], bool]]:
        """Static bodies for the floor and the obstacles: (body, label, robot links to skip,
        weldable)."""
        bodies = []
        client = self.client
        if scene.floor_z is not None:
            floor = bullet.create_floor(client, scene.floor_z)
            bodies.append((floor, "floor", {-1}, False))  # base_link stands on the floor
        # The wire's tip may touch a weldable part (touch sensing, the weld: within
        # WIRE_PENETRATION_M outside a search); nothing else may.
        wire = {i for i, name in self.robot.link_names.items() if name == WIRE_TIP_LINK}
        self.weldable = []  # (body, name) of the weldable parts
        for obstacle in scene.obstacles:
            bodies.append((create_obstacle(client, obstacle, visual=False), obstacle.name,
                           wire if obstacle.weldable else set(), obstacle.weldable))
            if obstacle.weldable:
                self.weldable.append((bodies[-1][0], obstacle.name))
        self._seams = [(create_seam(client, seam), seam.name) for seam in scene.seams]
        self._weldable_names = {name for _, name in self.weldable}
        return bodies


def create_obstacle(client: int, obstacle, visual: bool, actual: bool = False) -> int:
    """A static PyBullet body for one scene obstacle: at its nominal pose (the planner's
    model), or at its true pose when ``actual`` (the simulation's world)."""
    kwargs = {}
    if obstacle.shape is Shape.BOX:
        kwargs = {"halfExtents": (obstacle.size / 2).tolist()}
    elif obstacle.shape is Shape.CYLINDER:
        kwargs = {"radius": float(obstacle.size[0]), "height": float(obstacle.size[1])}
    else:
        kwargs = {"radius": float(obstacle.size[0])}
    kind = {Shape.BOX: pybullet.GEOM_BOX, Shape.CYLINDER: pybullet.GEOM_CYLINDER,
            Shape.SPHERE: pybullet.GEOM_SPHERE}[obstacle.shape]
    shape = pybullet.createCollisionShape(kind, physicsClientId=client, **kwargs)
    look = -1
    if visual:
        visual_kwargs = dict(kwargs)
        if "height" in visual_kwargs:
            visual_kwargs["length"] = visual_kwargs.pop("height")
        look = pybullet.createVisualShape(kind, rgbaColor=[0.4, 0.5, 0.6, 1],
                                          physicsClientId=client, **visual_kwargs)
    pose = obstacle.true_pose if actual else obstacle.pose
    position = pose[:3, 3].tolist()
    orientation = _quaternion(pose[:3, :3])
    body = pybullet.createMultiBody(0, shape, look, basePosition=position,
                                    baseOrientation=orientation, physicsClientId=client)
    compliance = obstacle.compliance
    if compliance is not None:  # a soft contact (scene files' ``compliance``)
        pybullet.changeDynamics(body, -1, contactStiffness=compliance.stiffness_n_m,
                                contactDamping=compliance.damping_n_s_m,
                                physicsClientId=client)
    return body


def _quaternion(rotation) -> list[float]:
    """(x, y, z, w) of a rotation matrix, PyBullet's order."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rotation).as_quat().tolist()
