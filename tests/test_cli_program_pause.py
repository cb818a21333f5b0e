"""``run`` paused and resumed from the command line, in real processes: signals for scripts,
``p``/``r``/``s`` typed on a terminal (a pty); the samples the output delivered (``--trace``) show
the hold, the regain and the rest."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from units import pose_to_operator

ROOT = Path(__file__).resolve().parent.parent
PERIOD_S = 0.01  # the default 100 Hz


@pytest.fixture(scope="module")
def program(tmp_path_factory, er50):
    """Two lines and a blended corner near home, an event between them: about 6.7 s."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))

    def pose(dx=0.0, dy=0.0, dz=0.0):
        return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0] + dx, xyz[1] + dy, xyz[2] + dz,
                                                      *rpy)) + "]"

    path = tmp_path_factory.mktemp("pause") / "p.weld"
    path.write_text(f"speed 100\nmovel p={pose(0, 200)}\nset do=x value=1\n"
                    f"movel p={pose(0, 200, -200)} zone=20\nmovel p={pose(-100, 0, -200)}\n")
    return str(path)


class Terminal:
    """A pty for the child's stdin: what the operator types at a real terminal."""

    def __init__(self):
        import os
        import pty

        self.master, self.slave = pty.openpty()
        self._os = os

    def type(self, text: str) -> None:
        self._os.write(self.master, text.encode())

    def close(self) -> None:
        for fd in (self.master, self.slave):
            self._os.close(fd)


def start(program, trace, *extra, stdin=subprocess.DEVNULL):
    process = subprocess.Popen(
        [sys.executable, "main.py", "run", program, "--trace", str(trace), "--json", *extra],
        cwd=ROOT, stdin=stdin.slave if isinstance(stdin, Terminal) else stdin,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return process


def said(process, starts: str, timeout_s: float = 120.0) -> str:
    """The child's next stderr line that starts so (waiting for it)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if line.startswith(starts):
            return line
        assert line, f"the run ended before saying {starts!r}"
    raise AssertionError(f"no {starts!r} within {timeout_s} s")


def finished(process) -> tuple[int, dict, str]:
    if process.stdin is not None and process.stdin.closed:
        process.stdin = None  # closed by the test: nothing more to send
    out, err = process.communicate(timeout=120)
    return process.returncode, json.loads(out), err


def read_trace(path):
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    return rows[:, 0], rows[:, 1].astype(int), rows[:, 2:]


@pytest.fixture(scope="module")
def unpaused(program, tmp_path_factory):
    """The program run without a pause, the reference: its lines, its last joints and its
    duration (the run's time, here the sim's at pace fast: the plan's durations, as a
    real-time run takes them, without the real-time run's own few ms of overhead)."""
    from cli_run import run_main

    trace = tmp_path_factory.mktemp("unpaused") / "trace.csv"
    done = run_main("run", program, "--trace", trace, "--json", "--output", "sim",
                    "--sim-pace", "fast")  # in this process: no subprocess's start-up
    code, summary = done.code, json.loads(done.out)
    assert code == 0 and summary["status"] == "completed" and summary["pauses"] == []
    return summary, read_trace(trace)


def check_paused_run(summary, trace, unpaused, paused_at, resumed_at):
    times, lines, joints = trace
    assert summary["status"] == "completed"
    (pause,) = summary["pauses"]
    assert pause["held_s"] == pytest.approx(resumed_at - paused_at, abs=0.25)
    # nothing delivered while paused: one gap, from the pause to after the resume
    gap = int(np.argmax(np.diff(times)))
    assert times[gap] <= paused_at + 0.1 and times[gap + 1] >= resumed_at
    assert np.count_nonzero((times > paused_at + 0.1) & (times < resumed_at)) == 0
    # the joints held: the rest starts where the robot stopped (no regain needed)
    assert pause["regain_mm"] == pytest.approx(0.0, abs=1e-3)
    np.testing.assert_allclose(joints[gap + 1], joints[gap], atol=1e-3)
    assert pause["line"] == lines[gap]
    # the same program: the same end pose, every line done, a run longer by the pause
    _, (_, unpaused_lines, unpaused_joints) = unpaused
    np.testing.assert_allclose(joints[-1], unpaused_joints[-1], atol=1e-6)
    assert set(lines) == set(unpaused_lines)
    assert summary["duration_s"] > unpaused[0]["duration_s"] + 0.8 * pause["held_s"]
    assert [e["name"] for e in summary["events"]] == ["x"]


def test_signals_pause_hold_and_resume_on_the_none_output(program, tmp_path, unpaused):
    trace = tmp_path / "trace.csv"
    process = start(program, trace, "--output", "none", "--realtime")
    said(process, "running p.weld on none")
    time.sleep(1.0)  # inside the first line
    paused_at = time.monotonic()
    process.send_signal(signal.SIGUSR1)
    assert said(process, "Paused at line ").startswith("Paused at line 2")
    time.sleep(1.5)
    resumed_at = time.monotonic()
    process.send_signal(signal.SIGUSR2)
    code, summary, _ = finished(process)
    assert code == 0
    check_paused_run(summary, read_trace(trace), unpaused, paused_at, resumed_at)


def test_commands_typed_on_a_terminal_pause_and_resume_on_sim(program, tmp_path, unpaused):
    trace = tmp_path / "trace.csv"
    terminal = Terminal()
    process = start(program, trace, "--output", "sim", stdin=terminal)
    said(process, "running p.weld on sim")
    time.sleep(3.5)  # inside the blended corner
    paused_at = time.monotonic()
    terminal.type("p\n")
    said(process, "Paused at line ")
    time.sleep(1.0)
    resumed_at = time.monotonic()
    terminal.type("r\n")
    code, summary, err = finished(process)
    terminal.close()
    assert code == 0, (summary, err)
    check_paused_run(summary, read_trace(trace), unpaused, paused_at, resumed_at)


def test_stop_while_paused_and_a_typed_stop(program, tmp_path):
    process = start(program, tmp_path / "a.csv", "--output", "none", "--realtime")
    said(process, "running")
    time.sleep(0.5)
    paused_at = time.monotonic()
    process.send_signal(signal.SIGUSR1)
    said(process, "Paused at line")
    process.send_signal(signal.SIGINT)
    code, summary, _ = finished(process)
    assert code == 1 and summary["status"] == "stopped"
    assert summary["message"].startswith("Stopped while paused at line 2")
    assert len(summary["pauses"]) == 1
    times, _, joints = read_trace(tmp_path / "a.csv")
    assert times[-1] <= paused_at + 0.1  # nothing was sent after the pause, to the stop
    terminal = Terminal()
    process = start(program, tmp_path / "b.csv", "--output", "none", "--realtime",
                    stdin=terminal)
    said(process, "running")
    terminal.type("what\ns\n")
    code, summary, err = finished(process)
    terminal.close()
    assert code == 1 and summary["status"] == "stopped"
    assert "'what': while it runs: p Enter pauses, r Enter resumes, s Enter stops" in err


def test_a_closed_or_empty_stdin_does_not_disturb_a_run(program, tmp_path):
    for stdin in (subprocess.DEVNULL, "closed"):
        process = subprocess.Popen(
            [sys.executable, "main.py", "run", program, "--json"], cwd=ROOT,
            stdin=subprocess.DEVNULL if stdin != "closed" else None,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=(lambda: __import__("os").close(0)) if stdin == "closed" else None)
        code, summary, err = finished(process)
        assert code == 0 and summary["status"] == "completed", err
        assert "Traceback" not in err


def test_a_run_leaves_a_scripts_stdin_to_the_script(tmp_path):
    """``while read x; do ...; run ...; done < list``: the run reads none of the list (a
    command in it included); only a terminal's lines are commands."""
    program = tmp_path / "tiny.weld"
    program.write_text("movej joints=[0, -60, 170, 0, 60, 0]\nwait 0.1\n")
    listing = tmp_path / "list.txt"
    listing.write_text("s\nb\nc\n")
    with listing.open() as stdin:
        done = subprocess.run(
            ["sh", "-c", f'"{sys.executable}" main.py run "{program}" --json; cat'], cwd=ROOT,
            stdin=stdin, capture_output=True, text=True, timeout=120)
    summary, end = json.JSONDecoder().raw_decode(done.stdout)
    assert summary["status"] == "completed", done.stderr
    assert done.stdout[end:].lstrip("\n") == "s\nb\nc\n"


@pytest.mark.parametrize("argv, says", [
    (["--trace", "t.csv"], "--trace needs an output that streams"),
    (["--output", "sim", "--realtime"], "--realtime applies to --output none"),
])
def test_trace_and_realtime_are_refused_where_they_mean_nothing(capsys, program, argv, says):
    from main import main

    code = main(["run", program, *argv])
    _, err = capsys.readouterr()
    assert code == 2 and says in err and err.count("\n") == 1


def test_a_robot_moved_while_paused_is_brought_back_before_the_rest(er50, program):
    """The shared resume (as the window's): the regain is a MoveL back to the stop pose.

    This test and the in-process ones below run on the none output at pace fast: their
    pauses are asked at a sample's count and their resumes once the pause is seen, so
    their claims (where it held, what it regained, the arc's order) are the same at any
    wall-clock pace; the signals' and the terminal's tests above keep real time."""
    import threading

    from outputs.none_output import NoneOutput
    from programs.cell import load_cell
    from programs.plan import plan_program
    from programs.resolve import resolve
    from programs.run_control import RunControl
    from programs.runner import run_program
    from programs.syntax import read_program

    steps = resolve(read_program(program), program, er50, load_cell())
    plan = plan_program(er50, steps, er50.home)
    output, control, sent = NoneOutput(er50, pace="fast"), RunControl(), []
    output.open(start_q=er50.home)

    def on_sample(line, q):
        sent.append(q.copy())
        if len(sent) == 60:
            control.request_pause()

    def replan(steps, point, q, fine=False):
        from programs.resume import rest_of_program

        return plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)

    done = {}
    worker = threading.Thread(target=lambda: done.update(result=run_program(
        plan, er50, output, control=control, program=steps, replan=replan,
        on_sample=on_sample)))
    worker.start()
    deadline = time.monotonic() + 30
    while not control.paused and time.monotonic() < deadline:
        time.sleep(0.01)
    assert control.paused
    stop = er50.fk(output.status().last_q)
    moved = output.status().last_q.copy()
    for _ in range(20):  # the operator jogs joint 1 while paused
        moved[0] += 0.001
        output.send(output.gate.last_time + 0.01, moved)
    paused_count = len(sent)
    control.request_resume()
    worker.join(60)
    result = done["result"]
    assert result.ok, result.message
    (pause,) = result.pauses
    distance = np.linalg.norm(er50.fk(moved)[:3, 3] - stop[:3, 3]) * 1000
    assert pause.regain_mm == pytest.approx(distance, rel=1e-6) and distance > 10
    rest = np.array(sent[paused_count:])
    np.testing.assert_allclose(rest[0], moved, atol=0.01)  # from where it was jogged to
    back = next(i for i, q in enumerate(rest)
                if np.linalg.norm(er50.fk(q)[:3, 3] - stop[:3, 3]) < 1e-6)
    assert back > 10  # a regain of its own, then the rest from the stop pose
    output.close()


def test_a_resume_said_as_a_pause_is_being_taken_ends_it_and_one_before_any_does_not():
    from programs.run_control import RunControl

    control = RunControl()
    control.request_pause()
    control.request_resume()  # a signal between the request and the runner's stop
    control.take_pause()
    assert control.take_resume() and not control.paused
    early = RunControl()
    early.request_resume()  # nothing to resume yet
    early.request_pause()
    early.take_pause()
    early.request_stop()
    assert not early.take_resume()


@pytest.fixture(scope="module")
def welded(tmp_path_factory, er50):
    """A seam between ``arc on`` and ``arc off``: the torch burns along both lines."""
    xyz, rpy = pose_to_operator(er50.fk(er50.home))

    def pose(dy=0.0, dz=0.0):
        return "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + dy, xyz[2] + dz, *rpy)) + "]"

    path = tmp_path_factory.mktemp("arc") / "arc.weld"
    path.write_text(f"speed 100\narc on schedule=3\nmovel p={pose(200)}\n"
                    f"movel p={pose(200, -200)}\narc off\n")
    return str(path)


def run_paused(er50, program, resume: bool):
    """Pause inside the first welded line (60 samples in), then resume or stop: (result, io,
    the arc as the I/O had it while held)."""
    import threading

    from outputs.none_output import NoneOutput
    from programs.cell import load_cell
    from programs.plan import plan_program
    from programs.resolve import resolve
    from programs.resume import rest_of_program
    from programs.run_control import RunControl
    from programs.runner import RecordingIO, run_program
    from programs.syntax import read_program

    steps = resolve(read_program(program), program, er50, load_cell())
    plan = plan_program(er50, steps, er50.home)
    output, control, io, sent = NoneOutput(er50, pace="fast"), RunControl(), RecordingIO(), []
    output.open(start_q=er50.home)

    def on_sample(line, q):
        sent.append(q)
        if len(sent) == 60:
            control.request_pause()

    def replan(steps, point, q, fine=False):
        return plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)

    done = {}
    worker = threading.Thread(target=lambda: done.update(result=run_program(
        plan, er50, output, io, control=control, program=steps, replan=replan,
        on_sample=on_sample)))
    worker.start()
    deadline = time.monotonic() + 30
    while not control.paused and time.monotonic() < deadline:
        time.sleep(0.01)
    held_arc = io.arc
    moved = output.status().last_q.copy()
    for _ in range(20):  # jogged while paused: the regain moves, with the torch out
        moved[0] += 0.001
        output.send(output.gate.last_time + 0.01, moved)
    control.request_resume() if resume else control.request_stop()
    worker.join(60)
    output.close()
    return done["result"], io, held_arc


def arcs(result):
    return [(e.line, e.value) for e in result.events if e.kind == "arc"]


def test_a_pause_switches_the_arc_off_and_the_resume_strikes_it_again(er50, welded):
    result, io, held_arc = run_paused(er50, welded, resume=True)
    assert result.ok, result.message
    assert held_arc == 0  # never burning on a held robot
    # on at line 2, out at the pause (line 3, the line it goes on from), struck again once
    # regained, out at the program's arc off
    assert arcs(result) == [(2, 3), (3, 0), (3, 3), (5, 0)]
    t_out, t_strike = (e.t_s for e in result.events if e.kind == "arc" and e.line == 3)
    assert t_strike > t_out and io.arc == 0


def test_a_stop_while_paused_leaves_the_arc_off(er50, welded):
    result, io, held_arc = run_paused(er50, welded, resume=False)
    assert result.status.value == "stopped"
    assert held_arc == 0 and io.arc == 0
    assert arcs(result) == [(2, 3), (3, 0)]


def test_a_pause_during_the_regain_holds_again_and_regains_the_same_point(er50, program):
    """Paused, jogged, resumed; paused again 20 samples into the regain: it holds (not a stop),
    and the next resume regains the first pause's point, then runs the rest."""
    import threading

    from outputs.none_output import NoneOutput
    from programs.cell import load_cell
    from programs.plan import plan_program
    from programs.resolve import resolve
    from programs.resume import rest_of_program
    from programs.run_control import RunControl
    from programs.runner import run_program
    from programs.syntax import read_program

    steps = resolve(read_program(program), program, er50, load_cell())
    plan = plan_program(er50, steps, er50.home)
    output, control, sent, regain, asked = NoneOutput(er50, pace="fast"), RunControl(), [], {}, []
    output.open(start_q=er50.home)

    def on_sample(line, q):
        sent.append(q.copy())
        if (len(sent) == 60 and not asked) or (
                len(asked) == 1 and len(sent) == regain.get("at", -1) + 20):
            asked.append(len(sent))  # once inside line 2, once inside the regain
            control.request_pause()

    def replan(steps, point, q, fine=False):
        return plan_program(er50, rest_of_program(steps, point, fine), q, from_line=point.line)

    def held():
        deadline = time.monotonic() + 30
        while not control.paused and time.monotonic() < deadline:
            time.sleep(0.01)
        return control.paused

    said, done = [], {}
    worker = threading.Thread(target=lambda: done.update(result=run_program(
        plan, er50, output, control=control, program=steps, replan=replan,
        on_sample=on_sample, say=said.append)))
    worker.start()
    assert held()
    stop = er50.fk(output.status().last_q)
    moved = output.status().last_q.copy()
    for _ in range(20):
        moved[0] += 0.001
        output.send(output.gate.last_time + 0.01, moved)
    regain["at"] = len(sent)
    control.request_resume()
    deadline = time.monotonic() + 30
    # held again, as the engine says ("The path was not regained (...); it stays paused at
    # line 2"); this waited for "Paused while regaining", never said, to its deadline
    while not any("it stays paused at" in t for t in said) and worker.is_alive() \
            and time.monotonic() < deadline:
        time.sleep(0.01)
    assert held() and worker.is_alive(), said  # held again, not ended
    halfway = len(sent)
    control.request_resume()
    worker.join(120)
    output.close()
    result = done["result"]
    assert result.ok, result.message
    assert len(result.pauses) == 1 and result.pauses[0].line == 2
    rest = np.array(sent[halfway:])
    back = [i for i, q in enumerate(rest) if np.linalg.norm(er50.fk(q)[:3, 3] - stop[:3, 3]) < 1e-6]
    assert back and back[0] > 0  # regained the first pause's point, from where it held
