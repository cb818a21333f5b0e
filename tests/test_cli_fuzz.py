"""Random bytes and random token sequences to every command (issue 10).

Whatever is typed, the CLI answers within a bounded time with exit 0, 1 or 2
and never a traceback: 3 is an internal error, a bug. Seeded and bounded in
count (hypothesis, ``derandomize``); most runs go through ``main.main`` in
this process, a handful through real processes for the contract as a shell
sees it. Nothing is written outside a temporary directory: every command that
writes is given its file there last (the last occurrence of an option wins)
and every motion is planned only (``--output none``).
"""

from __future__ import annotations

import functools
import subprocess
import sys
import time

import pytest
from cli_run import ROOT, run_main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

MAX_RUN_S = 10.0
COMMANDS = {
    "robots": [],
    "fk": ["--joints"],
    "solve": ["--pose", "--current"],
    "replay": ["FILE", "--speed", "--rate", "--start-joints", "--override", "--allow-partial",
               "--export", "--plot", "--output", "--sim-gui", "--scene", "--urdf", "--ros-topic"],
    "step": ["--length", "--height", "--duration", "--steps", "--swing-fraction", "--rate",
             "--start-joints", "--override", "--export", "--plot"],
    "poses list": [], "poses save": ["NAME", "--joints", "--pose", "--current", "--overwrite"],
    "poses show": ["NAME"], "poses rename": ["NAME", "NAME"], "poses delete": ["NAME"],
    "urdf": [],
    "derive": ["--latex"],
}
COMMON = ["--robot", "--json", "--help"]
NUMBERS = ["0", "1", "-1", "20", "170", "-90", "1443.5", "1663", "0.5", "-1e1", "1e-3", "1e308",
           "-1e308", "1e-300", "nan", "-inf", "1_000", "\u0661", "0x1", "", " ", "5000"]
WORDS = ["er50", "leg", "sim", "ros", "none", "a,b", "-", "--", "-x", "../", "home", "x" * 40]

text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
               max_size=20)


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    """A directory for the files the tokens may name, with a lab cache of its own.

    The shipped robots are derived once beforehand, untimed: a cold SymPy
    derivation of the ER50 is the lab's own budget (seconds, more under load),
    not what this test bounds.
    """
    from lab.derivation import derive

    directory = tmp_path_factory.mktemp("fuzz")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(directory / "cache"))
        for robot in ("er50", "leg"):
            derive(robot)
        yield directory


def tokens_for(command: str, sandbox, data) -> list[str]:
    options = COMMANDS[command] + COMMON
    files = [str(sandbox / "robot.yaml"), str(sandbox / "path.csv"),
             str(ROOT / "config" / "paths" / "er50_weld_seam.csv"),
             str(ROOT / "config" / "paths" / "leg_foot_path.csv"), str(sandbox)]
    token = st.one_of(st.sampled_from(options), st.sampled_from(NUMBERS), st.sampled_from(WORDS),
                      st.sampled_from(files), text)
    argv = command.split() + data.draw(st.lists(token, max_size=12), label="tokens")
    # Last, so they win over any drawn: written files stay in the sandbox, nothing plays.
    if command.startswith("poses"):
        argv += ["--poses-file", str(sandbox / "poses.json")]
    if command == "urdf":
        argv += ["--out", str(sandbox / "out.urdf")]
    if command in ("replay", "step"):
        argv += ["--output", "none"]
        if "--export" in argv:
            argv += ["--export", str(sandbox / "out.csv")]
        if "--plot" in argv:
            argv += ["--plot", str(sandbox / "out.png")]
    return argv


@settings(max_examples=300, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(sorted(COMMANDS)), robot=st.binary(max_size=300),
       path=st.binary(max_size=300), data=st.data())
def test_random_tokens_and_files_never_reach_an_internal_error(sandbox, command, robot, path,
                                                               data):
    (sandbox / "robot.yaml").write_bytes(robot)
    (sandbox / "path.csv").write_bytes(path)
    argv = tokens_for(command, sandbox, data)
    run = run_main(*argv)
    assert run.code in (0, 1, 2), (argv, run.err)
    assert "Traceback" not in run.err + run.out, argv
    if run.code == 2:
        assert len(run.err_lines) >= 1 and run.err_lines[-1].startswith("error: "), run.err
    assert run.seconds <= MAX_RUN_S, (argv, run.seconds)


def test_random_bytes_and_tokens_in_real_processes(tmp_path):
    """The contract as a shell sees it: arguments that are not UTF-8, a binary robot file."""
    robot = tmp_path / "robot.yaml"
    robot.write_bytes(bytes(range(256)) * 4)
    cases = [
        (["fk", "--robot", str(robot), "--joints", "0"], 2),
        ([b"fk", b"--joints", b"\xff\xfe", b"0"], 2),
        (["solve", "--pose", "1e308", "-1e1", "0"], 2),
        (["replay", str(ROOT / "config" / "paths" / "er50_weld_seam.csv"), "--speed", "0.001"], 2),
        (["fk", "--joints", "-1e1", "0", "170", "0", "0", "0"], 0),
    ]
    started = time.monotonic()
    processes = [subprocess.Popen([sys.executable, str(ROOT / "main.py"), *argv], cwd=ROOT,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE)
                 for argv, _ in cases]
    for (argv, expected), process in zip(cases, processes, strict=True):
        out, err = process.communicate(timeout=60)
        assert process.returncode == expected, (argv, err)
        assert b"Traceback" not in err
        if expected == 2:
            lines = err.decode(errors="replace").strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: "), (argv, err)
    # Five processes on a shared 2-core machine, each a toolbox import: 10 s each at most.
    assert time.monotonic() - started <= MAX_RUN_S * len(cases) / 2


# serve's requests (issue 20): every key of every op with values from the edges of what JSON
# carries, and keys no op has; each answered in one valid JSON line, never an internal error.
SERVE_KEYS = ["id", "op", "x", "joints_deg", "pose", "current_deg", "move", "start_deg",
              "goal_deg", "speed_mm_s", "override", "rate_hz", "samples"]
json_scalar = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
                        st.floats(allow_nan=False, allow_infinity=False), text,
                        st.sampled_from(["fk", "solve", "plan", "movej", "movel"]))
json_value = st.recursive(json_scalar, lambda inner: st.one_of(
    st.lists(inner, max_size=8), st.dictionaries(text, inner, max_size=4)), max_leaves=24)
joint_like = st.lists(st.one_of(st.floats(-400, 400), st.sampled_from([1e308, -1e308, 0])),
                      max_size=8)


@functools.cache
def _server():
    from cli.serve_commands import Server
    from robot_model import load_robot

    return Server(load_robot("er50", toolbox=False))


edge = st.one_of(st.floats(-3000, 3000), st.sampled_from([0, -1, 1e-300, 1e308, 10**30]))
pose_like = st.lists(st.one_of(st.floats(-2500, 2500), edge), min_size=3, max_size=6)
# well-formed but for their values, so that planning and solving run (not only the checks)
near_valid = st.one_of(
    st.fixed_dictionaries({"op": st.just("fk"), "joints_deg": joint_like}),
    st.fixed_dictionaries({"op": st.just("solve"), "pose": pose_like},
                          optional={"current_deg": joint_like}),
    st.fixed_dictionaries({"op": st.just("plan"), "move": st.sampled_from(["movej", "movel"])},
                          optional={"pose": pose_like, "goal_deg": joint_like,
                                    "start_deg": joint_like, "speed_mm_s": edge,
                                    "override": edge, "rate_hz": edge,
                                    "samples": st.booleans()}))


@settings(max_examples=300, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(request=st.one_of(near_valid, st.dictionaries(st.sampled_from(SERVE_KEYS),
                                                     st.one_of(json_value, joint_like),
                                                     max_size=7)),
       op=st.sampled_from(["fk", "solve", "plan", None, None, None]))
def test_random_serve_requests_are_answered_in_one_line_never_an_internal_error(request, op):
    import json

    from cli.serve_commands import _encoded

    if op is not None and "op" not in request:
        request = {**request, "op": op}
    started = time.perf_counter()
    answer = _server().answer(json.dumps(request).encode())
    assert time.perf_counter() - started <= MAX_RUN_S, request
    decoded = json.loads(_encoded(answer))  # one line the client can read
    assert isinstance(decoded, dict) and isinstance(decoded.get("ok"), bool), decoded
    assert "internal error" not in decoded.get("error", ""), (request, decoded)
