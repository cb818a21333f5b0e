"""Layout rules of kinematics/ that a refactoring could silently break."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np

from robot_model import IKStatus, near_singularity

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "kinematics"


def imported_modules(path: Path) -> set[str]:
    """Every module a file imports, at any depth (method-level imports too)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.add(node.module)
    return names


def test_no_kinematics_module_imports_the_lab_or_its_own_face():
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) >= 10
    for path in files:
        for name in imported_modules(path):
            assert name.split(".")[0] not in ("lab", "robot_model"), f"{path.name} imports {name}"


def test_solving_loads_no_lab_module():
    code = ("import sys, robot_model\n"
            "m = robot_model.load_robot('er50')\n"
            "assert m.ik(m.fk(m.home)).q is not None and m.ik_reason\n"
            "print(sorted(n for n in sys.modules if n == 'lab' or n.startswith('lab.')))\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def test_the_near_singularity_threshold_is_written_once():
    """Every caller asks kinematics.explain.near_singularity; none compares the threshold."""
    users = []
    for path in ROOT.rglob("*.py"):
        if ".venv" in path.parts or path.parent.name == "tests":
            continue
        if "NEAR_SINGULAR_CONDITION" in path.read_text():
            users.append(path.relative_to(ROOT).as_posix())
    assert sorted(users) == ["kinematics/explain.py", "robot_model.py"]  # the rule, its face


def test_the_rule_agrees_with_the_ik_status(er50):
    rng = np.random.default_rng(3)
    q = rng.uniform(er50.limits[:, 0], er50.limits[:, 1], size=(40, er50.n))
    q[:5, 4] = 0.01  # wrist singular
    for row in q:
        result = er50.ik(er50.fk(row), row)
        assert result.status.has_solution
        nearness = near_singularity(er50, result.q)
        assert (result.status is IKStatus.NEAR_SINGULAR) == nearness.near
        assert result.singularities == nearness.names
