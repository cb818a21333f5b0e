"""Pendant edits of a weld program: touch-up, insert a point, delete a line, undo.

No tkinter here. Each edit changes the listing of a
:class:`~er50_gui.controllers.program.ProgramController`, saves the file
atomically (temporary file, fsync, rename) and hands the new text back to it,
which reads and checks it again. Points are written in the line's work
object and tool, as the operator wrote them; a comment on the line stays.
A touch-up is asked first (a :class:`Confirmation` saying how far the point
moves: a stray click must not move a seam); every edit can be undone, the
last :data:`UNDO_DEPTH` of them, each undo saved as atomically.
"""

from __future__ import annotations

import math
import re

import numpy as np

from er50_gui.controllers.operator_log import Level
from er50_gui.controllers.poses import Confirmation
from errors import ControllerError
from units import pose_to_operator, rad_to_deg

_TARGET = re.compile(r"\b(p|to|joints)=\[[^\]]*\]", re.IGNORECASE)
UNDO_DEPTH = 20  # edits kept for undo


def touch_up(program) -> Confirmation | None:
    """The question whether the current line's point becomes the TCP pose now (``joints=``:
    the joints now), saying how far it moves; its ``confirm()`` saves. None when refused."""
    line = _edit_line(program, "touch up")
    if line is None:
        return False
    move = program.move_at(line)
    if move is None:
        program.log.say(Level.ERROR, f"Line {line} is not a move: nothing to touch up.")
        return False
    text = program.listing[line - 1]
    code = text.split("#", 1)[0]
    lowered = code.lower()
    if "pose=" in lowered:
        program.log.say(Level.ERROR, f"Line {line} moves to a named pose: save the pose "
                        "again on the Named poses tab instead.")
        return False
    key = "joints" if "joints=" in lowered else ("to" if "to=" in lowered else "p")
    values = _joints_text(program) if key == "joints" else _pose_text(program, move)
    last = [m for m in _TARGET.finditer(code) if m.group(1).lower() == key][-1]
    new = code[:last.start()] + f"{key}={values}" + code[last.end():]
    question = (f"Touch up line {line}: its point moves {_moved_text(program, move, key)} to "
                "where the robot is now. Save it?")
    return Confirmation(question, lambda: _save(program, line, [new + text[len(code):]], True,
                                                f"Touched up line {line}"))


def undo(program) -> bool:
    """The listing as it was before the last edit, saved again."""
    if not program.edit_history:
        program.log.say(Level.ERROR, "Nothing to undo: no edit since the program was opened.")
        return False
    if not program.editable():
        program.log.say(Level.ERROR, "Stop the program to undo an edit.")
        return False
    listing, line, what = program.edit_history[-1]
    if not _write(program, listing):
        return False
    program.edit_history.pop()
    program.edited(listing, line, f"Undid: {what[0].lower()}{what[1:]}")
    return True


def _moved_text(program, move, key) -> str:
    """How far the touch-up moves the line's point, in the operator's words."""
    model, q = program.runner.model, program.runner.q
    if key == "joints":
        return f"{math.degrees(float(np.abs(q - move.joints).max())):.1f} deg (the largest joint)"
    tcp = model.fk(q) @ np.linalg.inv(move.flange_from_tcp)  # in the line's tool
    target = move.target
    distance = float(np.linalg.norm(tcp[:3, 3] - target[:3, 3])) * 1000.0
    turn = np.clip((np.trace(tcp[:3, :3].T @ target[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return f"{distance:.1f} mm and turns {math.degrees(float(np.arccos(turn))):.1f} deg"


def insert_point(program) -> bool:
    """A MoveL to the TCP pose now after the current line, in the tool and work object there."""
    line = _edit_line(program, "insert a point")
    if line is None:
        return False
    move = _state_after(program, line)
    return _save(program, line + 1, [f"movel p={_pose_text(program, move)}"], False,
                 f"Inserted a point as line {line + 1}")


def delete_line(program) -> bool:
    line = _edit_line(program, "delete a line")
    if line is None:
        return False
    return _save(program, line, [], True, f"Deleted line {line}")


def _edit_line(program, what) -> int | None:
    if not program.editable() or program.path is None:
        program.log.say(Level.ERROR, f"Open a program and stop it to {what}.")
        return None
    line = program.current_line
    if line is None or not 1 <= line <= len(program.listing):
        program.log.say(Level.ERROR, f"Choose a line of the listing to {what}.")
        return None
    return line


def _save(program, line, new_lines, replace: bool, what: str) -> bool:
    before = list(program.listing)
    listing = list(before)
    listing[line - 1:line - 1 + (1 if replace else 0)] = new_lines
    if not _write(program, listing):
        return False
    program.edit_history.append((before, line, what))
    del program.edit_history[:-UNDO_DEPTH]
    program.edited(listing, line, what)
    return True


def _write(program, listing) -> bool:
    from atomic_file import write_text_atomically

    try:
        write_text_atomically(program.path, "\n".join(listing) + "\n")
    except (OSError, ControllerError) as exc:
        program.log.say(Level.ERROR, f"{program.path.name}: not saved ({exc}).")
        return False
    return True


def _state_after(program, line):
    """The modal state (tool, work object) after ``line``: a probe move resolved there."""
    from programs.resolve import resolve
    from programs.syntax import parse_program

    text = "\n".join(program.listing[:line] + ["movel p=[0, 0, 0, 0, 0, 0]"])
    resolved = resolve(parse_program(text, str(program.path)), str(program.path),
                       program.runner.model, program.cell(), program.pose_store())
    return resolved.steps[-1]


def _pose_text(program, move) -> str:
    cell = program.cell()
    wobj = np.eye(4) if move.wobj in (None, "world") else cell.wobjs[move.wobj]
    tcp = program.runner.model.fk(program.runner.q) @ np.linalg.inv(move.flange_from_tcp)
    xyz, rpy = pose_to_operator(np.linalg.inv(wobj) @ tcp)
    return "[" + ", ".join(number_text(v) for v in (*xyz, *rpy)) + "]"


def _joints_text(program) -> str:
    return "[" + ", ".join(number_text(v) for v in rad_to_deg(program.runner.q)) + "]"


def number_text(value: float) -> str:
    """A number as an operator writes it: at most 3 decimals, no trailing zeros, no -0."""
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text
