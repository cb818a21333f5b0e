"""The pre-check of pressed segments: a ``contact force=``'s contact is planned, not a surprise.

Between ``contact force=N dir=[..] max_mm=MM`` and ``contact off`` the MoveLs are pressed:
at run time every sample moves along ``dir`` until the surface pushes back, at most
``max_mm`` (motion.contact_force). Before anything moves (:func:`programs.plan.
with_collision_check`) each pressed segment is checked against the planner's model:

1. what it presses: at every pressed sample the first part along ``dir`` from the TCP
   within ``max_mm`` (:mod:`outputs.pybullet.press_reach`). A part not marked
   ``weldable: true`` (a fixture, the floor, a seam's groove), or nothing at all along
   the segment, is refused at the contact's line;
2. the programmed path is checked as every path is (as the output checks it before it
   streams it: the wire at most WIRE_PENETRATION_M in a weldable part);
3. the path pressed: its samples (those CHECK_STEP_M apart along the TCP's path, the
   checker probing between them as between any two samples) moved along ``dir`` by
   offsets up to ``max_mm`` (no more than CHECK_STEP_M apart), each checked as a path.
   There the pressing link (the wire's tip, else tool0) may be in the parts pressed as
   deep as ``max_mm`` plus that WIRE_PENETRATION_M (a
   :class:`outputs.pybullet.collision.Press`); every other contact, the rest of the robot
   and its torch included, stays a collision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from programs.resolve import EventKind
from units import m_to_mm


@dataclass(frozen=True)
class PressedSegment:
    """One ``contact force=`` ... ``contact off``: its line, what it holds, its motions."""

    line: int  # the contact's
    spec: object  # programs.resolve.ContactSpec
    motions: tuple  # the pressed Motions, in order


def pressed_segments(plan) -> list[PressedSegment]:
    """The plan's pressed segments: the motions between a contact and its contact off."""
    from programs.plan import Motion

    found, current, motions = [], None, []
    for item in plan.items:
        if isinstance(item, Motion):
            if current is not None:
                motions.append(item)
            continue
        event = item.event
        if event.kind is not EventKind.CONTACT:
            continue
        if current is not None and motions:
            found.append(PressedSegment(current.line, current.contact, tuple(motions)))
        current, motions = (event if event.value else None), []
    if current is not None and motions:  # a plan that ends pressing (a partial one)
        found.append(PressedSegment(current.line, current.contact, tuple(motions)))
    return found


def _tcp(model, motion, q) -> np.ndarray:
    """The program's TCP [m] (K, 3) at joints q (K, n) of ``motion``."""
    poses = model.fk(q).reshape(-1, 4, 4)
    if motion.tool is not None:
        poses = poses @ motion.tool
    return poses[:, :3, 3]


def pressed_parts(model, parts_along, segment: PressedSegment, scene_source: str):
    """(the weldable parts the segment presses, None) or (None, (line, why))."""
    spec, reach = segment.spec, segment.spec.max_offset_m
    pressed = set()
    for motion in segment.motions:
        q = motion.trajectory.q
        for hit in parts_along.first(_tcp(model, motion, q), spec.direction, reach):
            if hit is None:
                continue
            name, weldable = hit
            if not weldable:
                return None, (segment.line, (
                    f"contact presses {name} (the first part {m_to_mm(reach):g} mm along dir "
                    f"from the pressed path of line {int(motion.lines[-1])}), which is not "
                    f"marked weldable; allowed a contact toward a part of the scene "
                    f"{scene_source} marked weldable: true"))
            pressed.add(name)
    if not pressed:
        return None, (segment.line, (
            f"contact meets no part within {m_to_mm(reach):g} mm (its max_mm) along dir from "
            f"the pressed path; allowed a contact whose path runs on a part marked weldable: "
            f"true, within max_mm of it"))
    return frozenset(pressed), None


def displaced(model, q, direction, offset_m: float) -> np.ndarray | None:
    """Joints (K, n) [rad] with the TCP moved by ``offset_m`` along ``direction`` (world),
    the orientation kept, each nearest its own sample; None when one is out of reach."""
    poses = model.fk(q).reshape(-1, 4, 4).copy()
    poses[:, :3, 3] += offset_m * np.asarray(direction, dtype=float)
    out = np.empty_like(np.asarray(q, dtype=float))
    for k, (pose, near) in enumerate(zip(poses, q, strict=True)):
        found = model.ik(pose, near)
        if not found.status.has_solution:
            return None
        out[k] = found.q
    return out


def spaced(tcp, step_m: float) -> np.ndarray:
    """Indices of the samples of a path (TCP (K, 3) [m]) at least ``step_m`` apart along it,
    the first and the last kept: the pressed paths' IK at a few hundred points, not at
    every sample (a 300 mm pressed move at 30 mm/s has 1000)."""
    travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tcp, axis=0), axis=1))])
    marks = np.floor(travel / step_m)
    keep = np.flatnonzero(np.diff(marks, prepend=-1.0) > 0)
    return np.unique(np.append(keep, len(tcp) - 1))


def pressed_collision(model, checker, segment: PressedSegment, press, step_m):
    """(line, why) of the first collision of the robot pressed along the segment at some
    depth up to max_mm (see the module docstring, 3.), or None."""
    spec = segment.spec
    depth = spec.max_offset_m
    count = max(1, math.ceil(depth / step_m))
    for motion in segment.motions:
        line = int(motion.lines[-1])
        rows = spaced(_tcp(model, motion, motion.trajectory.q), step_m)
        # on the program's timeline, as the programmed path's collisions are said
        times, path = motion.t0_s + motion.trajectory.times[rows], motion.trajectory.q[rows]
        for offset in depth * np.arange(1, count + 1) / count:
            q = displaced(model, path, spec.direction, offset)
            if q is None:
                return line, (f"pressed {m_to_mm(offset):g} mm along dir (the contact's "
                              f"max_mm, line {segment.line}), the path leaves the robot's "
                              "reach; allowed a max_mm the robot reaches along the path")
            found = checker.first_collision(times, q, pressing=press)
            if found is not None:  # its sample on the timeline, not in the few checked
                found = replace(found, sample_index=int(round(
                    found.time_s * motion.trajectory.rate_hz)))
                return line, (
                    f"pressed {m_to_mm(depth):g} mm along dir (the contact's max_mm, line "
                    f"{segment.line}), at {m_to_mm(offset):.3g} mm {found.message}; allowed "
                    f"only the pressing {press.link} in the part pressed "
                    f"({', '.join(sorted(press.parts))}) as deep as max_mm: a smaller max_mm "
                    "or a path further from what it meets")
    return None
