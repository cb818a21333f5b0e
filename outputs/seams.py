"""Curved seams in scene files: a groove along a polyline, the surface a seam sensor sees.

A scene file's ``seams:`` section (operator units, mm and degrees)::

    seams:
      - name: joint_1
        groove: v_groove        # or fillet
        points_mm: [[1300, 0, 600], [1450, 5, 600], [1600, 0, 600]]   # the root line
        opening_deg: 90         # the full angle between the two flanks (default 90)
        depth_mm: 5             # the flanks' height along the opening direction (default 5)
        width_mm: 20            # v_groove only: the plates' top beside each flank (default 20)
        opening_dir: [0, 0, 1]  # where the groove opens, world frame (default up)

The points are the root of the groove (where the weld goes) in the robot's
world frame. Each flank rises from the root at half the opening angle from the
opening direction, to ``depth_mm`` along it; a V-groove adds the plates' top
surfaces, flat, ``width_mm`` beyond each flank's edge; a fillet is the corner of
two plates (say a horizontal plate and a wall, ``opening_dir`` their bisector)
and has only its flanks. At an inner point the cross-section is taken across
the mean of the two segments' directions (a mitre), so the surface is one
triangle mesh (:meth:`Seam.mesh`): the simulation builds it as static geometry
for the sensor's rays, and the collision checks see it as the plates it is (only
the wire's tip may be in it, 2 mm at most: :mod:`outputs.pybullet.contact_watch`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from units import deg_to_rad, mm_to_m

# Consecutive points closer than this are one point [m].
MIN_SEGMENT_M = 1e-4
_KEYS = {"name", "groove", "points_mm", "opening_deg", "depth_mm", "width_mm", "opening_dir"}


class Groove(enum.Enum):
    FILLET = "fillet"
    V_GROOVE = "v_groove"


@dataclass(frozen=True)
class Seam:
    name: str
    groove: Groove
    points: np.ndarray  # (N, 3) the root line, world frame [m]
    opening: float  # full angle between the flanks [rad]
    depth: float  # flanks' height along the opening direction [m]
    width: float  # plates' top beside each flank (V-groove; 0 for a fillet) [m]
    opening_dir: np.ndarray  # (3,) unit, where the groove opens (world)

    @property
    def length(self) -> float:
        """Along the root line [m]."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def sections(self) -> tuple[np.ndarray, np.ndarray]:
        """Per point: the unit lateral (across the seam) and opening directions, (N, 3) each.

        The tangent at an inner point is the mean of its two segments' (the mitre's plane);
        the opening direction is ``opening_dir`` made square to it."""
        steps = np.diff(self.points, axis=0)
        steps /= np.linalg.norm(steps, axis=1, keepdims=True)
        tangents = np.vstack([steps[:1], steps[:-1] + steps[1:], steps[-1:]])
        tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
        up = self.opening_dir - (tangents @ self.opening_dir)[:, None] * tangents
        up /= np.linalg.norm(up, axis=1, keepdims=True)
        lateral = np.cross(up, tangents)
        return lateral, up

    def profile(self) -> np.ndarray:
        """The cross-section's corners as (lateral, up) [m], left to right."""
        half = self.depth * math.tan(self.opening / 2)
        corners = [(half, self.depth), (0.0, 0.0), (-half, self.depth)]
        if self.groove is Groove.V_GROOVE:
            corners = [(half + self.width, self.depth), *corners,
                       (-half - self.width, self.depth)]
        return np.array(corners)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """The groove's surface: vertices (M, 3) [m] and triangle indices (K, 3)."""
        lateral, up = self.sections()
        profile = self.profile()
        vertices = (self.points[:, None, :] + profile[None, :, :1] * lateral[:, None, :]
                    + profile[None, :, 1:] * up[:, None, :]).reshape(-1, 3)
        width = len(profile)
        triangles = []
        for i in range(len(self.points) - 1):
            for j in range(width - 1):
                a, b = i * width + j, i * width + j + 1
                c, d = a + width, b + width
                triangles += [(a, b, d), (a, d, c)]
        return vertices, np.array(triangles, dtype=int)

    def root_nearest(self, point) -> tuple[np.ndarray, float]:
        """The root line's point nearest ``point`` [m] and its distance along the seam [m]."""
        point = np.asarray(point, dtype=float)
        best, best_d2, best_s, start = None, math.inf, 0.0, 0.0
        for a, b in zip(self.points[:-1], self.points[1:], strict=True):
            step = b - a
            length = float(np.linalg.norm(step))
            u = min(max(float((point - a) @ step) / length**2, 0.0), 1.0)
            foot = a + u * step
            d2 = float((point - foot) @ (point - foot))
            if d2 < best_d2:
                best, best_d2, best_s = foot, d2, start + u * length
            start += length
        return best, best_s


def parse_seams(items, error) -> tuple[Seam, ...]:
    """The ``seams`` list of a scene file; ``error(key, problem)`` makes the DataFileError."""
    if items is None:
        return ()
    if not isinstance(items, list):
        raise error("seams", "must be a list of seams")
    names = {}
    return tuple(_parse_seam(item, f"seams[{i}]", i, error, names)
                 for i, item in enumerate(items))


def _parse_seam(item, key, index, error, names) -> Seam:
    # one number and name rule for the whole scene file
    from outputs.scene import _number, _vector, unique_name

    if not isinstance(item, dict):
        raise error(key, "must be a mapping")
    unknown = sorted(set(item) - _KEYS, key=str)
    if unknown:
        raise error(f"{key}.{str(unknown[0])[:40]}",
                    f"is unknown; allowed: {', '.join(sorted(_KEYS))}")
    grooves = [g.value for g in Groove]
    if item.get("groove") not in grooves:
        raise error(f"{key}.groove", f"must be one of {', '.join(grooves)}")
    groove = Groove(item["groove"])
    raw_points = item.get("points_mm")
    if not isinstance(raw_points, list) or len(raw_points) < 2:
        raise error(f"{key}.points_mm", "must be a list of at least 2 points [x, y, z]")
    points = mm_to_m(np.array([_vector(p, f"{key}.points_mm[{i}]", 3, error)
                               for i, p in enumerate(raw_points)]))
    if (np.linalg.norm(np.diff(points, axis=0), axis=1) < MIN_SEGMENT_M).any():
        raise error(f"{key}.points_mm", f"has two consecutive points closer than "
                    f"{MIN_SEGMENT_M * 1000:g} mm")
    opening = _number(item.get("opening_deg", 90), f"{key}.opening_deg", error)
    if not 10 <= opening <= 170:
        raise error(f"{key}.opening_deg", f"is {opening:g}; allowed 10 <= opening_deg <= 170")
    depth = _number(item.get("depth_mm", 5), f"{key}.depth_mm", error)
    width = _number(item.get("width_mm", 20 if groove is Groove.V_GROOVE else 0),
                    f"{key}.width_mm", error)
    if depth <= 0:
        raise error(f"{key}.depth_mm", "must be positive")
    if width < 0 or (groove is Groove.FILLET and "width_mm" in item):
        raise error(f"{key}.width_mm", "is for a v_groove only, and at least 0")
    direction = _vector(item.get("opening_dir", [0, 0, 1]), f"{key}.opening_dir", 3, error)
    norm = float(np.linalg.norm(direction))
    if norm == 0:
        raise error(f"{key}.opening_dir", "must not be zero")
    direction = direction / norm
    steps = np.diff(points, axis=0)
    along = np.abs(steps @ direction) / np.linalg.norm(steps, axis=1)
    if (along > math.cos(math.radians(10))).any():
        raise error(f"{key}.opening_dir", "must be across the seam (more than 10 deg "
                    "from every segment)")
    name = unique_name(item.get("name", f"seam_{index + 1}"), key, names, "seam", error)
    return Seam(name, groove, points, float(deg_to_rad(opening)), float(mm_to_m(depth)),
                float(mm_to_m(width)), direction)
