"""``run --from-line N`` with a modal weave: the approach to line N never weaves, the weave
starts where line N starts (issue 22, "What was seen" 6).

The run goes through ``main`` (the none output, ``--export``); the exported joints are read
through the Robotics Toolbox's fkine.
"""

import csv
import json
import threading
import time

import numpy as np
import pytest

from main import main
from programs.cell import load_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.resume import rest_of_program, starting_at
from programs.syntax import parse_program
from units import pose_to_operator

WIDTH_MM = 6.0


def _tcp_mm(er50, path) -> np.ndarray:
    with open(path, newline="") as handle:
        rows = [row for row in csv.reader(handle) if row and not row[0].startswith("#")]
    q = np.radians(np.array(rows[1:], float)[:, 1:])
    return np.array([er50.robot.fkine(row).t for row in q]) * 1000.0


def seam(er50):
    """A program whose lines 4 and 5 weave (a -> c -> d), and its points [mm]."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    home = np.asarray(xyz, float)
    a, c, d = home + [0, 40, 0], home + [40, 40, 0], home + [40, 0, 0]

    def pose(p):
        return "[" + ", ".join(f"{v:.4f}" for v in (*p, *rpy)) + "]"

    return (f"speed 20\nmovel p={pose(a)}\nweave shape=zigzag width={WIDTH_MM:g} length=5\n"
            f"movel p={pose(c)}\nmovel p={pose(d)}\nweave off\n"), c, d


def check_approach_then_weave(er50, tcp, c, d):
    """TCP samples [mm]: they reach c, unwoven before it, woven from it along c -> d."""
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


def test_from_line_approaches_the_line_start_unwoven_then_weaves_along_it(er50, tmp_path,
                                                                          capsys):
    text, c, d = seam(er50)
    program = tmp_path / "seam.weld"
    program.write_text(text)
    export = tmp_path / "run.csv"
    code = main(["run", str(program), "--from-line", "5", "--export", str(export), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["status"] == "completed"
    check_approach_then_weave(er50, _tcp_mm(er50, export), c, d)


def test_a_pause_in_the_approach_resumes_with_the_approach(er50):
    """Paused while it approaches line 5's start: the rest goes on from the approach's line
    (line 4, whose point it goes to), again unwoven, then weaves along line 5."""
    from outputs.none_output import NoneOutput
    from programs.run_control import RunControl
    from programs.runner import RecordingIO, run_program

    text, c, d = seam(er50)
    program = starting_at(resolve(parse_program(text, "seam.weld"), "seam.weld", er50,
                                  load_cell()), 5)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    # pace fast: paused at a sample's count, resumed once held: the same samples at any
    # wall-clock pace
    output, control, sent, rests = NoneOutput(er50, pace="fast"), RunControl(), [], []
    output.open(start_q=er50.home)

    def on_sample(line, q):
        sent.append(q.copy())
        if len(sent) == 60:  # 0.6 s into the 2.8 s approach
            control.request_pause()

    def replan(steps, point, q, fine=False):
        rests.append(point.line)
        return plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)

    done = {}
    worker = threading.Thread(target=lambda: done.update(result=run_program(
        plan, er50, output, RecordingIO(), control=control, program=program, replan=replan,
        on_sample=on_sample)))
    worker.start()
    deadline = time.monotonic() + 60.0
    while not control.paused and time.monotonic() < deadline:
        time.sleep(0.01)
    assert control.paused
    control.request_resume()
    worker.join(60.0)
    output.close()
    assert done["result"].ok, done["result"].message
    assert rests == [4]
    tcp = np.array([er50.robot.fkine(q).t for q in sent]) * 1000.0
    check_approach_then_weave(er50, tcp, c, d)
