"""The statements of a weld program, parsed into blocks: instructions, targets, variables,
loops, ifs, procedures, calls and includes (an include's statements in its place).

Each statement is parsed once, with its expressions compiled; an instruction whose
values are all written out is parsed by :mod:`programs.syntax` as before (the same
:class:`~programs.syntax.Instruction`, the same errors), one with expressions keeps
its compiled values for :mod:`programs.language.unroll` to compute each time it runs.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from programs import syntax
from programs.language.expressions import (
    Context,
    ExpressionSyntaxError,
    compile_expression,
    describe,
    evaluate,
    names_read,
    pose,
)
from programs.language.expressions import number as as_number
from programs.syntax import _FORMS, Instruction, ProgramError
from quoting import quoted, shortened
from regular_file import NotReadable, read_regular_bytes

MAX_INCLUDE_DEPTH = 8  # a file included by a file included by ... 8 levels below the program

# Words that are statements or operators: never the name of a variable, target or procedure.
KEYWORDS = frozenset({"target", "var", "for", "from", "to", "step", "endfor", "while",
                      "endwhile", "if", "else", "endif", "proc", "endproc", "call", "include",
                      "and", "or", "not", "di", "offs", "reltool"})
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_FIRST = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)")
_ASSIGN = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=(?!=)")
_CALL = re.compile(r"\s*(?:call\s+)?([A-Za-z_][A-Za-z0-9_]*)\s*\(", re.IGNORECASE)
_FOR = re.compile(r"\s*for\s+(\S+)\s+from\s+(.+?)\s+to\s+(.+?)(?:\s+step\s+(.+?))?\s*\Z",
                  re.IGNORECASE)
_PROC = re.compile(r"\s*proc\s+([A-Za-z_][A-Za-z0-9_]*)\s*\((.*)\)\s*\Z", re.IGNORECASE)
_TARGET_CONF = re.compile(r"(.*?)\s+conf=(\S*)\s*\Z", re.IGNORECASE | re.DOTALL)
_LOOK = 256  # characters a statement's first words are looked for in (names are shorter)
NAME_KINDS = ("name", "signal", "from", "onoff", "off?", "shape", "arc_mode", "conf")
STATEMENTS = ("target NAME = POSE [conf=WORDS]", "var NAME = EXPR", "NAME = EXPR", "for/endfor",
              "while/endwhile", "if/else/endif", "proc NAME(..)/endproc", "NAME(..)",
              "include FILE")


@dataclass
class Statement:
    source: str
    line: int
    column: int
    text: str
    listing_line: int  # the main file's line: its own, or the include's that brought it


@dataclass
class Instr(Statement):
    literal: Instruction | None = None  # all values written out
    keyword: str = ""
    fixed: dict = field(default_factory=dict)  # key -> Value (written out)
    computed: dict = field(default_factory=dict)  # key -> (kind, node, column, text)


@dataclass
class Let(Statement):
    kind: str = "var"  # var, target, set (NAME = EXPR)
    name: str = ""
    expr: object = None
    conf: str | None = None  # a target's configuration (programs.configuration's token)


@dataclass
class For(Statement):
    name: str = ""
    first: object = None
    last: object = None
    step: object = None
    body: list = field(default_factory=list)
    end: int = 0


@dataclass
class While(Statement):
    condition: object = None
    body: list = field(default_factory=list)
    end: int = 0


@dataclass
class If(Statement):
    condition: object = None
    body: list = field(default_factory=list)
    other: list = field(default_factory=list)
    end: int = 0


@dataclass
class Call(Statement):
    name: str = ""
    args: list = field(default_factory=list)


@dataclass
class Proc(Statement):
    name: str = ""
    params: list = field(default_factory=list)
    body: list = field(default_factory=list)
    end: int = 0


@dataclass
class Parsed:
    """A program's statements, its procedures, and what the bounds and checks need."""

    main: str
    body: list
    procs: dict = field(default_factory=dict)  # name -> Proc
    files: list = field(default_factory=list)  # included files (Path), in the order read
    size: int = 0  # bytes of every file together
    inputs_read: set = field(default_factory=set)  # by waitdi and di()
    spans: list = field(default_factory=list)  # (first, last, what): the main file's blocks
    structured: bool = False  # loops, calls or includes: keyed by position, not by line
    names: dict = field(default_factory=dict)  # name -> (kind, source, line): duplicates


def parse_text(text: str, source: str) -> Parsed:
    """The statements of a program text (files it includes relative to ``source``)."""
    parsed = Parsed(source, [])
    parsed.size = len(text.encode("utf-8", "surrogatepass"))
    chain = (os.path.realpath(source),) if Path(source).is_file() else ()
    parsed.body = _parse_file(text, source, parsed, chain, None)
    check_calls(parsed)
    return parsed


def _error(source, line, column, found, allowed, stack=()):
    return ProgramError(source, line, column, found, allowed, stack)


def _parse_file(text, source, parsed: Parsed, chain, include_line) -> list:
    """The top-level block of one file; ``include_line``: the main file's line that
    brought it (None: the main file)."""
    lines = syntax.parse_lines(text, source)
    # (statement, its block, where the next lines go): the open blocks
    top: list = []
    stack: list = []
    block = top
    for number, code in lines:
        if not code.strip():
            continue
        listing = number if include_line is None else include_line
        first = _FIRST.match(code, 0, _LOOK)  # a word of a line's start: 5 MB lines pass fast
        word = first.group(1).lower() if first else ""
        column = (first.start(1) + 1) if first else len(code) - len(code.lstrip()) + 1
        here = dict(source=source, line=number, column=column, text=code.strip(),
                    listing_line=listing)
        if word in ("endfor", "endwhile", "endif", "endproc", "else"):
            _close(word, code, here, stack, source)
            opener = stack[-1][0] if stack else None
            if word == "else":
                block = opener.other
                continue
            done = stack.pop()[0]
            done.end = number
            if include_line is None and not stack and not isinstance(done, Proc):
                parsed.spans.append((done.line, number, _what(done)))
            if isinstance(done, Proc) and include_line is None:
                parsed.spans.append((done.line, number, f"procedure {done.name}"))
            block = top if not stack else _open_block(stack[-1])
            continue
        statement = _statement(word, code, here, parsed, stack, chain, include_line)
        for node in _expressions_of(statement):
            names_read(node, set(), parsed.inputs_read)
        if isinstance(statement, list):  # an include: its statements in its place
            block.extend(statement)
            continue
        if isinstance(statement, Proc):
            if stack:
                raise _error(source, number, column, "a proc inside a block",
                             "proc ... endproc at the top level of a file, outside loops, "
                             "ifs and other procedures")
            parsed.procs[statement.name] = statement
        else:
            block.append(statement)
        if isinstance(statement, For | While | If | Proc):
            stack.append((statement, statement.body))
            block = statement.body
    if stack:
        opener = stack[-1][0]
        ends = {For: "endfor", While: "endwhile", If: "endif", Proc: "endproc"}
        raise _error(source, opener.line, opener.column,
                     f"{_what(opener)} that no {ends[type(opener)]} closes",
                     f"{ends[type(opener)]} after its last line")
    return top


def _expressions_of(statement):
    if isinstance(statement, Let):
        return [statement.expr]
    if isinstance(statement, For):
        return [n for n in (statement.first, statement.last, statement.step) if n is not None]
    if isinstance(statement, While | If):
        return [statement.condition]
    return []


def _open_block(entry):
    statement, _ = entry
    if isinstance(statement, If) and statement.end == -1:  # after its else
        return statement.other
    return statement.body


def _what(statement) -> str:
    if isinstance(statement, For):
        return "the for loop"
    if isinstance(statement, While):
        return "the while loop"
    if isinstance(statement, If):
        return "the if"
    return f"procedure {statement.name}"


def _close(word, code, here, stack, source) -> None:
    opener = stack[-1][0] if stack else None
    wanted = {"endfor": For, "endwhile": While, "endif": If, "else": If, "endproc": Proc}[word]
    if code.strip().lower() != word:
        raise _error(source, here["line"], here["column"] + len(word),
                     quoted(code.strip()[len(word):].strip()), f"{word} alone on its line")
    if not isinstance(opener, wanted) or word == "else" and opener.end == -1:
        opened = "nothing open" if opener is None else \
            f"{_what(opener)} of line {opener.line} open"
        raise _error(source, here["line"], here["column"], f"{word} with {opened}",
                     f"{word} closing " + ("an if without an else" if word == "else" else
                                           f"a {wanted.__name__.lower()}"))
    if word == "else":
        opener.end = -1  # marks the else seen: the next lines go to .other


def _statement(word, code, here, parsed, stack, chain, include_line):
    source, number, column = here["source"], here["line"], here["column"]
    if word == "include":
        if stack:
            raise _error(source, number, column, "an include inside a block",
                         "include FILE at the top level of a file")
        return _include(code, here, parsed, chain, include_line)
    if word in ("target", "var"):
        match = re.match(r"\s*\S+\s+([A-Za-z_][A-Za-z0-9_]*)\s*=(?!=)(.*)\Z", code)
        if match is None:
            raise _error(source, number, column, quoted(code.strip()),
                         f"{word} NAME = " + ("a pose" if word == "target" else "an expression"))
        name = _new_name(match.group(1), word, here, parsed, match.start(1) + 1)
        text, conf = match.group(2), None
        configured = _TARGET_CONF.match(text) if word == "target" else None
        if configured is not None:  # target P = POSE conf=WORDS
            text = configured.group(1)
            conf = syntax._convert("conf", configured.group(2), match.start(2) +
                                   configured.start(2) + 1, number, source)
        return Let(**here, kind=word, name=name, conf=conf,
                   expr=_expr(text, match.start(2) + 1, here))
    if word == "for":
        match = _FOR.match(code)
        if match is None:
            raise _error(source, number, column, quoted(code.strip()),
                         "for NAME from EXPR to EXPR [step EXPR]")
        name = _counter(match.group(1), here, parsed, stack, match.start(1) + 1)
        step = None if match.group(4) is None else _expr(match.group(4), match.start(4) + 1,
                                                         here)
        parsed.structured = True
        return For(**here, name=name, first=_expr(match.group(2), match.start(2) + 1, here),
                   last=_expr(match.group(3), match.start(3) + 1, here), step=step)
    if word in ("while", "if"):
        rest = code[column - 1 + len(word):]
        if not rest.strip():
            raise _error(source, number, column + len(word), f"{word} without a condition",
                         f"{word} COND: a comparison, di(NAME), and / or / not of them")
        node = _expr(rest, column + len(word), here)
        if word == "while":
            parsed.structured = True
            return While(**here, condition=node)
        return If(**here, condition=node)
    if word == "proc":
        match = _PROC.match(code)
        if match is None:
            raise _error(source, number, column, quoted(code.strip()),
                         "proc NAME(a, b, ...) with names for its arguments")
        name = _new_name(match.group(1), "proc", here, parsed, match.start(1) + 1)
        params = [p.strip() for p in match.group(2).split(",")] if match.group(2).strip() \
            else []
        for param in params:
            _counter(param, here, parsed, [], match.start(2) + 1, what="an argument")
        if len(set(params)) != len(params):
            raise _error(source, number, match.start(2) + 1, "an argument named twice",
                         "each argument's name once")
        return Proc(**here, name=name, params=params)
    if word not in _FORMS:
        call = _CALL.match(code, 0, _LOOK)
        if call is not None and (word == "call" or call.group(1).lower() not in KEYWORDS):
            return _call(code, call, here, parsed)
        assign = _ASSIGN.match(code, 0, _LOOK)
        if assign is not None and word not in KEYWORDS:
            return Let(**here, kind="set", name=assign.group(1),
                       expr=_expr(code[assign.end():], assign.end() + 1, here))
        found = quoted(code.strip().split()[0]) if code.strip() else "nothing"
        raise _error(source, number, column, found,
                     "an instruction: " + ", ".join(_FORMS) + "; or a statement: "
                     + ", ".join(STATEMENTS))
    return _instruction(code, here, parsed)


def _expr(text, column, here):
    try:
        return compile_expression(text, column)
    except ExpressionSyntaxError as exc:
        raise _error(here["source"], here["line"], exc.column, exc.found, exc.allowed) from None


def _new_name(name, kind, here, parsed, column) -> str:
    """A var, target or proc name: not a keyword, not another's."""
    _check_word(name, here, column, kind)
    known = parsed.names.get(name)
    if known is not None:
        raise _error(here["source"], here["line"], column,
                     f"{kind} {quoted(name)}, already the name of a {known[0]} at "
                     f"{known[1]}:{known[2]}", "each name once: targets, variables and "
                     "procedures by different names")
    parsed.names[name] = (kind, here["source"], here["line"])
    return name


def _check_word(name, here, column, what) -> None:
    if not _NAME.match(name) or name.lower() in KEYWORDS or name.lower() in _FORMS:
        raise _error(here["source"], here["line"], column, f"{what} name {quoted(name)}",
                     "a name of letters, digits and '_' starting with a letter or '_', "
                     "not a keyword or an instruction")


def _counter(name, here, parsed, stack, column, what="a counter") -> str:
    """A loop counter or a procedure's argument: not a var, target or proc, nor the
    counter of a loop around it."""
    _check_word(name, here, column, what)
    known = parsed.names.get(name)
    if known is not None:
        raise _error(here["source"], here["line"], column,
                     f"{what} {quoted(name)}, already the name of a {known[0]} at "
                     f"{known[1]}:{known[2]}", "a name of its own")
    for opener, _ in stack:
        if isinstance(opener, For) and opener.name == name:
            raise _error(here["source"], here["line"], column,
                         f"counter {quoted(name)} inside the loop of line {opener.line} that "
                         "counts with it", "a counter of its own in a nested loop")
    return name


def _call(code, match, here, parsed) -> Call:
    name = match.group(1)
    column = match.start(1) + 1
    text = code[match.end() - 1:].strip()
    try:
        node = compile_expression("[" + text[1:-1] + "]" if text.endswith(")") else text,
                                  match.end())
    except ExpressionSyntaxError as exc:
        raise _error(here["source"], here["line"], exc.column, exc.found,
                     "NAME(arguments): " + exc.allowed) from None
    if not text.endswith(")") or node[0] != "list":
        raise _error(here["source"], here["line"], column, quoted(code.strip()),
                     "a call NAME(a, b, ...) alone on its line")
    args = node[2]
    for arg in args:
        names_read(arg, set(), parsed.inputs_read)
    parsed.structured = True
    return Call(**{**here, "column": column}, name=name, args=args)


def _include(code, here, parsed, chain, include_line):
    source, number, column = here["source"], here["line"], here["column"]
    rest = code[column - 1 + len("include"):].strip()
    if len(rest) >= 2 and rest[0] == rest[-1] and rest[0] in "\"'":
        rest = rest[1:-1]
    where = column + len("include") + 1
    if not rest:
        raise _error(source, number, where, "include without a file",
                     "include FILE, relative to the including file")
    if len(chain) > MAX_INCLUDE_DEPTH:
        raise _error(source, number, where, f"an include {len(chain)} levels deep",
                     f"includes at most {MAX_INCLUDE_DEPTH} levels deep")
    path = Path(source).parent / rest
    real = os.path.realpath(path)
    if real in chain:
        raise _error(source, number, where, f"include {quoted(rest)}, a cycle (it includes "
                     "the file that includes it)", "includes without cycles")
    budget = syntax.MAX_FILE_BYTES - parsed.size
    try:
        data = read_regular_bytes(path, max(budget, 0))
    except NotReadable as exc:
        raise _error(source, number, where, f"include {quoted(rest)}: {shortened(str(exc))}",
                     "a regular file (relative to the including file); the program and its "
                     f"includes together at most {syntax.MAX_FILE_BYTES} bytes") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _error(source, number, where, f"include {quoted(rest)}: not UTF-8 text (at byte "
                     f"{exc.start})", "a UTF-8 text file") from None
    parsed.size += len(data)
    parsed.files.append(path)
    parsed.structured = True
    return _parse_file(text, str(path), parsed, (*chain, real),
                       number if include_line is None else include_line)


def _instruction(code, here, parsed) -> Instr:
    """An instruction: parsed by :mod:`programs.syntax` when written out, else its values
    compiled (the written-out ones converted once)."""
    source, number = here["source"], here["line"]
    try:
        literal = syntax._parse_line(code, number, source)
    except ProgramError as error:
        literal, first_error = None, error
    if literal is not None:
        _note(literal.keyword, literal.args, here, parsed)
        return Instr(**here, literal=literal, keyword=literal.keyword)
    tokens = _split(code)
    _, word, keyword_column = next(tokens)
    keyword = word.lower()
    if keyword not in _FORMS:  # glued to what follows (movej,p=..): as the parser says
        raise first_error
    bare_kind, keys, _ = _FORMS[keyword]
    fixed, computed = {}, {}
    for key, text, col in _joined(tokens, code):
        lowered = "" if key is None else key.lower()
        kind = bare_kind if key is None else keys.get(lowered)
        value_col = col if key is None else col + len(key) + 1
        if kind is None or lowered in fixed or lowered in computed:
            raise first_error
        try:
            fixed[lowered] = syntax.Value(syntax._convert(kind, text, value_col, number, source),
                                          col, text)
            continue
        except ProgramError as own:
            # a word (never an expression) or a number written out: its own error, as the
            # parser gives it, wherever else the line holds a name or an expression
            if kind in NAME_KINDS or _written_out(text):
                raise own from None
        if kind == "jspeed":  # computed: a joint share when written v%, else a TCP speed
            kind = "percent" if text.endswith("%") else "speed"
        expression = text[:-1] if kind == "percent" and text.endswith("%") else text
        if kind == "percent" and not text.endswith("%"):
            raise first_error
        try:
            node = _expr(expression, value_col, here)
        except ProgramError as exc:
            raise _error(source, number, exc.column, exc.found, f"{syntax._ALLOWED[kind]}, "
                         f"or an expression: {exc.allowed}") from None
        names, inputs = set(), set()
        names_read(node, names, inputs)
        parsed.inputs_read |= inputs
        if names or inputs:
            computed[lowered] = (kind, node, col, text)
        else:  # constant: computed and checked now, as a written-out value is
            ctx = _constant(here)
            value = typed(kind, evaluate(node, ctx), node, ctx, col, text)
            fixed[lowered] = converted(kind, value, text, value_col, col, number, source)
    if not computed and not fixed:
        raise first_error
    _note(keyword, {**fixed, **{k: None for k in computed}}, here, parsed)
    if not computed:
        _, keys, required = _FORMS[keyword]
        syntax._check_form(keyword, fixed, bare_kind, required, keys, number, keyword_column,
                           len(code) + 1, source)
        return Instr(**here, keyword=keyword, literal=Instruction(
            number, keyword_column, keyword, fixed, code.strip()))
    return Instr(**here, keyword=keyword, fixed=fixed, computed=computed)


def typed(kind, value, node, ctx, col, text):
    """A computed value as its argument's kind takes it: a pose, a list, or a number."""
    if kind == "pose":
        return pose(value, node, ctx)
    if kind in ("joints", "xyz", "rpy", "direction"):
        if not isinstance(value, tuple):
            raise ctx.fail(col, f"{text}, {describe(value)}", syntax._ALLOWED[kind])
        return value
    return as_number(value, node, ctx)


_OPERATORS = "+-*/<>=!"


def _joined(tokens, code):
    """Bare words joined where an operator joins them: ``wait t / 2`` is one value."""
    pending = None
    for token in tokens:
        if pending is not None and pending[0] is None and token[0] is None and (
                pending[1][-1] in _OPERATORS + "(" or token[1][0] in _OPERATORS + ")"):
            start = pending[2]
            pending = (None, code[start - 1:token[2] - 1 + len(token[1])], start)
            continue
        if pending is not None:
            yield pending
        pending = token
    if pending is not None:
        yield pending


def _written_out(text: str) -> bool:
    """A number or a list of numbers as the instructions always took them (no expression):
    its error is the one it always had."""
    text = text[:-1] if text.endswith("%") else text
    if text.startswith("[") and text.count(",", 0, 200) >= syntax.MAX_JOINTS:
        return True  # too many values however they are written: refused by their count
    if text.startswith("[") and text.endswith("]"):
        return all(syntax._NUMBER.match(item.strip()) for item in text[1:-1].split(","))
    return syntax._NUMBER.match(text) is not None


def converted(kind, value, text, value_col, col, number, source, stack=()) -> syntax.Value:
    """A computed value checked against its kind's limits, as the Value of a written one."""
    shown = f"{text} = {value:g}" if isinstance(value, float) else text
    try:
        return syntax.Value(syntax._convert(kind, shown, value_col, number, source, value),
                            col, text)
    except ProgramError as exc:
        if not stack:
            raise
        raise ProgramError(exc.source, exc.line, exc.column, exc.found, exc.allowed,
                           stack) from None


def _constant(here) -> Context:
    def fail(column, found, allowed):
        return ProgramError(here["source"], here["line"], column, found, allowed)
    return Context(lambda name, column: None, lambda name, column: False, fail)


def _note(keyword, args, here, parsed) -> None:
    """The inputs a waitdi reads; an inline tool or work object defined once."""
    if keyword in ("waitdi", "search") and args.get("di") is not None:
        parsed.inputs_read.add(args["di"].value)
    if keyword in ("tool", "wobj") and ("xyz" in args or "rpy" in args) and "" in args:
        name = args[""].value
        known = parsed.names.get((keyword, name))
        if known is not None:
            raise _error(here["source"], here["line"], args[""].column,
                         f"{keyword} {quoted(name)} defined again (first at {known[1]}:"
                         f"{known[2]})", f"each inline {keyword} defined once; "
                         f"'{keyword} {name}' alone selects it")
        parsed.names[(keyword, name)] = (keyword, here["source"], here["line"])


_WORD_PART = re.compile(r"[^\s()\[\]]*")
_BRACKET = re.compile(r"[()\[\]]")
_KEY = re.compile(r"([A-Za-z_]\w*)=(?!=)")
_SPACE = re.compile(r"\s*")


def _split(code: str):
    """(key or None, text, column) of each word of a line, one at a time (an error ends the
    line): words are split at spaces outside brackets and parentheses, so
    ``p=offs(P, 0, 0, 5)`` is one."""
    at, n, first = 0, len(code), True
    while True:
        at = _SPACE.match(code, at).end()
        if at >= n:
            return
        start, depth = at, 0
        while at < n:
            at = _WORD_PART.match(code, at).end()
            if at >= n or depth == 0 and code[at].isspace():
                break
            if code[at].isspace():  # inside brackets: on to the next bracket
                found = _BRACKET.search(code, at)
                at = n if found is None else found.start()
                continue
            depth += 1 if code[at] in "([" else -1
            at += 1
        word = code[start:at]
        match = None if first else _KEY.match(word)
        first = False
        if match:
            yield match.group(1), word[match.end():], start + 1
        else:
            yield None, word, start + 1


def check_calls(parsed: Parsed) -> None:
    """Every call names a procedure with as many arguments; no procedure calls itself,
    directly or through others."""
    def calls(block):
        for statement in block:
            if isinstance(statement, Call):
                yield statement
            for inner in ("body", "other"):
                yield from calls(getattr(statement, inner, ()))

    for statement in calls(parsed.body + [p for p in parsed.procs.values()]):
        proc = parsed.procs.get(statement.name)
        if proc is None:
            raise _error(statement.source, statement.line, statement.column,
                         f"a call of {quoted(statement.name)}, which no proc defines",
                         "a call of a procedure: " + (", ".join(sorted(parsed.procs))
                                                      or "none defined"))
        if len(statement.args) != len(proc.params):
            raise _error(statement.source, statement.line, statement.column,
                         f"{statement.name} with {len(statement.args)} arguments",
                         f"{statement.name}({', '.join(proc.params)}), defined at "
                         f"{proc.source}:{proc.line}")
    # recursion: a depth-first walk of the call graph
    graph = {name: [c.name for c in calls(proc.body)] for name, proc in parsed.procs.items()}
    state: dict[str, int] = {}

    def visit(name, path):
        state[name] = 1
        for callee in graph[name]:
            if state.get(callee) == 1:
                cycle = path[path.index(callee):] + [callee] if callee in path else [callee]
                proc = parsed.procs[name]
                call = next(c for c in calls(proc.body) if c.name == callee)
                raise _error(call.source, call.line, call.column,
                             f"a recursive call ({' -> '.join(cycle)})",
                             "procedures that do not call themselves, directly or through "
                             "others (loops repeat instead)")
            if state.get(callee) is None:
                visit(callee, path + [callee])
        state[name] = 2

    for name in graph:
        if state.get(name) is None:
            visit(name, [name])
