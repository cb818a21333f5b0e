"""A paused weld goes on from the programmed seam: the weave's offset left out, the arc struck
again ``restart`` mm back along the seam from where it went out, a MoveC kept on its circle.

The run is in-process on the none output in real time (the runner shared by ``run`` and the
window); what it delivered is read through the Robotics Toolbox's FK.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from programs.plan import plan_program
from programs.resolve import resolve
from programs.syntax import parse_program
from units import pose_to_operator

WAIT_S = 60.0


def weld_text(er50, seam: str, restart: str = "") -> str:
    xyz, rpy = pose_to_operator(er50.fk(er50.home))

    def pose(dx=0.0, dy=0.0, dz=0.0):
        return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz,
                                                      *rpy)) + "]"

    return (f"speed 40\narc on schedule=2{restart}\n"
            "weave shape=zigzag width=6 freq=2\n"
            + seam.format(a=pose(0, 120), via=pose(-35.1, 84.9), b=pose(-120, 0))
            + "\nweave off\narc off\n")


def paused_run(er50, text, pause_after: int):
    """Run, pause after ``pause_after`` samples, resume at once: (result, samples delivered,
    the rest of the program as replanned)."""
    from outputs.none_output import NoneOutput
    from programs.cell import load_cell
    from programs.resume import rest_of_program
    from programs.run_control import RunControl
    from programs.runner import RecordingIO, run_program

    steps = resolve(parse_program(text, "seam.weld"), "seam.weld", er50, load_cell())
    plan = plan_program(er50, steps, er50.home)
    assert plan.ok, plan.message
    # pace fast: paused at a sample's count, resumed once held: the samples delivered and
    # the replanned rest are the same at any wall-clock pace
    output, control, io, sent = NoneOutput(er50, pace="fast"), RunControl(), RecordingIO(), []
    output.open(start_q=er50.home)
    rests = []

    def on_sample(line, q):
        sent.append(q.copy())
        if len(sent) == pause_after:
            control.request_pause()

    def replan(steps, point, q, fine=False):
        rest = plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)
        rests.append((point, rest))
        return rest

    done = {}
    worker = threading.Thread(target=lambda: done.update(result=run_program(
        plan, er50, output, io, control=control, program=steps, replan=replan,
        on_sample=on_sample)))
    worker.start()
    deadline = time.monotonic() + WAIT_S
    while not control.paused and time.monotonic() < deadline:
        time.sleep(0.01)
    assert control.paused
    paused_at = len(sent)
    control.request_resume()
    worker.join(WAIT_S)
    output.close()
    return done["result"], np.array(sent), paused_at, rests, plan


@pytest.fixture(scope="module")
def toolbox(er50):
    from robot_model import load_robot

    return load_robot("er50")


def tcp(model, q) -> np.ndarray:
    return np.array([np.asarray(model.robot.fkine(row).A)[:3, 3] for row in q])


def test_a_weaving_movel_resumes_from_the_seam_with_the_overlap(er50, toolbox):
    """Paused mid-seam (the torch 3 mm off the seam at the weave's edge at most): the regain
    goes back onto the seam's centre line, 5 mm (the default restart) behind where the arc
    went out, the arc is struck there, and the weave fades in again from the seam."""
    text = weld_text(er50, "movel p={a}")
    result, sent, paused_at, rests, plan = paused_run(er50, text, 150)
    assert result.ok, result.message
    assert [e.value for e in result.events if e.kind == "arc"] == [2, 0, 2, 0]
    (point, rest), = rests
    seam_start = er50.fk(er50.home)[:3, 3]
    seam_end = plan.motions[0].centre[-1]
    direction = (seam_end - seam_start) / np.linalg.norm(seam_end - seam_start)

    def along(p):
        return (p - seam_start) @ direction

    def across(p):
        rel = p - seam_start
        return np.linalg.norm(rel - np.outer(rel @ direction, direction), axis=-1)

    positions = tcp(toolbox, sent)
    arc_off = positions[paused_at - 1]  # the arc went out at the sample the pause was asked
    resume_at = point.stop_pose[:3, 3]
    assert across(resume_at[None])[0] <= 1e-8  # on the centre line
    assert along(arc_off) - along(resume_at) == pytest.approx(5e-3, abs=1e-4)
    # the rest starts there, on the seam, and the weave grows from zero
    first = rest.motions[0]
    np.testing.assert_allclose(first.trajectory.tcp[0], resume_at, atol=1e-6)
    offsets = across(first.trajectory.tcp[:20])
    assert offsets[0] <= 1e-8 and offsets[1:].max() > 0 and offsets.max() < 3e-3


def test_a_weaving_movec_stays_on_its_circle_after_a_pause(er50):
    text = weld_text(er50, "movec via={via} to={b}", restart=" restart=0")
    result, sent, paused_at, rests, plan = paused_run(er50, text, 150)
    assert result.ok, result.message
    (point, rest), = rests
    centre_line = plan.motions[0].centre
    start, via, end = centre_line[0], centre_line[len(centre_line) // 2], centre_line[-1]
    a, b = via - start, end - start
    normal = np.cross(a, b) / np.linalg.norm(np.cross(a, b))
    # the circle through the three points
    matrix = np.array([a, b, normal])
    rhs = np.array([a @ (start + via) / 2, b @ (start + end) / 2, normal @ start])
    centre = np.linalg.solve(matrix, rhs)
    radius = np.linalg.norm(start - centre)

    def off_circle(points):
        rel = points - centre
        planar = rel - np.outer(rel @ normal, normal)
        return np.abs(np.linalg.norm(planar, axis=1) - radius) + np.abs(rel @ normal)

    assert off_circle(point.stop_pose[None, :3, 3])[0] <= 1e-6  # restart=0: where it went out
    rest_centre = rest.motions[0].centre
    assert off_circle(rest_centre).max() <= 1e-5  # the rest of the arc, not 2 mm inside it


def test_the_restart_overlap_never_goes_back_past_the_lines_start(er50):
    text = weld_text(er50, "movel p={a}", restart=" restart=100")
    result, sent, paused_at, rests, plan = paused_run(er50, text, 60)
    assert result.ok, result.message
    (point, _), = rests
    np.testing.assert_allclose(point.stop_pose[:3, 3], plan.motions[0].centre[0], atol=1e-9)


@pytest.mark.parametrize("line, found", [
    ("arc off restart=5", "restart= with arc off"),
    ("arc on restart=101", "'101'"),
    ("arc on restart=-1", "'-1'"),
])
def test_restart_is_checked(line, found):
    from programs.syntax import ProgramError

    with pytest.raises(ProgramError, match="allowed") as refused:
        parse_program(line, "p.weld")
    assert found in str(refused.value)
