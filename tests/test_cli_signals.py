"""Signals during a run: the handlers only relay them to a helper thread (never acting inside
the output's lock on the thread that holds it), and a second Ctrl-C always interrupts."""

from __future__ import annotations

import signal
import time

import pytest


def test_a_signal_never_acts_on_the_output_from_inside_its_lock(er50):
    """SIGUSR1 (pause) arriving while the main thread is inside the output's lock: the handler
    only relays it; the output's state is not changed under the lock, the stop comes after."""
    from cli.program_commands import _operator_commands
    from outputs import OutputState
    from outputs.none_output import NoneOutput
    from programs.run_control import RunControl

    output, control = NoneOutput(er50), RunControl()
    output.open(start_q=er50.home)
    control.halt_motion = output.stop
    token = output.prepare()
    with _operator_commands(control, typed=False):
        with output._lock:  # as in a state change of the output
            signal.raise_signal(signal.SIGUSR1)
            assert output.status().state is OutputState.READY  # untouched under the lock
        deadline = time.monotonic() + 10
        while output.prepare() == token and time.monotonic() < deadline:
            time.sleep(0.005)
    assert control.pause_pending and output.prepare() != token
    output.close()


def test_a_second_ctrl_c_interrupts_whatever_blocks():
    """The first Ctrl-C asks the run to stop; the second (an output.open() that never returns)
    is Python's KeyboardInterrupt."""
    from cli.program_commands import _operator_commands
    from programs.run_control import RunControl

    control = RunControl()
    with pytest.raises(KeyboardInterrupt), _operator_commands(control, typed=False):
        signal.raise_signal(signal.SIGINT)
        deadline = time.monotonic() + 10
        while not control.stop_requested and time.monotonic() < deadline:
            time.sleep(0.005)
        assert control.stop_requested
        signal.raise_signal(signal.SIGINT)
        time.sleep(10)  # blocked (as in open()): interrupted at once


def test_an_interrupted_command_says_one_line_and_exits_130():
    """Ctrl-C on a command with no stop of its own (serve waiting for a request): one line, exit
    130 as a shell reports it, never a traceback."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    child = subprocess.Popen([sys.executable, "main.py", "serve", "--stdio"], cwd=root,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        child.stdin.write('{"id": 1, "op": "fk", "joints_deg": [0, -90, 180, 0, 0, 0]}\n')
        child.stdin.flush()
        assert '"id": 1' in child.stdout.readline()  # serving, now blocked on the next line
        os.kill(child.pid, signal.SIGINT)
        _, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 130
    assert err.strip() == "interrupted"
