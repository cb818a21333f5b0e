"""What the GUI tab and the CLI show: summary(), manipulability_slice() and ``main.py derive``."""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from lab_testing import SESSION_CACHE, SESSION_CACHE_HOME, derivation, model, random_configurations

import main
from lab import FactorRole, fast_jacobian, manipulability_slice, summary


@pytest.mark.parametrize("name", ["leg", "er50", "puma_dh"])
def test_summary_strings_are_the_jacobian(name):
    m = model(name)
    lab = summary(m, SESSION_CACHE)
    symbols = sp.symbols(f"q1:{m.n + 1}", real=True)
    jacobian = sp.lambdify(symbols, sp.Matrix(lab.jacobian).applyfunc(
        lambda text: sp.sympify(text, locals={str(s): s for s in symbols})), "numpy")
    for q in random_configurations(4, m.n, 10):
        assert np.abs(np.array(jacobian(*q), float) - m.jacobian(q)).max() <= 1e-12
    assert [name for _, name in lab.symbols] == list(m.joint_names)
    assert lab.det_factors and lab.singularities
    assert lab.jacobian_latex.startswith("\\left[")


def test_arm_slice_is_the_manipulability_over_j2_and_j3():
    m = model("er50")
    q_now = np.deg2rad([10, -40, 150, 20, 50, 0])
    grid = manipulability_slice(m, q_now, resolution=21, cache=SESSION_CACHE)
    assert grid.values.shape == (21, 21) and grid.unit == "rad"
    assert (grid.x[0], grid.x[-1]) == tuple(m.limits[1]) and (grid.y[0], grid.y[-1]) == tuple(
        m.limits[2])
    assert grid.current == (q_now[1], q_now[2])
    assert grid.current_value == pytest.approx(m.manipulability(q_now), rel=1e-9)
    for i, j in [(0, 0), (5, 17), (20, 20), (13, 2)]:
        q = q_now.copy()
        q[1], q[2] = grid.x[j], grid.y[i]
        assert grid.values[i, j] == pytest.approx(m.manipulability(q), rel=1e-9, abs=1e-15)


def test_arm_slice_dips_on_the_stretched_elbow():
    m = model("er50")
    grid = manipulability_slice(m, m.home, resolution=331, cache=SESSION_CACHE)
    stretched = np.deg2rad(next(c.angles_deg[0] for c in derivation("er50").analysis.conditions
                                if c.meaning.startswith("elbow stretched")))
    row = np.argmin(np.abs(grid.y - stretched))
    assert abs(grid.y[row] - stretched) < np.deg2rad(0.3)
    assert np.nanmax(grid.values[row]) < 0.02 * np.nanmax(grid.values)


def test_leg_slice_is_over_the_sagittal_plane():
    m = model("leg")
    grid = manipulability_slice(m, m.home, resolution=41, cache=SESSION_CACHE)
    foot = m.fk(m.home)[:3, 3]
    assert grid.unit == "m" and (grid.x_label, grid.y_label) == ("x", "z")
    assert grid.current == (foot[0], foot[2])
    assert grid.current_value == pytest.approx(m.manipulability(m.home), rel=1e-9)
    assert np.isnan(grid.values[0, 0])  # a corner beyond reach
    reachable = np.argwhere(np.isfinite(grid.values))
    assert len(reachable) > 50
    for i, j in reachable[:: max(1, len(reachable) // 10)]:
        target = np.array([grid.x[j], foot[1], grid.y[i]])
        result = m.ik(target, m.home)
        assert result.status.has_solution
        assert grid.values[i, j] == pytest.approx(m.manipulability(result.q), rel=1e-9,
                                                  abs=1e-15)


@pytest.fixture
def session_cache_env(monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(SESSION_CACHE_HOME))


def test_derive_json(session_cache_env, capsys):
    assert main.main(["derive", "--robot", "er50", "--json", "--latex"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert len(payload["jacobian"]) == 6 and all(len(row) == 6 for row in payload["jacobian"])
    assert all(isinstance(entry, str) for row in payload["jacobian"] for entry in row)
    assert payload["det_factors"][-1] == "sin(q5)"
    kinds = {entry["kind"] for entry in payload["singularities"]}
    assert kinds == {role.value for role in (FactorRole.WRIST, FactorRole.ELBOW,
                                             FactorRole.SHOULDER)}
    assert all({"condition", "meaning"} <= set(entry) for entry in payload["singularities"])
    assert payload["latex"].startswith("\\left[")


def test_derive_text_and_c(session_cache_env, capsys, tmp_path):
    assert main.main(["derive", "--robot", "leg", "--c", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    assert "J[vx, q2] = " in out and "knee straight" in out
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["leg.c", "leg.h"]


def test_derive_unknown_robot_is_one_line_and_exit_2(session_cache_env, capsys):
    assert main.main(["derive", "--robot", "no_such_robot"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown robot") and err.count("\n") == 1


def test_derive_into_a_file_instead_of_a_directory_is_exit_2(session_cache_env, capsys, tmp_path):
    blocker = tmp_path / "taken"
    blocker.write_text("")
    assert main.main(["derive", "--robot", "leg", "--c", str(blocker)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: cannot write the C source into") and err.count("\n") == 1


def test_model_can_switch_to_the_generated_jacobian():
    from robot_model import load_robot

    model = load_robot("er50")
    q = np.deg2rad([10, -40, 160, 20, 50, -30])
    toolbox = model.jacobian(q)
    model.use_jacobian(fast_jacobian(model, SESSION_CACHE))
    np.testing.assert_allclose(model.jacobian(q), toolbox, atol=1e-12)
    assert model.condition_number(q) == pytest.approx(np.linalg.cond(toolbox), rel=1e-9)
