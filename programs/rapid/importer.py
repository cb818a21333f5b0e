"""``convert MODULE.mod``: a RAPID module read, run, written as a weld program, and checked.

Bounded like every input: the module is a regular file of at most
:data:`MAX_FILE_BYTES` (a FIFO or a device is refused without blocking), read as
UTF-8 (Latin-1 when it is not: RobotStudio writes either, and only comments and
strings may hold such characters), its statements, records, nesting and unrolling
bounded by the parser and the interpreter. Only what ``run`` accepts is returned: the
text parsed, resolved with its cell and planned from home as ``run`` does; an error of
the language or the plan is said at the RAPID line it came from.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path

from errors import InputError
from programs.cell import CELL_FILE
from programs.rapid.emit import emit
from programs.rapid.errors import RapidError
from programs.rapid.interpret import run_module
from programs.rapid.parser import parse_module
from regular_file import NotReadable, read_regular_bytes

MAX_FILE_BYTES = 2**20  # about 9,000 robtargets; a large weld module is a few hundred KiB
MODULE_SUFFIXES = (".mod", ".modx", ".sys", ".prg")
CELL_HEADER = "# Cell converted from "  # the first line of every cell file convert writes


class ImportStatus(enum.Enum):
    OK = "ok"
    INFEASIBLE = "infeasible"  # a valid program the robot cannot run (run would exit 1)


@dataclass(frozen=True)
class ModuleConversion:
    status: ImportStatus
    message: str
    text: str | None  # the program, only when OK
    cell_text: str | None  # the cell file it runs with, only when OK and the form needs one
    warnings: tuple  # "line N: ..." per RAPID line not converted as written
    program: object = None  # the resolved Program (programs.resolve) and its plan, as run
    plan: object = None     # makes them from the text (for callers that check the motion)
    lines: dict | None = None  # program line -> RAPID line

    @property
    def ok(self) -> bool:
        return self.status is ImportStatus.OK


def is_module(path) -> bool:
    return Path(path).suffix.lower() in MODULE_SUFFIXES


def read_module_text(path) -> str:
    try:
        raw = read_regular_bytes(path, MAX_FILE_BYTES)
    except NotReadable as exc:
        raise InputError(f"RAPID module {path}: {exc}") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def convert_module(path, model, robot: str, cell_path=None, cell_name: str = "cell.yaml"
                   ) -> ModuleConversion:
    """The weld program of the RAPID module at ``path`` for ``model`` (``robot`` as named on
    the command line), with the tools and work objects of ``cell_path`` if given; its cell
    file is to be written as ``cell_name`` beside the program. RapidError (an InputError)
    for what cannot be converted."""
    if model.position_only:
        raise InputError(f"a weld program moves an arm with a full TCP pose; {model.name} is "
                         "position only")
    source = str(path)
    module = parse_module(read_module_text(path), source)
    run = run_module(module, source)
    base = _cell_entries(cell_path)
    for section, names in (("tools", run.tools), ("wobjs", run.wobjs)):
        clash = sorted(set(names) & set(base[section]))
        if clash:
            raise InputError(f"{cell_path or CELL_FILE}: {section}.{clash[0]} is also data of "
                             f"the module {Path(path).name}; allowed a cell without the "
                             "module's names (give another --cell)")
    emitted = emit(run, source, Path(path).name, Path(robot).stem, cell_name)
    cell = base  # inline frames: the program runs with the cell run reads
    if emitted.cell is not None:
        cell = {section: {**base[section], **emitted.cell[section]}
                for section in ("tools", "wobjs")}
    status, message, program, plan = _planned(emitted, cell, model, robot, source)
    cell_text = None if emitted.cell is None else cell_yaml(cell, Path(path).name)
    ok = status is ImportStatus.OK
    return ModuleConversion(status, message, emitted.text if ok else None,
                            cell_text if ok else None, emitted.warnings, program, plan,
                            emitted.lines)


def cell_yaml(cell: dict, module_name: str) -> str:
    """A cell file (:mod:`programs.cell`) of flow mappings, numbers as decimals."""
    from programs.convert import decimal

    lines = [f"{CELL_HEADER}{module_name} by 'python main.py convert' [mm, deg]"]
    for section in ("tools", "wobjs"):
        lines.append(f"{section}:" + ("" if cell[section] else " {}"))
        for name, entry in cell[section].items():
            xyz = ", ".join(decimal(v) for v in entry["xyz_mm"])
            rpy = ", ".join(decimal(v) for v in entry["rpy_deg"])
            lines.append(f"  {name}: {{xyz_mm: [{xyz}], rpy_deg: [{rpy}]}}")
    return "\n".join(lines) + "\n"


def _cell_entries(cell_path) -> dict:
    """The entries (mm, deg) of the cell file ``run`` will read (--cell, else the default
    config/cell.yaml), checked as ``run`` checks them: an inline frame may not take a name
    of it."""
    from programs.cell import CELL_FILE, load_cell

    cell = load_cell(cell_path)  # every entry checked, errors named as run names them
    if not cell.tools and not cell.wobjs:
        return {"tools": {}, "wobjs": {}}
    from bounded_yaml import read_yaml_file
    from programs.cell import MAX_FILE_BYTES as CELL_BYTES

    raw = read_yaml_file(CELL_FILE if cell_path is None else cell_path, CELL_BYTES) or {}
    return {section: {name: {"xyz_mm": entry.get("xyz_mm", [0, 0, 0]),
                             "rpy_deg": entry.get("rpy_deg", [0, 0, 0])}
                      for name, entry in (raw.get(section) or {}).items()}
            for section in ("tools", "wobjs")}


def _planned(emitted, cell, model, robot, source):
    from programs.cell import parse_cell
    from programs.plan import plan_program
    from programs.resolve import resolve
    from programs.syntax import ProgramError, parse_program

    try:
        instructions = parse_program(emitted.text, "the converted program")
        program = resolve(instructions, "the converted program", model,
                          parse_cell(cell, "the converted program's cell"), robot_arg=robot)
    except ProgramError as exc:
        rapid_line = emitted.lines.get(exc.line, 1)
        raise RapidError(source, rapid_line, 1, f"what the weld language refuses: {exc}",
                         "a module whose moves the language can write") from None
    plan = plan_program(model, program, model.home.copy())
    if not plan.ok:
        where = f"RAPID line {emitted.lines[plan.line]}: " if plan.line in emitted.lines else ""
        return (ImportStatus.INFEASIBLE, f"run would not complete it: {where}{plan.message}",
                program, plan)
    return ImportStatus.OK, plan.message, program, plan
