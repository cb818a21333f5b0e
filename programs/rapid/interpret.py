"""A parsed RAPID module run as RAPID runs it, into moves and events (:class:`Run`).

Data are evaluated once, in order; ``PROC main`` (or the module's only procedure)
runs with its calls and ``FOR`` loops unrolled; ``Offs`` and ``RelTool`` are computed
here, so every move carries its target as RAPID puts it: a pose in its work object's
object frame [mm] (world = uframe . oframe . target; the TCP through the tool's
tframe). Per construct, what the importer cannot reproduce is either a warning (the
motion is the same: process data, pendant text, configuration supervision) or a
:class:`RapidError` (the motion would differ: a stationary tool, a moving user frame,
a V-shaped weave, an unknown instruction). Warnings are one line each, naming the
RAPID line, said once per line however often a loop runs it.

Bounded: at most :data:`MAX_STEPS` moves and events and :data:`MAX_EXECUTED`
statements (a loop's count is checked before it runs), calls :data:`MAX_CALL_DEPTH` deep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from programs.rapid import data as rd
from programs.rapid.errors import RapidError
from programs.rapid.parser import (
    Assign,
    Binary,
    Bool,
    Call,
    For,
    Instr,
    Module,
    Name,
    Num,
    Record,
    Str,
    Unary,
)

MAX_STEPS = 100_000  # as many as a weld program may hold
MAX_EXECUTED = 1_000_000
MAX_CALL_DEPTH = 32
_PREDEFINED = {"tool0": ("tooldata", rd.Tool(True, np.eye(4))),
               "wobj0": ("wobjdata", rd.WObj(False, True, "", np.eye(4))),
               "high": ("dionum", 1.0), "low": ("dionum", 0.0)}
_PREDEFINED.update({k: ("speeddata", rd.as_speed(v)) for k, v in rd.PREDEFINED_SPEEDS.items()})
_PREDEFINED.update({k: ("zonedata", rd.as_zone(v)) for k, v in rd.PREDEFINED_ZONES.items()})
# Instructions that do not move the robot and are left out with a warning.
_IGNORED = {"tpwrite": "pendant text", "tperase": "pendant text",
            "confl": "configuration supervision (every move keeps the joints continuous)",
            "confj": "configuration supervision (a MoveJ takes the IK solution nearest the "
                     "current joints)",
            "singarea": "singularity interpolation (the planner keeps the programmed "
                        "orientation exactly)",
            "accset": "acceleration reduction (the planner uses the robot's limits)"}
# Optional arguments of the moves: ignored with a warning, or refused.
_MOVE_WARN = {"conc": "\\Conc (the next instruction runs after the move)",
              "t": "\\T (the move runs at its speeddata, not in a given time)",
              "inpos": "\\Inpos (the point is a fine point)",
              "corr": "\\Corr (no path correction)", "tload": "\\TLoad (loads do not "
                                                            "change the path)",
              "noeoffs": "\\NoEOffs (no external axes)", "track": "\\Track (no seam tracking)",
              "seamname": "\\SeamName (pendant text)"}
_WEAVE_SHAPES = {1.0: "zigzag", 3.0: "triangle"}
# Data declared for an optional argument the importer warns about and does not map.
_OPAQUE = ("trackdata", "loaddata")


@dataclass(frozen=True)
class Weave:
    shape: str  # zigzag | triangle
    length_mm: float
    width_mm: float
    dwell_left_mm: float
    dwell_center_mm: float
    dwell_right_mm: float
    line: int
    direction_deg: float = 0.0  # weave_dir: the language's angle=
    tilt_deg: float = 0.0  # weave_tilt: the language's tilt=
    bias_mm: float = 0.0  # weave_bias: the language's bias=


@dataclass(frozen=True)
class MoveStep:
    kind: str  # movej | movel | movec | moveabsj
    line: int
    target: np.ndarray | None  # (4, 4) object frame -> TCP [mm]
    via: np.ndarray | None  # movec: (4, 4) the CirPoint [mm]
    joints_deg: tuple | None  # moveabsj
    speed_mm_s: float
    ori_deg_s: float
    zone: rd.Zone
    tool: str  # names of the module's data (tool0, wobj0 predefined)
    wobj: str
    weave: Weave | None = None
    label: str = ""  # the target as written, for the program's comments
    # How the target was written, when by a module robtarget's name: (name, "name", ()),
    # (name, "offs", (dx, dy, dz)) or (name, "reltool", (dx, dy, dz, rx, ry, rz)) [mm, deg]
    form: tuple | None = None
    via_form: tuple | None = None


@dataclass(frozen=True)
class EventStep:
    kind: str  # arc_on | arc_off | set | waitdi | wait
    line: int
    name: str = ""
    value: float = 0.0
    timeout_s: float | None = None


@dataclass
class Run:
    module: str
    steps: list = field(default_factory=list)
    tools: dict = field(default_factory=dict)  # name -> rd.Tool, those the moves use
    wobjs: dict = field(default_factory=dict)  # name -> rd.WObj
    targets: dict = field(default_factory=dict)  # name -> ((4, 4) [mm], declaration line)
    warnings: list = field(default_factory=list)  # "line N: ..." once per line and text


def run_module(module: Module, source: str, entry: str | None = None) -> Run:
    return _Interpreter(module, source).run(entry)


class _Interpreter:
    def __init__(self, module: Module, source: str):
        self.module, self.source = module, source
        self.out = Run(module.name)
        self.seen = set()
        self.executed = 0
        self.depth = 0
        self.arc_line = None  # the line that struck the arc, while it burns
        self.schedule = 0  # its weld schedule
        self.seams = set()
        self.globals = {}
        self.spelling = {}  # lower-case name -> as declared (the program keeps the module's)
        self.declared = {}  # lower-case name -> the line declaring it
        for kind, name, line in module.skipped:
            self.warn(line, f"{kind} {name} not converted (only PROCs are run)")

    # -- diagnostics
    def fail(self, node, found: str, allowed: str):
        raise RapidError(self.source, node.line, node.column, found, allowed)

    def warn(self, line: int, text: str) -> None:
        if (line, text) not in self.seen:
            self.seen.add((line, text))
            self.out.warnings.append(f"line {line}: {text}")

    def emit(self, step, node) -> None:
        if len(self.out.steps) >= MAX_STEPS:
            self.fail(node, f"more than {MAX_STEPS} moves and events once unrolled",
                      f"at most {MAX_STEPS}, as a weld program")
        self.out.steps.append(step)

    # -- the run
    def run(self, entry):
        for decl in self.module.data:
            self.declare(decl, self.globals)
        procs = self.module.procs
        name = entry or ("main" if "main" in procs else None)
        if name is None and len(procs) == 1:
            name = next(iter(procs))
        if name not in procs:
            found = ", ".join(p.text for p in procs.values()) or "no PROC"
            raise RapidError(self.source, 1, 1, f"{found} and no PROC main",
                             "a module with PROC main (or with one PROC) to run")
        proc = procs[name]
        if proc.params:
            raise RapidError(self.source, proc.line, 1, f"PROC {proc.text} with parameters",
                             "an entry PROC without parameters")
        self.call(proc, [], None)
        if self.arc_line is not None:
            raise RapidError(self.source, self.arc_line, 1, "a weld that no ArcLEnd or "
                             "ArcCEnd ends", "every seam ended before the program ends")
        return self.out

    def declare(self, decl, scope) -> None:
        value = 0.0 if decl.value is None and decl.type == "num" else None
        if decl.value is not None:
            value = self.typed(self.eval(decl.value, scope), decl.type, decl.value)
        elif decl.storage == "const":
            self.fail(decl, f"CONST {decl.type} {decl.text} without a value",
                      "a constant declared with ':= value'")
        elif decl.type not in ("num", *rd.CONVERTERS):
            self.typed(None, decl.type, decl)  # says which types are allowed
        if decl.name in scope or (scope is self.globals and decl.name in self.module.procs):
            self.fail(decl, f"a second {decl.text}", "each name declared once")
        scope[decl.name] = (decl.type, value, decl.storage)
        self.spelling.setdefault(decl.name, decl.text)
        self.declared.setdefault(decl.name, decl.line)

    def call(self, proc, values, node) -> None:
        self.depth += 1
        if self.depth > MAX_CALL_DEPTH:
            self.fail(node, f"calls {MAX_CALL_DEPTH} deep (at PROC {proc.text})",
                      f"at most {MAX_CALL_DEPTH} nested calls (no unbounded recursion)")
        scope = {}
        for param, value in zip(proc.params, values, strict=True):
            scope[param.name] = (param.type, value, "var")
        for decl in proc.data:
            self.declare(decl, scope)
        self.block(proc.body, scope)
        self.depth -= 1

    def block(self, body, scope) -> None:
        for stmt in body:
            self.executed += 1
            if self.executed > MAX_EXECUTED:
                self.fail(stmt, f"more than {MAX_EXECUTED} statements run",
                          f"at most {MAX_EXECUTED} (loops counted out)")
            if isinstance(stmt, For):
                self.for_loop(stmt, scope)
            elif isinstance(stmt, Assign):
                self.assign(stmt, scope)
            elif isinstance(stmt, Instr):
                self.instruction(stmt, scope)

    def for_loop(self, stmt: For, scope) -> None:
        first = self.number(stmt.start, scope)
        last = self.number(stmt.stop, scope)
        step = self.number(stmt.step, scope) if stmt.step is not None else \
            (1.0 if first <= last else -1.0)  # RAPID's default direction
        if step == 0:
            self.fail(stmt.step, "STEP 0", "a non-zero step")
        count = max(0, math.floor((last - first) / step + 1e-9) + 1)
        if count * max(1, len(stmt.body)) > MAX_EXECUTED - self.executed:
            self.fail(stmt, f"a FOR of {count} turns", f"at most {MAX_EXECUTED} statements "
                      "run in all (loops counted out before they run)")
        if stmt.var in scope:
            self.fail(stmt, f"the counter {stmt.var} also declared",
                      "a counter name of its own (RAPID declares it by the FOR)")
        for i in range(count):
            scope[stmt.var] = ("num", first + i * step, "const")
            self.block(stmt.body, scope)
        scope.pop(stmt.var, None)

    def assign(self, stmt: Assign, scope) -> None:
        where = scope if stmt.name in scope else self.globals
        if stmt.name not in where:
            self.fail(stmt, f"{stmt.name} := ... to an undeclared name",
                      "an assignment to a declared VAR or PERS")
        type_, _, storage = where[stmt.name]
        if storage == "const":
            self.fail(stmt, f"an assignment to {stmt.name}, a constant (or a FOR counter)",
                      "an assignment to a VAR or PERS")
        where[stmt.name] = (type_, self.typed(self.eval(stmt.value, scope), type_, stmt.value),
                            storage)

    # -- values
    def lookup(self, node: Name, scope):
        for where in (scope, self.globals, _PREDEFINED):
            if node.name in where:
                return where[node.name][:2]
        self.fail(node, f"the name {node.text}", "a name declared in the module, a "
                  "predefined v5..v7000, fine, z0..z200, tool0, wobj0, high or low")

    def eval(self, node, scope):
        if isinstance(node, Num):
            return node.value
        if isinstance(node, (Str, Bool)):
            return node.value
        if isinstance(node, Name):
            value = self.lookup(node, scope)[1]
            if value is None:  # a VAR declared without a value, never assigned one
                self.fail(node, f"{node.text} before it is given a value",
                          f"{node.text} := ... first")
            return value
        if isinstance(node, Record):
            return tuple(self.eval(item, scope) for item in node.items)
        if isinstance(node, Unary):
            value = self.number(node.operand, scope)
            return -value if node.op == "-" else value
        if isinstance(node, Binary):
            a, b = self.number(node.left, scope), self.number(node.right, scope)
            if node.op == "/" and b == 0:
                self.fail(node, "a division by zero", "a non-zero divisor")
            value = {"+": a + b, "-": a - b, "*": a * b}.get(node.op) if node.op != "/" \
                else a / b
            if not math.isfinite(value):
                self.fail(node, "a value beyond the float range", "finite values")
            return value
        if isinstance(node, Call):
            if node.name == "offs":
                return self.offs(node, scope)
            if node.name == "reltool":
                return self.reltool(node, scope)
            self.fail(node, f"the function {node.text}", "Offs or RelTool")
        self.fail(node, "this value", "a number, a name, a record or Offs/RelTool")

    def number(self, node, scope) -> float:
        value = self.eval(node, scope)
        if isinstance(value, bool) or not isinstance(value, float):
            self.fail(node, "a value that is not a number", "a num")
        return value

    def typed(self, value, type_: str, node):
        if type_ in ("num", "dionum"):
            if isinstance(value, bool) or not isinstance(value, float):
                self.fail(node, "a value that is not a number", f"a {type_}")
            return value
        if type_ == "bool":
            if not isinstance(value, bool):
                self.fail(node, "a value that is not TRUE or FALSE", "a bool")
            return value
        if type_ == "string":
            if not isinstance(value, str):
                self.fail(node, "a value that is not a string", "a string")
            return value
        if type_ in _OPAQUE:  # held for the argument that warns it is not mapped (\Track)
            return value
        convert = rd.CONVERTERS.get(type_)
        if convert is None:
            self.fail(node, f"data of type {type_}", "num, bool, string, " +
                      ", ".join((*rd.CONVERTERS, *_OPAQUE)))
        wanted = {"robtarget": rd.RobTarget, "jointtarget": rd.JointTarget,
                  "tooldata": rd.Tool, "wobjdata": rd.WObj, "speeddata": rd.Speed,
                  "zonedata": rd.Zone, "welddata": rd.Weld, "weavedata": rd.WeaveData}
        if isinstance(value, wanted.get(type_, tuple)) and not isinstance(value, tuple):
            return value
        if not isinstance(value, tuple):
            self.fail(node, f"a value that is not a {type_}", f"a {type_} record or name")
        try:
            return convert(value)
        except rd.Shape as exc:
            self.fail(node, f"a record that is not a {type_}", str(exc))

    def args(self, node, args, positional: int, optional: dict, what: str):
        """(positional Arg expressions, {name: Arg}) with the count and the names checked."""
        plain = [a for a in args if a.name is None]
        named = {}
        for a in args:
            if a.name is None:
                continue
            if a.name not in optional:
                self.fail(a, f"the optional argument \\{a.name}",
                          f"{what} with " + (", ".join(f"\\{k}" for k in optional) or "none"))
            named[a.name] = a
        if len(plain) != positional:
            self.fail(node, f"{len(plain)} arguments", f"{positional} for {what}")
        return plain, named

    def offs(self, node: Call, scope) -> rd.RobTarget:
        plain, _ = self.args(node, node.args, 4, {}, "Offs(point, x, y, z)")
        point = self.typed(self.eval(plain[0].value, scope), "robtarget", plain[0].value)
        shift = [self.number(a.value, scope) for a in plain[1:]]
        moved = point.frame.copy()
        moved[:3, 3] += shift  # in the object frame, as the robtarget's own coordinates
        return rd.RobTarget(moved, point.conf, point.extax)

    def reltool(self, node: Call, scope) -> rd.RobTarget:
        plain, named = self.args(node, node.args, 4, {"rx": 1, "ry": 1, "rz": 1},
                                 "RelTool(point, dx, dy, dz [\\Rx] [\\Ry] [\\Rz])")
        point = self.typed(self.eval(plain[0].value, scope), "robtarget", plain[0].value)
        shift = np.eye(4)
        shift[:3, 3] = [self.number(a.value, scope) for a in plain[1:]]
        turn = np.eye(4)
        for axis in ("rx", "ry", "rz"):  # about x, then the new y, then the new z
            if axis in named:
                if named[axis].value is None:
                    self.fail(named[axis], f"\\{axis} without a value", f"\\{axis}:=deg")
                turn = turn @ _about(axis, self.number(named[axis].value, scope))
        return rd.RobTarget(point.frame @ shift @ turn, point.conf, point.extax)

    # -- instructions
    def instruction(self, stmt: Instr, scope) -> None:
        name = stmt.name
        if name in ("movej", "movel"):
            self.move(stmt, scope, name, cir=False, arc=None)
        elif name == "movec":
            self.move(stmt, scope, name, cir=True, arc=None)
        elif name == "moveabsj":
            self.move(stmt, scope, name, cir=False, arc=None)
        elif name in ("arclstart", "arcl", "arclend"):
            self.move(stmt, scope, "movel", cir=False, arc=name[4:] or "on")
        elif name in ("arccstart", "arcc", "arccend"):
            self.move(stmt, scope, "movec", cir=True, arc=name[4:] or "on")
        elif name == "setdo":
            self.setdo(stmt, scope)
        elif name in ("set", "reset"):  # SetDO signal, 1 / SetDO signal, 0
            plain, _ = self.args(stmt, stmt.args, 1, {}, f"{stmt.text.split()[0]} signal")
            self.emit(EventStep("set", stmt.line, self.signal(plain[0]),
                                1.0 if name == "set" else 0.0), stmt)
        elif name == "waitdi":
            self.waitdi(stmt, scope)
        elif name == "waittime":
            plain, _ = self.args(stmt, stmt.args, 1, {"inpos": 1}, "WaitTime time [\\InPos]")
            seconds = self.number(plain[0].value, scope)
            if seconds < 0:
                self.fail(plain[0], f"WaitTime {seconds:g}", "a time >= 0 s")
            self.emit(EventStep("wait", stmt.line, value=seconds), stmt)
        elif name in self.module.procs:
            self.proc_call(stmt, scope)
        elif name in _IGNORED:
            self.warn(stmt.line, f"{stmt.text} left out: {_IGNORED[name]}")
        else:
            self.fail(stmt, f"the instruction {stmt.text}",
                      "MoveJ, MoveL, MoveC, MoveAbsJ, ArcLStart, ArcL, ArcLEnd, ArcCStart, "
                      "ArcC, ArcCEnd, SetDO, Set, Reset, WaitDI, WaitTime, a PROC of the "
                      "module, or "
                      + ", ".join(k for k in _IGNORED) + " (left out)")

    def proc_call(self, stmt: Instr, scope) -> None:
        proc = self.module.procs[stmt.name]
        signature = f"{proc.text}(" + ", ".join(f"{p.type} {p.name}" for p in proc.params) + ")"
        plain, _ = self.args(stmt, stmt.args, len(proc.params), {}, signature)
        values = [self.typed(self.eval(a.value, scope), p.type, a.value)
                  for a, p in zip(plain, proc.params, strict=True)]
        self.call(proc, values, stmt)

    def signal(self, arg) -> str:
        if not isinstance(arg.value, Name):
            self.fail(arg, "a signal that is not a name", "a signal name")
        return arg.value.text

    def setdo(self, stmt, scope) -> None:
        plain, named = self.args(stmt, stmt.args, 2, {"sdelay": 1, "sync": 1},
                                 "SetDO signal, value [\\SDelay] [\\Sync]")
        if "sdelay" in named:
            self.fail(named["sdelay"], "\\SDelay", "SetDO without a delay (write WaitTime "
                      "before it)")
        value = self.number(plain[1].value, scope)
        if value not in (0.0, 1.0):
            self.fail(plain[1], f"the value {value:g}", "0 or 1 (low or high)")
        self.emit(EventStep("set", stmt.line, self.signal(plain[0]), value), stmt)

    def waitdi(self, stmt, scope) -> None:
        plain, named = self.args(stmt, stmt.args, 2, {"maxtime": 1, "timeflag": 1},
                                 "WaitDI signal, value [\\MaxTime]")
        if "timeflag" in named:
            self.fail(named["timeflag"], "\\TimeFlag (go on after the time out)",
                      "WaitDI with or without \\MaxTime (a time out stops the program)")
        value = self.number(plain[1].value, scope)
        if value not in (0.0, 1.0):
            self.fail(plain[1], f"the value {value:g}", "0 or 1 (low or high)")
        timeout = None
        if "maxtime" in named:
            timeout = self.number(named["maxtime"].value, scope)
            if timeout <= 0:
                self.fail(named["maxtime"], f"\\MaxTime:={timeout:g}", "a time > 0 s")
        self.emit(EventStep("waitdi", stmt.line, self.signal(plain[0]), value, timeout), stmt)

    def move(self, stmt: Instr, scope, kind: str, cir: bool, arc: str | None) -> None:
        weld = arc is not None
        names = (["cirpoint"] if cir else []) + (
            ["tojointpos"] if stmt.name == "moveabsj" else ["topoint"]) + ["speed"] + (
            ["seam", "weld"] if weld else []) + ["zone", "tool"]
        optional = dict.fromkeys(["v", "z", "wobj", "id", "weave", *_MOVE_WARN], 1)
        plain, named = self.args(stmt, stmt.args, len(names), optional,
                                 f"{stmt.text} " + ", ".join(names))
        given = dict(zip(names, plain, strict=True))
        for key, arg in named.items():
            if key in _MOVE_WARN:
                self.warn(stmt.line, f"{_MOVE_WARN[key]} ignored")
            elif key == "id":
                self.fail(arg, "\\ID (synchronized MultiMove)", "a single robot's moves")
            elif key == "weave" and not weld:
                self.fail(arg, "\\Weave on a move without the arc", "\\Weave on Arc moves")
        speed = self.typed(self.eval(given["speed"].value, scope), "speeddata",
                           given["speed"].value)
        v_tcp = self.number(named["v"].value, scope) if "v" in named else speed.v_tcp
        zone = self.typed(self.eval(given["zone"].value, scope), "zonedata", given["zone"].value)
        if "inpos" in named:
            zone = rd.Zone(True, 0.0, 0.0, 0.0)
        elif "z" in named:
            radius = self.number(named["z"].value, scope)
            zone = rd.Zone(False, radius, max(radius, zone.pzone_ori), zone.zone_ori)
        tool = self.data_name(given["tool"], "tooldata", scope)
        wobj = self.data_name(named["wobj"], "wobjdata", scope) if "wobj" in named else "wobj0"
        if wobj.lower() == "wobj0":
            wobj = "wobj0"
        target = via = joints = form = via_form = None
        label = ""
        if stmt.name == "moveabsj":
            point = given["tojointpos"]
            jt = self.typed(self.eval(point.value, scope), "jointtarget", point.value)
            joints = jt.joints_deg
            self.check_extax(jt.extax, stmt)
        else:
            point = given["topoint"]
            rt = self.typed(self.eval(point.value, scope), "robtarget", point.value)
            target = rt.frame
            self.check_extax(rt.extax, stmt)
            label = _label(point.value)
            form = self.pose_form(point.value, scope)
            if cir:
                cp = given["cirpoint"]
                rc = self.typed(self.eval(cp.value, scope), "robtarget", cp.value)
                via = rc.frame
                via_form = self.pose_form(cp.value, scope)
                self.check_extax(rc.extax, stmt)
        if kind == "movej":  # its v_tcp bounds the TCP, as the language's movej speed=MM_S
            self.warn(stmt.line, f"{stmt.text}: confdata not used (the IK solution nearest "
                      "the current joints)")
        elif kind == "moveabsj":
            self.warn(stmt.line, f"{stmt.text}: its joint values are the robot model's joint "
                      "angles [deg] (the zero of each may differ from the ABB robot's)")
        weave = None
        if weld:
            v_tcp, weave = self.weld(stmt, scope, given, named, arc, v_tcp)
        elif self.arc_line is not None:
            self.fail(stmt, f"{stmt.text} while welding (the seam struck at line "
                      f"{self.arc_line} has not ended)", "ArcL/ArcC, or ArcLEnd/ArcCEnd first")
        step = MoveStep(kind, stmt.line, target, via, joints, v_tcp, speed.v_ori, zone, tool,
                        wobj, weave, label, form, via_form)
        self.emit(step, stmt)
        if arc == "start":
            self.emit(EventStep("arc_on", stmt.line, value=self.schedule), stmt)
        elif arc == "end":
            self.emit(EventStep("arc_off", stmt.line), stmt)
            self.arc_line = None

    def weld(self, stmt, scope, given, named, arc, v_tcp):
        """The weld speed and weave of an Arc move; starts and ends the seam's bookkeeping."""
        self.typed(self.eval(given["seam"].value, scope), "seamdata", given["seam"].value)
        seam = _label(given["seam"].value)
        if seam not in self.seams:  # said once per seamdata: the same for every seam
            self.seams.add(seam)
            self.warn(stmt.line, f"seamdata {seam} (gas, ignition, heat and crater fill "
                      "times) not mapped: the weld equipment's own")
        weld = self.typed(self.eval(given["weld"].value, scope), "welddata",
                          given["weld"].value)
        schedule = weld.schedule
        if schedule != int(schedule) or not 1 <= schedule <= 9999:
            self.fail(given["weld"].value, f"weld_sched {schedule:g}",
                      "a schedule 1 <= n <= 9999 (an integer)")
        if arc == "start":
            if self.arc_line is not None:
                self.fail(stmt, f"{stmt.text} while welding (struck at line {self.arc_line})",
                          "ArcLEnd/ArcCEnd before the next seam starts")
            self.arc_line, self.schedule = stmt.line, int(schedule)
            # The start instruction's speed brings the torch to the seam; it welds after.
            return v_tcp, None
        if self.arc_line is None:
            self.fail(stmt, f"{stmt.text} without a seam started", "ArcLStart or ArcCStart "
                      "first")
        if int(schedule) != self.schedule:
            self.fail(given["weld"].value, f"weld_sched {schedule:g} in the seam struck with "
                      f"{self.schedule}", "one schedule per seam (the arc would stop to "
                      "change it)")
        speed = weld.speed
        if speed <= 0:
            self.warn(stmt.line, "welddata's weld_speed is 0: welds at the instruction's "
                      "speeddata")
            speed = v_tcp
        weave = None
        if "weave" in named:
            w = self.typed(self.eval(named["weave"].value, scope), "weavedata",
                           named["weave"].value)
            weave = self.weave(w, named["weave"])
        return speed, weave

    def weave(self, w: rd.WeaveData, arg) -> Weave | None:
        if w.shape == 0:
            return None
        if w.shape not in _WEAVE_SHAPES:
            self.fail(arg, f"weave_shape {w.shape:g}", "0 (none), 1 (zigzag) or 3 "
                      "(triangular): V-shaped and circular weaves move the torch off the "
                      "plane the language weaves in")
        if w.type != 0:
            self.fail(arg, f"weave_type {w.type:g}", "0 (geometric: the whole robot weaves "
                      "by length)")
        for what, value in (("weave_height", w.height), ("weave_ori", w.ori)):
            if value != 0:
                self.fail(arg, f"{what} {value:g}", f"{what} 0 (not converted: the language "
                          "weaves in one plane and keeps the torch's orientation)")
        if w.length <= 0 or w.width <= 0:
            self.fail(arg, f"weave_length {w.length:g}, weave_width {w.width:g}",
                      "a length > 0 mm and a width > 0 mm")
        return Weave(_WEAVE_SHAPES[w.shape], w.length, w.width, w.dwell_left, w.dwell_center,
                     w.dwell_right, arg.line, w.direction, w.tilt, w.bias)

    def pose_form(self, node, scope) -> tuple | None:
        """How a target is written, when it names a module robtarget (alone, or in Offs or
        RelTool with numbers): the program can then name it too."""
        offset = isinstance(node, Call) and node.name in ("offs", "reltool")
        base = node.args[0].value if offset else node
        if not isinstance(base, Name) or base.name in scope or base.name not in self.globals:
            return None
        type_, value, _ = self.globals[base.name]
        if type_ != "robtarget" or value is None:
            return None
        name = self.spelling[base.name]
        frame, _ = self.out.targets.setdefault(name, (value.frame, self.declared[base.name]))
        if not np.array_equal(frame, value.frame):  # a PERS given another value since
            return None
        if not offset:
            return name, "name", ()
        numbers = [self.number(a.value, scope) for a in node.args[1:4]]
        if node.name == "reltool":
            turns = {a.name: self.number(a.value, scope) for a in node.args[4:]}
            numbers += [turns.get(axis, 0.0) for axis in ("rx", "ry", "rz")]
        return name, node.name, tuple(numbers)

    def data_name(self, arg, type_: str, scope) -> str:
        """The name of a tooldata or wobjdata argument, checked and recorded."""
        if not isinstance(arg.value, Name):
            self.fail(arg, f"a {type_} that is not a name", f"the name of a {type_}")
        value = self.typed(self.lookup(arg.value, scope)[1], type_, arg.value)
        name = self.spelling.get(arg.value.name, arg.value.text)
        known = (self.out.tools if type_ == "tooldata" else self.out.wobjs).get(name)
        if known is not None and not np.array_equal(known.frame, value.frame):
            self.fail(arg, f"{arg.value.text} with another frame than before (a local "
                      "declaration or an assignment changed it)", f"one frame per {type_} "
                      "name in a module")
        if type_ == "tooldata":
            if not value.robhold:
                self.fail(arg, f"the stationary tool {arg.value.text} (robhold FALSE)",
                          "a tool the robot holds")
            self.out.tools[name] = value
        else:
            if value.robhold:
                self.fail(arg, f"the work object {arg.value.text} held by the robot "
                          "(robhold TRUE)", "a work object in the cell")
            if not value.ufprog:
                self.fail(arg, f"the work object {arg.value.text} moved by a mechanical unit "
                          "(ufprog FALSE)", "a fixed user frame (ufprog TRUE)")
            if value.ufmec:
                self.warn(arg.line, f"{arg.value.text}: ufmec {value.ufmec!r} ignored (the "
                          "user frame is fixed)")
            self.out.wobjs[name] = value
        return name

    def check_extax(self, extax, stmt) -> None:
        used = [f"{v:g}" for v in extax if abs(v) < rd.EXTAX_UNUSED * 0.999]
        if used:
            self.warn(stmt.line, f"external axes [{', '.join(used)}] ignored (no external "
                      "axes)")


def _about(axis: str, degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    turn = np.eye(4)
    i, j = {"rx": (1, 2), "ry": (2, 0), "rz": (0, 1)}[axis]
    turn[i, i], turn[i, j], turn[j, i], turn[j, j] = c, -s, s, c
    return turn


def _label(node) -> str:
    if isinstance(node, Name):
        return node.text
    if isinstance(node, Call):
        inner = _label(node.args[0].value) if node.args else ""
        return f"{node.text}({inner}, ..)"
    return "a record"
