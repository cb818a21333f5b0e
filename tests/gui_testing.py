"""Shared pieces of the window tests: a virtual clock, a recording output, a started state.

Time is driven by hand: the runner's clock and sleep are a virtual clock that
the stream's pacing advances, so a 2 s move runs in milliseconds and a test
can stop it at a chosen sample. The fake output is the real
``outputs.base.Output`` with only its delivery hook replaced, so the safety
gate and the real-time pacing are the production ones. FK is checked against
the toolbox's own ``fkine`` (independent of the analytic IK under test).
"""

from __future__ import annotations

import threading
import time

import numpy as np

from er50_gui.controllers.operator_state import OperatorState
from outputs.base import Output

WAIT_S = 60.0


class VirtualClock:
    """clock() and sleep(): sleeping advances the time at once.

    With ``gate_at_s`` set, the sleep that would pass that time blocks until
    the test calls :meth:`release`: the stream is frozen mid-move there.
    """

    def __init__(self, gate_at_s: float | None = None):
        self.now = 100.0
        self.gate_at_s = gate_at_s
        self._origin = None
        self.reached = threading.Event()
        self._released = threading.Event()

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        if self.gate_at_s is not None and self._origin is not None and \
                self.now - self._origin >= self.gate_at_s and not self._released.is_set():
            self.reached.set()
            assert self._released.wait(WAIT_S), "the test never released the clock"
        self.now += seconds

    def arm(self, gate_at_s: float) -> None:
        """Freeze the next stream ``gate_at_s`` seconds after now."""
        self.gate_at_s, self._origin = gate_at_s, self.now
        self.reached.clear()
        self._released.clear()

    def release(self) -> None:
        self._released.set()


class FakeOutput(Output):
    """The production Output with a recording delivery: what would reach a robot."""

    name = "fake"

    def __init__(self, model):
        super().__init__(model)
        self.delivered: list[tuple[float, np.ndarray]] = []

    def _deliver(self, time_s, q, first) -> None:
        self.delivered.append((time_s, np.array(q)))


def make_fake(name, model):
    return FakeOutput(model)


def started(robot="er50", output="sim", clock=None, make_output=make_fake, poses_file=None,
            lab_cache=None) -> OperatorState:
    clock = clock or VirtualClock()
    state = OperatorState(robot, output, clock=clock, sleep=clock.sleep,
                          make_output=make_output, poses_file=poses_file, lab_cache=lab_cache)
    state.clock = clock
    state.start()
    assert state.wait_idle(WAIT_S)
    assert state.runner.ready, state.log.status_line
    return state


def freeze_at(state, clock, start, at_s):
    """``start()`` (a program's run, resume, ...) and let its stream run ``at_s`` of virtual
    time, the window's tick polling meanwhile; the stream is frozen there until
    ``clock.release()``."""
    clock.arm(gate_at_s=at_s)
    assert start()
    deadline = time.monotonic() + WAIT_S
    while not clock.reached.is_set() and time.monotonic() < deadline:
        state.poll()  # the check's result starts the first motion
        time.sleep(0.005)
    assert clock.reached.is_set()


def type_pose(state, xyz_mm, rpy_deg=None):
    for key, value in zip(("x", "y", "z"), xyz_mm, strict=True):
        state.target.set_text(key, str(value))
    if rpy_deg is not None:
        for key, value in zip(("roll", "pitch", "yaw"), rpy_deg, strict=True):
            state.target.set_text(key, str(value))


def type_fk_of(state, q):
    """Type the TCP pose of joints q into the form, as the operator would read it."""
    from units import pose_to_operator

    model = state.runner.model
    xyz, rpy = pose_to_operator(model.fk(q))
    type_pose(state, [f"{v:.6f}" for v in xyz],
              None if model.position_only else [f"{v:.8f}" for v in rpy])


def toolbox_tcp(model, q) -> np.ndarray:
    return np.asarray(model.robot.fkine(q).A)


def delivered_q(state) -> np.ndarray:
    return np.array([q for _, q in state.runner.output.delivered])


def finish(state):
    assert state.wait_idle(WAIT_S)
    assert not state.runner.moving
    return state


def move_to_joints(state, q) -> None:
    """Put the robot at joints q [rad] through a real MoveJ (test set-up)."""
    from trajectory_planner import plan_movej

    runner = state.runner
    start = runner.q.copy()
    assert runner.run_motion("set-up", lambda: plan_movej(runner.model, start, q))
    finish(state)


def pump(view, condition, timeout_s=WAIT_S):
    """Run a real window's Tk loop (``view``: an OperatorWindow) until ``condition()``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, view.state.log.status_line
        view.root.update()
        time.sleep(0.005)
    view.root.update()
