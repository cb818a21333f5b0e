"""The symbolic FK and Jacobian against the toolbox model and against finite differences.

Robots: the shipped leg (MDH, rotated base, tool offset) and ER50 (MDH), the
ER50 on a tilted base with an angled tool, and a Puma 560 in standard DH with
base and tool, so both conventions and both fixed transforms are exercised.

Tolerances: symbolic vs toolbox is exact arithmetic on both sides, so only
rounding separates them (1e-12). Central differences with step h have
truncation error h^2/6 * |d^3 f/dq^3| <= h^2/6 * (sum of link lengths, < 3 m)
= 5e-11 at h = 1e-5, plus rounding eps * |f| / h = 7e-11: the 1e-9 bound holds
with a margin of about 8.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from lab_testing import derivation, model

from lab.symbolic import derive_kinematics, exact_angle, exact_number

ROBOTS = ["leg", "er50", "er50_base_tool", "puma_dh"]
EXACT_TOL = 1e-12
FD_STEP = 1e-5
FD_TOL = 1e-9


def configurations(n: int):
    angle = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)
    return st.lists(angle, min_size=n, max_size=n).map(np.array)


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    d = derivation(request.param)
    return model(request.param), d, sp.lambdify(d.q, d.fk, "numpy"), \
        sp.lambdify(d.q, d.jacobian, "numpy")


def central_difference_jacobian(m, q) -> np.ndarray:
    """(6, n): position by central differences, rotation by vee((dR/dq) R^T)."""
    rotation = m.fk(q)[:3, :3]
    columns = []
    for i in range(m.n):
        step = np.zeros(m.n)
        step[i] = FD_STEP
        plus, minus = m.fk(q + step), m.fk(q - step)
        linear = (plus[:3, 3] - minus[:3, 3]) / (2 * FD_STEP)
        spin = (plus[:3, :3] - minus[:3, :3]) / (2 * FD_STEP) @ rotation.T
        angular = np.array([spin[2, 1] - spin[1, 2], spin[0, 2] - spin[2, 0],
                            spin[1, 0] - spin[0, 1]]) / 2
        columns.append(np.concatenate([linear, angular]))
    return np.array(columns).T


@settings(derandomize=True, max_examples=40, deadline=None)
@given(data=st.data())
def test_symbolic_fk_equals_model_fk(robot, data):
    m, _, fk, _ = robot
    q = data.draw(configurations(m.n))
    assert np.abs(np.array(fk(*q), float) - m.fk(q)).max() <= EXACT_TOL


@settings(derandomize=True, max_examples=40, deadline=None)
@given(data=st.data())
def test_symbolic_jacobian_equals_jacob0(robot, data):
    m, _, _, jacobian = robot
    q = data.draw(configurations(m.n))
    assert np.abs(np.array(jacobian(*q), float) - m.jacobian(q)).max() <= EXACT_TOL


@settings(derandomize=True, max_examples=40, deadline=None)
@given(data=st.data())
def test_symbolic_jacobian_equals_central_differences_of_fk(robot, data):
    m, _, _, jacobian = robot
    q = data.draw(configurations(m.n))
    error = np.abs(np.array(jacobian(*q), float) - central_difference_jacobian(m, q)).max()
    assert error <= FD_TOL


def test_the_finite_difference_reference_can_fail():
    """A Jacobian with one column swapped is caught by the same comparison."""
    m = model("er50")
    q = np.deg2rad([10, -40, 120, 30, 50, -20])
    wrong = m.jacobian(q)[:, [1, 0, 2, 3, 4, 5]]
    assert np.abs(wrong - central_difference_jacobian(m, q)).max() > 1e-2


@settings(derandomize=True, max_examples=30, deadline=None)
@given(data=st.data())
def test_generated_functions_equal_jacob0(robot, data):
    m, d, _, _ = robot
    q = data.draw(configurations(m.n))
    assert np.abs(d.jacobian_function(q) - m.jacobian(q)).max() <= EXACT_TOL
    batch = d.batch_jacobian_function(np.stack([q, -q, q / 2]))
    expected = np.stack([m.jacobian(q), m.jacobian(-q), m.jacobian(q / 2)])
    assert batch.shape == (3, 6, m.n)
    assert np.abs(batch - expected).max() <= EXACT_TOL


def test_shipped_robots_simplify_fully_and_show_parallel_axes():
    d = derivation("er50")
    assert d.fully_simplified
    text = str(d.jacobian)
    assert "sin(q2 + q3)" in text and "cos(q2 + q3)" in text  # J2 parallel to J3


def test_a_zero_budget_stops_simplification_and_stays_exact():
    m = model("leg")
    kin = derive_kinematics(m.spec, budget_s=0.0)
    assert not kin.fully_simplified
    jacobian = sp.lambdify(kin.q, kin.jacobian, "numpy")
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, (20, m.n)):
        assert np.abs(np.array(jacobian(*q), float) - m.jacobian(q)).max() <= EXACT_TOL


@pytest.mark.parametrize(("value", "expected"), [
    (6.123233995736766e-17, 0), (-1.0, -1), (0.7071067811865476, sp.sqrt(2) / 2),
    (-0.8660254037844386, -sp.sqrt(3) / 2), (0.603, sp.Rational(603, 1000)),
])
def test_exact_numbers(value, expected):
    assert exact_number(value) == expected


def test_exact_angles():
    assert exact_angle(math.radians(-90)) == -sp.pi / 2
    assert exact_angle(math.radians(45)) == sp.pi / 4
    assert exact_angle(0.1234) == sp.Rational("0.1234")
