"""URDF files generated from a robot's YAML description.

The URDF is the description ROS (robot_state_publisher, RViz) and PyBullet
read; it is generated, never edited, so its kinematics cannot drift from the
model's. Frames follow ROS-Industrial: ``base_link`` (the model's world frame)
``-> link_1 ... link_n`` (link i is the MDH frame i, rotating with joint i)
``-> flange -> tool0`` (the TCP, the frame ``model.fk`` returns).

A DH table is regrouped into MDH links first (the model's regrouping,
:class:`kinematics.chain.MdhChain`): joint i's origin is
``Rx(alpha_{i-1}) Tx(a_{i-1}) Tz(d_i) Rz(offset_i)`` and it rotates about its z
axis; the base transform goes into joint 1's origin, the DH trailing
``Tx(a_n) Rx(alpha_n)`` into the flange, the tool into tool0.

Geometry is deliberately plain: a cylinder around each joint axis and
cylinders along the offsets between joints, the same shapes for visual and
collision, solid at :data:`LINK_DENSITY_KG_M3` for masses and inertias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from atomic_file import write_text_atomically
from kinematics.chain import MdhChain, rot_x_transform
from kinematics.spec import RobotKind, RobotSpec
from units import matrix_to_rpy

URDF_DIR = Path(__file__).resolve().parent.parent / "urdf"

# Solid-cylinder density giving castings of plausible mass (an ER50-class arm
# comes out at a few hundred kg without its pedestal, the leg at under 2 kg).
LINK_DENSITY_KG_M3 = 4500.0
GRAVITY_M_S2 = 9.81
# Joint efforts (the drives' torque limits, the sim's motor forces): this factor
# times what the drive must hold at once (:func:`joint_efforts`): everything
# beyond the joint stretched out horizontally, a hand's push on its outer surface,
# and that mass accelerated at the joint's limit.
EFFORT_SAFETY_FACTOR = 3.0
MIN_EFFORT_NM = 5.0
# A firm push by hand (about 15 kgf), the force hand guiding and a bump must not
# turn a drive with [N].
HAND_PUSH_N = 150.0
# Segment radius: this fraction of the robot's total offset length at the base,
# tapering linearly to half of it at the last link, never below MIN_RADIUS_M.
RADIUS_FRACTION = 0.035
MIN_RADIUS_M = 0.015
# Segments shorter than this are not drawn.
MIN_SEGMENT_M = 1e-3
# Frames without geometry (flange, tool0) carry this token mass so that every
# link has an inertia (PyBullet otherwise assumes 1 kg).
TOKEN_MASS_KG = 1e-3


@dataclass(frozen=True)
class _Cylinder:
    """A cylinder in a link frame: centre [m], unit axis, radius and length [m]."""

    centre: np.ndarray
    axis: np.ndarray
    radius: float
    length: float


def default_urdf_path(spec: RobotSpec) -> Path:
    """``urdf/<robot file stem>.urdf``, e.g. ``urdf/er50.urdf`` for ``config/robots/er50.yaml``."""
    return URDF_DIR / f"{Path(spec.source).stem}.urdf"


def downstream_reach(spec: RobotSpec) -> np.ndarray:
    """Per joint, an upper bound on how far any point of the links it moves is from its axis [m].

    The offsets beyond the joint laid end to end, plus the thickest shape's
    radius: a point then moves at most ``sum_j reach_j |dq_j|`` along any
    joint-space straight line (used to space the collision checker's probes).
    """
    origins, flange, tool = joint_origins(spec)
    widest = 1.2 * max(_radii(spec, origins, flange, tool))  # housings are 1.2 x the segments
    return np.array(_downstream_reach(origins, flange, tool)) + widest


def link_names(spec: RobotSpec) -> tuple[str, ...]:
    """``base_link``, ``link_1`` ... ``link_n``, ``flange``, ``tool0``."""
    return ("base_link", *(f"link_{i + 1}" for i in range(spec.n)), "flange", "tool0")


def joint_origins(spec: RobotSpec) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Parent -> child transforms: the n joint origins, link_n -> flange, flange -> tool0."""
    chain = MdhChain.from_spec(spec)
    origins = []
    for i in range(spec.n):
        transform = rot_x_transform(chain.alpha[i], chain.a[i]) @ _trans(0.0, 0.0, chain.d[i]) \
            @ _rot_z(chain.offset[i])
        origins.append(chain.pre @ transform if i == 0 else transform)
    # The chain's post is (DH trailing link) @ tool: the flange is what precedes the tool.
    flange = chain.post @ np.linalg.inv(spec.tool)
    return origins, flange, spec.tool.copy()


def urdf_text(spec: RobotSpec) -> str:
    """The URDF document of a robot, deterministic (the committed file is compared to it)."""
    origins, flange, tool = joint_origins(spec)
    names = link_names(spec)
    radii = _radii(spec, origins, flange, tool)
    shapes = _link_shapes(spec, origins, flange, tool, radii)
    masses = [_mass(cylinders) for cylinders in shapes]
    efforts = joint_efforts(spec, masses, _downstream_reach(origins, flange, tool),
                            1.2 * max(radii))
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- Generated from {Path(spec.source).name} by `python main.py urdf`. Do not edit:",
        "     change the YAML file and regenerate. Units: metres, radians, kg. -->",
        f"<robot name={quoteattr(spec.name)}>",
    ]
    for index, link in enumerate(names):
        is_base = index == 0
        cylinders = shapes[index] if index < len(shapes) else []  # flange, tool0: frames only
        lines += _link_xml(link, cylinders, with_inertia=not is_base)
    for i, (joint, effort) in enumerate(zip(spec.joints, efforts, strict=True)):
        lines += [
            f'  <joint name={quoteattr(joint.name)} type="revolute">',
            f'    <parent link="{names[i]}"/>',
            f'    <child link="{names[i + 1]}"/>',
            f"    {_origin_xml(origins[i])}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_num(joint.lower)}" upper="{_num(joint.upper)}" '
            f'velocity="{_num(joint.max_speed)}" effort="{_num(effort)}"/>',
            "  </joint>",
        ]
    for parent, child, transform in ((names[-3], "flange", flange), ("flange", "tool0", tool)):
        lines += [
            f'  <joint name="{child}_joint" type="fixed">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f"    {_origin_xml(transform)}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def joint_efforts(spec: RobotSpec, masses, reach, widest_m: float) -> list[float]:
    """Each drive's torque limit [N m], rounded to 0.1, from the links' masses and reach.

    ``masses`` [kg] are base_link ... link_n's, ``reach`` [m] each joint's
    offsets beyond it laid end to end, ``widest_m`` the thickest housing's
    radius. Joint i must hold, at once, with :data:`EFFORT_SAFETY_FACTOR`:
    gravity on the mass m beyond it stretched out horizontally (g m r), on an
    arm a hand's push on the outermost surface (F l, l = r + widest: a hand on
    the wrist's housing still turns the last axis) and m accelerated at the joint's
    limit as a uniform rod of length l about its end (m l^2 / 3 alpha).
    """
    push = HAND_PUSH_N if spec.kind is RobotKind.ARM else 0.0  # a leg is not guided by hand
    efforts = []
    for i, joint in enumerate(spec.joints):
        mass = sum(masses[i + 1:]) + 2 * TOKEN_MASS_KG  # link_i+1 ... link_n, flange, tool0
        lever = reach[i] + widest_m
        hold = (GRAVITY_M_S2 * mass * reach[i] + push * lever
                + mass * lever**2 / 3 * joint.max_accel)
        efforts.append(round(max(MIN_EFFORT_NM, EFFORT_SAFETY_FACTOR * hold), 1))
    return efforts


def write_urdf(spec: RobotSpec, path: str | Path | None = None) -> Path:
    """Write the URDF atomically (temp file, fsync, rename); returns the path written."""
    if path is None:
        path = default_urdf_path(spec)
        path.parent.mkdir(parents=True, exist_ok=True)  # the checkout's own urdf/
    write_text_atomically(path, urdf_text(spec))  # as typed: a trailing / names a directory
    return Path(path)


# ---------------------------------------------------------------- geometry
def _radii(spec, origins, flange, tool) -> list[float]:
    """Segment radius of each link (base_link ... link_n) [m], tapering towards the tool."""
    total = sum(np.linalg.norm(t[:3, 3]) for t in [*origins, flange, tool])
    base = max(MIN_RADIUS_M, RADIUS_FRACTION * total)
    count = spec.n + 1
    return [max(MIN_RADIUS_M, base * (1.0 - 0.5 * i / max(count - 1, 1))) for i in range(count)]


def _link_shapes(spec, origins, flange, tool, radii) -> list[list[_Cylinder]]:
    """Cylinders of base_link ... link_n, each in its own link frame.

    Link i holds a housing around its joint axis (the last one behind the
    flange face) and the offsets to the next joint's origin (the last link:
    to the flange and on to the TCP, so a leg's shank or a torch is part of
    it). Segments stop short of the next joint's housing so that links two
    apart do not touch at a spherical wrist.
    """
    shapes = []
    for i in range(spec.n + 1):
        radius = radii[i]
        cylinders = []
        if i > 0:  # housing around the joint axis (z of link i)
            # The last one ends at the flange face: nothing sticks out beyond the TCP.
            length = 1.0 * radius if i == spec.n else 2.4 * radius
            centre = np.array([0.0, 0.0, -length / 2 if i == spec.n else 0.0])
            cylinders.append(_Cylinder(centre, np.array([0.0, 0.0, 1.0]), 1.2 * radius, length))
        if i < spec.n:
            waypoints = _offset_path(origins[i])
            end_gap = 2.0 * radii[i + 1]
        else:
            waypoints = _offset_path(flange)
            waypoints += [flange[:3, :3] @ p + flange[:3, 3] for p in _offset_path(tool)[1:]]
            end_gap = 0.0
        start_gap = 1.2 * radius if i > 0 else 0.0
        cylinders += _polyline(waypoints, radius, start_gap, end_gap)
        shapes.append(cylinders)
    return shapes


def _offset_path(transform) -> list[np.ndarray]:
    """Points from a frame's origin to a child origin, along x first, then the child's z.

    This is how the MDH offsets run (a along x_{i-1}, then d along z_i); for
    a general transform it is the x component, then the rest.
    """
    end = transform[:3, 3]
    x_leg = np.array([end[0], 0.0, 0.0])
    return [np.zeros(3), x_leg, end]


def _polyline(points, radius, start_gap, end_gap) -> list[_Cylinder]:
    segments = [(p, q) for p, q in zip(points[:-1], points[1:], strict=True)
                if np.linalg.norm(q - p) > MIN_SEGMENT_M]
    cylinders = []
    for k, (p, q) in enumerate(segments):
        vector = q - p
        length = float(np.linalg.norm(vector))
        axis = vector / length
        trim_start = start_gap if k == 0 else 0.0
        trim_end = end_gap if k == len(segments) - 1 else 0.0
        if length - trim_start - trim_end <= MIN_SEGMENT_M:
            continue
        p = p + axis * trim_start
        length -= trim_start + trim_end
        cylinders.append(_Cylinder(p + axis * length / 2, axis, radius, length))
    return cylinders


def _mass(cylinders) -> float:
    return sum(LINK_DENSITY_KG_M3 * math.pi * c.radius**2 * c.length for c in cylinders)


def _inertia(cylinders) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of mass [m] and inertia tensor about it [kg m^2] of solid cylinders."""
    masses = [LINK_DENSITY_KG_M3 * math.pi * c.radius**2 * c.length for c in cylinders]
    mass = sum(masses)
    com = sum(m * c.centre for m, c in zip(masses, cylinders, strict=True)) / mass
    tensor = np.zeros((3, 3))
    for m, c in zip(masses, cylinders, strict=True):
        radial = m * (3 * c.radius**2 + c.length**2) / 12
        axial = m * c.radius**2 / 2
        local = radial * np.eye(3) + (axial - radial) * np.outer(c.axis, c.axis)
        r = c.centre - com
        tensor += local + m * (r @ r * np.eye(3) - np.outer(r, r))
    return mass, com, tensor


def _downstream_reach(origins, flange, tool) -> list[float]:
    """Sum of offset lengths beyond each joint [m]: the lever arm fully stretched."""
    lengths = [float(np.linalg.norm(t[:3, 3])) for t in [*origins[1:], flange, tool]]
    return [sum(lengths[i:]) for i in range(len(origins))]


# --------------------------------------------------------------------- XML
def _link_xml(name, cylinders, with_inertia: bool) -> list[str]:
    lines = [f'  <link name="{name}">']
    if with_inertia:
        if cylinders:
            mass, com, tensor = _inertia(cylinders)
        else:
            mass, com, tensor = TOKEN_MASS_KG, np.zeros(3), np.eye(3) * 1e-6
        lines += [
            "    <inertial>",
            f'      <origin xyz="{_vec(com)}" rpy="0 0 0"/>',
            f'      <mass value="{_num(mass)}"/>',
            f'      <inertia ixx="{_num(tensor[0, 0])}" ixy="{_num(tensor[0, 1])}" '
            f'ixz="{_num(tensor[0, 2])}" iyy="{_num(tensor[1, 1])}" iyz="{_num(tensor[1, 2])}" '
            f'izz="{_num(tensor[2, 2])}"/>',
            "    </inertial>",
        ]
    for c in cylinders:
        origin = _origin_xml(_cylinder_frame(c))
        geometry = f'<cylinder radius="{_num(c.radius)}" length="{_num(c.length)}"/>'
        lines += [
            "    <visual>",
            f"      {origin}",
            f"      <geometry>{geometry}</geometry>",
            '      <material name="steel"><color rgba="0.85 0.45 0.1 1"/></material>',
            "    </visual>",
            "    <collision>",
            f"      {origin}",
            f"      <geometry>{geometry}</geometry>",
            "    </collision>",
        ]
    lines.append("  </link>")
    return lines


def _cylinder_frame(c: _Cylinder) -> np.ndarray:
    """A frame at the cylinder's centre whose z axis is the cylinder's axis."""
    frame = np.eye(4)
    frame[:3, 3] = c.centre
    z = c.axis
    if z[2] > 1.0 - 1e-12:  # already along z: keep the origin free of rotation
        return frame
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    frame[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return frame


def _origin_xml(transform) -> str:
    rpy = matrix_to_rpy(transform[:3, :3])
    return f'<origin xyz="{_vec(transform[:3, 3])}" rpy="{_vec(rpy)}"/>'


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def _num(value: float) -> str:
    """Shortest text that reads back as the same double; tiny round-off shown as 0."""
    value = float(value)
    if abs(value) < 1e-15:
        return "0"
    return repr(value)


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    transform = np.eye(4)
    transform[0:2, 0:2] = [[c, -s], [s, c]]
    return transform


def _trans(x: float, y: float, z: float) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, 3] = (x, y, z)
    return transform
