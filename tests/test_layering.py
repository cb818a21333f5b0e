"""The layers import one way (docs/architecture.md, "Layout"): read every import statement,
method-level ones included, of the planner and the kinematics packages and of the
operator-input package."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# package -> top-level modules it must never import (its own face, and every layer above it)
FORBIDDEN = {
    "kinematics": {"robot_model", "trajectory_planner", "motion", "programs", "cli", "er50_gui",
                   "monitor", "main"},
    "motion": {"trajectory_planner", "programs", "cli", "er50_gui", "monitor", "main"},
    "programs": {"cli", "er50_gui", "monitor", "main"},
}


def imported_modules(source: Path) -> list[tuple[int, str]]:
    """Every absolute module name an ``import`` or ``from ... import`` names, with its line."""
    found = []
    for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"), str(source))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
            # ``from motion import foot_steps`` names a module too
            found += [(node.lineno, f"{node.module}.{alias.name}") for alias in node.names]
    return found


def test_the_reader_sees_method_level_and_from_imports(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text("import os\ndef f():\n    from trajectory_planner import plan_path\n"
                      "    from motion import movej\n", encoding="utf-8")
    names = {name for _, name in imported_modules(sample)}
    assert {"os", "trajectory_planner", "trajectory_planner.plan_path", "motion",
            "motion.movej"} <= names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_module_imports_its_face_or_a_layer_above(package):
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, f"no sources under {package}/"
    wrong = [f"{path.relative_to(ROOT)}:{line} imports {name}"
             for path in files for line, name in imported_modules(path)
             if name.split(".")[0] in FORBIDDEN[package]]
    assert not wrong, "\n".join(wrong)


def test_the_moved_operator_inputs_live_in_programs_only():
    for name in ("weld_path", "foot_steps", "pose_store", "trajectory_csv", "trajectory_plot"):
        assert (ROOT / "programs" / f"{name}.py").is_file()
        assert not (ROOT / "motion" / f"{name}.py").exists()
