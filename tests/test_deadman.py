"""The deadman heartbeat (er50_gui/controllers/deadman.py), display-free, on a virtual clock.

A hold-to-run control counts as held only while the window beats: a beat older than
the timeout (300 ms) is a release, seen by the side that moves (here the runner's
streaming worker), and the control stays released when the window comes back. The
window's beats are played by the virtual clock itself: while the test lets the window
"answer", every sleep of the stream beats (so the last beat is at most one 10 ms
period before the stall); after the stall, none.
"""

from __future__ import annotations

import numpy as np
import pytest
from gui_testing import FakeOutput, VirtualClock, finish, started

from er50_gui.controllers.deadman import BEAT_S, TIMEOUT_S, Deadman
from er50_gui.controllers.jog import JogAxis, JogMode
from er50_gui.controllers.motion_runner import MotionStatus
from er50_gui.controllers.operator_log import OperatorLog
from motion.speed_cap import OperatingMode

PERIOD_S = 0.01  # the plans' sample period


class FakeClock:
    def __init__(self):
        self.now = 10.0

    def __call__(self):
        return self.now


def test_a_held_control_is_released_once_the_beats_are_older_than_the_timeout():
    clock = FakeClock()
    log = OperatorLog(clock)
    deadman = Deadman(log, clock)
    released, beats = [], []
    deadman.hold("the enabling key", lambda: released.append("key"), on_beat=beats.append)
    assert deadman.stalled_s() is None and not deadman.armed  # no window beats: unwatched
    clock.now += 5.0
    assert deadman.stalled_s() is None
    deadman.beat()  # the window's first beat arms it
    for _ in range(40):  # beats every 50 ms for 2 s: held throughout
        clock.now += BEAT_S
        deadman.beat()
        assert deadman.stalled_s() is None
    assert len(beats) == 41 and beats[-1] == clock.now  # each beat passed on, with its time
    last = clock.now
    clock.now = last + TIMEOUT_S - 1e-9  # the loop stalls: at the timeout, still held
    assert deadman.stalled_s() is None
    clock.now = last + TIMEOUT_S + 0.001
    assert deadman.stalled_s() == pytest.approx(TIMEOUT_S + 0.001)
    assert deadman.stalled_s(since_s=last + 0.1) is None  # counted from a stream's start
    assert released == []  # the mover stops on its own; the hold is released in the loop
    clock.now = last + 1.5  # the loop comes back after 1.5 s and beats: the gap is kept
    deadman.beat()
    assert deadman.stalled_s() is None and released == []
    gap = deadman.take_stall()
    assert gap == pytest.approx(1.5) and deadman.take_stall() is None
    deadman.expire(gap)  # the runner's poll: the mover let go meanwhile
    assert released == ["key"] and not deadman.held()
    assert log.entries[-1].text == ("The window stopped answering for 1500 ms: released (the "
                                    "enabling key); press again to go on.")
    for _ in range(5):  # the window beats again: it stays released
        clock.now += BEAT_S
        deadman.beat()
    assert released == ["key"] and deadman.stalled_s() is None


def test_a_control_let_go_is_not_released_by_a_later_stall():
    clock = FakeClock()
    deadman = Deadman(OperatorLog(clock), clock)
    released = []
    deadman.beat()
    deadman.hold("Guide", lambda: released.append("guide"))
    deadman.let_go("Guide")
    clock.now += 3.0
    assert deadman.stalled_s() is None
    deadman.beat()
    assert deadman.take_stall() is None and released == []


class HeartClock(VirtualClock):
    """The virtual clock whose sleeps beat ``deadman`` (the window answering) until
    ``stall_at`` [s] on this clock; no beat after it."""

    deadman = None
    stall_at = None

    def sleep(self, seconds: float) -> None:
        super().sleep(seconds)
        if self.deadman is not None and (self.stall_at is None or self.now < self.stall_at):
            self.deadman.beat()


class TimedOutput(FakeOutput):
    """The production Output, recording the virtual time of each delivery."""

    def __init__(self, model, clock):
        super().__init__(model)
        self.clock, self.at = clock, []

    def _deliver(self, time_s, q, first) -> None:
        super()._deliver(time_s, q, first)
        self.at.append(self.clock())


@pytest.fixture
def t1():
    clock = HeartClock()
    state = started(clock=clock, make_output=lambda _name, model: TimedOutput(model, clock))
    assert state.runner.set_mode(OperatingMode.T1)
    clock.deadman = state.runner.deadman
    state.runner.deadman.beat()  # a window beats
    yield state
    state.close()


def a_movej(state):
    """joint_1 by 40 deg: about 1.3 s in T1."""
    from trajectory_planner import plan_movej

    runner = state.runner
    start = runner.q.copy()
    goal = start.copy()
    goal[0] += np.radians(40.0)
    outcomes = []
    assert runner.run_motion("MoveJ", lambda: plan_movej(runner.model, start, goal),
                             outcomes.append)
    return outcomes


def first_off_the_plan(state, before: int) -> int:
    """The first delivered sample (from ``before``) that is not the plan's: the stop's."""
    plan = state.runner.last_trajectory.q
    sent = np.array([q for _, q in state.runner.output.delivered[before:]])
    off = np.flatnonzero(np.abs(sent - plan[:len(sent)]).max(axis=1) > 1e-12)
    assert len(off), "the motion ran as planned"
    return int(off[0])


def test_beats_that_stop_release_the_enabling_key_within_the_timeout_not_before(t1):
    state, clock = t1, t1.clock
    output = state.runner.output
    state.runner.enable(True)
    clock.stall_at = clock.now + 0.5  # the window stops answering 0.5 s into the move
    before = len(output.delivered)
    outcomes = a_movej(state)
    finish(state)
    (outcome,) = outcomes
    assert outcome.status is MotionStatus.STOPPED
    last_beat = state.runner.deadman.last_beat_s
    assert clock.stall_at - PERIOD_S <= last_beat < clock.stall_at
    stop = first_off_the_plan(state, before)
    stopped_at = output.at[before + stop]
    # the stop's first sample follows the first sample seen later than the timeout
    assert last_beat + TIMEOUT_S < stopped_at <= last_beat + TIMEOUT_S + 2 * PERIOD_S + 1e-9
    assert output.at[before + stop - 1] <= last_beat + TIMEOUT_S + PERIOD_S + 1e-9
    # released as the key's release does, said, and it stays released
    assert not state.runner.enabled and not state.runner.deadman.held()
    assert any(e.text.startswith("The window stopped answering for ") and
               e.text.endswith(": released (the enabling key); press again to go on.")
               for e in state.log.entries)
    assert outcome.stop is not None and outcome.stop.kind.value == "stop"
    runner = state.runner  # the next motion waits for a new press of the key
    assert not runner.run_motion("again", lambda: None)
    assert "not started; in T1 (reduced speed, hold to run) hold the enabling key" in \
        state.log.status_line


def test_beats_that_go_on_leave_the_motion_running_to_its_end(t1):
    state, clock = t1, t1.clock
    state.runner.enable(True)
    outcomes = a_movej(state)
    finish(state)
    assert outcomes[0].status is MotionStatus.COMPLETED
    state.jog.set_mode(JogMode.INCREMENTAL)  # a step moves by itself: its press began it
    state.settings.set_text("joint_step_deg", "20")
    start = state.runner.q.copy()
    assert state.jog.press(JogAxis(joint=0), +1)
    finish(state)
    assert state.runner.q[0] - start[0] == pytest.approx(np.radians(20.0), abs=1e-12)
    assert state.runner.enabled and state.runner.deadman.held("the enabling key")
    del clock


def test_a_held_jog_stops_as_its_release_does_when_the_beats_stop(t1):
    state, clock = t1, t1.clock
    output = state.runner.output
    state.settings.set_text("jog_percent", "10")
    clock.stall_at = clock.now + 0.4
    before = len(output.delivered)
    outcomes = []
    state.runner.motion_listeners.append(outcomes.append)
    assert state.jog.press(JogAxis(joint=0), +1)
    finish(state)
    (outcome,) = outcomes
    assert outcome.status is MotionStatus.STOPPED
    last_beat = state.runner.deadman.last_beat_s
    stop = first_off_the_plan(state, before)
    assert last_beat + TIMEOUT_S < output.at[before + stop] <= \
        last_beat + TIMEOUT_S + 2 * PERIOD_S + 1e-9
    assert "released (the held jog)" in " ".join(state.log.tail(6))
    assert not state.runner.moving and not state.runner.deadman.held()


def test_an_automatic_motion_in_auto_and_an_incremental_jog_are_not_watched(t1):
    state, clock = t1, t1.clock
    assert state.runner.set_mode(OperatingMode.AUTO)
    clock.stall_at = clock.now  # no beat at all from now on
    outcomes = a_movej(state)
    finish(state)
    assert outcomes[0].status is MotionStatus.COMPLETED
    state.jog.set_mode(JogMode.INCREMENTAL)  # a step moves by itself: its press began it
    state.settings.set_text("joint_step_deg", "20")
    start = state.runner.q.copy()
    assert state.jog.press(JogAxis(joint=0), +1)
    finish(state)
    assert state.runner.q[0] - start[0] == pytest.approx(np.radians(20.0), abs=1e-12)
