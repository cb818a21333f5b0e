"""Bad input that was seen to do harm, each case from the issue that saw it.

An output option naming a file the command reads (`run P.weld --export P.weld` replaced the
program with a CSV, exit 0, no backup; `convert S.csv --out S.csv` and `replay S.csv --export
S.csv` replaced the seam) is refused in one line, exit 2, the file as it was, a link to it
too; one line that crashed a command (`run --rate 0`, `serve`'s `{"op": []}`, a monitor
channel directory that is not ours) is bad input or an answer, never exit 3."""

from __future__ import annotations

import os

import pytest
from cli_run import run_main

SEAM = ("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n"
        "1400, -100, 600, 180, 0, 180\n1400, 100, 600, 180, 0, 180\n")
PROGRAM = "movej p=[1400, 0, 600, 180, 0, 180]\n"


def _cases(tmp_path):
    seam, program = tmp_path / "seam.csv", tmp_path / "p.weld"
    seam.write_text(SEAM)
    program.write_text(PROGRAM)
    link = tmp_path / "link.weld"
    os.symlink(program, link)
    return seam, program, link


@pytest.mark.parametrize("argv, input_name, what", [
    (["run", "{program}", "--export", "{program}"], "program", "--export"),
    (["run", "{program}", "--plot", "{program}"], "program", "--plot"),
    (["run", "{program}", "--export", "{link}"], "program", "--export"),
    (["run", "{program}", "--output", "none", "--realtime", "--trace", "{program}"], "program",
     "--trace"),
    (["convert", "{seam}", "--out", "{seam}"], "seam", "--out"),
    (["replay", "{seam}", "--speed", "50", "--export", "{seam}"], "seam", "--export"),
    (["replay", "{seam}", "--speed", "50", "--record", "{seam}"], "seam", "--record"),
])
def test_an_output_naming_an_input_is_refused_and_the_input_kept(tmp_path, argv, input_name,
                                                                 what):
    seam, program, link = _cases(tmp_path)
    paths = {"seam": seam, "program": program, "link": link}
    before = {name: path.read_text() for name, path in paths.items()}
    run = run_main(*[a.format(**paths) for a in argv])
    run.assert_refused(what, "is the file", "it reads")
    assert {name: path.read_text() for name, path in paths.items()} == before
    assert link.is_symlink()


def test_run_with_a_rate_of_zero_is_bad_input_not_a_crash():
    """Seen: `run P.weld --rate 0` exited 3 (ZeroDivisionError)."""
    run_main("run", "config/programs/fillet.weld", "--rate", "0").assert_refused(
        "rate 0 Hz: allowed")


@pytest.mark.parametrize("op", ["[]", "{}", "[1, 2]"])
def test_serve_answers_an_op_that_is_not_a_name_and_serves_the_next_line(op):
    """Seen: `serve --stdio` died on {"op": []} (unhashable, exit 3, later lines unanswered)."""
    import json
    import subprocess
    import sys

    from cli_run import ROOT

    lines = (f'{{"id": 1, "op": {op}}}\n'
             '{"id": 2, "op": "fk", "joints_deg": [0, -60, 170, 0, 60, 0]}\n')
    done = subprocess.run([sys.executable, "main.py", "serve", "--stdio"], input=lines,
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert done.returncode == 0, done.stderr
    first, second = (json.loads(line) for line in done.stdout.splitlines())
    assert first["id"] == 1 and not first["ok"] and "allowed fk" in first["error"]
    assert second["id"] == 2 and second["ok"]


@pytest.mark.parametrize("problem", ["a file", "open to others"])
def test_a_monitor_channel_directory_that_cannot_be_used_is_one_line(tmp_path, problem,
                                                                     monkeypatch):
    """Seen: channel-directory problems exited 3 (an internal error) from `replay --monitor`
    and `monitor`. Now one line naming the directory and what it must be, exit 2."""
    import os

    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    directory = tmp_path / f"er50-monitor-{os.getuid()}"
    if problem == "a file":
        directory.write_text("not a directory")
    else:
        directory.mkdir(mode=0o777)
        directory.chmod(0o777)
    run = run_main("replay", "config/paths/er50_weld_seam.csv", "--speed", "50",
                   "--monitor", "18765")
    run.assert_refused(str(directory))


@pytest.mark.parametrize("output", ["ros", "ros2"])
@pytest.mark.parametrize("name", ["weld-gas", "do.1"])
@pytest.mark.parametrize("text, line", [
    ("set do={name} value=1\n" + PROGRAM, 1),
    (PROGRAM + "trigger at=5 do={name} value=1\nmovel p=[1400, 20, 600, 180, 0, 180]\n", 2),
])
def test_an_io_name_that_makes_no_ros_topic_is_refused_before_anything_starts(
        tmp_path, output, name, text, line):
    """The program's grammar allows '.' and '-' in I/O names; ROS topic names do not (seen:
    the ROS 2 I/O node died on /io/weld-gas, and the run only said "its node ended"). A
    trigger's output too: refused before the motion, not as it is declared mid-program."""
    program = tmp_path / "p.weld"
    program.write_text(text.format(name=name))
    run_main("run", str(program), "--output", output).assert_refused(
        f"p.weld:{line}:", "no ROS topic name", "allowed")


@pytest.mark.parametrize("argv, second", [
    (["run", "{program}", "--output", "none", "--realtime", "--export", "{out}", "--trace",
      "{out}"], "--trace"),
    (["run", "{program}", "--output", "none", "--realtime", "--export", "{out}", "--trace",
      "{out_link}"], "--trace"),
    (["replay", "{seam}", "--speed", "50", "--export", "{out}", "--plot", "{out}"], "--plot"),
    (["run", "{program}", "--export", "{new}", "--record", "{new}"], "--record"),
])
def test_two_outputs_naming_one_file_are_refused_before_anything_is_written(tmp_path, argv,
                                                                           second):
    """Issue 20: outputs are compared with each other too (`--export T --trace T`: the trace
    replaced the export, exit 0). An existing file (or a link to it) and a new one alike."""
    seam, program, _ = _cases(tmp_path)
    out, new = tmp_path / "out.csv", tmp_path / "new.csv"
    out.write_text("the operator's own file\n")
    os.symlink(out, tmp_path / "out_link.csv")
    paths = {"seam": seam, "program": program, "out": out, "new": new,
             "out_link": tmp_path / "out_link.csv"}
    run = run_main(*[a.format(**paths) for a in argv])
    run.assert_refused(second, "is the file of", "give each output a file of its own")
    assert out.read_text() == "the operator's own file\n" and not new.exists()


@pytest.mark.parametrize("option", ["--plot", "--export"])
def test_run_refuses_standard_output_for_a_file_it_writes(tmp_path, option, monkeypatch):
    """Issue 20: `run P.weld --plot -` wrote a PNG named '-' (exit 0); `run` writes neither
    an image nor its CSV to standard output, so '-' is refused before planning."""
    _, program, _ = _cases(tmp_path)
    monkeypatch.chdir(tmp_path)
    run_main("run", str(program), option, "-").assert_refused(
        f"{option} -:", "does not go to standard output")
    assert not (tmp_path / "-").exists()
