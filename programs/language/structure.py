"""Where each unrolled instruction comes from, and how the engine's keys map to source lines.

The pipeline after the parser keys every step by an integer (``Move.line``,
``Event.line``, each sample's ``lines``): unique per executed instruction and
increasing along the program, which the pre-check's ``from_line``, the pause's
resume and the re-strike's walk back along "the same line" rely on. A program
whose instructions each run once, in the order of its lines, in its own file, is
keyed by its source lines as before (no :class:`Structure`). A program with loops,
procedure calls or includes is keyed by the instruction's position in the unrolled
program (1, 2, ...) and carries a :class:`Structure` that names, for every key, the
file, line, column and call stack (:meth:`Structure.where`), the line of the main
file a listing highlights (:meth:`Structure.listing_line`), and what ``--from-line``
means there (:meth:`Structure.key_for_line`: the first instruction run for that
top-level line; a line inside a loop, an if or a procedure is refused).
"""

from __future__ import annotations

from dataclasses import dataclass

from errors import InputError


@dataclass(frozen=True)
class Origin:
    source: str  # the file the instruction is written in
    line: int
    column: int
    stack: tuple[str, ...]  # innermost first: "i=2", "in proc layer called at p.weld:30"
    listing_line: int  # the main file's line a listing highlights
    top_line: int  # the main file's top-level statement it runs under


@dataclass(frozen=True)
class Span:
    first: int
    last: int
    what: str  # "the for loop", "procedure layer", ...


@dataclass(frozen=True)
class Structure:
    main: str  # the main file's source name
    origins: tuple[Origin, ...]  # origins[key - 1]
    spans: tuple[Span, ...] = ()  # the main file's top-level loops, ifs and procedures

    def origin(self, key: int) -> Origin | None:
        return self.origins[key - 1] if 1 <= key <= len(self.origins) else None

    def where(self, key) -> str:
        """``12 (i=2, in proc layer called at p.weld:30)``: the line (file:line in another
        file) and its call stack."""
        origin = None if key is None else self.origin(int(key))
        if origin is None:
            return str(key)
        place = str(origin.line) if origin.source == self.main else \
            f"{origin.source}:{origin.line}"
        return f"{place} ({', '.join(origin.stack)})" if origin.stack else place

    def listing_line(self, key) -> int | None:
        origin = None if key is None else self.origin(int(key))
        return None if origin is None else origin.listing_line

    def key_for_line(self, line: int) -> int | None:
        """The key to plan from for ``--from-line line``: the first instruction run for a
        top-level line on or after it (None: none); InputError inside a block."""
        for span in self.spans:
            if span.first < line <= span.last:
                raise InputError(f"--from-line {line}: the line is inside {span.what} of lines "
                                 f"{span.first}-{span.last}, which runs its lines more than "
                                 f"once or elsewhere; allowed a line outside loops, ifs and "
                                 f"procedures (line {span.first} starts that block)")
        return next((k for k, o in enumerate(self.origins, 1) if o.top_line >= line), None)


def where(program, key) -> str:
    """A step's key as a message names it: its line, and its call stack when it has one."""
    structure = getattr(program, "structure", None)
    return str(key) if structure is None else structure.where(key)


def listing_line(program, key):
    """The line of the program's file a listing highlights for a step's key."""
    structure = getattr(program, "structure", None)
    return key if structure is None or key is None else structure.listing_line(key)


def relocated(structure: Structure | None, error):
    """A ProgramError raised at a step's key, named at its source line with its stack."""
    from programs.syntax import ProgramError

    origin = None if structure is None else structure.origin(error.line)
    if origin is None or getattr(error, "stack", ()):
        return error
    return ProgramError(origin.source, origin.line, error.column, error.found, error.allowed,
                        origin.stack)
