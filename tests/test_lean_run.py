"""The CLI's program and motion commands build their model as the window does (numpy FK, a
closed form's IK in its C export: cli.common.load_motion_robot): a ``run --output none``
child imports no toolbox (seconds per subprocess in the suite), and the joints planned are
the toolbox model's to 1e-12 rad."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from cli_run import ROOT

import robot_model
from cli.common import load_motion_robot
from kinematics.model import RobotModel
from kinematics.spec import load_spec
from main import main

TOOLBOX = ("roboticstoolbox", "spatialmath")
FILLET = str(ROOT / "config" / "programs" / "fillet.weld")  # a weave, a MoveL, a MoveC

_CHILD = r"""
import contextlib, io, json, sys
sys.path.insert(0, sys.argv[1])
import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main.main(json.loads(sys.argv[2]))
print(json.dumps({"code": code, "modules": sorted({m.split(".")[0] for m in sys.modules})}))
"""


def test_a_run_with_no_output_imports_no_toolbox():
    argv = ["run", FILLET, "--output", "none", "--json"]
    done = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT), json.dumps(argv)],
                          capture_output=True, text=True, cwd=ROOT, timeout=180)
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["code"] == 0
    assert not set(report["modules"]) & set(TOOLBOX), sorted(set(report["modules"]) &
                                                             set(TOOLBOX))


def exported(argv, tmp_path, name) -> np.ndarray:
    """The joints [deg] of the command's --export, every row."""
    path = tmp_path / f"{name}.csv"
    assert main([*argv, "--export", str(path)]) == 0
    rows = [line.split(",") for line in path.read_text().splitlines()
            if line and not line.startswith("#")][1:]
    return np.array(rows, dtype=float)


@pytest.mark.parametrize("argv", [
    ["run", FILLET, "--output", "none"],
    ["step", "--robot", "leg", "--length", "100", "--height", "40", "--duration", "1"],
], ids=["fillet", "leg step"])
def test_the_lean_model_plans_the_toolbox_models_joints(argv, tmp_path, monkeypatch, capsys):
    """The same command with the toolbox's FK and Jacobians (RobotModel's default) planned
    the same samples: the CSV's 9 decimals of a degree (1.7e-11 rad) agree."""
    lean = exported(argv, tmp_path, "lean")
    made = []

    def with_the_toolbox(name, toolbox=True, *, ik_in_c=False):
        made.append(RobotModel(load_spec(name), toolbox=True))
        return made[-1]

    monkeypatch.setattr(robot_model, "load_robot", with_the_toolbox)
    with_toolbox = exported(argv, tmp_path, "toolbox")
    capsys.readouterr()
    assert made and made[0].__dict__.get("ets") is not None  # its FK was the toolbox's
    assert lean.shape == with_toolbox.shape and len(lean) > 100
    np.testing.assert_allclose(lean, with_toolbox, rtol=0, atol=2e-9)  # [deg]


@pytest.mark.parametrize(("robot", "toolbox_fk"), [("er50", False), ("leg", False),
                                                   ("panda", True)])
def test_only_a_robot_without_a_closed_form_keeps_the_toolbox(robot, toolbox_fk):
    """The Panda's numeric IK iterates to a tolerance: FK's roundoff would move its joints."""
    model = load_motion_robot(robot)
    assert ("ets" in model.__dict__) is toolbox_fk  # RobotModel(toolbox=True) builds it
    assert (model._c_library is not None) is not toolbox_fk
