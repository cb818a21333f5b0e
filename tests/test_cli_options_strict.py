"""Every numeric option takes ASCII numbers only; step's bounds; the window's options on main.py.

Issue 20 items 7 and 8. The numeric options are found by walking the parsers of
``main.py`` (every command, the window's too), so a new option is covered
without being listed here: an option is numeric when its type turns "1" into a
number. Each bad value is followed by ``--help``, so a value wrongly accepted
shows as exit 0 (the help), never as a command that runs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import pytest
from cli_run import ROOT, run_main, run_process

MAX_ERROR_CHARS = 200
BAD_NUMBERS = {"arabic-indic": "\u0661\u0664\u0660\u0660", "fullwidth": "\uff11",
               "underscore": "1_0", "5 MB": "1" * 5_000_000}


def _parsers(parser, path=()):
    """(command path, parser) of ``parser`` and every subcommand's under it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            seen = set()
            for name, sub in action.choices.items():
                if id(sub) not in seen:
                    seen.add(id(sub))
                    yield from _parsers(sub, (*path, name))


def _numeric(action) -> bool:
    try:
        return isinstance(action.type("1"), int | float)
    except (argparse.ArgumentTypeError, ValueError, TypeError):
        return False


def _all_typed_options():
    import main

    return [(path, action) for path, parser in _parsers(main.build_parser())
            for action in parser._actions if action.type is not None]


NUMERIC_OPTIONS = sorted({(" ".join(path), action.option_strings[-1])
                          for path, action in _all_typed_options() if _numeric(action)})


def test_the_walk_finds_the_numeric_options_of_every_kind():
    found = set(NUMERIC_OPTIONS)
    assert {("step", "--duration"), ("step", "--steps"), ("monitor", "--port"),
            ("window", "--monitor"), ("run", "--from-line"), ("poses save", "--joints"),
            ("ros2-ik-server", "--max-requests")} <= found
    assert len(found) >= 25


def test_no_option_parses_with_float_or_int():
    loose = [(path, action.option_strings) for path, action in _all_typed_options()
             if action.type in (float, int)]
    assert not loose


@pytest.mark.parametrize("kind", sorted(BAD_NUMBERS))
@pytest.mark.parametrize("command, option", NUMERIC_OPTIONS)
def test_a_number_in_other_digits_or_too_long_is_refused_in_one_short_line(command, option,
                                                                           kind):
    text = BAD_NUMBERS[kind]
    run = run_main(*command.split(), option, text, "--help")
    run.assert_refused(f"argument {option}")
    assert len(run.err) <= MAX_ERROR_CHARS, run.err[:300]
    assert text[:80] in run.err if len(text) > 80 else repr(text) in run.err


@pytest.mark.parametrize("command, option", NUMERIC_OPTIONS)
def test_an_ascii_number_is_still_taken(command, option):
    run = run_main(*command.split(), option, "12", "--help")
    assert run.code == 0 and "usage:" in run.out, run.err


def test_floats_take_sign_point_and_exponent_whole_numbers_a_sign():
    from cli.option_numbers import finite_float, whole_number

    assert [finite_float(t) for t in ("-1e1", ".5", "+1.5E-3", " 2 ")] == [-10.0, 0.5, 0.0015, 2]
    assert [whole_number(t) for t in ("+3", "-0", "007")] == [3, 0, 7]
    for text in ("1.0", "1e3", "9" * 19, ""):
        with pytest.raises(argparse.ArgumentTypeError, match="whole number"):
            whole_number(text)


def test_a_long_value_through_a_real_process_is_one_short_line():
    run = run_process("fk", "--joints", "1" * 100_000, 0, 0, 0, 0, 0)  # argv's 128 KiB cap
    run.assert_refused("argument --joints", "(100000 characters)")
    assert len(run.err) <= MAX_ERROR_CHARS


def test_a_choice_is_quoted_briefly():
    run = run_main("window", "--output", "x" * 1_000_000)
    run.assert_refused("invalid choice", "(1000000 characters)", "'none'")
    assert len(run.err) <= MAX_ERROR_CHARS


def test_extra_arguments_are_quoted_briefly_too():
    run = run_main("robots", "x" * 5_000_000)
    run.assert_refused("unrecognized arguments: xxx", "characters)")
    assert len(run.err) <= 400


# ------------------------------------------------------------------ step's bounds
STEP = ("step", "--robot", "leg", "--length", 300, "--height", 50)


@pytest.mark.parametrize("option, value, fragment", [
    ("--duration", "1e-300", "duration 1e-300 s: allowed 0.001 <= duration <= 600 s"),
    ("--duration", "601", "duration 601 s: allowed 0.001 <= duration <= 600 s"),
    ("--swing-fraction", "1e-300", "swing fraction 1e-300: allowed 0.01 <= swing fraction"),
    ("--swing-fraction", "0.999", "allowed 0.01 <= swing fraction <= 0.99"),
])
def test_a_step_outside_its_bounds_is_refused(option, value, fragment):
    args = {"--duration": "1", "--swing-fraction": "0.5", option: value}
    run = run_main(*STEP, *(x for item in args.items() for x in item), "--output", "none")
    run.assert_refused(fragment)
    assert len(run.err) <= MAX_ERROR_CHARS


def test_the_shortest_step_allowed_is_slowed_by_a_bounded_factor():
    """The tightest corner: the shortest duration, the smallest swing, the slowest rate."""
    run = run_main(*STEP, "--duration", "0.001", "--swing-fraction", "0.01", "--rate", "1",
                   "--output", "none", "--json")
    assert run.code == 0, run.err
    message = json.loads(run.out)["message"]
    factor = message.split("Played ")[1].split(" times slower")[0]
    assert float(factor) <= 1e7 and len(factor) <= 12, message


# ------------------------------------------------------------------ the window on main.py
def test_main_window_help_lists_the_windows_options():
    run = run_main("window", "--help")
    assert run.code == 0
    for option in ("--state-file", "--robot", "--output", "--mode", "--poses", "--path",
                   "--monitor"):
        assert option in run.out


@pytest.mark.parametrize("argv, fragment", [
    (("window", "--output", "bogus"), "invalid choice: 'bogus'"),
    (("window", "--monitor", "1_0"), "not a whole number"),
    (("window", "--speed", "1"), "unrecognized arguments: --speed"),
    (("--state-file",), "argument --state-file: expected one argument"),
])
def test_a_bad_window_option_is_one_line(argv, fragment):
    run_main(*argv).assert_refused(fragment)


def test_the_window_never_writes_its_state_over_the_path_it_opens():
    seam = ROOT / "config" / "paths" / "er50_weld_seam.csv"
    run_main("window", "--state-file", seam, "--path", seam).assert_refused(
        "--state-file", "the path the window opens")


def test_python_m_er50_gui_refuses_in_one_line_too():
    done = subprocess.run([sys.executable, "-m", "er50_gui", "--mode", "fast"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip().splitlines() == [
        "error: argument --mode: invalid choice: 'fast' (choose from 't1', 't2', 'auto')"]


@pytest.mark.display
def test_a_window_option_first_opens_the_window_with_it(xvfb_display, tmp_path):
    state_file = tmp_path / "state.json"
    log_file = tmp_path / "app.log"
    with log_file.open("w") as log:
        process = subprocess.Popen(
            [sys.executable, str(ROOT / "main.py"), "--state-file", str(state_file),
             "--output", "none", "--poses", str(tmp_path / "poses.json")],
            cwd=ROOT, env=xvfb_display.env(), stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60.0
        state = None
        while time.monotonic() < deadline and process.poll() is None:
            try:
                state = json.loads(state_file.read_text())
            except (FileNotFoundError, json.JSONDecodeError):
                state = None
            if state and state["window"]["usable_after_s"] is not None:
                break
            time.sleep(0.1)
        assert state and state["window"]["usable_after_s"] is not None, log_file.read_text()
    finally:
        process.terminate()  # SIGTERM: the window closes as with its close button
        try:
            process.wait(timeout=15.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    assert process.returncode == 0, log_file.read_text()[-2000:]
