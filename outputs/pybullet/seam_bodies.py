"""A scene's seams in PyBullet: each groove a static triangle mesh that rays hit.

The mesh is concave (two flanks and the plates' tops), so it is built with
``GEOM_FORCE_CONCAVE_TRIMESH``, which Bullet allows for static bodies only. The
physics never pushes the robot's links against it (a filter per pair: the wire
works inside the groove), while a ray cast (``rayTestBatch``) still hits it (see
:mod:`.laser_line`); a collision group would not do, rays skip a body out of the
default group. The filter hides nothing from the checks: ``getClosestPoints``
ignores it, and both the planner's check (:mod:`.collision`) and the simulation's
collision detection (:mod:`.contact_watch`) see the plates, where only the wire's
tip may be, within :data:`~outputs.pybullet.collision.WIRE_PENETRATION_M`.
"""

from __future__ import annotations

from outputs.pybullet.bullet import errors_as_output_error, pybullet
from outputs.seams import Seam

SEAM_COLOUR = (0.55, 0.55, 0.6, 1.0)


def create_seam(client: int, seam: Seam, robot=None, visual: bool = False) -> int:
    """The seam's groove as a static body in ``client``, never pushed against by the
    physics of ``robot``'s links (a :class:`~outputs.pybullet.bullet.RobotBody`); its body
    id."""
    vertices, triangles = seam.mesh()
    vertices = vertices.tolist()
    indices = [int(i) for i in triangles.ravel()]
    with errors_as_output_error(f"seam {seam.name}"):
        shape = pybullet.createCollisionShape(
            pybullet.GEOM_MESH, vertices=vertices, indices=indices,
            flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=client)
        look = -1
        if visual:
            look = pybullet.createVisualShape(pybullet.GEOM_MESH, vertices=vertices,
                                              indices=indices, rgbaColor=SEAM_COLOUR,
                                              physicsClientId=client)
        body = pybullet.createMultiBody(0, shape, look, physicsClientId=client)
        if robot is not None:
            for link in robot.link_names:
                pybullet.setCollisionFilterPair(body, robot.body, -1, link, 0,
                                                physicsClientId=client)
    return body
