"""``run --from-line N`` with a modal weave: the approach to line N never weaves, the weave
starts where line N starts (issue 22, "What was seen" 6).

The run goes through ``main`` (the none output, ``--export``); the exported joints are read
through the Robotics Toolbox's fkine.
"""

import csv
import json

import numpy as np
import pytest

from main import main
from units import pose_to_operator

WIDTH_MM = 6.0


def _tcp_mm(er50, path) -> np.ndarray:
    with open(path, newline="") as handle:
        rows = [row for row in csv.reader(handle) if row and not row[0].startswith("#")]
    q = np.radians(np.array(rows[1:], float)[:, 1:])
    return np.array([er50.robot.fkine(row).t for row in q]) * 1000.0


def test_from_line_approaches_the_line_start_unwoven_then_weaves_along_it(er50, tmp_path,
                                                                          capsys):
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    home = np.asarray(xyz, float)
    a, c, d = home + [0, 40, 0], home + [40, 40, 0], home + [40, 0, 0]

    def pose(p):
        return "[" + ", ".join(f"{v:.4f}" for v in (*p, *rpy)) + "]"

    program = tmp_path / "seam.weld"
    program.write_text(f"speed 20\nmovel p={pose(a)}\n"
                       f"weave shape=zigzag width={WIDTH_MM:g} length=5\n"
                       f"movel p={pose(c)}\nmovel p={pose(d)}\nweave off\n")
    export = tmp_path / "run.csv"
    code = main(["run", str(program), "--from-line", "5", "--export", str(export), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["status"] == "completed"
    tcp = _tcp_mm(er50, export)
    # Line 5 runs from c to d: the robot starts at home, so it first goes to c, the line's
    # programmed start (line 4's point), and reaches it exactly.
    gap = np.linalg.norm(tcp - c, axis=1)
    assert gap.min() < 0.01, f"never at line 5's start: {gap.min():.3f} mm from it"
    k = int(np.argmax(gap < 0.01))
    # The weave's lateral direction on line 5: tool z x travel (docs/weld-programs.md).
    travel = (d - c) / np.linalg.norm(d - c)
    tool_z = er50.fk(er50.home)[:3, 2]
    lateral = np.cross(tool_z, travel)
    lateral /= np.linalg.norm(lateral)
    # Before c: no weave. A weave reverses the lateral velocity twice a cycle (16 times in
    # the 40 mm to c); a motion without one, a joint move's curve, at most twice.
    sideways = np.diff(tcp[:k + 1] @ lateral)
    moving = sideways[np.abs(sideways) > 1e-6]
    assert np.count_nonzero(np.diff(np.sign(moving))) <= 2
    # From c on: woven along c -> d, the full width clear of the fades (half a cycle each).
    rel = tcp[k:] - c
    along = rel @ travel
    middle = (along > 5) & (along < 35)
    across = rel[middle] @ lateral
    assert across.max() - across.min() == pytest.approx(WIDTH_MM, rel=0.01)
    assert np.abs(along).max() <= 40.0 + 1e-3
