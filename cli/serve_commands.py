"""``serve --stdio``: JSON lines in, JSON lines out, for programs that keep one process.

One request per line, one answer per line, in order, each flushed. A request is
a JSON object with ``op`` (``fk``, ``solve``, ``plan``) and the op's keys in mm
and degrees (docs/cli.md, "serve"); ``id``, if given, is echoed. An answer is
``{"id", "ok": true, "op", ...}`` or ``{"id", "ok": false, "error": "..."}``
where the error names what was allowed; the process keeps serving after any bad
line and ends at the end of its input. The robot is chosen once (``--robot``)
and loaded without the toolbox (:func:`robot_model.load_robot`); the planner is
imported at the first ``plan``. Numbers in answers carry every digit (FK of a
solution meets its target to 1e-9), unlike the CLI's rounded ``--json``.
"""

from __future__ import annotations

import json
import math
import sys

from cli.common import EXIT_OK, add_robot_argument, check_joints_deg, load_robot_arg
from errors import ControllerError, InputError
from json_requests import NotJson, decode, encode, id_problem
from units import deg_to_rad, mm_to_m, pose_to_operator, rad_to_deg

MAX_LINE_BYTES = 64 * 1024  # a request is a few hundred bytes
# A plan's samples in one answer line: 20,000 samples of 7 joints are about 2 MB of JSON.
MAX_REPLY_SAMPLES = 20_000
MOVES = ("movej", "movel")
KEYS = {
    "fk": {"joints_deg"},
    "solve": {"pose", "current_deg"},
    "plan": {"move", "start_deg", "goal_deg", "pose", "speed_mm_s", "override", "rate_hz",
             "samples"},
}
REQUIRED = {"fk": {"joints_deg"}, "solve": {"pose"}, "plan": {"move"}}
ALLOWED = {op: frozenset(keys | {"id", "op"}) for op, keys in KEYS.items()}
EXAMPLE = '{"id": 1, "op": "fk", "joints_deg": [0, -90, 180, 0, 0, 0]}'


def register(subparsers) -> None:
    serve = subparsers.add_parser(
        "serve", help="answer fk, solve and plan requests, one JSON object per line")
    add_robot_argument(serve)
    serve.add_argument("--stdio", action="store_true",
                       help="read requests from stdin, answer on stdout (the only transport)")
    serve.set_defaults(handler=run_serve)


def run_serve(args) -> int:
    if not args.stdio:
        raise InputError("serve needs --stdio (requests on stdin, answers on stdout; the only "
                         "transport)")
    server = Server(load_robot_arg(args, toolbox=False))
    serve_lines(server, sys.stdin.buffer, sys.stdout)
    return EXIT_OK


def serve_lines(server, stdin, stdout) -> None:
    """Answer every line of ``stdin`` (binary) on ``stdout`` (text) until its end."""
    while True:
        line = stdin.readline(MAX_LINE_BYTES + 1)
        if not line:
            return
        if len(line) > MAX_LINE_BYTES:
            while line and not line.endswith(b"\n"):  # the rest of the line, unread
                line = stdin.readline(MAX_LINE_BYTES)
            answer = _error(None, f"a request line is at most {MAX_LINE_BYTES} bytes; this one "
                                  "is longer")
        elif not line.strip():
            continue
        else:
            answer = server.answer(line)
        stdout.write(_encoded(answer) + "\n")
        stdout.flush()


def _encoded(answer: dict) -> str:
    """The answer's line; one that cannot be encoded becomes an error line (never the end)."""
    try:
        return encode(answer)
    except (ValueError, TypeError, RecursionError) as exc:
        request_id = answer.get("id")
        try:
            encode(request_id)
        except (ValueError, TypeError, RecursionError):
            request_id = None
        return encode(_error(request_id, f"the answer cannot be written as JSON "
                                         f"({exc.__class__.__name__}: {str(exc)[:200]})"))


class Server:
    """Requests -> answers for one robot. :meth:`answer` never raises for bad input."""

    def __init__(self, model):
        self.model = model
        self._ops = {"fk": self._fk, "solve": self._solve, "plan": self._plan}
        from cli.kinematics_commands import current_joints, parse_target, solve_payload

        self._parse_target, self._solve_payload = parse_target, solve_payload
        self._current_joints = current_joints  # the CLI's --current check: within the ranges
        self._pose_counts = _pose_counts(model)

    def answer(self, line: bytes) -> dict:
        try:
            request = decode(line)
        except NotJson as exc:
            return _error(None, f"not JSON ({exc}); a request is one JSON object per "
                                f"line, e.g. {EXAMPLE}")
        if not isinstance(request, dict):
            return _error(None, f"a request is a JSON object with 'op' (allowed: "
                                f"{', '.join(KEYS)}), e.g. {EXAMPLE}")
        request_id = request.get("id")
        problem = id_problem(request_id)
        if problem is not None:
            return _error(None, problem)
        op = request.get("op")
        if not isinstance(op, str) or op not in KEYS:  # (a list or an object is not hashable)
            shown = json.dumps(op)[:40] if op is not None else "missing"
            return _error(request_id, f"op {shown}: allowed {', '.join(KEYS)}")
        allowed = ALLOWED[op]
        if not request.keys() <= allowed:
            unknown = sorted(str(key) for key in request if key not in allowed)
            return _error(request_id, f"{op}: unknown key {unknown[0][:40]!r}; allowed: "
                                      f"{', '.join(sorted(allowed))}")
        if not REQUIRED[op] <= request.keys():
            missing = sorted(REQUIRED[op] - request.keys())
            return _error(request_id, f"{op}: key {missing[0]!r} is missing")
        try:
            payload = self._ops[op](request)
        except ControllerError as exc:
            return _error(request_id, f"{op}: {exc}")
        except Exception as exc:  # a bug: said in the answer, and the next request is served
            return _error(request_id, f"{op}: internal error ({exc.__class__.__name__}: "
                                      f"{str(exc)[:200]})")
        return {"id": request_id, "ok": True, "op": op, **payload}

    # ------------------------------------------------------------------ ops
    def _fk(self, request) -> dict:
        from motion.plan_checks import outside_ranges

        model = self.model
        joints = deg_to_rad(check_joints_deg(_numbers(request["joints_deg"], "joints_deg",
                                                      (model.n,)), model.n, "joints_deg"))
        xyz_mm, rpy_deg = pose_to_operator(model.fk(joints))
        return {"xyz_mm": xyz_mm.tolist(), "rpy_deg": rpy_deg.tolist(),
                "outside_ranges": outside_ranges(model, joints)}

    def _solve(self, request) -> dict:
        model = self.model
        target = self._parse_target(model, _numbers(request["pose"], "pose", self._pose_counts))
        current = None if "current_deg" not in request else self._current_joints(
            model, _numbers(request["current_deg"], "current_deg", (model.n,)), "current_deg")
        return self._solve_payload(model.ik(target, current), digits=None)

    def _plan(self, request) -> dict:
        import trajectory_planner as planner  # only when a program plans

        model = self.model
        move = request["move"]
        if move not in MOVES:
            raise InputError(f"move {json.dumps(move)[:40]}: allowed {', '.join(MOVES)}")
        start = self._joints(request, "start_deg")
        start = model.home.copy() if start is None else start
        override = _number(request.get("override", 1.0), "override")
        rate = _number(request.get("rate_hz", planner.DEFAULT_RATE_HZ), "rate_hz")
        samples = request.get("samples", False)
        if not isinstance(samples, bool):
            raise InputError("samples must be true or false")
        if move == "movej":
            if ("goal_deg" in request) == ("pose" in request):
                raise InputError("movej takes one of goal_deg [deg] or pose [mm, deg]")
            if "speed_mm_s" in request:
                raise InputError("movej: speed_mm_s is for movel; movej takes override")
            if "goal_deg" in request:
                goal = self._joints(request, "goal_deg")
            else:
                goal = self._goal_of_pose(request, start)
            result = planner.plan_movej(model, start, goal, override, rate)
        else:
            if "pose" not in request or "speed_mm_s" not in request or "goal_deg" in request:
                raise InputError("movel takes pose [mm, deg] and speed_mm_s [mm/s]")
            from cli.kinematics_commands import parse_target

            target = parse_target(model, _numbers(request["pose"], "pose", _pose_counts(model)))
            speed = float(mm_to_m(_number(request["speed_mm_s"], "speed_mm_s")))
            result = planner.plan_movel(model, start, target, speed, rate, override)
        return _plan_payload(result, samples)

    def _goal_of_pose(self, request, start):
        from cli.kinematics_commands import parse_target

        model = self.model
        target = parse_target(model, _numbers(request["pose"], "pose", _pose_counts(model)))
        found = model.ik(target, start)
        if found.q is None:
            raise InputError(f"pose: {found.message}")
        return found.q

    def _joints(self, request, key):
        if key not in request:
            return None
        n = self.model.n
        return deg_to_rad(check_joints_deg(_numbers(request[key], key, (n,)), n, key))


def _plan_payload(result, samples: bool) -> dict:
    trajectory = result.trajectory
    payload = {"status": result.status.value, "message": result.message,
               "fraction": round(result.fraction, 6), "failed_index": result.failed_index,
               "duration_s": None if trajectory is None else round(trajectory.duration, 6),
               "samples": 0 if trajectory is None else len(trajectory.times)}
    if trajectory is not None:
        payload["end_deg"] = rad_to_deg(trajectory.q[-1]).tolist()
    if samples and trajectory is not None:  # every digit: a program replays these
        if len(trajectory.times) > MAX_REPLY_SAMPLES:
            raise InputError(f"the plan has {len(trajectory.times)} samples; an answer carries "
                             f"at most {MAX_REPLY_SAMPLES}: lower rate_hz or ask without "
                             "samples")
        payload["t_s"] = trajectory.times.tolist()
        payload["joints_deg"] = rad_to_deg(trajectory.q).tolist()
    return payload


def _pose_counts(model) -> tuple[int, ...]:
    return (3,) if model.position_only else (3, 6)


def _numbers(value, key: str, counts: tuple[int, ...]) -> list[float]:
    if not isinstance(value, list) or len(value) not in counts:
        expected = " or ".join(str(c) for c in counts)
        raise InputError(f"{key} must be a list of {expected} numbers")
    # The usual request first, in one pass (JSON gives exactly int and float; bool is not
    # a number here); anything else goes through _number, which says what is wrong.
    try:
        numbers = [float(v) for v in value if type(v) is float or type(v) is int]
    except OverflowError:  # an int beyond float
        numbers = []
    if len(numbers) == len(value) and all(map(math.isfinite, numbers)):
        return numbers
    return [_number(v, f"{key}[{i}]") for i, v in enumerate(value)]


def _number(value, key: str) -> float:
    # bool is an int in Python, not a number in a request; a huge int overflows float()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{key} must be a number, got {json.dumps(value)[:40]}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise InputError(f"{key} must be a finite number")
    return number


def _error(request_id, message: str) -> dict:
    return {"id": request_id, "ok": False, "error": message}
