"""``convert MODULE.mod --out X.weld [--cell CELL.yaml]``.

A RAPID module becomes a weld program that runs alone (:mod:`programs.rapid`): its
tools and work objects defined inside it, none by a name of the cell file ``run``
reads (``--cell``, else config/cell.yaml). (``--cell-out`` names the cell file of the
flat form, :func:`programs.rapid.emit.emit_flat`, when the emitter writes that one.)
What is not converted as written is one warning line each on stderr (in ``--json``:
``warnings``); what would change the motion is refused, exit 2, one line naming the
RAPID line. No output may be an input (the module, the cell), another output, or a
file that convert did not write: an existing file is replaced only when its first line
is convert's own header.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from cli.common import EXIT_CANNOT, EXIT_OK, load_motion_robot, print_json
from errors import InputError

DEFAULT_SEAM_SPEED_MM_S = 20.0
_HEAD_BYTES = 256


def add_module_arguments(parser) -> None:
    parser.add_argument("--cell", metavar="CELL.yaml",
                        help="RAPID module: the cell file the program will run with "
                             "(default config/cell.yaml; the module's names must be free)")
    parser.add_argument("--cell-out", metavar="X.cell.yaml",
                        help="RAPID module, flat form only: the cell file to write")


def check_seam_arguments(args) -> None:
    """A seam CSV takes --speed, never the module's options."""
    for flag, value in (("--cell", args.cell), ("--cell-out", args.cell_out)):
        if value is not None:
            raise InputError(f"{flag} applies to a RAPID module (*.mod); {args.seam} is a seam")
    if args.speed is None:
        args.speed = DEFAULT_SEAM_SPEED_MM_S


def cell_out_path(args) -> Path:
    if args.cell_out is not None:
        return Path(args.cell_out)
    out = Path(args.out)
    return out.with_name(f"{out.stem}.cell.yaml")


def run_module_convert(args) -> int:
    from atomic_file import write_text_atomically
    from programs.rapid.emit import HEADER, INLINE_FRAMES
    from programs.rapid.importer import CELL_HEADER, convert_module

    if args.speed is not None:
        raise InputError("--speed applies to a seam CSV; a RAPID module's speeds are its "
                         "speeddata")
    cell_out = cell_out_path(args)
    outputs = [(Path(args.out), HEADER)]
    if INLINE_FRAMES:  # the program defines its tools and work objects: no cell file
        if args.cell_out is not None:
            raise InputError("--cell-out: the converted program defines the module's tools "
                             "and work objects inline and runs alone; no cell file is written")
    else:
        outputs.append((cell_out, CELL_HEADER))
    _check_outputs(args, cell_out, outputs)
    model = load_motion_robot(args.robot)
    conversion = convert_module(Path(args.seam), model, args.robot, args.cell,
                                cell_name=os.path.relpath(cell_out, Path(args.out).parent))
    for warning in conversion.warnings:
        if not args.json:
            print(f"warning: {args.seam}: {warning}", file=sys.stderr)
    if not conversion.ok:
        print(f"cannot convert {args.seam}: {conversion.message}; nothing written",
              file=sys.stderr)
        return EXIT_CANNOT
    if conversion.cell_text is not None:
        write_text_atomically(cell_out, conversion.cell_text)
    write_text_atomically(Path(args.out), conversion.text)
    summary = {"status": "ok", "out": args.out, "lines": conversion.text.count("\n"),
               "cell_out": None if conversion.cell_text is None else str(cell_out),
               "warnings": list(conversion.warnings)}
    if args.json:
        print_json(summary)
    else:
        cell = f" and {cell_out}; run it with --cell {cell_out}" if summary["cell_out"] else ""
        print(f"wrote {args.out} ({summary['lines']} lines){cell}")
    return EXIT_OK


def _check_outputs(args, cell_out: Path, outputs) -> None:
    """Refused before any work: an output that is an input or the other output, or an
    existing file convert did not write."""
    from atomic_file import writable_target

    inputs = [(args.seam, "the module"), (args.cell, "the cell file")]
    targets = []
    for path, header in outputs:
        target = writable_target(path)
        for read, what in inputs:
            if read is not None and _same(target, read):
                raise InputError(f"{path} is the file it reads as {what} ({read}); give "
                                 "another file")
        if target in targets:
            raise InputError(f"--out and the cell file are both {path}; give two files")
        targets.append(target)
        if target.exists() and not _starts_with(target, header):
            raise InputError(f"{path} exists and was not written by convert (its first line "
                             f"is not {header.strip()!r}); remove it or give another file")


def _same(target: Path, read) -> bool:
    try:
        return os.path.samefile(target, read)
    except (OSError, ValueError):
        return False


def _starts_with(path: Path, header: str) -> bool:
    try:
        with open(path, "rb") as file:
            return file.read(_HEAD_BYTES).decode("utf-8", "replace").startswith(header)
    except OSError:
        return False
