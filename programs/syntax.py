"""The ``*.weld`` program text: one instruction per line, parsed into :class:`Instruction`.

``#`` starts a comment, blank lines are ignored, keywords are case-insensitive,
arguments are ``key=value`` (a few instructions take one bare word or number).
Numbers are integers or decimals; a pose is ``[x, y, z, roll, pitch, yaw]`` in
mm and degrees, a joint vector ``[j1, ..., jn]`` in degrees. Everything found
wrong raises :class:`ProgramError` naming the file, line and column, what was
found and what is allowed. Values stay in operator units here; ranges are
checked here so that an error points at the text.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from errors import InputError

# Ranges of the operator's numbers (mm, mm/s, deg, s, Hz).
MAX_SPEED_MM_S = 5000.0
MAX_ZONE_MM = 1000.0
MAX_COORDINATE_MM = 100_000.0
MAX_ANGLE_DEG = 720.0
MAX_WEAVE_WIDTH_MM = 100.0
MAX_WEAVE_FREQ_HZ = 20.0
MAX_WAIT_S = 3600.0
MAX_SCHEDULE = 9999
MAX_RESTART_MM = 100.0  # a re-strike's overlap back along the seam
DEFAULT_RESTART_MM = 5.0
MAX_JOINTS = 12
WEAVE_SHAPES = ("zigzag", "sine", "triangle")

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)\Z")
# A token: key=[...], key=word, [...] or a word; anything else is one bad character.
_TOKEN = re.compile(r"\s*(?:([A-Za-z_]\w*)=)?(\[[^\]]*\]?|[^\s\[\]=]+)|\s*(\S)")


class ProgramError(InputError):
    """A program line that cannot be accepted: where, what was found, what is allowed."""

    def __init__(self, source: str, line: int, column: int, found: str, allowed: str):
        super().__init__(f"{source}:{line}:{column}: found {found}; allowed {allowed}")
        self.source, self.line, self.column = source, line, column
        self.found, self.allowed = found, allowed


@dataclass(frozen=True)
class Value:
    """One argument's value in operator units, with its column (1-based) for errors."""

    value: object  # float, str, tuple[float, ...]
    column: int
    text: str


@dataclass(frozen=True)
class Instruction:
    line: int  # 1-based
    column: int  # of the keyword
    keyword: str  # lower case
    args: dict[str, Value] = field(default_factory=dict)  # bare words under "" (at most one)
    text: str = ""  # the line as written, without its comment


# keyword -> (bare word kind or None, {key: kind}, required keys); kinds are checked below.
_FORMS = {
    "robot": ("name", {}, ()),
    "tool": ("name", {}, ()),
    "wobj": ("name", {}, ()),
    "speed": ("speed", {}, ()),
    "zone": ("zone", {}, ()),
    "movej": (None, {"pose": "name", "joints": "joints", "p": "pose", "speed": "percent",
                     "zone": "zone"}, ()),
    "movel": (None, {"p": "pose", "speed": "speed", "zone": "zone"}, ("p",)),
    "movec": (None, {"via": "pose", "to": "pose", "speed": "speed", "zone": "zone"},
              ("via", "to")),
    "weave": ("off?", {"shape": "shape", "width": "width", "freq": "freq", "dwell": "dwell"},
              ()),
    "arc": ("onoff", {"schedule": "schedule", "restart": "restart"}, ()),
    "set": (None, {"do": "name", "value": "bit"}, ("do", "value")),
    "waitdi": (None, {"di": "name", "value": "bit", "timeout": "timeout"}, ("di", "value")),
    "wait": ("seconds", {}, ()),
}

_ALLOWED = {
    "name": "a name of letters, digits, '_', '.', '-' starting with a letter or '_'",
    "speed": f"a TCP speed 0 < v <= {MAX_SPEED_MM_S:g} mm/s",
    "zone": f"'fine' or a blend radius 0 < r <= {MAX_ZONE_MM:g} mm",
    "percent": "a joint speed 0 < v <= 100 % written like 50%",
    "joints": f"[j1, ..., jn], 1 to {MAX_JOINTS} angles |j| <= {MAX_ANGLE_DEG:g} deg",
    "pose": (f"[x, y, z, roll, pitch, yaw] with |x|, |y|, |z| <= {MAX_COORDINATE_MM:g} mm "
             f"and angles |a| <= {MAX_ANGLE_DEG:g} deg"),
    "shape": " | ".join(WEAVE_SHAPES),
    "width": f"a weave width 0 < w <= {MAX_WEAVE_WIDTH_MM:g} mm (peak to peak)",
    "freq": f"a weave frequency 0 < f <= {MAX_WEAVE_FREQ_HZ:g} Hz",
    "dwell": "a dwell 0 <= d [s] shorter than a quarter period, 1 / (4 freq)",
    "schedule": f"an arc schedule 1 <= n <= {MAX_SCHEDULE} (an integer)",
    "restart": (f"a re-strike overlap 0 <= d <= {MAX_RESTART_MM:g} mm back along the seam "
                f"(default {DEFAULT_RESTART_MM:g})"),
    "bit": "0 or 1",
    "timeout": f"a timeout 0 < t <= {MAX_WAIT_S:g} s",
    "seconds": f"a time 0 <= t <= {MAX_WAIT_S:g} s",
    "onoff": "on or off",
    "off?": "off",
}


def parse_program(text: str, source: str = "program") -> list[Instruction]:
    """Every instruction of a program text; the first problem raises :class:`ProgramError`."""
    if text.startswith("\ufeff"):
        text = text[1:]
    instructions = []
    for number, raw in enumerate(text.splitlines(), start=1):
        code = raw.split("#", 1)[0].rstrip()
        if code.strip():
            instructions.append(_parse_line(code, number, source))
    return instructions


def read_program(path) -> list[Instruction]:
    """:func:`parse_program` of a file (UTF-8); InputError when it cannot be read."""
    from pathlib import Path

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"program {path}: cannot be read ({exc.__class__.__name__}: {exc}); "
                         "allowed: a UTF-8 text file") from None
    return parse_program(text, str(path))


def _tokens(code: str, number: int, source: str):
    """(key or None, text, column) per token of a line."""
    position = 0
    while position < len(code):
        match = _TOKEN.match(code, position)
        if match is None or not match.group(0).strip():
            break
        if match.group(3) is not None:
            column = match.start(3) + 1
            raise ProgramError(source, number, column, repr(match.group(3)),
                               "key=value arguments, [..] lists, words and numbers")
        key, text = match.group(1), match.group(2)
        column = (match.start(1) if key else match.start(2)) + 1
        yield key, text, column
        position = match.end()


def _parse_line(code: str, number: int, source: str) -> Instruction:
    tokens = list(_tokens(code, number, source))
    key, word, column = tokens[0]
    keyword = word.lower()
    if key is not None or keyword not in _FORMS:
        found = f"{key}={word}" if key else word
        raise ProgramError(source, number, column, f"{found!r}",
                           "an instruction: " + ", ".join(_FORMS))
    bare_kind, keys, required = _FORMS[keyword]
    args: dict[str, Value] = {}
    for key, text, col in tokens[1:]:
        if key is None:
            if bare_kind is None or "" in args:
                what = "no further words" if bare_kind else f"key=value arguments: {_keys(keys)}"
                raise ProgramError(source, number, col, f"{text!r} after {keyword}", what)
            args[""] = Value(_convert(bare_kind, text, col, number, source), col, text)
            continue
        lowered = key.lower()
        if lowered not in keys:
            raise ProgramError(source, number, col, f"argument {key!r} of {keyword}",
                               _keys(keys) if keys else "no key=value arguments")
        if lowered in args:
            raise ProgramError(source, number, col, f"{key!r} given twice", "each key once")
        args[lowered] = Value(_convert(keys[lowered], text, col + len(key) + 1, number, source),
                              col, text)
    end = len(code) + 1
    _check_form(keyword, args, bare_kind, required, keys, number, column, end, source)
    return Instruction(number, column, keyword, args, code.strip())


def _keys(keys) -> str:
    return ", ".join(f"{k}=" for k in keys)


def _check_form(keyword, args, bare_kind, required, keys, number, column, end, source):
    missing = [k for k in required if k not in args]
    if missing:
        raise ProgramError(source, number, end, f"no {missing[0]}= in {keyword}",
                           f"{keyword} needs {', '.join(k + '=' for k in required)}")
    if bare_kind in ("name", "speed", "zone", "seconds", "onoff") and "" not in args:
        raise ProgramError(source, number, end, f"{keyword} without its value",
                           f"{keyword} {_ALLOWED[bare_kind]}")
    if keyword == "movej":
        given = sorted((k for k in ("pose", "joints", "p") if k in args),
                       key=lambda k: args[k].column)
        if len(given) != 1:
            where = args[given[1]].column if len(given) > 1 else end
            raise ProgramError(source, number, where,
                               f"{' and '.join(k + '=' for k in given) or 'no target'} in movej",
                               "exactly one of pose=NAME, joints=[..], p=[..]")
    if keyword == "weave":
        off = "" in args
        settings = [k for k in keys if k in args]
        if off and settings:
            raise ProgramError(source, number, args[settings[0]].column,
                               f"{settings[0]}= after weave off", "weave off alone")
        if not off:
            for needed in ("shape", "width", "freq"):
                if needed not in args:
                    raise ProgramError(source, number, end, f"no {needed}= in weave",
                                       "weave shape= width= freq= [dwell=], or weave off")
            dwell = args.get("dwell")
            if dwell is not None and dwell.value >= 0.25 / args["freq"].value:
                raise ProgramError(source, number, dwell.column, f"dwell={dwell.text}",
                                   _ALLOWED["dwell"])
    for key in ("schedule", "restart"):
        if keyword == "arc" and key in args and args[""].value == "off":
            raise ProgramError(source, number, args[key].column, f"{key}= with arc off",
                               "arc off alone, or arc on schedule=N restart=MM")


def _convert(kind: str, text: str, column: int, number: int, source: str):
    def bad(found=None):
        return ProgramError(source, number, column, repr(text) if found is None else found,
                            _ALLOWED[kind])

    if kind == "name":
        if not _NAME.match(text):
            raise bad()
        return text
    if kind in ("onoff", "off?"):
        word = text.lower()
        if word not in (("on", "off") if kind == "onoff" else ("off",)):
            raise bad()
        return word
    if kind == "shape":
        if text.lower() not in WEAVE_SHAPES:
            raise bad()
        return text.lower()
    if kind == "zone" and text.lower() == "fine":
        return 0.0
    if kind in ("joints", "pose"):
        return _vector(kind, text, column, number, source)
    if kind == "percent":
        if not text.endswith("%"):
            raise bad()
        text = text[:-1]
    value = _number(text, bad)
    limits = {"speed": (0, MAX_SPEED_MM_S, False), "zone": (0, MAX_ZONE_MM, False),
              "percent": (0, 100, False), "width": (0, MAX_WEAVE_WIDTH_MM, False),
              "freq": (0, MAX_WEAVE_FREQ_HZ, False), "dwell": (0, MAX_WAIT_S, True),
              "timeout": (0, MAX_WAIT_S, False), "seconds": (0, MAX_WAIT_S, True),
              "schedule": (1, MAX_SCHEDULE, True), "bit": (0, 1, True),
              "restart": (0, MAX_RESTART_MM, True)}
    low, high, low_included = limits[kind]
    if not (value >= low if low_included else value > low) or value > high:
        raise bad()
    if kind in ("schedule", "bit") and value != int(value):
        raise bad()
    return int(value) if kind in ("schedule", "bit") else value


def _number(text, bad) -> float:
    if not _NUMBER.match(text):
        raise bad()
    value = float(text)
    if not math.isfinite(value):
        raise bad()
    return value


def _vector(kind, text, column, number, source) -> tuple[float, ...]:
    allowed = _ALLOWED[kind]
    if not (text.startswith("[") and text.endswith("]")):
        raise ProgramError(source, number, column, repr(text), allowed)
    items = text[1:-1].split(",")
    values = []
    offset = column + 1
    for item in items:
        stripped = item.strip()
        where = offset + (len(item) - len(item.lstrip()))
        if not _NUMBER.match(stripped):
            raise ProgramError(source, number, where, repr(stripped or item), allowed)
        values.append(float(stripped))
        offset += len(item) + 1
    count = len(values)
    if kind == "pose" and count != 6 or kind == "joints" and not 1 <= count <= MAX_JOINTS:
        raise ProgramError(source, number, column, f"{count} values {text}", allowed)
    for i, v in enumerate(values):
        limit = MAX_COORDINATE_MM if kind == "pose" and i < 3 else MAX_ANGLE_DEG
        if abs(v) > limit:
            raise ProgramError(source, number, column, f"{v:g} in {text}", allowed)
    return tuple(values)
