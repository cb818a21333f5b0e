"""The factored determinant and its solved zero sets, checked on the numeric model.

What is proven here:
* the factorisation is the determinant: ``det J_task(q) = constant * prod f_i(q)^m_i``
  against numpy's det of the toolbox Jacobian at random configurations;
* every stated zero set is singular: on points solved from the stated
  solution, the model's condition number exceeds 1e8 (it is about 1e16);
* nothing else is: ``cond <= sigma_max^n / |det|`` holds (a theorem, since
  ``|det| = prod sigma_i >= sigma_min * sigma_max^(n-1)``), so with the
  factorisation above the condition number is finite wherever no factor
  vanishes; and where every factor is at least 10 % of its largest value over
  the joint space, it stays below 1000 (measured maxima: 49 leg, 153 ER50,
  289 Puma);
* the roots and words agree with geometry derived by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from lab_testing import derivation, model, random_configurations

from lab.singularities import FactorRole

ROBOTS = ["leg", "er50", "er50_base_tool", "puma_dh"]
SINGULAR_CONDITION = 1e8
FAR_FRACTION = 0.1
FAR_CONDITION_BOUND = 1e3


def factor_functions(d):
    return [(sp.lambdify(d.q, f.expr, "numpy"), f.multiplicity) for f in d.analysis.factors]


@pytest.mark.parametrize("name", ROBOTS)
def test_factorisation_equals_the_determinant(name):
    m, d = model(name), derivation(name)
    constant = float(d.analysis.constant)
    factors = factor_functions(d)
    for q in random_configurations(1, m.n, 50):
        expected = np.linalg.det(m.task_jacobian(q))
        product = constant * math.prod(f(*q) ** k for f, k in factors)
        assert product == pytest.approx(expected, rel=1e-9, abs=1e-14)


@pytest.mark.parametrize(("name", "roles"), [
    ("leg", {FactorRole.ELBOW, FactorRole.SHOULDER}),
    ("er50", {FactorRole.ELBOW, FactorRole.SHOULDER, FactorRole.WRIST}),
    ("er50_base_tool", {FactorRole.ELBOW, FactorRole.SHOULDER, FactorRole.WRIST}),
    ("puma_dh", {FactorRole.ELBOW, FactorRole.SHOULDER, FactorRole.WRIST}),
])
def test_every_factor_is_named(name, roles):
    analysis = derivation(name).analysis
    assert {f.role for f in analysis.factors} == roles
    assert all(f.solution is not None for f in analysis.factors)
    assert all(c.meaning and c.condition.endswith("= 0") for c in analysis.conditions)


def zero_set_points(m, factor, count=10, seed=2):
    rng = np.random.default_rng(seed)
    points = []
    while len(points) < count:
        q = rng.uniform(-np.pi, np.pi, m.n)
        others = {s: q[i] for i, s in enumerate(sp.symbols(f"q1:{m.n + 1}", real=True))
                  if i != factor.solution.joint}
        for angle in factor.solution.angles(others):
            point = q.copy()
            point[factor.solution.joint] = angle
            points.append(point)
    return points


@pytest.mark.parametrize("name", ROBOTS)
def test_condition_number_blows_up_on_every_stated_zero_set(name):
    m, d = model(name), derivation(name)
    for factor in d.analysis.factors:
        f = sp.lambdify(d.q, factor.expr, "numpy")
        scale = max(abs(f(*q)) for q in random_configurations(4, m.n, 200))
        for q in zero_set_points(m, factor):
            assert abs(f(*q)) < 1e-12 * scale
            assert m.condition_number(q) > SINGULAR_CONDITION, (factor.expr, q)


@pytest.mark.parametrize("name", ROBOTS)
def test_condition_number_is_bounded_away_from_the_zero_sets(name):
    m, d = model(name), derivation(name)
    factors = factor_functions(d)
    samples = random_configurations(5, m.n, 1500)
    values = np.array([[abs(f(*q)) for f, _ in factors] for q in samples])
    fraction = (values / values.max(axis=0)).min(axis=1)
    constant = abs(float(d.analysis.constant))
    for q, row, share in zip(samples, values, fraction):
        jacobian = m.task_jacobian(q)
        sigma_max = np.linalg.svd(jacobian, compute_uv=False)[0]
        det = constant * math.prod(v**k for v, (_, k) in zip(row, factors))
        condition = m.condition_number(q)
        assert condition <= sigma_max**m.n / det * (1 + 1e-6)
        if share >= FAR_FRACTION:
            assert condition < FAR_CONDITION_BOUND


def test_er50_elbow_wrist_and_shoulder():
    """Stretched at 90 + atan(0.160 / 1.004) deg: the forearm's wrist-centre vector in
    frame 3 is (a3, -d4, 0) = (-0.160, -1.004, 0), at atan2(-1.004, -0.160) =
    -99.055 deg from x3; it lines up with the upper arm (x2) when theta3 cancels that."""
    conditions = derivation("er50").analysis.conditions
    elbow = {c.meaning.split(" (")[0]: c.angles_deg for c in conditions
             if c.role is FactorRole.ELBOW}
    stretched = 90 + math.degrees(math.atan(0.160 / 1.004))
    assert elbow["elbow stretched"] == pytest.approx((stretched,), abs=1e-4)
    assert elbow["elbow folded"] == pytest.approx((stretched - 180,), abs=1e-4)
    (wrist,) = [c for c in conditions if c.role is FactorRole.WRIST]
    assert wrist.condition == "sin(q5) = 0"
    assert wrist.angles_deg == (0.0, 180.0)
    assert "(joint_5 at 0 or 180 deg)" in wrist.meaning
    # The example in SingularCondition's docstring is this robot's.
    assert wrist.solution.startswith(
        "q5 = 0.0000 deg (+ k*360; inside joint_5's range -115..115 deg)")
    (shoulder,) = [c for c in conditions if c.role is FactorRole.SHOULDER]
    assert "on the joint_1 axis" in shoulder.meaning
    assert "inside joint_3's range" in [c for c in conditions
                                        if c.meaning.startswith("elbow stretched")][0].solution


def test_er50_shoulder_zero_set_puts_the_wrist_centre_on_the_first_axis():
    """The ER50's J1 axis is the world z axis (identity base, a0 = alpha0 = 0 in its file)."""
    m, d = model("er50"), derivation("er50")
    (factor,) = [f for f in d.analysis.factors if f.role is FactorRole.SHOULDER]
    for q in zero_set_points(m, factor):
        assert np.linalg.norm(m.placed_point(q)[:2]) < 1e-9


def test_leg_knee_and_hip_roll_axis():
    """Thigh and shank lie along x of the knee frame: straight at q3 = 0, folded at 180;
    equal lengths put the folded foot at the hip, on the hip-roll axis."""
    conditions = derivation("leg").analysis.conditions
    by_angle = {c.angles_deg: c for c in conditions if c.role is FactorRole.ELBOW}
    assert by_angle[(0.0,)].meaning.startswith("knee straight")
    assert by_angle[(180.0,)].meaning.startswith("knee fully folded")
    assert "hip_roll axis" in by_angle[(180.0,)].meaning
    (shoulder,) = [c for c in conditions if c.role is FactorRole.SHOULDER]
    assert "foot is on the hip_roll axis" in shoulder.meaning


def test_puma_shoulder_is_the_offset_plane_not_the_axis():
    """With the 0.150 m shoulder offset the wrist centre never reaches the J1 axis;
    the singular set is the plane through that axis along J2's axis."""
    (shoulder,) = [c for c in derivation("puma_dh").analysis.conditions
                   if c.role is FactorRole.SHOULDER]
    assert "in the plane through the j1 axis" in shoulder.meaning


def test_the_wrist_meaning_follows_the_joint_offset():
    """theta5 = q5 + 90 deg: the J4 and J6 axes align where sin(theta5) = 0, q5 = +-90 deg."""
    conditions = derivation("er50_j5_offset").analysis.conditions
    (wrist,) = [c for c in conditions if c.role is FactorRole.WRIST]
    assert sorted(wrist.angles_deg) == [-90.0, 90.0]
    assert "(joint_5 at -90 or 90 deg)" in wrist.meaning
    assert "0 or 180" not in wrist.meaning
