"""The program engine (programs.execution) by itself, on a port that delivers samples on a
virtual clock: random programs, paused, resumed and stopped at random samples.

Two ports carry the motions, as the two front ends do: one ends a motion inside ``move()``
(the CLI's, which streams in the calling thread; pauses come as it streams), one ends it
at a later poll (the window's, whose runner streams in a worker). Whatever the port, the
engine must give the same run; and whatever the pause, the torch is out while the robot
holds, nothing the joints cannot do is delivered, and the program still ends where it was
written to.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motion.stopping import StopKind, deceleration, rest_index, stopping_samples
from programs.execution import (
    EndStatus,
    ExecutionState,
    MotionEnd,
    ProgramExecution,
    RecordingIO,
    RunStatus,
)
from programs.plan import plan_program
from programs.resolve import resolve
from programs.resume import rest_of_program
from programs.runner import VirtualClock
from programs.syntax import parse_program
from units import pose_to_operator

# Consecutive samples may differ by the joints' speed and acceleration limits times this
# (the planner and the stop keep within the limits; the share covers float rounding).
LIMIT_MARGIN = 1.02


class SampledPort:
    """A motion advances ``per_tick`` samples a :meth:`tick` (at once inside ``move()`` when
    ``at_once``), each one period on the clock; a halt plays the stopping samples of
    :mod:`motion.stopping`, as an output does. ``on_sample(count)`` hears every delivery."""

    def __init__(self, model, q, clock, at_once: bool, per_tick: int = 9):
        self.model, self.clock, self.at_once, self.per_tick = model, clock, at_once, per_tick
        self.delivered = [np.array(q, dtype=float)]
        self.on_sample = lambda count: None
        self._run = None
        self.moves = 0

    def move(self, label, plan, lines, on_end) -> None:
        result = plan()
        if not result.ok:
            on_end(MotionEnd(EndStatus.REJECTED, result.message))
            return
        trajectory = result.trajectory
        np.testing.assert_allclose(trajectory.q[0], self.delivered[-1], atol=1e-9)
        self.moves += 1
        self._run = {"trajectory": trajectory, "k": 0, "on_end": on_end, "stopping": None,
                     "s": None}
        while self.at_once and self._run is not None:
            self.tick()

    def tick(self) -> None:
        for _ in range(self.per_tick):
            run = self._run
            if run is None:
                return
            trajectory = run["trajectory"]
            if run["stopping"] is not None:
                sample = next(run["stopping"], None)
                if sample is None:
                    self._end(EndStatus.STOPPED, rest_index(trajectory, run["s"]))
                    return
                run["s"] = sample.path_time_s
                self._deliver(sample.q)
            elif run["k"] == len(trajectory.q):
                self._end(EndStatus.COMPLETED, len(trajectory.q) - 1)
                return
            else:
                run["s"] = float(trajectory.times[run["k"]])
                run["k"] += 1
                self._deliver(trajectory.q[run["k"] - 1])

    def _deliver(self, q) -> None:
        self.delivered.append(np.array(q, dtype=float))
        self.clock.sleep(1.0 / 100.0)
        self.on_sample(len(self.delivered))

    def _end(self, status, index) -> None:
        on_end, self._run = self._run["on_end"], None
        on_end(MotionEnd(status, status.value, index))

    def halt(self, kind: StopKind) -> None:
        run = self._run
        if run is None or run["stopping"] is not None:
            return
        run["stopping"] = stopping_samples(run["trajectory"], max(run["k"] - 1, 0),
                                           deceleration(self.model, kind))

    def stop_at_touch(self) -> None:
        self.halt(StopKind.STOP)

    def samples_passed(self) -> int:
        return 0 if self._run is None else self._run["k"]

    def position(self) -> np.ndarray:
        return self.delivered[-1].copy()

    def compute(self, label, work, on_done) -> bool:
        on_done(work())
        return True


def program_text(model, draw) -> str:
    """A random weld program around the home pose: moves with zones, welded runs, I/O, waits."""
    xyz, rpy = pose_to_operator(model.fk(model.home))
    lines = [f"speed {draw(st.sampled_from([60, 120, 250]))}"]
    if draw(st.booleans()):  # the cell's torch: its TCP is not the robot file's
        lines.append("tool torch")
    arc = False
    for _ in range(draw(st.integers(2, 5))):
        if draw(st.booleans()):
            lines.append(f"zone {draw(st.sampled_from(['fine', '5', '20']))}")
        dx, dy, dz = (draw(st.integers(-80, 80)) for _ in range(3))
        pose = ", ".join(f"{v:.3f}" for v in (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz, *rpy))
        lines.append(f"movel p=[{pose}]")
        choice = draw(st.sampled_from(["none", "arc", "set", "wait"]))
        if choice == "arc":
            arc = not arc
            lines.append("arc on schedule=2" if arc else "arc off")
        elif choice == "set":
            lines.append(f"set do=clamp value={draw(st.integers(0, 1))}")
        elif choice == "wait":
            lines.append("wait 0.2")
    if arc:
        lines.append("arc off")
    return "\n".join(lines) + "\n"


def engine_for(model, text, port, clock, io=None):
    from programs.cell import load_cell

    program = resolve(parse_program(text, "p.weld"), "p.weld", model, load_cell())
    plan = plan_program(model, program, model.home)
    assert plan.ok, plan.message

    def replan(program, point, q, fine):
        return plan_program(model, rest_of_program(program, point, fine), q,
                            from_line=point.line)

    return program, ProgramExecution(plan, model, port, io or RecordingIO(), clock=clock,
                                     program=program, replan=replan)


def drive(engine, port, clock, on_tick=lambda: None, ticks=100_000):
    for _ in range(ticks):
        engine.poll()
        if engine.ended:
            return engine.result
        on_tick()
        port.tick()
        wake = engine.wake_in()
        if wake is not None and port.samples_passed() == 0:
            clock.sleep(min(wake, 0.01))
    raise AssertionError(f"the run never ended ({engine.state})")


def assert_within_limits(model, delivered):
    """Every joint's speed and acceleration within its limits, the robot holding after the
    last sample (as a real one does: the last sample repeated)."""
    q = np.array([*delivered, delivered[-1], delivered[-1]])
    period = 0.01
    step = np.abs(np.diff(q, axis=0))
    assert np.all(step <= model.max_speed * period * LIMIT_MARGIN + 1e-12), \
        np.max(step / (model.max_speed * period))
    share = np.abs(np.diff(q, n=2, axis=0)) / (deceleration(model, StopKind.STOP) * period ** 2)
    worst = np.unravel_index(np.argmax(share), share.shape)
    assert share[worst] <= LIMIT_MARGIN, (f"joint {worst[1] + 1} at {share[worst]:.3f}x its "
                                          f"limit at sample {worst[0] + 1} of {len(q)}")


SETTINGS = settings(max_examples=12, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(data=st.data())
def test_both_ports_give_the_same_run_of_a_random_program(er50, data):
    results, text = [], program_text(er50, data.draw)
    for at_once in (True, False):
        clock = VirtualClock()
        port = SampledPort(er50, er50.home, clock, at_once)
        _, engine = engine_for(er50, text, port, clock)
        result = drive(engine, port, clock)
        assert result.status is RunStatus.COMPLETED and engine.arc == 0, result.message
        results.append((result, port.delivered[-1]))
    (cli, cli_end), (window, window_end) = results
    assert [(e.line, e.kind, e.name, e.value) for e in cli.events] == \
        [(e.line, e.kind, e.name, e.value) for e in window.events]
    np.testing.assert_allclose([e.t_s for e in cli.events], [e.t_s for e in window.events],
                               atol=0.02)  # the window's port ends a motion within a tick
    np.testing.assert_allclose(cli_end, window_end, atol=1e-12)


@SETTINGS
@given(data=st.data())
def test_a_random_pause_holds_with_the_arc_out_and_the_run_ends_where_written(er50, data):
    at_once = data.draw(st.booleans(), label="the CLI's port")
    clock = VirtualClock()
    port = SampledPort(er50, er50.home, clock, at_once)
    text = program_text(er50, data.draw)
    program, engine = engine_for(er50, text, port, clock)
    io = engine.io
    pause_at = data.draw(st.integers(5, 400), label="pause at sample")
    stop_instead = data.draw(st.booleans(), label="stop while paused")
    seen = {"paused": 0, "arc_while_held": []}

    def on_sample(count):
        if count == pause_at:
            engine.pause()  # as a signal or a click arrives while the samples flow

    def on_tick():
        held = engine.state in (ExecutionState.PAUSING, ExecutionState.PAUSED,
                                ExecutionState.STOPPING)
        if held:
            seen["arc_while_held"].append(io.arc)
        if engine.state is ExecutionState.PAUSED and not engine.awaiting_step:
            seen["paused"] += 1
            if seen["paused"] == 3:  # held a few ticks, then resumed or stopped
                engine.stop() if stop_instead else engine.resume()

    port.on_sample = on_sample
    result = drive(engine, port, clock, on_tick)
    assert all(arc == 0 for arc in seen["arc_while_held"])
    assert io.arc == 0 and engine.arc == 0
    assert_within_limits(er50, port.delivered)
    if seen["paused"] and stop_instead:
        assert result.status is RunStatus.STOPPED and "paused" in result.message
        assert len(result.pauses) == 1
        return
    assert result.status is RunStatus.COMPLETED, result.message
    assert len(result.pauses) == (1 if seen["paused"] else 0)
    # Stopped along the path: the regain back to it is at most a zone's rounding (20 mm),
    # never a tool's length (seen: 250 mm, the robot file's TCP taken for the torch's).
    assert all(pause.regain_mm <= 20.0 + 1e-6 for pause in result.pauses), result.pauses
    last_move = [s for s in program.steps if hasattr(s, "target")][-1]
    tcp = er50.fk(port.delivered[-1]) @ np.linalg.inv(last_move.flange_from_tcp)
    np.testing.assert_allclose(tcp[:3, 3], last_move.target[:3, 3], atol=1e-6)
    lines = [e.line for e in result.events]
    assert lines == sorted(lines)  # the timeline keeps the program's order


def test_the_pointer_shows_the_moving_line_inside_a_blended_group(er50):
    clock = VirtualClock()
    port = SampledPort(er50, er50.home, clock, at_once=False, per_tick=5)
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    poses = [", ".join(f"{v:.3f}" for v in (xyz[0], xyz[1] + dy, xyz[2], *rpy))
             for dy in (60, 120, 180)]
    text = "speed 100\nzone 10\n" + "".join(f"movel p=[{p}]\n" for p in poses)
    _, engine = engine_for(er50, text, port, clock)
    shown = []
    drive(engine, port, clock, on_tick=lambda: shown.append(engine.line))
    assert port.moves == 1  # one blended motion
    assert sorted(set(shown)) == [3, 4, 5] and shown == sorted(shown)
    pointer = engine.pointer  # the instruction of the last line, and where it is written
    assert (pointer.source, pointer.line) == ("p.weld", 5)
    assert engine.program.steps[pointer.instruction].line == 5


def test_a_step_holds_before_each_instruction_with_the_arc_out(er50):
    clock = VirtualClock()
    port = SampledPort(er50, er50.home, clock, at_once=True)
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    pose = ", ".join(f"{v:.3f}" for v in (xyz[0], xyz[1] + 80, xyz[2], *rpy))
    text = f"arc on schedule=2\nmovel p=[{pose}]\narc off\n"
    from programs.cell import load_cell

    program = resolve(parse_program(text, "p.weld"), "p.weld", er50, load_cell())
    plan = plan_program(er50, rest_of_program(program, fine=True), er50.home)
    io = RecordingIO()
    engine = ProgramExecution(plan, er50, port, io, clock=clock, program=program, steps=0,
                              fine=True)
    held = []
    for _ in range(10):
        engine.poll()
        if engine.ended:
            break
        assert engine.awaiting_step
        held.append((engine.line, io.arc))
        engine.step()
    assert engine.result.ok
    # before line 1, before line 2 (the arc struck by line 1 is out while it holds), line 3
    assert held == [(1, 0), (2, 0), (3, 0)]
    # struck by line 1, out for the hold, struck again for line 2's move, out for the hold
    # before line 3, whose own arc off follows
    assert [(e.line, e.value) for e in engine.result.events] == [
        (1, 2), (1, 0), (2, 2), (2, 0), (3, 0)]


def test_a_stop_while_a_motion_decelerates_ends_the_run_once_it_is_at_rest(er50):
    clock = VirtualClock()
    port = SampledPort(er50, er50.home, clock, at_once=False)
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    pose = ", ".join(f"{v:.3f}" for v in (xyz[0], xyz[1] + 300, xyz[2], *rpy))
    _, engine = engine_for(er50, f"speed 250\nmovel p=[{pose}]\nset do=x value=1\n", port,
                           clock)
    ticks = {"n": 0}

    def on_tick():
        ticks["n"] += 1
        if ticks["n"] == 5:  # 45 samples into a 1.3 s move
            engine.stop()
            assert not engine.ended  # it decelerates first
            engine.poll()
            assert engine.state is ExecutionState.STOPPING

    result = drive(engine, port, clock, on_tick)
    assert result.status is RunStatus.STOPPED and engine.io.outputs == {}
    assert_within_limits(er50, port.delivered)  # at rest: it holds the last sample


@pytest.mark.parametrize("at_once", [True, False])
def test_a_waitdi_with_fixed_inputs_never_met_ends_at_once_and_one_met_goes_on(er50,
                                                                              at_once):
    clock = VirtualClock()
    port = SampledPort(er50, er50.home, clock, at_once)
    _, engine = engine_for(er50, "waitdi di=part value=1\nset do=x value=1\n", port, clock)
    result = drive(engine, port, clock)
    assert result.status is RunStatus.TIMED_OUT and "can never be met" in result.message
    port = SampledPort(er50, er50.home, clock, at_once)
    _, engine = engine_for(er50, "waitdi di=part value=1 timeout=5\nset do=x value=1\n", port,
                           clock, RecordingIO(inputs={"part": 1}))
    assert drive(engine, port, clock).ok and engine.io.outputs == {"x": 1}


def _held(engine, port):
    """Poll and tick until the run holds."""
    for _ in range(10_000):
        engine.poll()
        if engine.state is ExecutionState.PAUSED:
            return
        port.tick()
    raise AssertionError(f"never held ({engine.state})")


def test_a_replan_that_fails_ends_the_run_instead_of_hanging(er50):
    """Seen in review: a replan raising in the window's worker never answered, so the run
    stayed REPLANNING until Stop. The error now ends it, said."""
    clock = VirtualClock()
    port = SampledPort(er50, er50.home, clock, at_once=False)
    xyz, rpy = pose_to_operator(er50.fk(er50.home))
    pose = ", ".join(f"{v:.3f}" for v in (xyz[0], xyz[1] + 100, xyz[2], *rpy))

    def broken(program, point, q, fine):
        raise RuntimeError("the collision checker failed")

    _, engine = engine_for(er50, f"speed 100\nmovel p=[{pose}]\nset do=x value=1\n", port,
                           clock)
    engine.replan = broken
    port.on_sample = lambda count: count == 20 and engine.pause()  # mid-motion: replanned
    _held(engine, port)
    engine.resume()
    engine.poll()
    assert engine.ended and engine.result.status is RunStatus.INFEASIBLE
    assert "collision checker failed" in engine.result.message


def test_an_edit_while_paused_is_planned_anew_on_resume(er50):
    """Seen in review: a program edited while paused between items resumed with its old
    plan (a touched-up point would have been missed). use_program makes the rest replanned."""
    clock = VirtualClock()
    port = SampledPort(er50, er50.home, clock, at_once=False)
    xyz, rpy = pose_to_operator(er50.fk(er50.home))

    def pose(dy):
        return ", ".join(f"{v:.3f}" for v in (xyz[0], xyz[1] + dy, xyz[2], *rpy))

    text = f"speed 100\nmovel p=[{pose(100)}]\nwait 1\nmovel p=[{pose(200)}]\n"
    _, engine = engine_for(er50, text, port, clock)
    for _ in range(10_000):  # to the wait, and paused there: between the items
        engine.poll()
        if engine.state is ExecutionState.WAITING:
            break
        port.tick()
    engine.pause()
    _held(engine, port)
    assert engine.line == 3
    from programs.cell import load_cell

    edited = resolve(parse_program(text.replace(pose(200), pose(250)), "p.weld"), "p.weld",
                     er50, load_cell())
    engine.use_program(edited)
    result = drive(engine, port, clock, on_tick=lambda: engine.state is ExecutionState.PAUSED
                   and engine.resume())
    assert result.ok, result.message
    np.testing.assert_allclose(er50.fk(port.delivered[-1])[:3, 3],
                               edited.steps[-1].target[:3, 3], atol=1e-6)
