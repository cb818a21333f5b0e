"""Bound before you expand: programs, cell, robot and scene files (issue 20, items 3 and 8).

Each input's cost is worked out from its text before anything is sampled or
allocated: a program's waits and instructions, a file's size and type, a YAML
document's nodes (aliases counted as what they repeat), depth, integers and
keys. Anything over a bound is refused within 2 s and 300 MB with one line
naming the bound, exit 2; inputs within the bounds run as before. Where memory
is the defect, the run is a child process that measures itself
(:mod:`measured_run`); the rest go through ``main.main`` in this process.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from cli_run import run_main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from measured_run import run_measured
from special_files import deadline

ROOT = Path(__file__).resolve().parent.parent
FILLET = ROOT / "config" / "programs" / "fillet.weld"
ER50_TEXT = (ROOT / "config" / "robots" / "er50.yaml").read_text()
SECONDS = 2.0  # the bounds for a refusal: 2 s, and 300 MB, of which the command's
# own start-up (imports and robot) holds 235 MB, or 303 MB on a freshly written venv (the
# page cache maps the same libraries larger): the refusal itself may add this much
ADDED_BYTES = 64 * 2**20
QUOTED = 80  # an error quotes at most this much of a bad token


def write(directory: Path, name: str, text: str) -> Path:
    path = directory / name
    path.write_text(text)
    return path


def laughs(levels: int) -> str:
    """A flow sequence of ~40 bytes a level whose aliases expand to 9**levels strings."""
    items = ['&a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for level in range(1, levels):
        name, previous = chr(ord("a") + level), chr(ord("a") + level - 1)
        items.append(f"&{name} [" + ",".join([f"*{previous}"] * 9) + "]")
    return "[" + ", ".join(items) + "]"


# ------------------------------------------------------------------ programs: waits
@pytest.mark.parametrize("body, fragments", [
    ("wait 3600\n" * 100, ("line 1",)),  # 1.1 KB: 19 s and 4.9 GB before
    ("wait 3600\n" * 1000, ("line 1",)),  # a MemoryError before
    ("wait 2000\n" * 100, ("line 2", "4000 s")),
])
def test_waits_beyond_the_hour_are_refused_before_they_are_sampled(tmp_path, body, fragments):
    run = run_measured("run", write(tmp_path, "waits.weld", body), "--output", "none")
    run.assert_refused_within(SECONDS, ADDED_BYTES, *fragments, "allowed at most 3600 s")


def test_waits_beyond_the_hour_are_refused_by_a_process_that_loads_no_robot(tmp_path):
    """The whole command as a shell runs it, within the issue's 2 s and 300 MB: the waits
    are refused from the text, before the toolbox and the planner are imported (measured
    0.8 s and 49 MB at a load of 6; loading the robot alone is 200 MB)."""
    program = write(tmp_path, "waits.weld", "wait 3600\n" * 100)
    # the child's own peak is VmHWM (ru_maxrss would start at the forking pytest's size)
    command = [sys.executable, "-c", "import sys, main; code = main.main(sys.argv[1:]); "
               "print(open('/proc/self/status').read().split('VmHWM:')[1].split()[0]); "
               "sys.exit(code if 'roboticstoolbox' not in sys.modules else 99)",
               "run", str(program), "--output", "none"]
    # the interpreter's own start on this machine now, which the bound does not count
    interpreter = _timed([sys.executable, "-c", "import numpy"]).seconds
    run = _timed(command)
    assert run.returncode == 2, run.stderr  # 99: the toolbox was loaded
    assert "allowed at most 3600 s" in run.stderr
    assert run.seconds - interpreter <= SECONDS, (run.seconds, interpreter)
    peak_bytes = int(run.stdout.split()[-1]) * 1024
    assert peak_bytes <= 300 * 2**20, f"{peak_bytes / 2**20:.0f} MB"


def _timed(command) -> subprocess.CompletedProcess:
    """The child's completed process, with its wall time as ``seconds``."""
    started = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=60)
    done.seconds = time.perf_counter() - started
    return done


def test_a_program_of_waits_within_the_hour_runs(tmp_path):
    program = write(tmp_path, "waits.weld", "wait 0.5\n" * 20)
    run = run_main("run", program, "--output", "none")
    assert run.code == 0, run.err
    assert "cycle time 10.00 s" in run.out


@pytest.mark.parametrize("body, line", [
    ("movej pose=home\n" + "wait 1500\n" * 3 + "movej joints=[90, -60, 170, 0, 60, 0]\n", 4),
    ("wait 1800\nwait 1799\nmovej joints=[90, -60, 170, 0, 60, 0]\nmovej pose=home\n", 3),
])
def test_a_program_whose_moves_and_waits_pass_the_hour_stops_planning_there(tmp_path, body,
                                                                             line):
    run = run_main("run", write(tmp_path, "long.weld", body), "--output", "none")
    run.assert_refused(f"line {line}", "allowed at most 3600 s")
    assert run.seconds < SECONDS, run.seconds


# ------------------------------------------------------------------ programs: size, count
def test_a_program_beyond_the_size_cap_is_refused_unread(tmp_path):
    line = "movel p=[1400, 0, 600, 180, 0, 180]\n"  # 35 bytes: a million are 35 MB
    program = write(tmp_path, "huge.weld", line * (17 * 2**20 // len(line)))
    run = run_measured("run", program, "--output", "none")
    run.assert_refused_within(SECONDS, ADDED_BYTES, "larger than 16 MiB")


def test_more_instructions_than_allowed_are_refused_before_they_are_parsed(tmp_path):
    program = write(tmp_path, "many.weld", "# many waits\n" + "wait 0\n" * 100_001)
    run = run_main("run", program, "--output", "none")
    run.assert_refused("many.weld:100002:1:", "at most 100000 instructions")
    assert run.seconds < SECONDS, run.seconds


def test_the_most_instructions_allowed_are_parsed():
    from programs.syntax import MAX_INSTRUCTIONS, ProgramError, parse_program

    assert len(parse_program("wait 0\n\n" * MAX_INSTRUCTIONS)) == MAX_INSTRUCTIONS
    with pytest.raises(ProgramError, match=f":{2 * MAX_INSTRUCTIONS + 1}:1: "):
        parse_program("wait 0\n\n" * MAX_INSTRUCTIONS + "wait 0\n")


def test_sixteen_million_blank_lines_run_in_little_memory(tmp_path):
    # Within the bounds, so it runs; its lines were a list of 16 million strings (~1 GB).
    alone = run_measured("run", write(tmp_path, "alone.weld", "wait 0.1\n"), "--output", "none")
    program = write(tmp_path, "blank.weld", "\n" * (16 * 2**20 - 100) + "wait 0.1\n")
    run = run_measured("run", program, "--output", "none")
    assert alone.code == 0 and run.code == 0, run.err
    text_bytes = 2 * 16 * 2**20  # the file's bytes and its text
    assert run.peak_bytes <= alone.peak_bytes + text_bytes + 50 * 2**20, \
        f"{run.peak_bytes / 2**20:.0f} MB, alone {alone.peak_bytes / 2**20:.0f} MB"


@pytest.mark.parametrize("breaks", ["\n", "\r\n", "\r", "\n\x0c", "\u2028", "\x85"])
def test_lines_are_numbered_as_the_listing_numbers_them(breaks):
    from programs.syntax import ProgramError, parse_program

    text = breaks.join(["# comment", "", "wait 1", "   ", "wait 2 # two", "wait x"])
    with pytest.raises(ProgramError) as raised:
        parse_program(text)
    listing = text.splitlines()  # the window's listing
    assert listing[raised.value.line - 1] == "wait x"
    good = text.replace("wait x", "wait 3")
    assert [i.line for i in parse_program(good)] == \
        [n for n, line in enumerate(good.splitlines(), start=1) if line.split("#")[0].strip()]


@pytest.mark.parametrize("special", ["FIFO", "directory"])
def test_a_program_or_cell_that_is_no_regular_file_is_refused_without_blocking(tmp_path,
                                                                                special):
    from special_files import special_files

    with special_files(tmp_path) as made, deadline(5.0):
        run_main("run", made[special], "--output", "none").assert_refused(
            str(made[special]), f"{'a FIFO' if special == 'FIFO' else 'a directory'}")
        run_main("run", FILLET, "--cell", made[special], "--output", "none").assert_refused(
            "cell file", f"{'a FIFO' if special == 'FIFO' else 'a directory'}")


def test_the_window_opens_a_fifo_or_an_oversized_program_without_blocking(tmp_path):
    from gui_testing import VirtualClock, started
    from special_files import special_files

    from er50_gui.controllers.operator_log import Level

    state = started(clock=VirtualClock())
    try:
        big = tmp_path / "big.weld"
        big.write_bytes(b"wait 0\n" * (17 * 2**20 // 7))
        with special_files(tmp_path) as made, deadline(5.0):
            for path, says in ((made["FIFO"], "a FIFO"), (big, "larger than 16 MiB")):
                assert state.program.open(path) is False
                errors = [e.text for e in state.log.entries if e.level is Level.ERROR]
                assert says in errors[-1], errors
    finally:
        state.close()


def test_a_program_that_is_not_utf8_is_refused_with_the_byte(tmp_path):
    program = tmp_path / "latin.weld"
    program.write_bytes(b"wait 1 # caf\xe9\n")
    run_main("run", program, "--output", "none").assert_refused("not UTF-8", "byte 12")


# ------------------------------------------------------------------ programs: digits, quoting
@pytest.mark.parametrize("body, column", [
    ("wait \u0661\u0664\n", 6),  # Arabic-Indic 14
    ("wait \uff11\n", 6),  # fullwidth 1
    ("speed 1_0\n", 7),
    ("movel p=[\u0661\u0664\u0660\u0660, 0, 600, 180, 0, 180]\n", 10),
    ("movej joints=[0, -60, \uff11\uff17\uff10, 0, 60, 0]\n", 23),
])
def test_program_numbers_are_ascii_digits_only(tmp_path, body, column):
    run = run_main("run", write(tmp_path, "digits.weld", body), "--output", "none")
    run.assert_refused(f"digits.weld:1:{column}:", "allowed")


@pytest.mark.parametrize("value", ["1_0", "\u0661\u0660", "\uff11"])
def test_from_line_is_ascii_digits_only(value):
    run_main("run", FILLET, "--from-line", value, "--output", "none").assert_refused(
        "--from-line", "whole number")


# Tokens as long as a line may be (MAX_LINE_CHARS, 10,000 characters): each quoted at most
# 80 characters; a longer line is refused by its length (below)
@pytest.mark.parametrize("body, fragment", [
    ("x" * 9_990 + "\n", "long.weld:1:1:"),  # an unknown instruction
    ("tool " + "t" * 9_990 + "!\n", "long.weld:1:6:"),  # a bad name
    ("movel p=[" + "1, " * 3_000 + "1]\n", "3001 values"),  # a pose of 3,001 values
    ("movej joints=[" + "1, " * 3_000 + "1]\n", "3001 values"),
    ("movel p=[1400, 0, 600, 180, 0, " + "9" * 9_900 + "]\n", "long.weld:1:9:"),
    ("robot " + "r" * 9_990 + "\n", "unknown robot"),  # a good name, no robot's
    ("tool " + "t" * 9_990 + "\n", "long.weld:1:6:"),  # a name the cell lacks
    ("wait 1 " + "1 " * 4_900 + "\n", "long.weld:1:8:"),  # words after words
])
def test_an_error_quotes_at_most_80_characters_of_a_bad_token(tmp_path, body, fragment):
    run = run_main("run", write(tmp_path, "long.weld", body), "--output", "none")
    run.assert_refused(fragment)
    assert len(run.err) < 600, run.err[:600]
    middle = len(body) // 2
    assert not any(body[middle + k:middle + k + QUOTED + 1] in run.err for k in range(3))
    assert run.seconds < SECONDS, run.seconds


@pytest.mark.parametrize("body", [
    "x" * 5_000_000 + "\n",  # seen: a 5 MB token quoted whole
    "tool " + "t" * 5_000_000 + "!\n",
    "movel p=[" + "1, " * 2_000_000 + "1]\n",  # a pose of 2 million values
    "wait 1  # " + "c" * 20_000 + "\n",  # a comment counts
])
def test_a_line_beyond_its_cap_is_refused_by_its_length_unscanned(tmp_path, body):
    program = write(tmp_path, "long.weld", "wait 0\n" + body)
    run = run_main("run", program, "--output", "none")
    run.assert_refused("long.weld:2:1:", f"a line of {len(body) - 1:,} characters",
                       "at most 10,000 characters a line")
    assert len(run.err) < 300, run.err[:300]
    assert run.seconds < SECONDS, run.seconds


# ------------------------------------------------------------------ cell files
def test_a_billion_laughs_cell_is_refused_within_the_bounds(tmp_path):
    cell = write(tmp_path, "laughs.yaml", f"tools: {{torch: {laughs(9)}}}\n")
    assert len(cell.read_bytes()) < 500
    run = run_measured("run", FILLET, "--cell", cell, "--output", "none")
    run.assert_refused_within(SECONDS, ADDED_BYTES, "cell file", "laughs.yaml",
                              "allowed at most")


@pytest.mark.parametrize("text, fragments", [
    ("[" * 100_000, ("nested deeper than",)),
    ("tools: {t: {xyz_mm: [" + "1" * 5000 + ", 0, 0]}}\n", ("5000 digits", "line 1")),
    ("tools: {}\nwobjs: {}\ntools: {torch: {}}\n", ("'tools'", "line 3", "line 1")),
    ("tools:\n  t: {xyz_mm: [0, 0, 1], xyz_mm: [0, 0, 2]}\n", ("'xyz_mm'", "line 2")),
    ("tools: &a {t: *a}\n", ("alias", "line 1")),
    ("tools: {t: {xyz_mm: " + "[" * 40 + "]" * 40 + "}}\n", ("nested deeper than",)),
])
def test_a_cell_file_over_a_bound_is_refused_naming_it(tmp_path, text, fragments):
    cell = write(tmp_path, "cell.yaml", text)
    run = run_main("run", FILLET, "--cell", cell, "--output", "none")
    run.assert_refused("cell file", str(cell), *fragments)
    assert run.seconds < SECONDS, run.seconds


def test_a_cell_file_beyond_the_size_cap_is_refused_unread(tmp_path):
    cell = tmp_path / "huge.yaml"
    cell.write_text("tools: {torch: {xyz_mm: [0, 0, 250]}}\n" + "#" * (17 * 2**20) + "\n")
    run = run_measured("run", FILLET, "--cell", cell, "--output", "none")
    run.assert_refused_within(SECONDS, ADDED_BYTES, "cell file", "larger than 16 MiB")


@pytest.mark.parametrize("entry", [
    "{xyz_mm: [" + "x" * 5_000_000 + ", 0, 0]}",
    "{xyz_mm: [0, 0, 250], wrong: " + "w" * 5_000_000 + "}",
    "e" * 5_000_000,
])
def test_a_cell_error_quotes_a_bad_value_briefly(tmp_path, entry):
    cell = write(tmp_path, "cell.yaml", f"tools: {{torch: {entry}}}\n")
    run = run_main("run", FILLET, "--cell", cell, "--output", "none")
    run.assert_refused(str(cell), "tools.torch")
    assert len(run.err) < 600, run.err[:600]


def test_a_cell_with_a_few_aliases_loads_as_before(tmp_path):
    text = ("tools:\n  torch: &down {xyz_mm: [0, 0, 250], rpy_deg: [0, 0, 0]}\n"
            "  spare: *down\nwobjs:\n  table: {xyz_mm: [1300, -300, 300], rpy_deg: [0, 0, 0]}\n")
    run = run_main("run", FILLET, "--cell", write(tmp_path, "cell.yaml", text), "--output",
                   "none")
    assert run.code == 0, run.err


# ------------------------------------------------------------------ robot files
@pytest.mark.parametrize("text, fragments", [
    (ER50_TEXT + "\nkind: leg\n", ("'kind'", "given twice")),
    (ER50_TEXT.replace("name: ER50-C20", "name: " + "1" * 5000), ("5000 digits", "line 8")),
    ("[" * 60_000, ("nested deeper than",)),  # within the robot file's 64 KiB
    (ER50_TEXT.replace("home_deg: [0, -60, 170, 0, 60, 0]",
                       f"home_deg: [0, -60, 170, 0, 60, {laughs(6)}]"), ("allowed at most",)),
])
def test_a_robot_file_over_a_bound_is_refused_naming_it(tmp_path, text, fragments):
    robot = write(tmp_path, "robot.yaml", text)
    run = run_main("fk", "--robot", robot, "--joints", 0, 0, 170, 0, 0, 0)
    run.assert_refused("robot file", str(robot), *fragments)
    assert len(run.err) < 600, run.err[:600]
    assert run.seconds < SECONDS, run.seconds


def test_the_shipped_files_load_as_plain_yaml_loads_them():
    from bounded_yaml import load_yaml

    files = [*sorted((ROOT / "config" / "robots").glob("*.yaml")),
             *sorted((ROOT / "config" / "scenes").glob("*.yaml")), ROOT / "config" / "cell.yaml"]
    for path in files:
        text = path.read_text()
        assert load_yaml(text) == yaml.safe_load(text), path


# ------------------------------------------------------------------ scene files
@pytest.mark.parametrize("text, fragments", [
    ("floor_z_mm: 0\nfloor_z_mm: 100\n", ("'floor_z_mm'", "line 2")),
    (f"floor_z_mm: {laughs(6)}\n", ("allowed at most",)),
    ("floor_z_mm: " + "7" * 5000 + "\n", ("5000 digits",)),
    ("obstacles: " + "[" * 1000 + "]" * 1000 + "\n", ("nested deeper than",)),
])
def test_a_scene_file_over_a_bound_is_refused_naming_it(tmp_path, text, fragments):
    from errors import DataFileError
    from outputs.scene import load_scene

    scene = write(tmp_path, "scene.yaml", text)
    with pytest.raises(DataFileError) as raised:
        load_scene(scene)
    message = str(raised.value)
    assert message.startswith(f"scene file {scene}: ") and "\n" not in message
    for fragment in fragments:
        assert fragment in message, message


def test_a_scene_file_beyond_the_size_cap_is_refused_unread(tmp_path):
    from errors import DataFileError
    from outputs.scene import load_scene

    scene = tmp_path / "huge.yaml"
    scene.write_text("floor_z_mm: 0\n" + "#" * (17 * 2**20) + "\n")
    with pytest.raises(DataFileError, match="larger than 16 MiB"):
        load_scene(scene)


# ------------------------------------------------------------------ seeded fuzz
MAX_RUN_S = 10.0
KEYWORDS = ["robot", "tool", "wobj", "speed", "zone", "movej", "movel", "movec", "weave", "arc",
            "set", "waitdi", "wait", "MoveL", "WAIT", "include", "x" * 100, "\u0661", ""]
ARGUMENTS = [
    "p=[1400, 0, 600, 180, 0, 180]", "p=[1,2,3]", "p=[1e999, 0, 0, 0, 0, 0]", "p=[",
    "joints=[0, -60, 170, 0, 60, 0]", "joints=[10, -50, 160, 5, 50, 5]", "joints=[\u0661]",
    "joints=[" + "1, " * 40 + "1]", "pose=home", "pose=nowhere", "speed=50", "speed=50%",
    "zone=fine", "zone=10", "via=[1400, 50, 600, 180, 0, 180]",
    "to=[1400, 100, 600, 180, 0, 180]", "on", "off", "schedule=1", "restart=5", "do=gas",
    "di=x", "value=1", "value=2", "timeout=1", "shape=zigzag", "width=4", "freq=2",
    "dwell=0.05", "1", "0.5", "3600", "1e3", "\uff11", "1_0", "-1", ".5", "torch", "table",
    "world", "er50", "leg", "[", "]", "=", "#", "x" * 200, "9" * 400, "p=p=p", "\x00",
]
# Lines a program may hold as written (near the ER50's home), to reach the planner often.
VALID_LINES = [
    "movej joints=[0, -60, 170, 0, 60, 0]", "movej joints=[10, -50, 160, 5, 50, 5] zone=10",
    "movej pose=home speed=50%", "movel p=[1706, 0, 973, 180, 10, 180]",
    "movel p=[1706, 50, 950, 180, 10, 180] speed=100 zone=5",
    "movec via=[1720, 30, 960, 180, 10, 180] to=[1706, 60, 973, 180, 10, 180]",
    "speed 200", "zone 5", "zone fine", "wait 0.2", "set do=gas value=1", "arc on schedule=2",
    "arc off", "waitdi di=x value=1 timeout=0.5", "weave shape=sine width=4 freq=2",
    "weave off", "tool torch", "wobj world", "robot er50",
]
SEPARATORS = [" ", "  ", "\t", "\u00a0", ","]
BREAKS = ["\n", "\r\n", "\r", "\x0c", "\u2028", "\n\n# comment\n"]
YAML_PIECES = [
    "tools:", "wobjs:", "\n  torch: ", "\n  table: ", "{", "}", "[", "]", ", ", ": ", "\n",
    "  ", "- ", "xyz_mm: ", "rpy_deg: ", "[0, 0, 250]", "[1300, -300, 300]", "[0, 0, 0]",
    "&a ", "*a", "&b ", "*b", "<<: ", "!!int ", "!!float ", "!!binary ", "!!timestamp ",
    "!!set ", "!!python/object ", "? ", "'", '"', "1e999", "nan", ".inf", "0x1F", "0o17",
    "1_000", "190:20:30", "2001-13-45", "\u0661", "x" * 100, "9" * 40, "#", "---", "...",
    "%YAML 1.1\n", "~", "null", "true", "\t", "\x00", "\ufeff", "[" * 40, "]" * 40,
]
characters = st.characters(blacklist_categories=("Cs",))


@st.composite
def programs(draw) -> str:
    """Mostly lines as written, some of them with one word replaced, some random."""
    lines = []
    for _ in range(draw(st.integers(0, 8))):
        words = draw(st.sampled_from(VALID_LINES)).split(" ")
        if draw(st.integers(0, 11)) == 0:  # one word replaced
            words[draw(st.integers(0, len(words) - 1))] = draw(st.one_of(
                st.sampled_from(ARGUMENTS + KEYWORDS), st.text(characters, max_size=12)))
        elif draw(st.integers(0, 15)) == 0:  # a random line
            words = [draw(st.sampled_from(KEYWORDS))] + draw(st.lists(
                st.one_of(st.sampled_from(ARGUMENTS), st.text(characters, max_size=12)),
                max_size=4))
        separator = draw(st.sampled_from(SEPARATORS)) if draw(st.integers(0, 15)) == 0 else " "
        lines.append(separator.join(words))
    return draw(st.sampled_from(BREAKS)).join(lines)


def assert_contract(run, argv) -> None:
    assert run.code in (0, 1, 2), (argv, run.err[-500:])
    assert "Traceback" not in run.err + run.out, argv
    if run.code == 2:
        assert run.err_lines[-1].startswith("error: ") and len(run.err) < 2000, run.err[:2000]
    assert run.seconds <= MAX_RUN_S, (argv, run.seconds)


@settings(max_examples=300, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(text=programs(), from_line=st.sampled_from([None, "1", "3", "1_0", "\u0661"]))
def test_random_programs_never_reach_an_internal_error(tmp_path, text, from_line):
    program = tmp_path / "fuzz.weld"
    program.write_text(text, encoding="utf-8", newline="")
    argv = ["run", program, "--output", "none"] + \
        ([] if from_line is None else ["--from-line", from_line])
    assert_contract(run_main(*argv), argv)


@settings(max_examples=200, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(pieces=st.lists(st.one_of(st.sampled_from(YAML_PIECES), st.text(characters, max_size=8)),
                       max_size=40),
       raw=st.booleans(), data=st.binary(max_size=200))
def test_random_cell_files_never_reach_an_internal_error(tmp_path, pieces, raw, data):
    program = write(tmp_path, "cell.weld", "tool torch\nwobj table\nwait 0.1\n")
    cell = tmp_path / "cell.yaml"
    if raw:
        cell.write_bytes(data)
    else:
        cell.write_text("".join(pieces), encoding="utf-8", newline="")
    argv = ["run", program, "--cell", cell, "--output", "none"]
    assert_contract(run_main(*argv), argv)


@settings(max_examples=200, derandomize=True, deadline=None)
@given(pieces=st.lists(st.one_of(st.sampled_from(YAML_PIECES + ["floor_z_mm: ", "obstacles: ",
                                                                "name: ", "kind: ", "joints: "]),
                                 st.text(characters, max_size=8)), max_size=40))
def test_random_yaml_is_a_document_or_one_refusal_for_every_file_kind(pieces):
    """Robot, cell and scene files share the loader: a document or YamlRefused, and each
    parser turns any document into its file or its own one-line error."""
    from bounded_yaml import YamlRefused, load_yaml
    from errors import ControllerError
    from kinematics.spec import parse_spec
    from outputs.scene import parse_scene
    from programs.cell import parse_cell

    try:
        document = load_yaml("".join(pieces))
    except YamlRefused as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 400, str(exc)
        return
    for parse in (parse_spec, parse_cell, parse_scene):
        try:
            parse(document, "fuzz.yaml")
        except ControllerError as exc:
            assert "\n" not in str(exc) and len(str(exc)) < 1000, str(exc)
