"""The weld language's front end: named targets, variables and expressions, ``offs`` and
``reltool``, ``for``/``while``/``if``, procedures, ``include`` and inline tools and work
objects, all resolved into the :class:`programs.syntax.Instruction` list that
:mod:`programs.resolve` takes, with every value computed (docs/weld-programs.md).

* :mod:`.expressions`: expressions compiled once, evaluated per run of their statement.
* :mod:`.poses`: offs and reltool on poses in the operator's units.
* :mod:`.statements`: lines into statements and blocks; includes read in their place.
* :mod:`.unroll`: the statements run, bounded before they run, into instructions.
* :mod:`.structure`: where each unrolled instruction comes from (file, line, call stack),
  and how the engine's step keys map to source lines.
"""

from __future__ import annotations

from pathlib import Path


class ParsedProgram(list):
    """The unrolled instructions (a list, as the parser always gave), with what the front
    end learnt: ``structure`` (None when the steps are keyed by their source lines), the
    included ``files`` and the ``inputs_read`` by a waitdi or di()."""

    structure = None
    files: tuple[Path, ...] = ()
    inputs_read: frozenset[str] = frozenset()


def unroll_program(text: str, source: str, inputs=None) -> ParsedProgram:
    from programs.language.statements import parse_text
    from programs.language.unroll import unroll

    parsed = parse_text(text, source)
    instructions, structure = unroll(parsed, inputs)
    result = ParsedProgram(instructions)
    result.structure, result.files = structure, tuple(parsed.files)
    result.inputs_read = frozenset(parsed.inputs_read)
    return result
