"""The ``*.weld`` program text: one instruction per line, parsed into :class:`Instruction`.

``#`` starts a comment, blank lines are ignored, keywords are case-insensitive,
arguments are ``key=value`` (a few instructions take one bare word or number).
Numbers are integers or decimals; a pose is ``[x, y, z, roll, pitch, yaw]`` in
mm and degrees, a joint vector ``[j1, ..., jn]`` in degrees. Everything found
wrong raises :class:`ProgramError` naming the file, line and column, what was
found and what is allowed. Values stay in operator units here; ranges are
checked here so that an error points at the text.

Bounded before it is expanded: a program file is a regular file of at most
:data:`MAX_FILE_BYTES`, its instructions are counted (at most
:data:`MAX_INSTRUCTIONS`) before any is parsed, a line is tokenized only as far
as its first error, a list's values are counted before they are split, numbers
are ASCII digits only (``float()`` takes Arabic-Indic digits and '1_0') and an error
quotes at most 80 characters of a bad token (:mod:`quoting`).

The language's statements (targets, variables, loops, procedures, includes) are
:mod:`programs.language`'s: :func:`parse_program` gives their instructions unrolled,
each parsed here when its values are written out, else with its values computed and
checked here (``_convert``'s ``value``).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field

from errors import InputError
from gc_pause import without_collection
from quoting import quoted, shortened
from regular_file import NotReadable, read_regular_bytes

# Ranges of the operator's numbers (mm, mm/s, deg, s, Hz).
MAX_SPEED_MM_S = 5000.0
MAX_ZONE_MM = 1000.0
MAX_COORDINATE_MM = 100_000.0
MAX_ANGLE_DEG = 720.0
MAX_WEAVE_WIDTH_MM = 100.0
MAX_WEAVE_FREQ_HZ = 20.0
MIN_WEAVE_LENGTH_MM, MAX_WEAVE_LENGTH_MM = 0.5, 100.0  # a weave's cycle along the seam
MAX_WEAVE_TURN_DEG = 80.0  # angle= and tilt=: at 90 the weave runs along the seam or the torch
WEAVE_DWELLS = ("dwell_left", "dwell_centre", "dwell_right")
MAX_WAIT_S = 3600.0
MAX_SCHEDULE = 9999
MAX_RESTART_MM = 100.0  # a re-strike's overlap back along the seam
DEFAULT_RESTART_MM = 5.0
MAX_JOINTS = 12
MAX_STITCH_MM = 1000.0  # a stitch's weld or gap length
MAX_SEARCH_MM = 500.0  # a touch search's distance
MAX_SEARCH_SPEED_MM_S = 100.0  # the wire must stop within a fraction of a mm of the touch
MAX_SHIFT_SEARCHES = 6  # wobj W shift: 1, 2, 3, 4 or 6 searches (programs.touch_shift)
MAX_OFFSET_MM = 20_000.0  # an inline tool's or work object's offset, as a cell file's
MAX_FRAME_ANGLE_DEG = 360.0
WEAVE_SHAPES = ("zigzag", "sine", "triangle")
ARC_MODES = ("path", "object", "via")  # motion.movec.ArcMode
MAX_ORI_SPEED_DEG_S = 360.0
MAX_TRACK_MM = 50.0  # track max_mm=: the seam tracker's bound on its correction
# contact force=N: the set force (motion.contact_force's bounds), max_mm=: its offset's bound
MIN_CONTACT_N, MAX_CONTACT_N = 1.0, 500.0
MAX_CONTACT_MM = 50.0
DEFAULT_CONTACT_MM = 20.0
# A program's size: 16 MiB of text, 100,000 instructions (20,000 moves plan in about 70 s).
MAX_FILE_BYTES = 16 * 2**20
MAX_INSTRUCTIONS = 100_000
# A line: an instruction with its expressions is a few hundred characters; a 5 MB line
# took seconds of token scans before its error
MAX_LINE_CHARS = 10_000

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
# A digital signal's name is a name but the arc's own (on ROS /io/arc, an Int32 not a Bool).
ARC_SIGNAL = "arc"
_CONF = re.compile(r"[A-Za-z]+(?:/[A-Za-z]+)*\Z")
_NUMBER = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)\Z")
# str.splitlines' line boundaries: lines are numbered as the window's listing numbers them.
_BREAKS = "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"
_BREAK = re.compile(f"[{_BREAKS}]")
_OTHER_BREAK = re.compile(f"[{_BREAKS[1:]}]")
# A line holding an instruction: something before its comment. The first line is matched
# at 0; every other from the break before it (a leading character class lets the regex
# engine skip to the breaks in C, so 16 MiB of comments are passed over in a fraction of
# a second).
_FIRST_CODE = re.compile(rf"[^\S{_BREAKS}]*[^\s#]")
_NEXT_CODE = re.compile(rf"[{_BREAKS}][^\S{_BREAKS}]*[^\s#]")
# A token: key=[...], key=word, [...] or a word; anything else is one bad character.
_TOKEN = re.compile(r"\s*(?:([A-Za-z_]\w*)=)?(\[[^\]]*\]?|[^\s\[\]=]+)|\s*(\S)")


class ProgramError(InputError):
    """A program line that cannot be accepted: where, what was found, what is allowed."""

    def __init__(self, source: str, line: int, column: int, found: str, allowed: str,
                 stack: tuple[str, ...] = ()):
        # stack: where the line ran, innermost first ("i=2", "in proc layer called at p:30")
        within = f" ({', '.join(stack)})" if stack else ""
        super().__init__(f"{source}:{line}:{column}: found {found}; allowed {allowed}{within}")
        self.source, self.line, self.column = source, line, column
        self.found, self.allowed, self.stack = found, allowed, tuple(stack)


@dataclass(frozen=True)
class Value:
    """One argument's value in operator units, with its column (1-based) for errors."""

    value: object  # float, str, tuple[float, ...]
    column: int
    text: str
    written_at: str = ""  # a value carried from elsewhere (a target's conf=): file:line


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
    "tool": ("name", {"xyz": "xyz", "rpy": "rpy"}, ()),  # xyz=, rpy=: defined inline
    "wobj": ("name", {"xyz": "xyz", "rpy": "rpy"}, ()),
    "speed": ("speed", {"ori": "ori_speed"}, ()),
    "zone": ("zone", {"ori": "ori_zone"}, ()),
    "movej": (None, {"pose": "name", "joints": "joints", "p": "pose", "speed": "jspeed",
                     "zone": "zone", "conf": "conf"}, ()),
    "movel": (None, {"p": "pose", "speed": "speed", "zone": "zone",
                     "ori_speed": "ori_speed", "ori_zone": "ori_zone", "conf": "conf"}, ("p",)),
    "movec": (None, {"via": "pose", "to": "pose", "speed": "speed", "zone": "zone",
                     "mode": "arc_mode", "ori_speed": "ori_speed", "ori_zone": "ori_zone",
                     "conf": "conf"}, ("via", "to")),
    "weave": ("off?", {"shape": "shape", "width": "width", "freq": "freq", "length": "length",
                       "dwell": "dwell", **dict.fromkeys(WEAVE_DWELLS, "side_dwell"),
                       "angle": "turn", "tilt": "turn", "bias": "bias"}, ()),
    "arc": ("onoff", {"schedule": "schedule", "restart": "restart"}, ()),
    "set": (None, {"do": "signal", "value": "bit"}, ("do", "value")),
    "waitdi": (None, {"di": "signal", "value": "bit", "timeout": "timeout"}, ("di", "value")),
    "wait": ("seconds", {}, ()),
    "trigger": (None, {"at": "distance", "do": "signal", "value": "bit", "from": "from"},
                ("at", "do", "value")),
    "stitch": ("off?", {"weld": "stitch", "gap": "stitch"}, ()),
    "search": ("name", {"p": "pose", "dir": "direction", "dist": "search_dist",
                        "speed": "search_speed", "di": "signal"}, ("p", "dir", "dist", "speed")),
    # seam tracking (outputs.tracking): track on [sensor=NAME] [gain=G] [max_mm=MM], track off
    "track": ("onoff", {"sensor": "name", "gain": "gain", "max_mm": "track_max"}, ()),
    # constant contact force (outputs.contact_force): contact force=N dir=[..] [max_mm=MM],
    # contact off
    "contact": ("off?", {"force": "contact_force", "dir": "direction",
                         "max_mm": "contact_max"}, ()),
}

_ALLOWED = {
    "name": "a name of letters, digits, '_', '.', '-' starting with a letter or '_'",
    "signal": ("a signal name of letters, digits, '_', '.', '-' starting with a letter or '_', "
               f"other than '{ARC_SIGNAL}' (the arc's own, /io/{ARC_SIGNAL} on ROS)"),
    "speed": f"a TCP speed 0 < v <= {MAX_SPEED_MM_S:g} mm/s",
    "zone": f"'fine' or a blend radius 0 < r <= {MAX_ZONE_MM:g} mm",
    "percent": "a joint speed 0 < v <= 100 % written like 50%",
    "jspeed": ("a joint speed 0 < v <= 100 % written like 50%, or a TCP speed "
               f"0 < v <= {MAX_SPEED_MM_S:g} mm/s"),
    "joints": f"[j1, ..., jn], 1 to {MAX_JOINTS} angles |j| <= {MAX_ANGLE_DEG:g} deg",
    "pose": (f"[x, y, z, roll, pitch, yaw] with |x|, |y|, |z| <= {MAX_COORDINATE_MM:g} mm "
             f"and angles |a| <= {MAX_ANGLE_DEG:g} deg"),
    "shape": " | ".join(WEAVE_SHAPES),
    # the words are the robot's (programs.configuration), checked when the program resolves
    "conf": "a configuration: its branch's words joined by '/', like front/up/noflip",
    "width": f"a weave width 0 < w <= {MAX_WEAVE_WIDTH_MM:g} mm (peak to peak)",
    "freq": f"a weave frequency 0 < f <= {MAX_WEAVE_FREQ_HZ:g} Hz",
    "dwell": "a dwell 0 <= d [s] shorter than a quarter period, 1 / (4 freq)",
    "length": (f"a weave length {MIN_WEAVE_LENGTH_MM:g} <= l <= {MAX_WEAVE_LENGTH_MM:g} mm "
               "(the seam's length of one cycle)"),
    "side_dwell": "a dwell 0 <= d (s with freq=, mm of seam with length=)",
    "turn": f"an angle |a| <= {MAX_WEAVE_TURN_DEG:g} deg",
    "bias": f"a bias |b| <= half the weave's width, {MAX_WEAVE_WIDTH_MM / 2:g} mm at most",
    "schedule": f"an arc schedule 1 <= n <= {MAX_SCHEDULE} (an integer)",
    "restart": (f"a re-strike overlap 0 <= d <= {MAX_RESTART_MM:g} mm back along the seam "
                f"(default {DEFAULT_RESTART_MM:g})"),
    "bit": "0 or 1",
    "timeout": f"a timeout 0 < t <= {MAX_WAIT_S:g} s",
    "seconds": f"a time 0 <= t <= {MAX_WAIT_S:g} s",
    "onoff": "on or off",
    "off?": "off",
    "distance": f"a distance 0 <= d <= {MAX_COORDINATE_MM:g} mm along the move",
    "from": "start or end (where the distance is measured from)",
    "stitch": f"a stitch length 0 < l <= {MAX_STITCH_MM:g} mm",
    "ori_speed": f"an orientation speed 0 < w <= {MAX_ORI_SPEED_DEG_S:g} deg/s",
    "ori_zone": (f"an orientation zone 0 < r <= {MAX_ZONE_MM:g} mm (taken as at least the "
                 "zone)"),
    "arc_mode": " | ".join(ARC_MODES),
    "xyz": f"[x, y, z] with |x|, |y|, |z| <= {MAX_OFFSET_MM:g} mm",
    "direction": "a direction [dx, dy, dz], not all 0, in the work object's frame",
    "search_dist": f"a search distance 0 < d <= {MAX_SEARCH_MM:g} mm",
    "search_speed": f"a search speed 0 < v <= {MAX_SEARCH_SPEED_MM_S:g} mm/s",
    "rpy": f"[roll, pitch, yaw] with |a| <= {MAX_FRAME_ANGLE_DEG:g} deg",
    "gain": "a tracking gain 0 < g <= 1 (the share of the seam's offset corrected a sample)",
    "track_max": f"a tracking bound 0 < d <= {MAX_TRACK_MM:g} mm",
    "contact_force": f"a contact force {MIN_CONTACT_N:g} <= F <= {MAX_CONTACT_N:g} N",
    "contact_max": (f"a contact offset bound 0 < d <= {MAX_CONTACT_MM:g} mm (default "
                    f"{DEFAULT_CONTACT_MM:g})"),
}


@without_collection  # its objects made without the collector's walks (gc_pause)
def parse_program(text: str, source: str = "program", inputs=None) -> list[Instruction]:
    """Every instruction of a program text, its loops, procedures and includes unrolled
    (:mod:`programs.language`, ``inputs``: the --input values di(NAME) reads); the first
    problem raises :class:`ProgramError`.

    Lines are numbered as ``text.splitlines()`` numbers them; only the lines that hold an
    instruction are visited, after they are counted."""
    from programs.language import unroll_program

    return unroll_program(text, source, inputs)


def parse_lines(text: str, source: str):
    """(line number, code without its comment) of every line holding an instruction, after
    they are counted (:data:`MAX_INSTRUCTIONS`)."""
    if text.startswith("\ufeff"):
        text = text[1:]
    _check_count(text, source)
    lines = []
    for number, line in _code_lines(text):
        if len(line) > MAX_LINE_CHARS:  # before any token of it is scanned
            raise ProgramError(source, number, 1, f"a line of {len(line):,} characters",
                               f"at most {MAX_LINE_CHARS:,} characters a line, its comment "
                               "included")
        lines.append((number, line.split("#", 1)[0].rstrip()))
    return lines


def read_program_text(path) -> str:
    """The text of a program file: a regular file of at most :data:`MAX_FILE_BYTES`, UTF-8
    (a FIFO or a device is refused without blocking); InputError saying why not."""
    try:
        return read_regular_bytes(path, MAX_FILE_BYTES).decode("utf-8")
    except NotReadable as exc:
        raise InputError(f"program {path}: {exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"program {path}: not UTF-8 text (at byte {exc.start}); allowed a "
                         "UTF-8 text file") from None


def read_program(path, inputs=None) -> list[Instruction]:
    """:func:`parse_program` of a file (:func:`read_program_text`)."""
    return parse_program(read_program_text(path), str(path), inputs)


def _code_starts(text: str):
    """The index of every line's first character, for the lines that hold an instruction."""
    if _FIRST_CODE.match(text):
        yield 0
    for match in _NEXT_CODE.finditer(text):
        yield match.start() + 1


def _breaks(text: str, start: int, end: int, only_newlines: bool) -> int:
    """Line breaks in text[start:end] as str.splitlines counts them (\\r\\n is one)."""
    if only_newlines:
        return text.count("\n", start, end)
    return sum(text.count(c, start, end) for c in _BREAKS) - text.count("\r\n", start, end)


def _code_lines(text: str):
    """(line number, line) of every line that holds an instruction."""
    only_newlines = _OTHER_BREAK.search(text) is None
    number, at = 1, 0
    for start in _code_starts(text):
        number += _breaks(text, at, start, only_newlines)
        at = start
        end = _BREAK.search(text, start)
        yield number, text[start:end.start() if end else len(text)]


def _check_count(text: str, source: str) -> None:
    """ProgramError at the first instruction beyond :data:`MAX_INSTRUCTIONS`, found before
    any is parsed."""
    beyond = next(itertools.islice(_code_starts(text), MAX_INSTRUCTIONS, None), None)
    if beyond is not None:
        only_newlines = _OTHER_BREAK.search(text) is None
        line = 1 + _breaks(text, 0, beyond, only_newlines)
        raise ProgramError(source, line, 1, f"more than {MAX_INSTRUCTIONS} instructions",
                           f"at most {MAX_INSTRUCTIONS} instructions in a program")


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
    tokens = _tokens(code, number, source)  # taken one at a time: an error ends the line
    key, word, column = next(tokens)
    keyword = word.lower()
    if key is not None or keyword not in _FORMS:
        found = f"{key}={word}" if key else word
        raise ProgramError(source, number, column, quoted(found),
                           "an instruction: " + ", ".join(_FORMS))
    bare_kind, keys, required = _FORMS[keyword]
    args: dict[str, Value] = {}
    for key, text, col in tokens:
        if key is None and keyword == "wobj" and "" in args and text.lower() == "shift" \
                and "shift" not in args:
            args["shift"] = _shift_names(tokens, col, number, source)
            continue
        if key is None:
            if bare_kind is None or "" in args:
                what = "no further words" if bare_kind else f"key=value arguments: {_keys(keys)}"
                raise ProgramError(source, number, col, f"{quoted(text)} after {keyword}", what)
            args[""] = Value(_convert(bare_kind, text, col, number, source), col, text)
            continue
        lowered = key.lower()
        if lowered not in keys:
            raise ProgramError(source, number, col, f"argument {quoted(key)} of {keyword}",
                               _keys(keys) if keys else "no key=value arguments")
        if lowered in args:
            raise ProgramError(source, number, col, f"{quoted(key)} given twice",
                               "each key once")
        args[lowered] = Value(_convert(keys[lowered], text, col + len(key) + 1, number, source),
                              col, text)
    end = len(code) + 1
    _check_form(keyword, args, bare_kind, required, keys, number, column, end, source)
    return Instruction(number, column, keyword, args, code.strip())


def _shift_names(tokens, column, number, source) -> Value:
    """``wobj W shift NAME [NAME2 ...]``: the searches' names (the rest of the line)."""
    names = []
    for key, text, col in tokens:
        if key is not None or not _NAME.match(text):
            raise ProgramError(source, number, col, quoted(f"{key}={text}" if key else text),
                               "the names of the searches after 'shift' (wobj W shift NAME "
                               "[NAME2 ...]), nothing else")
        names.append(text)
    if not names:
        raise ProgramError(source, number, column, "shift without a search's name",
                           "wobj W shift NAME [NAME2 ...]: 1, 2, 3, 4 or 6 searches")
    if len(names) > MAX_SHIFT_SEARCHES:
        raise ProgramError(source, number, column, f"{len(names)} searches after shift",
                           "1, 2, 3, 4 or 6 searches (docs/weld-programs.md, touch sensing)")
    return Value(tuple(names), column, " ".join(names))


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
    if keyword == "wobj" and "shift" in args and ("xyz" in args or "rpy" in args):
        key = "xyz" if "xyz" in args else "rpy"
        raise ProgramError(source, number, args[key].column, f"{key}= with shift",
                           "either an inline work object (wobj W xyz=.. rpy=..) or a shift "
                           "of one (wobj W shift NAME ...)")
    if keyword == "movej":
        given = sorted((k for k in ("pose", "joints", "p") if k in args),
                       key=lambda k: args[k].column)
        if len(given) != 1:
            where = args[given[1]].column if len(given) > 1 else end
            raise ProgramError(source, number, where,
                               f"{' and '.join(k + '=' for k in given) or 'no target'} in movej",
                               "exactly one of pose=NAME, joints=[..], p=[..]")
        if "conf" in args and "p" not in args:
            raise ProgramError(source, number, args["conf"].column, f"conf= with {given[0]}=",
                               "conf= with p=[..] or a target (joints= and pose= name one "
                               "configuration already)")
    if keyword == "weave":
        off = "" in args
        settings = [k for k in keys if k in args]
        if off and settings:
            raise ProgramError(source, number, args[settings[0]].column,
                               f"{settings[0]}= after weave off", "weave off alone")
        if not off:
            _check_weave(args, number, end, source)
    # a fine point stops: an orientation zone there would be silently ignored
    zone, ori = ("", "ori") if keyword == "zone" else ("zone", "ori_zone")
    if zone in args and ori in args and args[zone].value == 0.0:
        raise ProgramError(source, number, args[ori].column, f"{ori}= with zone fine",
                           "an orientation zone with a zone MM (zone MM ori=MM), none at a "
                           "fine point")
    if keyword == "stitch":  # stitch off, or both lengths
        settings = [k for k in ("weld", "gap") if k in args]
        if "" in args and settings:
            raise ProgramError(source, number, args[settings[0]].column,
                               f"{settings[0]}= after stitch off", "stitch off alone")
        if "" not in args and len(settings) < 2:
            missing = "gap" if settings else "weld"
            raise ProgramError(source, number, end, f"no {missing}= in stitch",
                               "stitch weld=MM gap=MM, or stitch off")
    for key in ("sensor", "gain", "max_mm"):
        if keyword == "track" and key in args and args[""].value == "off":
            raise ProgramError(source, number, args[key].column, f"{key}= with track off",
                               "track off alone, or track on sensor=NAME gain=G max_mm=MM")
    if keyword == "contact":  # contact off, or a force and its direction
        settings = [k for k in ("force", "dir", "max_mm") if k in args]
        form = "contact force=N dir=[dx, dy, dz] [max_mm=MM], or contact off"
        if "" in args and settings:
            raise ProgramError(source, number, args[settings[0]].column,
                               f"{settings[0]}= with contact off", "contact off alone")
        for needed in ("force", "dir"):
            if "" not in args and needed not in args:
                raise ProgramError(source, number, end, f"no {needed}= in contact", form)
    for key in ("schedule", "restart"):
        if keyword == "arc" and key in args and args[""].value == "off":
            raise ProgramError(source, number, args[key].column, f"{key}= with arc off",
                               "arc off alone, or arc on schedule=N restart=MM")


def _check_weave(args, number, end, source) -> None:
    """A weave's settings together: freq= or length=, one dwell form, dwells and bias that
    fit its cycle and width."""
    form = ("weave shape= width= freq=HZ|length=MM [dwell=S | dwell_left= dwell_centre= "
            "dwell_right=] [angle=DEG] [tilt=DEG] [bias=MM], or weave off")
    for needed in ("shape", "width"):
        if needed not in args:
            raise ProgramError(source, number, end, f"no {needed}= in weave", form)
    if ("freq" in args) == ("length" in args):
        where = args["length"].column if "length" in args else end
        if "freq" in args:
            raise ProgramError(source, number, where, "both freq= and length=",
                               "one of freq=HZ (a weave on time) or length=MM (on the seam's "
                               "length)")
        raise ProgramError(source, number, where, "no freq= in weave (nor length=)", form)
    sides = [k for k in WEAVE_DWELLS if k in args]
    dwell = args.get("dwell")
    if dwell is not None and sides:
        raise ProgramError(source, number, args[sides[0]].column, f"dwell= and {sides[0]}=",
                           "either dwell=S (at each edge) or dwell_left= dwell_centre= "
                           "dwell_right=")
    if dwell is not None and "length" in args:
        raise ProgramError(source, number, dwell.column, "dwell= (seconds) with length=",
                           "dwell_left= dwell_centre= dwell_right= in mm of seam with length=")
    if dwell is not None and dwell.value >= 0.25 / args["freq"].value:
        raise ProgramError(source, number, dwell.column, f"dwell={dwell.text}",
                           _ALLOWED["dwell"])
    if sides:
        cycle, unit = ((args["length"].value, "mm") if "length" in args
                       else (1.0 / args["freq"].value, "s"))
        left, centre, right = (args[k].value if k in args else 0.0 for k in WEAVE_DWELLS)
        total = left + right + 2 * centre
        if total >= cycle:
            raise ProgramError(source, number, args[sides[0]].column,
                               f"dwells of {total:g} {unit} a cycle (left {left:g} + right "
                               f"{right:g} + 2 x centre {centre:g})",
                               f"dwells within the cycle: left + right + 2 x centre < "
                               f"{cycle:g} {unit}")
    bias = args.get("bias")
    if bias is not None and abs(bias.value) > 0.5 * args["width"].value:
        raise ProgramError(source, number, bias.column, f"bias={bias.text}",
                           f"a bias |b| <= half the width, {0.5 * args['width'].value:g} mm")


def _convert(kind: str, text: str, column: int, number: int, source: str, value=None):
    """The value of one argument, checked against its kind's limits; ``value``: already
    computed from an expression (a float, or a tuple for a vector kind)."""
    def bad(found=None):
        return ProgramError(source, number, column, quoted(text) if found is None else found,
                            _ALLOWED[kind])

    if kind == "name":
        if not _NAME.match(text):
            raise bad()
        return text
    if kind == "signal":
        if not _NAME.match(text):
            raise bad()
        if text == ARC_SIGNAL:
            raise bad(f"{quoted(text)}, the arc's own signal")
        return text
    if kind in ("onoff", "off?"):
        word = text.lower()
        if word not in (("on", "off") if kind == "onoff" else ("off",)):
            raise bad()
        return word
    if kind == "from":
        if text.lower() not in ("start", "end"):
            raise bad()
        return text.lower()
    if kind == "conf":
        if not _CONF.match(text):
            raise bad()
        return text.lower()
    if kind in ("shape", "arc_mode"):
        if text.lower() not in (WEAVE_SHAPES if kind == "shape" else ARC_MODES):
            raise bad()
        return text.lower()
    if kind == "zone" and text.lower() == "fine":
        return 0.0
    if kind in ("joints", "pose", "xyz", "rpy", "direction"):
        vector = _vector(kind, text, column, number, source, value)
        if kind == "direction" and math.hypot(*vector) < 1e-9:
            raise bad(f"{quoted(text)}, a zero direction")
        return vector
    if kind == "percent" and value is None:
        if not text.endswith("%"):
            raise bad()
        text = text[:-1]
    bounded = kind
    if kind == "jspeed":  # 50% a joint share; 250 a TCP speed [mm/s] (Value.text tells them)
        bounded = "percent" if text.endswith("%") else "speed"
        text = text[:-1] if text.endswith("%") else text
    value = _number(text, bad) if value is None else value
    limits = {"speed": (0, MAX_SPEED_MM_S, False), "zone": (0, MAX_ZONE_MM, False),
              "percent": (0, 100, False), "width": (0, MAX_WEAVE_WIDTH_MM, False),
              "freq": (0, MAX_WEAVE_FREQ_HZ, False), "dwell": (0, MAX_WAIT_S, True),
              "timeout": (0, MAX_WAIT_S, False), "seconds": (0, MAX_WAIT_S, True),
              "schedule": (1, MAX_SCHEDULE, True), "bit": (0, 1, True),
              "restart": (0, MAX_RESTART_MM, True),
              "distance": (0, MAX_COORDINATE_MM, True), "stitch": (0, MAX_STITCH_MM, False),
              "ori_speed": (0, MAX_ORI_SPEED_DEG_S, False), "ori_zone": (0, MAX_ZONE_MM, False),
              "length": (MIN_WEAVE_LENGTH_MM, MAX_WEAVE_LENGTH_MM, True),
              "side_dwell": (0, MAX_WAIT_S, True),
              "search_dist": (0, MAX_SEARCH_MM, False),
              "search_speed": (0, MAX_SEARCH_SPEED_MM_S, False),
              "turn": (-MAX_WEAVE_TURN_DEG, MAX_WEAVE_TURN_DEG, True),
              "bias": (-MAX_WEAVE_WIDTH_MM / 2, MAX_WEAVE_WIDTH_MM / 2, True),
              "gain": (0, 1, False), "track_max": (0, MAX_TRACK_MM, False),
              "contact_force": (MIN_CONTACT_N, MAX_CONTACT_N, True),
              "contact_max": (0, MAX_CONTACT_MM, False)}
    low, high, low_included = limits[bounded]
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


def _vector(kind, text, column, number, source, values=None) -> tuple[float, ...]:
    allowed = _ALLOWED[kind]
    size = {"pose": 6, "xyz": 3, "rpy": 3, "direction": 3}.get(kind)
    if values is not None:  # computed: its count and limits checked as a written one's
        return _vector_checked(kind, tuple(values), text, column, number, source, size)
    if not (text.startswith("[") and text.endswith("]")):
        raise ProgramError(source, number, column, quoted(text), allowed)
    count = text.count(",") + 1  # counted before the values are split and converted
    if count > (size or MAX_JOINTS):
        raise ProgramError(source, number, column, f"{count} values {shortened(text)}", allowed)
    items = text[1:-1].split(",")
    values = []
    offset = column + 1
    for item in items:
        stripped = item.strip()
        where = offset + (len(item) - len(item.lstrip()))
        if not _NUMBER.match(stripped):
            raise ProgramError(source, number, where, quoted(stripped or item), allowed)
        values.append(float(stripped))
        offset += len(item) + 1
    return _vector_checked(kind, tuple(values), text, column, number, source, size)


def _vector_checked(kind, values, text, column, number, source, size) -> tuple[float, ...]:
    allowed = _ALLOWED[kind]
    count = len(values)
    if size is not None and count != size or kind == "joints" and not 1 <= count <= MAX_JOINTS:
        raise ProgramError(source, number, column, f"{count} values {shortened(text)}", allowed)
    if kind == "pose" and all(abs(v) <= MAX_COORDINATE_MM for v in values[:3]) and \
            all(abs(v) <= MAX_ANGLE_DEG for v in values[3:]):
        return tuple(values)  # the usual case in one pass; otherwise the first one outside
    for i, v in enumerate(values):
        limit = MAX_COORDINATE_MM if kind == "pose" and i < 3 else MAX_OFFSET_MM \
            if kind in ("xyz", "direction") else MAX_FRAME_ANGLE_DEG if kind == "rpy" \
            else MAX_ANGLE_DEG
        if abs(v) > limit:
            raise ProgramError(source, number, column, f"{v:g} in {shortened(text)}", allowed)
    return tuple(values)
