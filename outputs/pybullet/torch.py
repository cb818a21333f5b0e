"""The welding torch as links of the simulated robot: a torch body and the wire's tip.

The committed URDFs end at ``flange`` and ``tool0``, frames without shapes. For
touch sensing the simulation needs what touches the part: :func:`torch_urdf_text`
adds to a robot's URDF text a ``torch`` link on the flange (a cylinder from just
past the flange face to the nozzle, :data:`STICKOUT_M` short of the TCP) and its
child ``wire_tip`` at the TCP of a cell tool (``config/cell.yaml``'s flange -> TCP):
a capsule of the wire's radius whose end is exactly at the TCP, reaching back to
the nozzle. ``wire_tip`` is the torch's child, so the collision check never pairs
the two; both are light (the drives' loads stay the robot file's). The text is
cached by :mod:`outputs.pybullet.urdf_source` like every generated variant.
"""

from __future__ import annotations

import numpy as np

from units import matrix_to_rpy

TORCH_LINK = "torch"
WIRE_TIP_LINK = "wire_tip"
TORCH_RADIUS_M = 0.015  # the gas nozzle's
STICKOUT_M = 0.015  # the wire beyond the nozzle
WIRE_RADIUS_M = 0.0006  # a 1.2 mm wire
FACE_GAP_M = 0.002  # between the flange face (where the last link's shapes end) and the torch
TORCH_MASS_KG = 0.05
WIRE_MASS_KG = 0.001


def torch_urdf_text(robot_text: str, flange_from_tcp: np.ndarray) -> str:
    """``robot_text`` (a URDF with a ``flange`` link) with the torch and the wire's tip of
    a tool whose TCP is ``flange_from_tcp`` (4, 4) [m] in the flange's frame."""
    tcp = np.asarray(flange_from_tcp, dtype=float)
    nozzle = tcp[:3, 3] - STICKOUT_M * tcp[:3, 2]
    length = float(np.linalg.norm(nozzle))
    if length <= FACE_GAP_M + 0.01:
        raise ValueError(f"a tool whose nozzle is {length * 1000:.1f} mm from the flange has "
                         "no room for a torch body; allowed a TCP at least "
                         f"{(FACE_GAP_M + 0.01 + STICKOUT_M) * 1000:.0f} mm from it")
    axis = nozzle / length
    body = length - FACE_GAP_M
    torch_frame = _frame_along(axis, axis * (FACE_GAP_M + body / 2))
    capsule = np.eye(4)
    capsule[2, 3] = -STICKOUT_M / 2  # its end's surface at the TCP, its other at the nozzle
    added = [
        *_link(TORCH_LINK, torch_frame, f'<cylinder radius="{TORCH_RADIUS_M!r}" '
               f'length="{body!r}"/>', TORCH_MASS_KG),
        *_link(WIRE_TIP_LINK, capsule, f'<capsule radius="{WIRE_RADIUS_M!r}" '
               f'length="{STICKOUT_M - 2 * WIRE_RADIUS_M!r}"/>', WIRE_MASS_KG),
        *_fixed("flange", TORCH_LINK, np.eye(4)),
        *_fixed(TORCH_LINK, WIRE_TIP_LINK, tcp),
    ]
    head, end, _ = robot_text.rpartition("</robot>")
    if not end:
        raise ValueError("the robot's URDF text has no </robot>")
    return head + "\n".join(added) + "\n</robot>\n"


def _frame_along(axis, centre) -> np.ndarray:
    """A frame at ``centre`` whose z axis is ``axis`` (a URDF cylinder's axis)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, axis)
    x /= np.linalg.norm(x)
    frame = np.eye(4)
    frame[:3, :3] = np.column_stack([x, np.cross(axis, x), axis])
    frame[:3, 3] = centre
    return frame


def _origin(transform) -> str:
    xyz = " ".join(repr(float(v)) for v in transform[:3, 3])
    rpy = " ".join(repr(float(v)) for v in matrix_to_rpy(transform[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _link(name, frame, geometry, mass) -> list[str]:
    inertia = mass * 1e-4  # a small solid's, kg m^2: these links only carry shapes
    return [
        f'  <link name="{name}">',
        "    <inertial>",
        f"      {_origin(frame)}",
        f'      <mass value="{mass!r}"/>',
        f'      <inertia ixx="{inertia!r}" ixy="0" ixz="0" iyy="{inertia!r}" iyz="0" '
        f'izz="{inertia!r}"/>',
        "    </inertial>",
        "    <visual>",
        f"      {_origin(frame)}",
        f"      <geometry>{geometry}</geometry>",
        '      <material name="copper"><color rgba="0.72 0.45 0.2 1"/></material>',
        "    </visual>",
        "    <collision>",
        f"      {_origin(frame)}",
        f"      <geometry>{geometry}</geometry>",
        "    </collision>",
        "  </link>",
    ]


def _fixed(parent, child, transform) -> list[str]:
    return [f'  <joint name="{child}_joint" type="fixed">', f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>', f"    {_origin(transform)}", "  </joint>"]
