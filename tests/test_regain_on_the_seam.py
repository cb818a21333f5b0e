"""A tracked weld paused and resumed goes on from the corrected path, on the real seam.

On the sim over tests/seam_runs.py's bent seam (the programmed line along +y at
x = 1500 mm, the seam bent +5 mm in x at 75 mm along it): paused 45 mm along, where
the correction is about 3 mm, the regain ends on the seam ``restart`` mm back along
the corrected path, the re-strike is there, and the tracker goes on from the
correction it had there, never stepping (its bounds: ``TrackingLimits``). Errors are
measured on the joints delivered, by the model's FK, against the scene's root line.
A correction that cannot be trusted any more (the seam lost at the pause, the robot
jogged while paused) is left: the regain goes to the programmed path, said so.
A work object shifted by a search: the regain goes to the shifted path.
"""

from __future__ import annotations

import numpy as np
import pytest
from seam_runs import START_MM, seam_scene

from motion.seam_tracking import TrackingLimits
from outputs.pybullet.sim_output import SimOutput
from programs.cell import parse_cell
from programs.plan import plan_program
from programs.resolve import resolve
from programs.resume import rest_of_program
from programs.run_control import RunControl
from programs.runner import RecordingIO, run_program
from programs.syntax import parse_program

ORIENTATION = "180, 0, 90"  # the torch straight down, its x along +y
CELL = {"sensors": {"laser": {"noise_mm": 0.1, "latency_ms": 30, "seed": 3}}}
GOAL_M = 0.5e-3  # the tracking goal
PERIOD_S = 0.01  # 100 Hz
LIMITS = TrackingLimits()  # the correction's bounds (track on says no others)
X0, Z0 = START_MM[0] / 1000, START_MM[2] / 1000  # the programmed line's x and z [m]


def program_text(length_mm=90):
    x, y, z = START_MM
    return (f"movej p=[{x:g}, {y:g}, {z:g}, {ORIENTATION}] speed=50%\n"
            "track on sensor=laser max_mm=8\n"
            "arc on\n"
            f"movel p=[{x:g}, {y + length_mm:g}, {z:g}, {ORIENTATION}] speed=30\n"
            "arc off\n"
            "track off\n")


def paused_run(er50, pause_at: int, gap_mm=None, while_paused=None, output_class=SimOutput,
               regain_pause_at: int | None = None):
    """The program run on the sim, paused once ``pause_at`` samples of the weld (line 4) were
    delivered, resumed at once (after ``while_paused(output)``): (result, said, samples
    (line, q) delivered, the index of the first one after the pause, the trackers' logs:
    the paused stream's and the resumed one's; None in the window's child process,
    ``output_class`` ProcessOutput). ``regain_pause_at``: paused again after that many
    samples of the regain, resumed at once."""
    cell = parse_cell(CELL, "cell")
    program = resolve(parse_program(program_text(), "seam.weld"), "seam.weld", er50, cell)
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    # the flange is the TCP: its wrist stands in the groove's plates, so no collision checks
    scene = seam_scene(gap_mm=gap_mm)
    # in this process at pace fast (test_sim_pace: the sensor's latency and noise count in
    # stream time): the pauses are asked at a sample's count and the resumes once the pause
    # is said, so where it rested, what it regained and the tracker's log are the same at
    # any wall-clock pace. The window's child stays in real time: it streams on its own
    # while the pause crosses the pipe, and at pace fast it would be far past the sample
    # the pause was asked at (the 5 mm back from the arc-off then measured from elsewhere).
    output = SimOutput(er50, scene=scene, check_collisions=False, pace="fast") \
        if output_class is SimOutput else output_class("sim", er50, scene=scene,
                                                       check_collisions=False)
    control, samples, said, marks = RunControl(), [], [], {}

    def on_sample(line, q):
        samples.append((line, np.array(q)))
        if sum(1 for ln, _ in samples if ln == 4) == pause_at and "asked" not in marks:
            marks["asked"] = True
            control.request_pause()
        regained = sum(1 for ln, _ in samples if ln == -1)
        if regained == regain_pause_at and "again" not in marks:
            marks["again"] = True
            control.request_pause()

    def say(text):
        said.append(text)
        if text.startswith("The path was not regained"):
            control.request_resume()
        if text.startswith("Paused"):
            marks["paused"] = len(samples)
            marks["tracking"] = output.tracking
            marks["paused_log"] = list(getattr(output.tracking, "log", []))
            if while_paused is not None:
                while_paused(output)
                marks["paused"] = len(samples)
            control.request_resume()

    def replan(steps, point, q, fine=False):
        return plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)

    try:
        output.open(start_q=plan.start_q)
        result = run_program(plan, er50, output, RecordingIO(), program=program,
                             sensors=cell.sensors, control=control, replan=replan,
                             on_sample=on_sample, say=say)
    finally:
        output.close()
    assert "paused" in marks, said
    return (result, said, samples, marks["paused"], marks["paused_log"],
            list(getattr(marks["tracking"], "log", [])))


def tcp(er50, samples):
    return np.array([er50.fk(q)[:3, 3] for _, q in samples])


def off_seam(points):
    truth = seam_scene().seams[0]
    return np.array([np.linalg.norm(truth.root_nearest(p)[0] - p) for p in points])


@pytest.fixture(scope="module")
def resumed(er50):
    return paused_run(er50, 150)  # 45 mm along at 30 mm/s


def test_the_regain_ends_on_the_seam_and_the_weld_stays_on_it(er50, resumed):
    check_on_the_seam(er50, *resumed[:4])


def test_in_the_windows_child_process_the_same(er50):
    """The window's output (a ProcessOutput, the SeamCorrection in its child) through the
    same engine and resume."""
    from outputs.process_output import ProcessOutput

    check_on_the_seam(er50, *paused_run(er50, 150, output_class=ProcessOutput)[:4])


def check_on_the_seam(er50, result, said, samples, at):
    assert result.status.value == "completed", result.message
    assert len(result.pauses) == 1
    positions = tcp(er50, samples)
    rest = positions[at - 1]
    assert 2e-3 < rest[0] - X0 < 4e-3  # rested on the corrected path, ~3 mm off the line
    regain = [i for i in range(at, len(samples)) if samples[i][0] == -1]
    assert regain, "no regain"
    end = positions[regain[-1]]
    assert off_seam([end])[0] < GOAL_M  # the regain ends on the seam
    assert end[0] - X0 > 2e-3  # not on the programmed line
    # 5 mm (the default restart) back along the seam from where the arc went out
    assert rest[1] - end[1] == pytest.approx(5e-3, abs=1.0e-3)
    after = positions[at:]
    assert off_seam(after).max() < GOAL_M, off_seam(after).max()  # the regain, the rest
    assert [e.value for e in result.events if e.kind == "arc"] == [1, 0, 1, 0]
    assert any(text.startswith("Resuming") and "corrected" in text for text in said), said


def test_a_pause_during_the_regain_regains_the_same_corrected_point(er50):
    result, said, samples, at, _, _ = paused_run(er50, 150, regain_pause_at=8)
    assert any(text.startswith("The path was not regained") for text in said), said
    resumes = [text for text in said if text.startswith("Resuming")]
    assert len(resumes) == 2 and all("corrected path" in text for text in resumes), said
    check_on_the_seam(er50, result, said, samples, at)


def test_the_correction_goes_on_across_the_pause_without_a_step(er50, resumed):
    result, _, samples, at, paused_log, resumed_log = resumed
    positions = tcp(er50, samples)
    regain_end = max(i for i in range(at, len(samples)) if samples[i][0] == -1)
    # the TCP's offset from the programmed line (along y) is the correction, x and z
    offset = positions[regain_end:, [0, 2]] - [X0, Z0]
    steps = np.linalg.norm(np.diff(offset, axis=0), axis=1)
    accel = np.linalg.norm(np.diff(offset, 2, axis=0), axis=1)
    noise = 2e-6  # the joints' rounding through FK, and the seam's 0.1 mm noise filtered
    assert steps.max() <= LIMITS.max_speed * PERIOD_S + noise
    assert accel.max() <= LIMITS.max_accel * PERIOD_S ** 2 + noise
    # the tracker's own log: the resumed stream starts from the paused one's correction
    # at the restart point, at rest, never from zero
    first = resumed_log[0][1]
    assert np.linalg.norm(first.correction) > 2e-3
    assert np.linalg.norm(first.velocity) <= LIMITS.max_accel * PERIOD_S + 1e-12
    held = paused_log[-1][1].correction
    assert np.linalg.norm(first.correction - held) < 0.6e-3  # 5 mm back on the bend


def test_the_seam_lost_at_the_pause_regains_the_programmed_path_and_says_so(er50):
    # the groove missing from 40 mm: the sensor (30 mm ahead) lost it at 10 mm; paused at
    # 24 mm while bridging, the correction is not trusted
    result, said, samples, at, _, _ = paused_run(er50, 80, gap_mm=(40, 100))
    assert any("seam was lost" in text and "programmed path" in text for text in said), said
    positions = tcp(er50, samples)
    regain = [i for i in range(at, len(samples)) if samples[i][0] == -1]
    assert abs(positions[regain[-1]][0] - X0) < 1e-6  # on the programmed line
    assert result.status.value == "stopped"  # the seam never seen again: the tracker's stop


def test_a_robot_jogged_while_paused_regains_the_programmed_path_and_says_so(er50):
    from trajectory_planner import plan_movel

    def jog(output):  # 3 mm up, as the window's jog would
        q = output.status().last_q  # where the pause holds it: the jog starts there
        goal = er50.fk(q)
        goal[2, 3] += 3e-3
        moved = plan_movel(er50, q, goal, 0.02)
        assert moved.ok, moved.message
        assert output.stream(moved.trajectory).status.value == "completed"

    result, said, samples, at, _, _ = paused_run(er50, 150, while_paused=jog)
    assert result.status.value == "completed", result.message
    assert any("moved while paused" in text and "programmed path" in text
               for text in said), said
    positions = tcp(er50, samples)
    regain = [i for i in range(at, len(samples)) if samples[i][0] == -1]
    assert abs(positions[regain[-1]][0] - X0) < 1e-6  # on the programmed line


def test_a_shifted_work_object_regains_the_shifted_path(er50):
    """``wobj table shift sx`` after a search finds the plate 3 mm further along x than
    taught; the weld along its joint paused and resumed (the CLI's run on sim, in this
    process as in cli/program_commands.py): the regain goes back onto the true joint
    (tests/touch_scenes.py's, from the scene, not the shift), 5 mm back along it, and the
    rest of the weld stays on it.

    At pace fast: the pause is asked 150 samples into the weld (1.5 s of its 3.3 s, where a
    signal 3 s after the touch used to land) and the resume once it is said, so the touch,
    the shift and the regain are the same at any wall-clock pace."""
    from touch_scenes import CELL as TOUCH_CELL
    from touch_scenes import DOWN, joint_line, plate_scene

    from programs.plan import with_collision_check
    from programs.touch import NominalTouch, SimTouch, corrected_scene, search_tool

    text = (f"robot er50\ntool torch\nwobj table\nspeed 500\n"
            f"movej p=[80, 100, 5, {DOWN}] speed=100%\n"
            f"search sx p=[80, 100, 5, {DOWN}] dir=[1, 0, 0] dist=30 speed=50\n"
            f"movel p=[80, 100, 20, {DOWN}]\nwobj table shift sx\n"
            f"movel p=[100, 20, 20, {DOWN}]\nmovel p=[100, 20, 10, {DOWN}] speed=50\n"
            f"arc on\nmovel p=[100, 120, 10, {DOWN}] speed=30\narc off\n"
            f"movel p=[100, 120, 60, {DOWN}]\n")
    weld = 12  # the arc's movel
    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, TOUCH_CELL)
    scene = plate_scene((3, 0, 0))
    output = SimOutput(er50, scene=scene, tool=search_tool(program, TOUCH_CELL), pace="fast")
    plan = with_collision_check(er50, plan_program(er50, program, er50.home), output.scene,
                                output.urdf_path)
    assert plan.ok, plan.message
    nominal = NominalTouch(er50, output.scene, output.urdf_path)
    control, samples, said, asked = RunControl(), [], [], []

    def on_sample(line, q):
        samples.append((line, np.array(q)))
        if sum(1 for ln, _ in samples if ln == weld) == 150 and not asked:
            asked.append(len(samples))
            control.request_pause()

    def say(text):  # resumed once paused
        said.append(text)
        if text.startswith("Paused"):
            control.request_resume()

    def replan(steps, point, q, fine=False):  # the CLI's: the parts where the search found them
        rest = plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)
        return with_collision_check(er50, rest, corrected_scene(scene, steps), output.urdf_path)

    try:
        output.open(start_q=plan.start_q)
        result = run_program(plan, er50, output, RecordingIO(), program=program,
                             control=control, replan=replan, touch=SimTouch(er50, output, nominal),
                             on_sample=on_sample, say=say)
    finally:
        nominal.close()
        output.close()
    assert result.status.value == "completed", result.message
    assert any(t.startswith(f"Paused at line {weld}") for t in said), said
    lines = np.array([line for line, _ in samples])
    torch = TOUCH_CELL.tools["torch"]
    tcp = np.array([(er50.fk(q) @ torch)[:3, 3] for _, q in samples])
    start_m, end_m = joint_line(plate_scene((3, 0, 0)))
    along = (end_m - start_m) / np.linalg.norm(end_m - start_m)

    def off_joint(p):
        rel = p - start_m
        return np.linalg.norm(rel - np.outer(rel @ along, along), axis=1)

    regain = np.flatnonzero(lines == -1)  # the regain's samples
    assert len(regain) and np.all(lines[regain[0] - 1] == weld), "not paused in the weld"
    rested, regained = tcp[regain[0] - 1], tcp[regain[-1]]
    resumed = np.flatnonzero(lines[regain[-1]:] == weld) + regain[-1]
    assert off_joint(regained[None])[0] < 0.2e-3  # on the real joint, not the taught one
    np.testing.assert_allclose(tcp[resumed[0]], regained, atol=1e-5)  # the rest from there
    back = (rested - regained) @ along
    assert 4e-3 < back < 8e-3, back  # the re-strike overlap (5 mm) back along it
    assert off_joint(tcp[resumed]).max() < 0.2e-3
    (pause,) = result.pauses
    assert pause.regain_mm > 4.0


def test_the_restart_overlap_is_walked_back_along_the_corrected_path(er50):
    """paused_in_motion with a made-up tracking state, by hand: along a MoveL in +y at
    constant speed, a correction growing in x as m * (y - y0) makes the corrected path a
    straight line of direction (m, 1, 0) / sqrt(1 + m^2); 5 mm back along it from the
    arc-off sample is dy = 5 / sqrt(1 + m^2) back in y, the correction m * (y - y0)
    there, and the point's pose on the programmed path that position less the correction."""
    from motion.seam_tracking import SeamTracker, TrackStatus
    from outputs.tracking import TrackedPause
    from programs.resume import paused_in_motion

    text = program_text(length_mm=90)
    program = resolve(parse_program(text, "seam.weld"), "seam.weld", er50,
                      parse_cell(CELL, "cell"))
    plan = plan_program(er50, program, er50.home)
    item = next(m for m in plan.motions if m.centre is not None)
    y0, m = item.centre[0, 1], 0.1
    offsets = np.zeros_like(item.centre)
    offsets[:, 0] = m * (item.centre[:, 1] - y0)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(item.centre, axis=0),
                                                        axis=1))])
    state = TrackedPause(SeamTracker(0.03, PERIOD_S), offsets, s, TrackStatus.TRACKING, "")
    k = 150  # at 30 mm/s, past the acceleration
    q = item.trajectory.q[k + 10]
    point = paused_in_motion(er50, program, item, k + 10, q, arc_off=(k, 5e-3),
                             tracked=state)
    y = item.centre[k, 1] - 5e-3 / np.sqrt(1 + m * m)
    expected = np.array([X0 + m * (y - y0), y, Z0])
    np.testing.assert_allclose(point.stop_pose[:3, 3], expected, atol=1e-9)
    regain = point.tracked
    np.testing.assert_allclose(regain.correction, [m * (y - y0), 0, 0], atol=1e-9)
    np.testing.assert_allclose(regain.nominal_pose[:3, 3], [X0, y, Z0], atol=1e-9)
    assert regain.s_m == pytest.approx(y - y0, abs=1e-9)
    np.testing.assert_allclose(regain.nominal_pose[:3, :3], point.stop_pose[:3, :3])
    # not trusted (bridging): the programmed path, with the reason
    bridging = TrackedPause(state.tracker, offsets, s, TrackStatus.BRIDGING, "Bridging.")
    point = paused_in_motion(er50, program, item, k + 10, q, arc_off=(k, 5e-3),
                             tracked=bridging)
    assert point.tracked is None and "seam was lost" in point.untracked
    assert point.stop_pose[0, 3] == pytest.approx(X0, abs=1e-9)
