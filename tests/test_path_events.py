"""Events on the path (issue 22, item 4): triggers, stitch welds and a schedule change that
blends, planned at samples and executed by the engine without stopping.

Distances are checked against the arc length of the planned samples' TCP through the
toolbox's fkine (not the planner's path): an event at distance d is at the first sample at
or after d. A move's path runs from the sample before its first (where it leaves the
previous move) to its last (docs/weld-programs.md).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_program_execution import SampledPort, drive

from motion.stopping import rest_index
from programs.cell import load_cell
from programs.execution import ExecutionState, ProgramExecution, RecordingIO, RunStatus
from programs.plan import plan_program
from programs.resolve import resolve
from programs.resume import rest_of_program
from programs.runner import VirtualClock, run_program
from programs.syntax import ProgramError, parse_program
from units import pose_to_operator

TOLERANCE_M = 1e-6  # fkine's arc length against the planner's, summed over the samples


def pose(model, dx=0.0, dy=0.0, dz=0.0) -> str:
    xyz, rpy = pose_to_operator(model.fk(model.home))
    return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz,
                                                  *rpy)) + "]"


def planned(model, text):
    program = resolve(parse_program(text, "p.weld"), "p.weld", model, load_cell())
    plan = plan_program(model, program, model.home)
    assert plan.ok, plan.message
    return program, plan


def arc_length(model, q) -> np.ndarray:
    """(N,) [m] along the TCP of joints q, through the toolbox's fkine."""
    tcp = np.array([model.robot.fkine(row).t for row in q])
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tcp, axis=0), axis=1))])


def assert_first_at_or_after(s, k, target, start=0):
    assert s[k] >= target - TOLERANCE_M, (k, s[k], target)
    assert k == start or s[k - 1] < target + TOLERANCE_M, (k, s[k - 1], target)


def span(lines, line):
    own = np.flatnonzero(lines == line)
    return max(int(own[0]) - 1, 0), int(own[-1])


# A blended MoveL into a quarter circle of radius 40 mm (its centre 40 mm along x).
CHAIN = ("movel p={p1} zone=10\n"
         "movec via={via} to={p2} zone=fine\n")


def chain_text(model, before_line="", before_arc=""):
    r = 40.0
    return CHAIN.replace("movel", before_line + "movel").replace(
        "movec", before_arc + "movec").format(
        p1=pose(model, 0, 60), p2=pose(model, r, 60 + r),
        via=pose(model, r - r * np.cos(np.pi / 4), 60 + r * np.sin(np.pi / 4)))


def test_triggers_set_their_outputs_within_one_sample_of_their_distances(er50):
    text = f"speed 100\nmovel p={pose(er50, 0, -40)}\n" + chain_text(
        er50,
        before_line="trigger at=12.5 do=a value=1\ntrigger at=7.25 do=a value=0 from=end\n"
                    "trigger at=40 do=b value=1\n",
        before_arc="trigger at=3 do=c value=1\ntrigger at=20 do=c value=0 from=end\n")
    program, plan = planned(er50, text)
    motion = plan.motions[1]
    assert set(motion.lines) == {6, 9}  # one blended motion, no stop between the moves
    s = arc_length(er50, motion.trajectory.q)
    wanted = {(3, "a", 1): (6, 12.5, False), (4, "a", 0): (6, 7.25, True),
              (5, "b", 1): (6, 40.0, False), (7, "c", 1): (9, 3.0, False),
              (8, "c", 0): (9, 20.0, True)}
    got = {(e.event.line, e.event.name, e.event.value): e for e in motion.events}
    assert set(got) == set(wanted)
    for key, (move_line, at_mm, from_end) in wanted.items():
        start, end = span(motion.lines, move_line)
        target = s[end] - at_mm / 1000 if from_end else s[start] + at_mm / 1000
        assert_first_at_or_after(s, got[key].sample, target, start)
        length = (s[end] - s[start]) * 1000
        assert got[key].path_m * 1000 == pytest.approx(length - at_mm if from_end else at_mm,
                                                       abs=1e-3)
    # Executed on the virtual clock: each at its sample's time, in sample order.
    result = run_program(plan, er50, None, RecordingIO(), program=program)
    assert result.ok, result.message
    on_path = [e for e in result.events if e.path_mm is not None]
    assert [(e.line, e.name, e.value) for e in on_path] == [
        (e.event.line, e.event.name, e.event.value) for e in motion.events]
    np.testing.assert_allclose([e.t_s for e in on_path],
                               [motion.t0_s + motion.trajectory.times[e.sample]
                                for e in motion.events], atol=1e-9)


@pytest.mark.parametrize("text, line, column, found", [
    ("trigger at=30 do=a value=1\nmovel p={a}\n", 1, 9, "at=30 mm beyond the move's path"),
    ("trigger at=5 do=a value=1\nmovej p={a}\n", 1, 1, "a trigger whose next move is a movej"),
    ("movel p={a}\ntrigger at=5 do=a value=1\n", 2, 1, "a trigger that no move follows"),
    ("trigger at=5 do=a value=1 from=middle\nmovel p={a}\n", 1, 32, "'middle'"),
    ("arc on\nstitch weld=5\nmovel p={a}\narc off\n", 2, 14, "no gap= in stitch"),
    ("stitch off gap=3\n", 1, 12, "gap= after stitch off"),
    ("stitch weld=0 gap=3\n", 1, 13, "'0'"),
    ("arc on\nstitch weld=5 gap=-3\nmovel p={a}\narc off\n", 2, 19, "'-3'"),
    ("trigger at=-5 do=a value=1\nmovel p={a}\n", 1, 12, "'-5'"),
    ("trigger at=5 do=a value=1 from=end\ntrigger at=20.5 do=b value=1 from=end\n"
     "movel p={a}\n", 2, 9, "at=20.5 mm beyond the move's path of 20.000 mm (line 3)"),
    # the arc's own name is no signal (on ROS it is /io/arc, an Int32)
    ("trigger at=5 do=arc value=1\nmovel p={a}\n", 1, 17, "'arc', the arc's own signal"),
    ("trigger at=5 do=1x value=1\nmovel p={a}\n", 1, 17, "'1x'"),
    ("set do=arc value=1\n", 1, 8, "'arc', the arc's own signal"),
    ("waitdi di=arc value=1\n", 1, 11, "'arc', the arc's own signal"),
])
def test_a_trigger_or_stitch_that_cannot_be_is_an_error_at_its_line(er50, text, line, column,
                                                                   found):
    text = text.format(a=pose(er50, 0, 20))  # a move of 20 mm
    with pytest.raises(ProgramError) as caught:
        planned(er50, text)
    assert (caught.value.line, caught.value.column) == (line, column), str(caught.value)
    assert found in caught.value.found
    assert str(caught.value).startswith(f"p.weld:{line}:{column}: ")  # one line naming it
    assert "\n" not in str(caught.value)


def test_a_stitch_switches_the_arc_along_a_blended_chain_within_one_sample(er50):
    weld, gap = 15.0, 7.5
    text = (f"speed 100\nmovel p={pose(er50, 0, -40)}\narc on schedule=2\n"
            "stitch weld=15 gap=7.5\n" + chain_text(er50) + "stitch off\narc off\n")
    _, plan = planned(er50, text)
    motion = plan.motions[1]
    s = arc_length(er50, motion.trajectory.q)
    edges = [n * (weld + gap) + w for n in range(20) for w in (weld, 0.0) if n or w]
    edges = [e / 1000 for e in sorted(edges) if e / 1000 < s[-1] - TOLERANCE_M]
    arcs = [e for e in motion.events if e.event.kind.value == "arc"]
    assert [e.event.value for e in arcs] == [0, 2] * (len(edges) // 2) + [0] * (len(edges) % 2)
    for event, target in zip(arcs, edges, strict=True):
        assert_first_at_or_after(s, event.sample, target)
    assert len(edges) >= 6  # the pattern goes on across the blend into the arc


def test_a_schedule_change_between_blended_moves_blends_at_the_corner(er50):
    a, b, c = pose(er50, 0, -40), pose(er50, 0, 20), pose(er50, 60, 20)
    text = (f"speed 100\nmovel p={a}\narc on schedule=1\nmovel p={b} zone=10\n"
            f"arc on schedule=2\nmovel p={c}\narc off\n")
    program, plan = planned(er50, text)
    assert plan.schedule_stops == ()
    motion = plan.motions[1]
    assert set(motion.lines) == {4, 6}  # one motion through the corner
    (change,) = motion.events
    assert (change.event.line, change.event.value) == (5, 2)
    assert change.sample == int(np.flatnonzero(motion.lines == 6)[0])  # the zone's start
    tcp = np.array([er50.robot.fkine(row).t for row in motion.trajectory.q])
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) * plan.rate_hz
    around = speed[change.sample - 20:change.sample + 20]
    assert around.min() > 0.5 * 0.1  # no stop at the corner (half of 100 mm/s at least)
    io = RecordingIO()
    result = run_program(plan, er50, None, io, program=program)
    assert [(e.kind, e.value) for e in result.events] == [("arc", 1), ("arc", 2), ("arc", 0)]


def test_a_motion_slowed_for_t1_keeps_its_events_at_their_distances(er50):
    from motion.speed_cap import OperatingMode
    from programs.plan import capped_motion

    to = pose(er50, 0, 150)
    _, plan = planned(er50, f"speed 600\ntrigger at=70 do=x value=1\nmovel p={to}\n")
    capped = capped_motion(er50, plan.motions[0], OperatingMode.T1)
    assert len(capped.trajectory.q) > 1.3 * len(plan.motions[0].trajectory.q)  # slowed down
    (event,) = capped.events
    assert_first_at_or_after(arc_length(er50, capped.trajectory.q), event.sample, 0.070)


class PathPort(SampledPort):
    """:class:`SampledPort` that tells the engine of each plan sample delivered."""

    hook = None

    def move(self, label, plan, lines, on_end, on_sample=None) -> None:
        self.hook = on_sample
        super().move(label, plan, lines, on_end)

    def _deliver(self, q) -> None:
        super()._deliver(q)
        run = self._run
        if self.hook is not None and run is not None:  # while it slows down too, as
            # outputs/base.py does: the index of the path's sample it has reached
            self.hook(run["k"] - 1 if run["stopping"] is None
                      else rest_index(run["trajectory"], run["s"]))


def engine_run(model, text, pause_when, at_once=True):
    """The run of ``text`` paused once ``pause_when(engine)`` holds at a delivered sample,
    resumed after a few ticks; (result, the outputs seen while held)."""
    program = resolve(parse_program(text, "p.weld"), "p.weld", model, load_cell())
    plan = plan_program(model, program, model.home)
    assert plan.ok, plan.message
    clock = VirtualClock()
    port = PathPort(model, model.home, clock, at_once)

    def replan(program, point, q, fine):
        return plan_program(model, rest_of_program(program, point, fine), q,
                            from_line=point.line)

    io = RecordingIO()
    engine = ProgramExecution(plan, model, port, io, clock=clock, program=program,
                              replan=replan)
    seen = {"paused": 0, "held": []}

    def on_sample(count):
        if not seen["paused"] and engine.state is ExecutionState.RUNNING and pause_when(engine):
            seen["paused"] = 1
            engine.pause()

    def on_tick():
        if engine.state is ExecutionState.PAUSED:
            seen["held"].append((dict(io.outputs), io.arc))
            if len(seen["held"]) == 3:
                engine.resume()

    port.on_sample = on_sample
    return drive(engine, port, clock, on_tick), seen["held"]


@pytest.mark.parametrize("at_once", [True, False])
def test_a_pause_past_a_trigger_resumes_with_the_state_of_its_re_strike_point(er50, at_once):
    """Paused 4 mm past a trigger with the arc burning: the resume goes on from 20 mm
    behind (restart=20), before the trigger, so the output is what the program has there
    (0, undone) and the trigger sets it again at its own distance on the rest."""
    a, b = pose(er50, 0, -100), pose(er50, 0, 100)
    text = (f"speed 100\nmovel p={a}\narc on schedule=2 restart=20\n"
            f"trigger at=50 do=x value=1\nmovel p={b}\narc off\n")
    count = {"n": 0}

    def past_the_trigger(engine):
        count["n"] += engine.io.outputs.get("x") == 1
        return count["n"] == 4  # 4 samples of 1 mm after the one that set it

    result, held = engine_run(er50, text, past_the_trigger, at_once)
    assert result.status is RunStatus.COMPLETED, result.message
    assert held and all(arc == 0 for _, arc in held)
    after = [(e.kind, e.value, e.path_mm) for e in result.events][2:]
    # the arc out at the pause; x undone at the resume point; struck again; x again at 50 mm
    assert after == [("arc", 0, None), ("set", 0, None), ("arc", 2, None), ("set", 1, 50.0),
                     ("arc", 0, None)]
    assert len(result.pauses) == 1


@pytest.mark.parametrize("at_once", [True, False])
def test_a_trigger_passed_while_a_pause_decelerates_is_set_at_the_resume(er50, at_once):
    """Paused as the trigger's sample is delivered: nothing fires while it slows down and
    holds; the output is set once, at the resume, as the program has it at that point."""
    a, b = pose(er50, 0, -100), pose(er50, 0, 100)
    text = f"speed 250\nmovel p={a}\ntrigger at=100 do=x value=1\nmovel p={b}\n"
    program, plan = planned(er50, text)
    motion = plan.motions[1]
    (trigger,) = motion.events
    delivered = {"k": 0}

    def before_the_trigger(engine):
        moving = engine._moving
        if moving is None or 4 not in moving.lines:
            return False
        delivered["k"] += 1
        return delivered["k"] == trigger.sample + 1  # as the trigger's sample is delivered

    result, held = engine_run(er50, text, before_the_trigger, at_once)
    assert result.status is RunStatus.COMPLETED, result.message
    assert held and all("x" not in outputs for outputs, _ in held)
    sets = [e for e in result.events if e.kind == "set"]
    assert [(e.name, e.value, e.path_mm) for e in sets] == [("x", 1, None)]  # at the resume
    assert sets[0].t_s >= result.pauses[0].t_s + result.pauses[0].held_s - 1e-9


def test_run_lists_the_path_events_in_its_summary_and_its_export(er50, capsys, tmp_path):
    from test_cli_program import run_json

    program, export = tmp_path / "p.weld", tmp_path / "p.csv"
    program.write_text(f"speed 100\ntrigger at=20 do=clamp value=1\nmovel p={pose(er50, 0, 50)}"
                       "\nset do=clamp value=0\n")
    code, summary, err = run_json(capsys, "run", str(program), "--export", str(export))
    assert code == 0, err
    assert summary["events"][0] == {"t_s": summary["events"][0]["t_s"], "line": 2,
                                    "kind": "set", "name": "clamp", "value": 1, "path_mm": 20.0}
    assert "path_mm" not in summary["events"][1]  # a set between motions
    notes = [line for line in export.read_text().splitlines() if line.startswith("#")]
    assert notes == [f"# event t_s={summary['events'][0]['t_s']:.6f} line=2 kind=set "
                     "name=clamp value=1 path_mm=20.000",
                     f"# event t_s={summary['events'][1]['t_s']:.6f} line=4 kind=set "
                     "name=clamp value=0"]
    assert len(np.loadtxt(export, delimiter=",", skiprows=1)) > 50  # readers skip the notes


@pytest.mark.parametrize("at_once", [True, False])
def test_a_pause_in_a_stitch_s_gap_resumes_without_striking_and_keeps_the_pattern(er50,
                                                                                  at_once):
    """Paused 10 mm into a 30 mm gap: held with the arc out, the resume strikes nothing (the
    program has the arc off there) and the pattern goes on at its own distances."""
    a, b = pose(er50, 0, -100), pose(er50, 0, 100)
    text = (f"speed 100\nmovel p={a}\narc on schedule=2\nstitch weld=10 gap=30\n"
            f"movel p={b}\nstitch off\narc off\n")
    count = {"n": 0}

    def in_the_gap(engine):
        count["n"] += engine.arc == 0 and engine._moving is not None and engine.line == 5
        return count["n"] == 10  # 10 samples of 1 mm into the first gap

    result, held = engine_run(er50, text, in_the_gap, at_once)
    assert result.status is RunStatus.COMPLETED, result.message
    assert held and all(arc == 0 for _, arc in held)
    pause = result.pauses[0]
    after = [(e.value, e.path_mm) for e in result.events
             if e.kind == "arc" and e.t_s >= pause.t_s + pause.held_s - 1e-9]
    edges = [(2 if k % 2 == 0 else 0, float(40 * (k // 2 + 1) + 10 * (k % 2)))
             for k in range(9)]  # on at 40, off at 50, on at 80, ... (200 mm)
    assert [v for v, _ in after] == [v for v, _ in edges] + [0] and after[-1][1] is None
    assert [d for _, d in after[:-1]] == pytest.approx([d for _, d in edges], abs=1e-9)


def test_a_stop_in_a_stitch_s_weld_puts_the_arc_out_and_fires_nothing_after_it(er50):
    """Stopped 5 mm into the second weld of a stitch, a trigger 30 mm ahead: the arc goes out
    at the request, nothing on the path fires while the robot decelerates (the port still
    reports the samples it reaches, as an output does), the run ends stopped with it out."""
    a, b = pose(er50, 0, -100), pose(er50, 0, 100)
    text = (f"speed 100\nmovel p={a}\narc on schedule=3\nstitch weld=10 gap=10\n"
            f"trigger at=55 do=x value=1\nmovel p={b}\nstitch off\narc off\n")
    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, load_cell())
    plan = plan_program(er50, program, er50.home)
    assert plan.ok, plan.message
    clock = VirtualClock()
    port = PathPort(er50, er50.home, clock, True)
    io = RecordingIO()
    engine = ProgramExecution(plan, er50, port, io, clock=clock, program=program)
    asked = {}

    def on_sample(count):
        strikes = [e for e in engine.events if e.kind == "arc" and e.value == 3]
        if not asked and len(strikes) == 2 and engine._next_path and \
                engine._moving.events[engine._next_path - 1].path_m >= 0.020:
            # 5 samples of 1 mm into the second weld (20..30 mm)
            asked.setdefault("n", 0)
        if "n" in asked and "t_s" not in asked:
            asked["n"] += 1
            if asked["n"] == 5:
                asked["t_s"] = clock() - engine.t0
                engine.stop()

    port.on_sample = on_sample
    result = drive(engine, port, clock)
    assert result.status is RunStatus.STOPPED, result.message
    assert io.arc == 0 and "x" not in io.outputs
    after = [(e.kind, e.value, e.path_mm) for e in result.events if e.t_s >= asked["t_s"]]
    assert after == [("arc", 0, None)]  # out at the request, then nothing
    on_path = [(e.value, e.path_mm) for e in result.events if e.path_mm is not None]
    assert [v for v, _ in on_path] == [0, 3]  # struck by 'arc on' (line 3), out, in again
    assert [d for _, d in on_path] == pytest.approx([10.0, 20.0], abs=1e-9)
    stopped_mm = 1000 * arc_length(er50, port.delivered)[-1] - 100.0  # from the move's start
    assert 25.0 < stopped_mm < 55.0  # it came to rest short of the trigger


@pytest.mark.parametrize("weave", ["weave shape=zigzag width=6 length=5",
                                   "weave shape=sine width=4 freq=2"])
def test_a_trigger_on_a_woven_move_is_at_its_distance_along_the_seam(er50, weave):
    """Distances are along the programmed path, the weave's offset left out: on a straight
    MoveL the TCP's coordinate along the seam (fkine's TCP projected on A -> B), whose
    woven arc length is longer."""
    a_xyz = np.array(er50.robot.fkine(er50.home).t) + [0.0, -0.040, 0.0]
    text = (f"speed 50\nmovel p={pose(er50, 0, -40)}\n{weave}\n"
            f"trigger at=37.5 do=x value=1\ntrigger at=12 do=x value=0 from=end\n"
            f"movel p={pose(er50, 0, 60)}\nweave off\n")
    _, plan = planned(er50, text)
    motion = plan.motions[1]
    tcp = np.array([er50.robot.fkine(q).t for q in motion.trajectory.q])
    along = (tcp - a_xyz) @ np.array([0.0, 1.0, 0.0])
    assert np.all(np.diff(along) >= -1e-9) and along[-1] == pytest.approx(0.100, abs=1e-6)
    assert arc_length(er50, motion.trajectory.q)[-1] > 0.101  # the weave's way is longer
    on, off = motion.events
    assert_first_at_or_after(along, on.sample, 0.0375)
    assert_first_at_or_after(along, off.sample, 0.088)


def loop_text(model, passes: int) -> str:
    """``passes`` times along the same 60 mm seam, a trigger 10 mm further along each time."""
    return (f"speed 100\ntarget P = {pose(model, 0, -30)}\n"
            f"for i from 1 to {passes}\n"
            "  movel p=P\n"
            "  trigger at=10*i do=a value=1\n"
            "  movel p=offs(P, 0, 60, 0)\n"
            "  set do=a value=0\n"
            "endfor\n")


def test_a_trigger_in_a_loop_takes_its_pass_s_distance(er50):
    program, plan = planned(er50, loop_text(er50, 3))
    seams = [m for m in plan.motions if m.events]
    assert [e.path_m * 1000 for m in seams for e in m.events] == pytest.approx([10, 20, 30])
    for motion, at_m in zip(seams, (0.010, 0.020, 0.030), strict=True):
        (event,) = motion.events
        s = arc_length(er50, motion.trajectory.q)
        assert_first_at_or_after(s, event.sample, at_m)
        assert program.structure.listing_line(event.event.line) == 5  # the trigger's line
    result = run_program(plan, er50, None, RecordingIO(), program=program)
    assert [(e.name, e.value, e.path_mm) for e in result.events] == [
        ("a", v, d) for n in (10.0, 20.0, 30.0) for v, d in ((1, n), (0, None))]


def test_a_trigger_beyond_its_move_in_a_loop_names_its_line_and_pass(er50):
    with pytest.raises(ProgramError) as caught:
        planned(er50, loop_text(er50, 7))  # the 7th pass: 70 mm along a 60 mm move
    message = str(caught.value)
    assert message.startswith("p.weld:5:11: found at=70 mm beyond the move's path of 60.000 mm "
                              "(line 6 (i=7))"), message
    assert message.endswith("(i=7)") and "\n" not in message
