"""RAPID's lexical rules: tokens with their line and column.

``!`` starts a comment to the end of the line; identifiers are letters, digits and
``_`` starting with a letter (at most 32 characters, compared without case, as
keywords are); numbers may carry an exponent (``9E+09``); strings are in double
quotes with ``""`` or ``\\\\`` for a quote or a backslash inside; the punctuation is
``:= , ; ( ) [ ] { } \\ + - * / < > = <> <= >= . :``. A statement runs across lines
until its ``;`` (the parser reads tokens, never lines). A leading ``%%%`` ... ``%%%``
header (older controllers' module files) is passed over. Any other character is an
error at its column (a placeholder ``<EXP>`` fails in the parser, '<' being an operator).
"""

from __future__ import annotations

import enum
import re
from typing import NamedTuple

from programs.rapid.errors import RapidError
from quoting import shortened

MAX_IDENTIFIER = 32  # RAPID's own limit


class Kind(enum.Enum):
    NAME = "name"
    NUMBER = "number"
    STRING = "string"
    PUNCT = "punct"
    END = "end of the module"


class Token(NamedTuple):  # a tuple: a module of a million tokens is read in about a second
    kind: Kind
    text: str  # as written (a NAME keeps its case; compare with .word)
    line: int
    column: int
    value: object = None  # float for a NUMBER, str for a STRING

    @property
    def word(self) -> str:
        return self.text.lower()


_PATTERN = re.compile(r"""
    (?P<space>[ \t\f\v]+) | (?P<newline>\r\n|\n|\r) | (?P<comment>![^\r\n]*)
  | (?P<number>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
  | (?P<name>[A-Za-z][A-Za-z0-9_]*)
  | (?P<string>"(?:[^"\\\r\n]|""|\\\\|\\")*")
  | (?P<punct>:=|<>|<=|>=|[,;()\[\]{}\\+\-*/<>=.:])
""", re.VERBOSE)


_HEADER = re.compile(r"\s*%%%.*?%%%[ \t]*(?:\r\n|\n|\r|\Z)", re.DOTALL)


def tokens(text: str, source: str) -> list[Token]:
    """Every token of ``text`` and an END token; RapidError at the first character that
    starts none."""
    return list(iter_tokens(text, source))


def iter_tokens(text: str, source: str):
    """:func:`tokens` one at a time, as the parser reads them."""
    line, start, at = 1, 0, 0
    header = _HEADER.match(text)
    if header:  # the '%%% VERSION:1 LANGUAGE:ENGLISH %%%' block of older controllers
        at = header.end()
        line += len(re.findall(r"\r\n|\n|\r", header.group()))
        start = at
    number, name, string, punct = Kind.NUMBER, Kind.NAME, Kind.STRING, Kind.PUNCT
    for match in _PATTERN.finditer(text, at):
        if match.start() != at:  # a character no token starts with
            break
        kind, piece, column = match.lastgroup, match.group(), at - start + 1
        at = match.end()
        if kind == "space" or kind == "comment":
            continue
        if kind == "newline":
            line, start = line + 1, at
        elif kind == "name":
            if len(piece) > MAX_IDENTIFIER:
                raise RapidError(source, line, column, f"the name {shortened(piece)!r} of "
                                 f"{len(piece)} characters",
                                 f"at most {MAX_IDENTIFIER} characters, as RAPID")
            yield Token(name, piece, line, column)
        elif kind == "punct":
            yield Token(punct, piece, line, column)
        elif kind == "number":
            yield Token(number, piece, line, column, float(piece))
        else:
            value = piece[1:-1].replace('""', '"').replace("\\\\", "\\").replace('\\"', '"')
            yield Token(string, piece, line, column, value)
    if at < len(text):
        raise RapidError(source, line, at - start + 1, f"the character {text[at]!r}",
                         "RAPID text: names, numbers, strings, ':=', ',', ';', brackets "
                         "and operators")
    yield Token(Kind.END, "", line, at - start + 1)
