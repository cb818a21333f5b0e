"""A RAPID run (:class:`programs.rapid.interpret.Run`) written in the weld language.

:func:`emit` is the one place that chooses the form. Both write every move unrolled,
with its numbers (the FOR loops, the calls, ``Offs`` and ``RelTool`` already computed),
each pose in its work object's frame as RAPID stores it, and end each instruction with
a comment naming its RAPID line. :func:`emit_inline` (used) defines the module's
tooldata and wobjdata (uframe . oframe as one frame) inside the program, which then
runs alone, and names the module's robtargets (``target NAME = [..]``; moves write
``NAME``, ``offs(NAME, ..)`` or ``reltool(NAME, ..)`` with the numbers the module
computed, which the language composes as RAPID does); :func:`emit_flat` (the first
pass's language) writes numbers only and puts the frames in a cell file beside the
program, which ``run --cell`` reads. Mapped per construct:

- speeddata: v_tcp -> ``speed=`` (at most the language's 5000 mm/s, else a warning);
  v_ori, v_leax, v_reax are not written (the planner's orientation speed).
- zonedata: ``fine`` or pzone_tcp -> ``zone=``; pzone_ori and zone_ori are not written.
- MoveJ and MoveAbsJ -> ``movej ... speed=V`` [mm/s]: v_tcp bounds the joint move's TCP
  speed, as in RAPID.
- weavedata: zigzag or triangular, weave_length -> ``length=`` (a weave by length: its pitch
  whatever the override), weave_width -> ``width=``, dwell_left/center/right [mm of seam] ->
  ``dwell_left= dwell_centre= dwell_right=``, weave_dir -> ``angle=``, weave_tilt ->
  ``tilt=``, weave_bias -> ``bias=``; the language checks their bounds (said at the RAPID
  line).
- welddata: weld_sched -> ``arc on schedule=``, weld_speed -> the move's speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from programs.convert import decimal
from programs.rapid.interpret import MoveStep, Run
from programs.syntax import MAX_SPEED_MM_S
from units import matrix_to_rpy, rad_to_deg

HEADER = "# Converted from "  # the first line of every program convert writes


@dataclass(frozen=True)
class Emitted:
    text: str
    cell: dict | None  # {"tools": {..}, "wobjs": {..}} in mm and deg, when the form needs one
    lines: dict  # program line -> RAPID line
    warnings: tuple


# The language defines tools and work objects inline (issue 22's second pass): the program
# runs alone. False writes the flat form with a cell file beside it (the first pass).
INLINE_FRAMES = True


def emit(run: Run, source: str, module_name: str, robot: str, cell_name: str) -> Emitted:
    """The program of ``run`` in the form the language runs (the one switch between
    :func:`emit_inline` and :func:`emit_flat`)."""
    form = emit_inline if INLINE_FRAMES else emit_flat
    return form(run, source, module_name, robot, cell_name)


def operator_pose(frame: np.ndarray) -> list[float]:
    """[x, y, z, roll, pitch, yaw] [mm, deg] of a (4, 4) pose in mm."""
    return [*frame[:3, 3].tolist(), *rad_to_deg(matrix_to_rpy(frame[:3, :3])).tolist()]


def _pose_text(frame: np.ndarray) -> str:
    return "[" + ", ".join(decimal(v) for v in operator_pose(frame)) + "]"


def _frame_entry(frame: np.ndarray) -> dict:
    xyz_rpy = operator_pose(frame)
    return {"xyz_mm": xyz_rpy[:3], "rpy_deg": xyz_rpy[3:]}


def emit_flat(run: Run, source: str, module_name: str, robot: str, cell_name: str) -> Emitted:
    """Today's language: ``tool NAME`` and ``wobj NAME`` select entries of a cell file."""
    return _emit(run, source, module_name, robot, cell_name, inline=False)


def emit_inline(run: Run, source: str, module_name: str, robot: str, cell_name: str
                ) -> Emitted:
    """The second pass's language (issue 22): the module's tooldata and wobjdata defined
    inside the program (``tool NAME xyz=[..] rpy=[..]`` the first time, ``tool NAME``
    after), so the program runs alone; no cell file."""
    return _emit(run, source, module_name, robot, cell_name, inline=True)


def _emit(run: Run, source: str, module_name: str, robot: str, cell_name: str, inline: bool
          ) -> Emitted:
    warnings = list(run.warnings)
    frames = ("# tools and work objects defined inline: it runs alone" if inline else
              f"# tools and work objects in {cell_name}: run it with --cell {cell_name}")
    lines = [f"{HEADER}{module_name} (RAPID module {run.module}) by 'python main.py convert':",
             "# every move unrolled, poses in their work object's frame [mm, deg];", frames,
             f"robot {robot}"]
    origin = {}
    defined = set()
    named = _nameable(run) if inline else set()

    zoned = None  # the last move, while it has a zone and nothing else followed it

    def put(text: str, rapid_line: int, label: str = "", move: MoveStep | None = None) -> None:
        nonlocal zoned
        lines.append(f"{text}  # {label}{', ' if label else ''}RAPID line {rapid_line}")
        origin[len(lines)] = rapid_line
        if zoned is not None:
            follows = f"the language runs '{text.split()[0]}' between motions" \
                if move is None else None if _joint(move) == _joint(zoned) else \
                "the language rounds no corner between a joint and a linear move"
            if follows:
                warnings.append(_zone_not_taken(zoned, follows))
            zoned = None
        if move is not None and not move.zone.fine and move.zone.pzone_tcp > 0:
            zoned = move

    def select(keyword: str, name: str, frame: np.ndarray, line: int) -> None:
        if inline and (keyword, name) not in defined:
            defined.add((keyword, name))
            xyz_rpy = [decimal(v) for v in operator_pose(frame)]
            put(f"{keyword} {name} xyz=[{', '.join(xyz_rpy[:3])}] "
                f"rpy=[{', '.join(xyz_rpy[3:])}]", line)
        else:
            put(f"{keyword} {name}", line)

    for name in sorted(named, key=lambda n: run.targets[n][1]):
        frame, line = run.targets[name]
        put(f"target {name} = {_pose_text(frame)}", line)

    def pose(frame, form) -> str:
        if form is None or form[0] not in named:
            return _pose_text(frame)
        name, kind, numbers = form
        if kind == "name":
            return name
        return f"{kind}({name}, {', '.join(decimal(v) for v in numbers)})"

    tool = wobj = weave = None
    for step in run.steps:
        if not isinstance(step, MoveStep):
            if step.kind == "arc_off" and weave is not None:
                put("weave off", step.line)
                weave = None
            put(_event(step), step.line)
            continue
        if step.tool != tool:
            tool = step.tool
            select("tool", tool, run.tools[tool].frame, step.line)
        if step.wobj != wobj:
            wobj = step.wobj
            if wobj == "wobj0":
                put("wobj world", step.line)
            else:
                select("wobj", wobj, run.wobjs[wobj].frame, step.line)
        wanted = None if step.weave is None else _weave(step)
        if wanted != weave:
            put("weave off" if wanted is None else wanted, step.line)
            weave = wanted
        put(_move(step, warnings, pose), step.line, step.label, step)
    if zoned is not None:
        warnings.append(_zone_not_taken(zoned, "it is the program's last move"))
    cell = None if inline else {
        "tools": {name: _frame_entry(tool.frame) for name, tool in run.tools.items()},
        "wobjs": {name: _frame_entry(w.frame) for name, w in run.wobjs.items()
                  if name.lower() != "wobj0"}}
    return Emitted("\n".join(lines) + "\n", cell, origin, tuple(warnings))


def _event(step) -> str:
    if step.kind == "arc_on":
        return f"arc on schedule={int(step.value)}"
    if step.kind == "arc_off":
        return "arc off"
    if step.kind == "set":
        return f"set do={step.name} value={int(step.value)}"
    if step.kind == "waitdi":
        timeout = "" if step.timeout_s is None else f" timeout={decimal(step.timeout_s)}"
        return f"waitdi di={step.name} value={int(step.value)}{timeout}"
    return f"wait {decimal(step.value)}"


def _joint(step: MoveStep) -> bool:
    return step.kind in ("movej", "moveabsj")


def _zone_not_taken(step: MoveStep, follows: str) -> str:
    return f"line {step.line}: its zone is not taken (the robot stops at its point): {follows}"


def _nameable(run: Run) -> set:
    """The module's robtargets the program may name: not a word of the language, nor a
    tool's or a work object's name (names ignore case here, as in RAPID)."""
    from programs.language.statements import KEYWORDS
    from programs.syntax import _FORMS

    taken = {w.lower() for w in (*KEYWORDS, *_FORMS, *run.tools, *run.wobjs, "world", "home")}
    return {name for name in run.targets if name.lower() not in taken}


def _move(step: MoveStep, warnings: list, pose=None) -> str:
    pose = pose or (lambda frame, form: _pose_text(frame))
    zone = "fine" if step.zone.fine or step.zone.pzone_tcp <= 0 else decimal(step.zone.pzone_tcp)
    speed = step.speed_mm_s
    if speed > MAX_SPEED_MM_S:
        warnings.append(f"line {step.line}: {speed:g} mm/s written as {MAX_SPEED_MM_S:g} "
                        "mm/s, the language's highest TCP speed")
        speed = MAX_SPEED_MM_S
    tail = f"speed={decimal(speed)} zone={zone}"  # a MoveJ's too: its TCP speed bound
    if step.kind == "moveabsj":
        return f"movej joints=[{', '.join(decimal(v) for v in step.joints_deg)}] {tail}"
    if step.kind == "movej":
        return f"movej p={pose(step.target, step.form)} {tail}"
    if step.kind == "movec":
        return f"movec via={pose(step.via, step.via_form)} to={pose(step.target, step.form)} " \
               f"{tail}"
    return f"movel p={pose(step.target, step.form)} {tail}"


def _weave(step: MoveStep) -> str:
    """RAPID's weavedata as the language's weave by length (its bounds are the language's:
    a refusal is said at the RAPID line)."""
    w = step.weave
    text = f"weave shape={w.shape} width={decimal(w.width_mm)} length={decimal(w.length_mm)}"
    dwells = (w.dwell_left_mm, w.dwell_center_mm, w.dwell_right_mm)
    if any(dwells):
        text += " " + " ".join(f"dwell_{side}={decimal(value)}" for side, value
                               in zip(("left", "centre", "right"), dwells, strict=True))
    for key, value in (("angle", w.direction_deg), ("tilt", w.tilt_deg), ("bias", w.bias_mm)):
        if value:
            text += f" {key}={decimal(value)}"
    return text
