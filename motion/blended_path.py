"""Consecutive linear and circular moves, their corners blended by their zones, planned as one.

Each :class:`CartesianMove` ends at a TCP pose (a MoveC through a via point
on the way), at its own speed, with a zone at its end. Corners whose zone
is 0 (fine), or that clamping or a sharp turn reduces to nothing
(:func:`motion.blend.effective_radii`), stop; the runs between them are each one
chain (:mod:`motion.chain_plan`). Moves that go nowhere are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion.blend import blended_pieces, effective_radii
from motion.branch_tracking import label_of
from motion.chain_plan import plan_chain
from motion.curves import Blend, Chain, LinePiece, Trimmed, measure
from motion.movec import Arc, ArcError, ArcMode
from motion.movel import DEFAULT_ORIENTATION_SPEED_RAD_S, Stop
from motion.orientation_zones import OrientationProfile, orientation_radii
from motion.piece_batch import PieceBatch
from motion.trajectory import Trajectory, at_rest, concatenate


@dataclass(frozen=True, slots=True)  # slots: one object a move (a program has thousands)
class CartesianMove:
    target: np.ndarray  # (4, 4) world -> TCP [m]
    speed_m_s: float
    zone_m: float  # blend radius at its end; 0: fine
    via: np.ndarray | None = None  # (3,) [m]: a MoveC's via point; None: a MoveL
    arc_mode: ArcMode = ArcMode.OBJECT  # a MoveC's orientation (motion.movec)
    via_pose: np.ndarray | None = None  # (4, 4) [m]: the pose an ArcMode.VIA arc passes
    ori_speed_rad_s: float = DEFAULT_ORIENTATION_SPEED_RAD_S  # the tool's turn rate bound
    ori_zone_m: float | None = None  # orientation zone at its end (None: 1.5 zone_m)


@dataclass(frozen=True, slots=True)  # slots: one object a corner (a chain has thousands)
class ZoneSpeed:
    """How fast the TCP goes through one blended corner."""

    move: int  # the move whose end point the zone rounds
    corner: np.ndarray  # (3,) the programmed point [m]
    radius_m: float  # the zone as planned (clamped)
    max_radius_m: float  # the largest zone its moves allow (half the shorter one)
    programmed_m_s: float  # the lower of the two moves' speeds, times the override
    lowest_m_s: float  # the lowest TCP speed along the blend (the path, without a weave)


@dataclass(frozen=True)
class BlendedPlan:
    trajectory: Trajectory | None  # None when it stops
    moves: np.ndarray | None  # (N,) the move of every sample (a blend: the move it leads into)
    stop: Stop | None
    failed_move: int | None
    zones: tuple[ZoneSpeed, ...] = ()  # every blended corner, in order
    centre: np.ndarray | None = None  # (N, 3) [m] the programmed path's TCP (a weave left out)


def plan_blended_moves(model, q_start, moves, dt, override=1.0, weave=None,
                       flange_from_tcp=None) -> BlendedPlan:
    """Plan ``moves`` from joints q_start [rad]; the TCP pose times ``flange_from_tcp``
    ((4, 4), default identity) is the model's target. Raises
    :class:`motion.movec.ArcError` (with the move's index) for a MoveC whose points make no
    circle."""
    flange_from_tcp = np.eye(4) if flange_from_tcp is None else flange_from_tcp
    previous = model.fk(q_start) @ np.linalg.inv(flange_from_tcp)
    made = []
    for index, move in enumerate(moves):
        try:
            made.append(LinePiece(previous, move.target) if move.via is None
                        else Arc.through(previous, move.via, move.target, move.arc_mode,
                                         move.via_pose))
        except ArcError as exc:
            raise ArcError(str(exc), index) from None
        previous = move.target
    measure([piece for piece in made if isinstance(piece, LinePiece)])
    kept = [i for i, piece in enumerate(made) if piece.length_m > 1e-9 or piece.angle_rad > 1e-9]
    pieces = [made[i] for i in kept]
    if not pieces:
        resting = at_rest(model, q_start, dt)
        return BlendedPlan(resting, np.array([len(moves) - 1]), None, None, (), resting.tcp)
    zones = [moves[i].zone_m for i in kept[:-1]]
    # made once: the radii and a chain without stops ask it (a single piece has no corner)
    batch = PieceBatch(pieces) if len(pieces) > 1 else None
    radii = effective_radii(pieces, zones, batch) if len(pieces) > 1 else np.zeros(0)
    ori_radii = orientation_radii(pieces, radii, [moves[i].ori_zone_m for i in kept[:-1]]) \
        if len(pieces) > 1 else np.zeros(0)
    parts, owners_of_samples, zone_speeds, centres = [], [], [], []
    q = np.asarray(q_start, float)
    label = label_of(model, q, model.fk(q))
    first = 0
    for last in [*np.flatnonzero(radii == 0.0), len(pieces) - 1]:
        run = kept[first:last + 1]
        whole = first == 0 and last == len(pieces) - 1
        run_pieces, owners, corners = blended_pieces(pieces[first:last + 1], radii[first:last],
                                                     batch if whole else None)
        speeds = [min(moves[run[o]].speed_m_s, moves[run[o - 1]].speed_m_s)
                  if isinstance(p, Blend) else moves[run[o]].speed_m_s
                  for p, o in zip(run_pieces, owners, strict=True)]
        omegas = [min(moves[run[o]].ori_speed_rad_s, moves[run[o - 1]].ori_speed_rad_s)
                  if isinstance(p, Blend) else moves[run[o]].ori_speed_rad_s
                  for p, o in zip(run_pieces, owners, strict=True)]
        profile = spans = None
        # a piece alone turns by its own interpolation; a run that does not turn needs none
        if len(run_pieces) > 1 and any(p.angle_rad > 1e-12 for p in pieces[first:last + 1]):
            profile = OrientationProfile(pieces[first:last + 1], ori_radii[first:last])
            spans = _sigma_spans(run_pieces, owners, profile.starts, radii[first:last])
        chain = Chain.of(run_pieces, speeds, owners, omegas, flange_from_tcp, profile, spans)
        planned = plan_chain(model, q, label, chain, dt, override, weave)
        if planned.trajectory is None:
            return BlendedPlan(None, None, planned.stop,
                               run[chain.owners[planned.piece_stopped]])
        parts.append(planned.trajectory)
        centre = planned.centre  # chain.position(planned.s), found with the samples' poses
        zone_speeds += _zone_speeds(chain, planned, centre, corners, radii[first:last],
                                    pieces[first:last + 1], run, moves, override, dt)
        sample_moves = np.asarray(run)[np.asarray(chain.owners)[planned.pieces]]
        owners_of_samples.append(sample_moves if not owners_of_samples else sample_moves[1:])
        centres.append(centre if not centres else centre[1:])
        q = planned.trajectory.q[-1]
        first = last + 1
    return BlendedPlan(concatenate(parts), np.concatenate(owners_of_samples), None, None,
                       tuple(zone_speeds), np.vstack(centres))


def _sigma_spans(run_pieces, owners, starts, radii) -> np.ndarray:
    """(P, 2) per piece of a run: where it starts along the programmed moves [m] and how
    much of them it stands for (a blend: the 2 r around its corner)."""
    out = np.zeros((len(run_pieces), 2))
    for p, (piece, o) in enumerate(zip(run_pieces, owners, strict=True)):
        if isinstance(piece, Blend):
            out[p] = starts[o] - radii[o - 1], 2.0 * radii[o - 1]
        elif isinstance(piece, Trimmed):
            length = starts[o + 1] - starts[o]
            out[p] = starts[o] + piece.u0 * length, (piece.u1 - piece.u0) * length
        else:
            out[p] = starts[o], starts[o + 1] - starts[o]
    return out


def _zone_speeds(chain, planned, path, corners, radii, pieces, run, moves, override, dt):
    """The lowest TCP speed along each blend of a planned run (a blend's samples are
    those of its piece; the speed is the path's (N, 3) [m], a weave's crossing left out)."""
    speed = np.linalg.norm(np.gradient(path, axis=0), axis=1) / dt
    blends = [p for p, piece in enumerate(chain.pieces) if isinstance(piece, Blend)]
    # the lowest speed of each piece's samples, in one pass (not one per blend)
    lowest = np.full(len(chain.pieces), np.inf)
    np.minimum.at(lowest, planned.pieces, speed)
    lowest = lowest[blends]
    # as Python floats at once (a float() of an array element each cost more than the rest)
    lowest = np.where(np.isfinite(lowest), lowest, 0.0).tolist()
    lengths, radii = [piece.length_m for piece in pieces], np.asarray(radii, float).tolist()
    out = []
    for k, low in enumerate(lowest):
        first, second = moves[run[k]], moves[run[k + 1]]
        out.append(ZoneSpeed(run[k], corners[k], radii[k], 0.5 * min(lengths[k], lengths[k + 1]),
                             min(first.speed_m_s, second.speed_m_s) * override, low))
    return out
