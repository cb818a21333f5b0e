"""The pre-check's fast paths (issue 22, planning time) against the slow ones they replace.

Each shortcut must give what the step-by-step code gave: a chain's samples placed once
(poses, pieces and positions from one locate) as each was asked alone; the Bezier
tables and rows as one product against :func:`motion.curves.bezier`; a held IK branch
solved into one row a target against the kernel at the width it had (eight rows); the
program's duration bound summed over arrays against the running sum, step by step; the
moves' sample spans found in one search against a search per move; a pose written
again made once, bit for bit the pose made anew. The references are the code before
(written out here), on seeded random inputs.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from kinematics import ik, ik_kernels
from kinematics.ik_result import solution_set
from kinematics.spec import ROBOTS_DIR
from motion.blend import blended_pieces, effective_radii
from motion.curves import (
    BLEND_W,
    Chain,
    LinePiece,
    Trimmed,
    bezier,
    bezier_rows,
    bezier_rows_tangent,
    bezier_table,
    bezier_tangent,
)
from motion.piece_batch import PieceBatch
from motion.trajectory import TrajectoryTooLongError, check_length
from programs.cell import parse_cell
from programs.path_timing import move_spans
from programs.plan import _check_waits
from programs.resolve import Event, EventKind, Move, MoveKind, _pose, resolve
from programs.syntax import parse_program
from robot_model import load_robot
from tests.test_blend_batch import random_pieces
from units import pose_from_operator

SEEDS = range(4)


def test_bezier_tables_and_rows_are_the_curve_to_rounding():
    rng = np.random.default_rng(11)
    control = rng.normal(0.0, 0.05, (40, 4, 3))
    np.testing.assert_allclose(bezier_table(control), bezier(control[:, None], BLEND_W),
                               rtol=0, atol=1e-15)
    w = np.concatenate([rng.random(37), [0.0, 1.0, 0.5]])
    np.testing.assert_allclose(bezier_rows(control, w), bezier(control, w), rtol=0, atol=1e-15)
    np.testing.assert_allclose(bezier_rows_tangent(control, w), bezier_tangent(control, w),
                               rtol=0, atol=1e-13)


def random_chain(rng) -> Chain:
    pieces = random_pieces(rng)
    radii = effective_radii(pieces, rng.uniform(0.001, 0.05, len(pieces) - 1))
    radii = np.where(radii > 0, radii, 1e-3)
    run, owners, _ = blended_pieces(pieces, radii)
    speeds = rng.uniform(0.01, 0.3, len(run))
    return Chain.of(run, speeds, owners, rng.uniform(0.5, 2.0, len(run)))


@pytest.mark.parametrize("seed", SEEDS)
def test_a_chains_samples_placed_at_once_are_each_asked_alone(seed):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng)
    s = np.sort(np.concatenate([rng.random(300), chain.bounds, [0.0, 1.0]]))
    offset = rng.normal(0.0, 0.002, (len(s), 3))
    for moved in (None, offset):
        poses, index, centre = chain.placed(s, moved)
        # as before: a locate and an evaluation per question
        pieces, u = chain.locate(s)
        expected = np.zeros((len(s), 4, 4))
        expected[:, 3, 3] = 1.0
        expected[:, :3, :3] = chain.rotation(s)
        expected[:, :3, 3] = chain.position(s) + (0.0 if moved is None else moved)
        assert np.array_equal(poses, expected)
        assert np.array_equal(poses, chain.poses(s, moved))
        assert np.array_equal(index, pieces)
        assert np.array_equal(centre, chain.position(s))
        # the rotations of lines and blends in one batch, as each piece turns alone
        for j in rng.integers(0, len(s), 40):
            alone = chain.pieces[pieces[j]].rotation(u[j:j + 1])[0]
            np.testing.assert_allclose(poses[j, :3, :3], alone, rtol=0, atol=1e-12)


def wide_wrist(directory):
    """The ER50 with an axis 6 of +-400 deg: two equivalents of most wrist angles."""
    document = copy.deepcopy(yaml.safe_load((ROBOTS_DIR / "er50.yaml").read_text()))
    document["name"] = "er50_j6_400"
    document["joints"][5]["limits_deg"] = [-400.0, 400.0]
    path = directory / "er50_j6_400.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return load_robot(path, toolbox=False)


def held_at_the_old_width(model, targets, q_ref, respect_limits, label):
    """The closed form of a held branch as it was called before: eight rows a target (one
    per raw solution), then the full width when any was left out."""
    def solve(capacity):
        return ik_kernels.solve_batch(model._closed_form.geometry, np.ascontiguousarray(targets),
                                      q_ref + model._chain.offset, label, model._ranges,
                                      respect_limits, capacity, 1)

    found = solve(ik._capacity(model, 8, generic=True))
    if found[4].any():
        found = solve(ik._capacity(model, 8))
    return solution_set(found, False)


@pytest.mark.parametrize("wide", [False, True])
def test_a_held_branch_in_one_row_a_target_is_the_branch_at_the_old_width(er50, tmp_path, wide):
    model = wide_wrist(tmp_path) if wide else er50
    assert model._c_library is None  # the compiled kernels' path, the one that changed
    rng = np.random.default_rng(5)
    q = rng.uniform(model.limits[:, 0], model.limits[:, 1], (300, model.n))
    q[:20, 0] = model.limits[0, 1]  # on a limit: twins a whole turn apart where it allows
    q[20:40, 5] = model.limits[5, 0]
    targets = model.fk(q)
    for respect_limits in (True, False):
        for label in range(4):
            new = model.ik_all_detailed(targets, respect_limits=respect_limits, q_ref=q[0],
                                        branch=label)
            old = held_at_the_old_width(model, targets, q[0], respect_limits, label)
            assert np.array_equal(new.q, old.q, equal_nan=True)
            for field in ("labels", "within", "count", "left_out"):
                assert np.array_equal(getattr(new, field), getattr(old, field)), field


def waits_step_by_step(steps, dt, override):
    """The bound as it was checked before: a running sum, a norm per chord."""
    total, at = 0.0, None
    for step in steps:
        if isinstance(step, Event) and step.duration_s > 0:
            total += step.duration_s
            check_length(total, dt, f"line {step.line}: the program's waits up to it")
        elif isinstance(step, Move) and step.target is not None:
            if at is not None and step.kind is not MoveKind.MOVEJ:
                total += float(np.linalg.norm(step.target[:3, 3] - at)) / (
                    step.speed_m_s * override)
                check_length(total, dt, f"line {step.line}: the program up to it (its waits, "
                             "and its moves at their programmed speeds)")
            at = step.target[:3, 3]
        elif isinstance(step, Move):
            at = None


def random_steps(rng, count):
    steps = []
    for line in range(1, count + 1):
        kind = rng.choice(["movel", "movej", "joints", "wait", "set"])
        if kind in ("wait", "set"):
            steps.append(Event(EventKind.WAIT if kind == "wait" else EventKind.SET, line,
                               kind, 0, duration_s=float(rng.uniform(0, 400)) if kind == "wait"
                               else 0.0))
            continue
        target = None
        if kind != "joints":
            target = np.eye(4)
            target[:3, 3] = rng.uniform(-2.0, 2.0, 3)
        steps.append(Move(MoveKind.MOVEJ if kind != "movel" else MoveKind.MOVEL, line, target,
                          None if target is not None else np.zeros(6), None,
                          float(rng.uniform(0.0005, 0.2)), 1.0, 0.0, None, np.eye(4), None,
                          None))
    return steps


@pytest.mark.parametrize("seed", range(12))
def test_the_duration_bound_over_arrays_is_the_running_sum(seed):
    rng = np.random.default_rng(seed)
    steps = random_steps(rng, int(rng.integers(1, 60)))
    dt, override = float(rng.choice([0.004, 0.01, 0.02])), float(rng.uniform(0.1, 1.0))
    outcomes = []
    for check in (waits_step_by_step, lambda *a: _check_waits(a[0], a[1], None, a[2])):
        try:
            check(steps, dt, override)
            outcomes.append(None)
        except TrajectoryTooLongError as exc:
            outcomes.append(str(exc))
    assert outcomes[0] == outcomes[1]


def spans_move_by_move(lines, moves):
    """The spans as they were found before: a search per move."""
    spans, previous_end = [], 0
    values, firsts = np.unique(lines, return_index=True)
    lasts = len(lines) - 1 - np.unique(lines[::-1], return_index=True)[1]
    for move in moves:
        at = int(np.searchsorted(values, move.line))
        if at == len(values) or values[at] != move.line:
            spans.append((previous_end, previous_end))
            continue
        first, last = int(firsts[at]), int(lasts[at])
        spans.append((max(first - 1, 0), last))
        previous_end = last
    return spans


@pytest.mark.parametrize("seed", range(8))
def test_move_spans_in_one_search_are_a_search_per_move(seed):
    rng = np.random.default_rng(seed)
    lines = np.sort(rng.choice(np.arange(1, 40), int(rng.integers(1, 30)), replace=False))
    samples = np.repeat(lines, rng.integers(1, 9, len(lines)))
    moves = [Move(MoveKind.MOVEL, int(line), None, None, None, 0.1, 1.0, 0.0, None, np.eye(4),
                  None, None) for line in np.sort(rng.choice(np.arange(0, 42), 20))]
    assert move_spans(samples, moves) == spans_move_by_move(samples, moves)


def test_a_pose_written_again_is_made_once_and_each_move_has_its_own(er50):
    cell = parse_cell({"tools": {"torch": {"xyz_mm": [0, 0, 250]}},
                       "wobjs": {"table": {"xyz_mm": [1000, -300, 300], "rpy_deg": [0, 0, 30]}}},
                      "cell")
    text = ("tool torch\nwobj table\ntarget C = [200, 0.0, 500, 180, 0, 180]\n"
            "for i from 1 to 3\n  movel p=C\n  movel p=offs(C, 10, 0, 0)\nendfor\n")
    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, cell)
    targets = [step.target for step in program.steps]
    made = [cell.wobjs["table"] @ pose_from_operator([200 + dx, 0.0, 500], [180, 0, 180])
            for dx in (0, 10)]
    for k, target in enumerate(targets):
        assert target.tobytes() == made[k % 2].tobytes()  # bit for bit the pose made anew
    assert len({id(t) for t in targets}) == len(targets)
    targets[0][0, 3] = 9.0  # a move's own array: the others keep theirs
    assert targets[2][0, 3] == made[0][0, 3]


def test_poses_are_kept_by_their_bits_so_a_signed_zero_is_its_own():
    poses = {}
    plus = _pose((1200.0, 0.0, 900.0, 180.0, 0.0, 180.0), poses)
    minus = _pose((1200.0, -0.0, 900.0, 180.0, -0.0, 180.0), poses)
    assert plus.tobytes() == pose_from_operator([1200, 0.0, 900], [180, 0.0, 180]).tobytes()
    assert minus.tobytes() == pose_from_operator([1200, -0.0, 900], [180, -0.0, 180]).tobytes()
    assert plus.tobytes() != minus.tobytes() and len(poses) == 2
    assert _pose((1200.0, 0.0, 900.0, 180.0, 0.0, 180.0), poses) is plus
    assert not plus.flags.writeable  # shared: every move multiplies it into its own array


@pytest.mark.parametrize("seed", SEEDS)
def test_a_batch_asked_about_some_kinds_of_its_pieces_only_answers_as_each_piece(seed):
    """The batch skips the kinds a question does not touch (an arc's pieces asked about
    their lines and blends only, lines only): each row still as its piece answers."""
    rng = np.random.default_rng(200 + seed)
    run = random_chain(rng).pieces
    batch = PieceBatch(run)
    kinds = np.array([type(p).__name__ for p in run])
    for chosen in (kinds != "Arc", kinds == "Trimmed", kinds == "Arc"):
        index = rng.choice(np.flatnonzero(chosen), 60) if chosen.any() else np.zeros(0, int)
        u = rng.random(len(index))
        for what in ("position", "tangent", "rotation"):
            got = batch.evaluate(index, u, what)
            for j in range(len(index)):
                alone = getattr(run[index[j]], what)(u[j:j + 1])[0]
                np.testing.assert_allclose(got[j], alone, rtol=0, atol=1e-12)


def test_a_batch_of_lines_only_answers_as_each_line():
    rng = np.random.default_rng(300)
    lines = [p for p in random_pieces(rng, 30) if isinstance(p, LinePiece)]
    lines += [Trimmed(line, 0.25, 0.75) for line in lines[:5]]
    batch = PieceBatch(lines)
    index, u = rng.integers(0, len(lines), 200), rng.random(200)
    for what in ("position", "tangent", "rotation"):
        got = batch.evaluate(index, u, what)
        for j in range(len(index)):
            np.testing.assert_allclose(got[j], getattr(lines[index[j]], what)(u[j:j + 1])[0],
                                       rtol=0, atol=1e-12)
