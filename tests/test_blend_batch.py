"""Corners and pieces evaluated in batches (issue 22, planning time) against one by one.

The batches (motion.piece_batch, motion.blend.corner_blends, motion.curves.measure)
must give the numbers the pieces' own methods give, to rounding: compared here
with each piece asked alone, and with each corner's blend built the way one
corner is (a Blend from the moves' points, tangents and rotations at r from the
corner, handles halved until its points evenly spread along it lie within r).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion.blend import HANDLE, HANDLE_HALVINGS, blended_pieces, corner_blends, effective_radii
from motion.curves import Blend, LinePiece, Trimmed, measure
from motion.movec import Arc, ArcMode
from motion.piece_batch import PieceBatch

SEEDS = range(6)


def random_pieces(rng, count=12):
    """Lines and arcs (every mode) through random poses, the tool turning on most."""
    poses = []
    for _ in range(count + 1):
        pose = np.eye(4)
        pose[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.4, 3)).as_matrix()
        pose[:3, 3] = rng.uniform(-0.2, 0.2, 3)
        poses.append(pose)
    pieces = []
    for start, end in zip(poses, poses[1:], strict=False):
        if rng.random() < 0.3:
            chord = end[:3, 3] - start[:3, 3]
            via = 0.5 * (start[:3, 3] + end[:3, 3]) + 0.3 * np.cross(chord, rng.normal(0, 1, 3))
            mode = rng.choice(list(ArcMode))
            via_pose = np.eye(4)
            via_pose[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.4, 3)).as_matrix()
            via_pose[:3, 3] = via
            pieces.append(Arc.through(start, via, end, mode,
                                      via_pose if mode is ArcMode.VIA else None))
        else:
            pieces.append(LinePiece(start, end))
    return pieces


def one_corner(first, second, radius):
    """The blend of one corner, piece by piece (the way before the batches)."""
    ua, ub = np.array([1.0 - radius / first.length_m]), np.array([radius / second.length_m])
    corner = first.position(np.array([1.0]))[0]
    k = HANDLE * radius
    for _ in range(HANDLE_HALVINGS):
        blend = Blend(first.position(ua)[0], first.tangent(ua)[0], second.position(ub)[0],
                      second.tangent(ub)[0], k, first.rotation(ua)[0], second.rotation(ub)[0])
        if np.linalg.norm(blend.points() - corner, axis=1).max() <= radius * (1 + 1e-9):
            return blend
        k *= 0.5
    return blend


@pytest.mark.parametrize("seed", SEEDS)
def test_every_corner_at_once_is_each_corner_alone(seed):
    rng = np.random.default_rng(seed)
    pieces = random_pieces(rng)
    radii = np.minimum(rng.uniform(0.001, 0.08, len(pieces) - 1),
                       0.5 * np.minimum([p.length_m for p in pieces[:-1]],
                                        [p.length_m for p in pieces[1:]]))
    blends, corners = corner_blends(pieces, radii)
    for i, (blend, corner) in enumerate(zip(blends, corners, strict=True)):
        alone = one_corner(pieces[i], pieces[i + 1], radii[i])
        np.testing.assert_allclose(blend.control, alone.control, rtol=0, atol=1e-12)
        np.testing.assert_allclose(blend.rotvec, alone.rotvec, rtol=0, atol=1e-12)
        np.testing.assert_allclose(blend.table_u, alone.table_u, rtol=0, atol=1e-12)
        assert blend.length_m == pytest.approx(alone.length_m, abs=1e-12)
        assert blend.angle_rad == pytest.approx(alone.angle_rad, abs=1e-12)
        np.testing.assert_allclose(corner, pieces[i].position(np.array([1.0]))[0], atol=1e-15)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_batch_of_pieces_answers_as_each_piece(seed):
    rng = np.random.default_rng(100 + seed)
    pieces = random_pieces(rng)
    radii = effective_radii(pieces, rng.uniform(0.001, 0.05, len(pieces) - 1))
    radii = np.where(radii > 0, radii, 1e-3)  # every corner blended, for the test
    run, _, _ = blended_pieces(pieces, radii)
    kinds = {type(p) for p in run}
    assert Blend in kinds and Trimmed in kinds
    batch = PieceBatch(run)
    index = rng.integers(0, len(run), 500)
    u = np.concatenate([rng.random(494), [0.0, 1.0, 0.0, 1.0, 0.5, 1e-12]])
    for what in ("position", "tangent", "rotation"):
        got = batch.evaluate(index, u, what)
        for j in range(len(index)):
            alone = getattr(run[index[j]], what)(u[j:j + 1])[0]
            np.testing.assert_allclose(got[j], alone, rtol=0, atol=1e-12,
                                       err_msg=f"{what} of {type(run[index[j]]).__name__}")


def test_lines_measured_at_once_are_each_line_measured_alone():
    rng = np.random.default_rng(7)
    pieces = [p for p in random_pieces(rng, 30) if isinstance(p, LinePiece)]
    batched = [LinePiece(p.start, p.end) for p in pieces]
    measure(batched)
    for line, alone in zip(batched, pieces, strict=True):
        alone_turn = Rotation.from_matrix(alone.start[:3, :3].T @ alone.end[:3, :3]).as_rotvec()
        np.testing.assert_allclose(line.rotvec, alone_turn, rtol=0, atol=1e-14)
        assert line.length_m == pytest.approx(
            float(np.linalg.norm(alone.end[:3, 3] - alone.start[:3, 3])), abs=1e-15)
        assert line.angle_rad == pytest.approx(float(np.linalg.norm(alone_turn)), abs=1e-14)
