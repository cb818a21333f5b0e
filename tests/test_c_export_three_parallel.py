"""The C fragment three_parallel.c against the numba ``solve_three_parallel``.

Each library is one translation unit as the export builds it (prelude, layout, a
three-parallel robot's geometry as ``G``, roots.c, three_parallel.c) plus a non-static
wrapper, compiled once per robot and precision with the strict flags. Robots: the UR5 table
(rank 1), the offset-wrist table (rank 2: theta1 from the quartic), a seeded random arm of the
THREE_PARALLEL class and one of the THREE_PARALLEL_REVERSED class (solved on the reversed
chain, the target inverted as batch.py does). Targets: FK at random joints, and at joints on
or next to the wrist and elbow singularities (the double roots the polish settles).

Double must give the numba kernel's solutions: the same count, labels and order, angles within
1e-9 rad (next to a singularity, plus the pose's round-off over the Jacobian's weakest
singular value: see POSE_ROUND_OFF). Float is held to what its use needs downstream: every
solution within 0.05 mm and 0.01 deg at the TCP, and, away from twin branches it cannot tell
apart, the double's branches.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from kinematics.analytic import ChainClass
from kinematics.analytic import layout as L
from kinematics.analytic.three_parallel import _pose_error, solve_three_parallel
from kinematics.c_export import prelude
from kinematics.c_export.prelude import Precision
from robot_model import load_robot
from tests.c_build import compile_shared
from tests.robot_files import (
    offset_wrist_joints,
    ur5_joints,
    write_random_arm,
    write_robot,
)

FRAGMENTS = Path(__file__).resolve().parents[1] / "kinematics" / "c_export" / "c"
DOUBLE_RAD = 1e-9
# Next to a singularity a solution is defined only to the pose's round-off over the
# Jacobian's smallest singular value: two solutions exact to 1e-16 there (numba's LAPACK
# lstsq, the C's Jacobi SVD) may differ by more than DOUBLE_RAD along that direction.
POSE_ROUND_OFF = 1e-15
# Downstream, a float solution must reach its target within these (issue 21).
FLOAT_M = 0.05e-3
FLOAT_DEG = 0.01
# Float cannot tell apart two branches closer than its double roots' error (~sqrt(eps) =
# 3.5e-4 rad, scaled up by the polish's rank decision and slide): a target whose double set
# holds two solutions within TWIN_RAD of each other (theta1, 2, 3, 5), or one whose wrist is
# within WRIST_SIN of singular (three_parallel.c's float WRIST_FREE is 4e-3), is checked at
# the TCP only. Elsewhere every branch must match within FLOAT_RAD, half the twin distance so
# that a match names one branch; how closely it matches is the TCP check's business (0.05 mm
# over a 1 m arm is 5e-5 rad).
TWIN_RAD = 0.02
WRIST_SIN = 0.02
FLOAT_RAD = TWIN_RAD / 2
# The share of targets on or next to a singularity that float may leave without a solution:
# a wrist within ~0.03 deg of singular, whose theta5 double root float cannot split (1 - cos
# is its epsilon) and whose theta6 is then off by the whole angle the polish cannot turn
# (measured: 2 of these 250 on the random reversed arm; of 3000, 6 there, 3 on the random
# arm, 1 on the offset wrist, none on the UR5).
SINGULAR_MISSES = 0.008
TARGETS = 250

WRAPPER = r"""
int t_solve(const double *target, const double *ref, double *out, int *labels)
{
    real t[16], r[6], o[8][6];
    int n, i, k;
    for (i = 0; i < 16; i++) {
        t[i] = (real)target[i];
    }
    for (i = 0; i < 6; i++) {
        r[i] = (real)ref[i];
    }
    n = solve_three_parallel(G, t, r, o, labels);
    for (i = 0; i < n; i++) {
        for (k = 0; k < 6; k++) {
            out[6 * i + k] = (double)o[i][k];
        }
    }
    return n;
}
"""


def source(precision: Precision, geometry) -> str:
    parts = [prelude.scalar_block(precision), prelude.layout_block(),
             prelude.array_block("G", geometry, prelude.geometry_comments())]
    parts += [(FRAGMENTS / name).read_text() for name in ("roots.c", "three_parallel.c")]
    return "\n".join(parts + [WRAPPER])


def random_arm_file(directory, seed, kind):
    """A random arm of the class with offsets, base and tool, as test_ik_closed_classes
    draws them."""
    return write_random_arm(directory, np.random.default_rng(seed), kind)[0]


def table_file(directory, joints):
    return write_robot(directory, "arm", joints(), convention="dh",
                       home_deg=[0, -90, 90, 0, 90, 0])


ROBOTS = {
    "ur5": lambda directory: table_file(directory, ur5_joints),
    "offset_wrist": lambda directory: table_file(directory, offset_wrist_joints),
    "random": lambda directory: random_arm_file(directory, 7, ChainClass.THREE_PARALLEL),
    "random_reversed": lambda directory: random_arm_file(
        directory, 8, ChainClass.THREE_PARALLEL_REVERSED),
}


@dataclass
class Robot:
    name: str
    model: object
    g: np.ndarray
    solvers: dict  # Precision -> ctypes function

    @property
    def reversed(self) -> bool:
        return self.g[L.REVERSED] > 0.5

    def singular_joints(self) -> tuple[int, int]:
        """(wrist, elbow) in the original chain's joint order: theta5 and theta3, or on
        the reversed chain theta2 and theta4."""
        return (1, 3) if self.reversed else (4, 2)

    def problem(self, theta):
        """(goal, ref) of the solver for the target FK(theta - offset): the world target
        (inverted on the reversed chain) and theta in the solver's order."""
        target = self.model.fk(theta - self.model._chain.offset)
        goal = rigid_inverse(target) if self.reversed else target
        ref = np.array([theta[int(self.g[L.PERM + k])] - self.g[L.SHIFT + k]
                        for k in range(6)])
        return target, np.ascontiguousarray(goal), ref

    def numba(self, goal, ref):
        out, labels = np.empty((8, 6)), np.empty(8, np.int64)
        n = solve_three_parallel(self.g, goal, ref, out, labels, np.empty((3, 3)),
                                 np.empty(8))
        return out[:n].copy(), labels[:n].copy()

    def c(self, precision, goal, ref):
        out, labels = np.zeros(48), np.zeros(8, np.int32)
        n = self.solvers[precision](goal.ravel(), ref, out, labels)
        assert 0 <= n <= 8
        return out.reshape(8, 6)[:n].copy(), labels[:n].astype(np.int64)

    def tcp_errors(self, target, raw):
        """Position [m] and rotation [deg] error of each solver solution at the TCP."""
        theta = np.empty_like(raw)
        for k in range(6):
            theta[:, int(self.g[L.PERM + k])] = raw[:, k] + self.g[L.SHIFT + k]
        poses = self.model.fk(theta - self.model._chain.offset).reshape(-1, 4, 4)
        position = np.linalg.norm(poses[:, :3, 3] - target[:3, 3], axis=1)
        turn = np.einsum("ij,nij->n", target[:3, :3], poses[:, :3, :3])
        rotation = np.degrees(np.arccos(np.clip((turn - 1.0) / 2.0, -1.0, 1.0)))
        return position, rotation

    def weakest(self, goal, raw_row) -> float:
        """The smallest singular value of the solver chain's Jacobian at one solution."""
        jac = np.empty((6, 6))
        _pose_error(self.g, raw_row.copy(), goal, jac, np.empty(6))
        return float(np.linalg.svd(jac, compute_uv=False)[-1])

    def wrist_sin(self, raw):
        """|h x R5 h6| of each solver solution: zero where axis 6 is parallel to axes 2..4."""
        h, h5, h6 = (self.g[L.SH + 3 * i:L.SH + 3 * i + 3] for i in (1, 4, 5))
        c, s = np.cos(raw[:, 4]), np.sin(raw[:, 4])
        turned = (np.outer(c, h6) + np.outer(s, np.cross(h5, h6))
                  + np.outer((1.0 - c) * (h5 @ h6), h5))
        return np.linalg.norm(np.cross(h, turned), axis=1)


def rigid_inverse(t):
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


@pytest.fixture(scope="module", params=list(ROBOTS))
def robot(request, tmp_path_factory) -> Robot:
    directory = tmp_path_factory.mktemp(request.param)
    model = load_robot(ROBOTS[request.param](directory), toolbox=False)
    closed = model._closed_form
    assert closed is not None and closed.geometry[L.KIND] == L.KIND_PARALLEL, model.ik_reason
    g = closed.geometry
    solvers = {}
    for precision in Precision:
        function = compile_shared(source(precision, g), directory, name=precision.value).t_solve
        double_p = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        function.restype = ctypes.c_int
        function.argtypes = [double_p, double_p, double_p,
                             np.ctypeslib.ndpointer(np.int32, flags="C_CONTIGUOUS")]
        solvers[precision] = function
    return Robot(request.param, model, g, solvers)


def random_thetas(rng, count):
    return rng.uniform(-math.pi, math.pi, (count, 6))


def singular_thetas(robot, rng, count):
    """theta on or next to the wrist singularity, the elbow's, or both: the joint at 0 or pi,
    then off it by 0 to 1e-3 rad."""
    wrist, elbow = robot.singular_joints()
    thetas = random_thetas(rng, count)
    for k, theta in enumerate(thetas):
        for index in ((wrist,), (elbow,), (wrist, elbow))[k % 3]:
            off = rng.choice([0.0, 1e-9, 1e-7, 1e-5, 1e-3]) * rng.choice([-1.0, 1.0])
            theta[index] = rng.choice([0.0, math.pi]) + off
    return thetas


def wrapped(a, b):
    return np.abs((np.asarray(a) - b + math.pi) % (2 * math.pi) - math.pi)


def assert_same_solutions(robot, thetas):
    """Double: the numba kernel's count, labels and order, angles within DOUBLE_RAD."""
    solved = 0
    for theta in thetas:
        _, goal, ref = robot.problem(theta)
        expected, expected_labels = robot.numba(goal, ref)
        got, got_labels = robot.c(Precision.DOUBLE, goal, ref)
        assert len(got) == len(expected), (theta, expected, got)
        np.testing.assert_array_equal(got_labels, expected_labels)
        for row, expected_row in zip(got, expected):
            allowed = DOUBLE_RAD + POSE_ROUND_OFF / robot.weakest(goal, expected_row)
            assert wrapped(row, expected_row).max() <= allowed, (theta, expected, got)
        solved += len(expected) > 0
    assert solved >= 0.9 * len(thetas)  # the generating configuration is a solution


def test_double_matches_numba_on_random_targets(robot):
    assert_same_solutions(robot, random_thetas(np.random.default_rng(1), TARGETS))


def test_double_matches_numba_next_to_singularities(robot):
    assert_same_solutions(robot, singular_thetas(robot, np.random.default_rng(2), TARGETS))


def test_float_solutions_reach_the_target(robot):
    """Every float solution within the TCP budget; a solution for every random target. On or
    within 1e-3 rad of a singularity (two at once, in the worst case) the float's polish may
    not settle the double roots' error (~sqrt(eps) = 3.5e-4 rad, too weak a direction for
    Newton) and the target then gets none: at most SINGULAR_MISSES of them."""
    rng = np.random.default_rng(3)
    worst_m = worst_deg = 0.0
    missed = 0
    for index, theta in enumerate(np.vstack([random_thetas(rng, TARGETS),
                                             singular_thetas(robot, rng, TARGETS)])):
        target, goal, ref = robot.problem(theta)
        got, _ = robot.c(Precision.FLOAT, goal, ref)
        if len(got) == 0:
            assert index >= TARGETS, theta  # a random target: the generating q reaches it
            missed += 1
            continue
        position, rotation = robot.tcp_errors(target, got)
        worst_m, worst_deg = max(worst_m, position.max()), max(worst_deg, rotation.max())
    print(f"{robot.name} float: worst {worst_m * 1e3:.4f} mm {worst_deg:.2e} deg; "
          f"{missed} of {TARGETS} singular targets unsolved")
    assert worst_m <= FLOAT_M and worst_deg <= FLOAT_DEG, (worst_m, worst_deg)
    assert missed <= SINGULAR_MISSES * TARGETS, missed


def test_float_finds_the_double_branches(robot):
    """Away from twins, the float and double sets are the same branches both ways, under the
    same labels."""
    compared = 0
    for theta in random_thetas(np.random.default_rng(4), TARGETS):
        _, goal, ref = robot.problem(theta)
        expected, expected_labels = robot.numba(goal, ref)
        if twins(expected) or (len(expected) and robot.wrist_sin(expected).min() < WRIST_SIN):
            continue
        got, got_labels = robot.c(Precision.FLOAT, goal, ref)
        for rows, labels, others, other_labels in ((expected, expected_labels, got, got_labels),
                                                   (got, got_labels, expected, expected_labels)):
            for row, label in zip(rows, labels):
                gaps = wrapped(others, row).max(axis=1)
                assert gaps.min() <= FLOAT_RAD, (theta, expected, got)
                assert other_labels[np.argmin(gaps)] == label, (theta, expected, got)
        compared += 1
    assert compared >= 0.8 * TARGETS


def twins(rows) -> bool:
    for i in range(len(rows)):
        for j in range(i):
            if wrapped(rows[i], rows[j])[[0, 1, 2, 4]].max() < TWIN_RAD:
                return True
    return False
