"""A RAPID module's text -> a small model: data declarations, procedures, statements.

The subset weld modules use: ``MODULE name [(attributes)]`` ... ``ENDMODULE``;
declarations ``[LOCAL|TASK] CONST|PERS|VAR type name [:= value];``; procedures
``[LOCAL] PROC name([type name, ...])`` ... ``ENDPROC`` holding local declarations,
``FOR v FROM a TO b [STEP s] DO`` ... ``ENDFOR``, assignments ``name := value;`` and
instructions or procedure calls ``Name arg, arg \\Opt:=value \\Switch;`` (an optional
argument follows the one before it with or without a comma). Values: numbers, strings,
TRUE/FALSE, names, records ``[[..], [..]]``, ``+ - * /``, parentheses, unary minus and
function calls (``Offs(..)``, ``RelTool(.. \\Rz:=30)``). ``FUNC`` and ``TRAP`` routines are
skipped whole (said as a warning; calling one is an error). Anything else (IF, WHILE,
TEST, GOTO, arrays, component access ``p.trans.x``, an ERROR handler) is an error at
its line: a construct the importer does not run is never silently left out.
Bounded as it is read: nesting (records, parentheses, loops) by :data:`MAX_DEPTH`, a
record's values by :data:`MAX_RECORD`, the declarations and statements by
:data:`MAX_STATEMENTS`.
"""

from __future__ import annotations

from dataclasses import dataclass

from programs.rapid.errors import RapidError
from programs.rapid.lexer import Kind, Token, iter_tokens

MAX_DEPTH = 32
MAX_RECORD = 64  # RAPID's weld records hold at most a few dozen components
MAX_STATEMENTS = 50_000  # declarations and statements of a module, counted as they are read
_STORAGE = ("const", "pers", "var")
_UNSUPPORTED = {"if": "IF", "while": "WHILE", "test": "TEST", "goto": "GOTO",
                "return": "RETURN", "exit": "EXIT", "raise": "RAISE", "retry": "RETRY",
                "trynext": "TRYNEXT", "error": "an ERROR handler", "undo": "an UNDO handler",
                "backward": "a BACKWARD handler", "connect": "CONNECT", "record": "RECORD",
                "alias": "ALIAS"}
_STATEMENTS = "a declaration, FOR, an assignment 'name := value;' or an instruction 'Name args;'"


@dataclass(slots=True)
class Expr:
    line: int
    column: int


@dataclass(slots=True)
class Num(Expr):
    value: float


@dataclass(slots=True)
class Str(Expr):
    value: str


@dataclass(slots=True)
class Bool(Expr):
    value: bool


@dataclass(slots=True)
class Name(Expr):
    name: str  # lower case: RAPID names ignore case
    text: str  # as written


@dataclass(slots=True)
class Record(Expr):
    items: tuple


@dataclass(slots=True)
class Unary(Expr):
    op: str
    operand: Expr


@dataclass(slots=True)
class Binary(Expr):
    op: str
    left: Expr
    right: Expr


@dataclass(slots=True)
class Arg:
    name: str | None  # lower case, for an optional argument '\Name'; None: positional
    value: Expr | None  # None for a switch '\Name'
    line: int
    column: int


@dataclass(slots=True)
class Call(Expr):
    name: str  # lower case
    text: str
    args: tuple  # Arg


@dataclass(slots=True)
class Data:
    storage: str  # const | pers | var
    type: str  # lower case
    name: str  # lower case
    text: str
    value: Expr | None
    line: int
    column: int


@dataclass(slots=True)
class Instr:
    name: str  # lower case
    text: str
    args: tuple  # Arg
    line: int
    column: int


@dataclass(slots=True)
class Assign:
    name: str
    value: Expr
    line: int
    column: int


@dataclass(slots=True)
class For:
    var: str
    start: Expr
    stop: Expr
    step: Expr | None
    body: tuple
    line: int
    column: int


@dataclass(slots=True)
class Param:
    type: str
    name: str
    line: int
    column: int


@dataclass(slots=True)
class Proc:
    name: str
    text: str
    params: tuple  # Param
    data: tuple  # Data (locals)
    body: tuple  # Instr | Assign | For | Data
    line: int


@dataclass(slots=True)
class Module:
    name: str
    data: tuple  # Data
    procs: dict  # lower-case name -> Proc
    skipped: tuple  # (kind, name, line) of the FUNC / TRAP routines passed over


def parse_module(text: str, source: str) -> Module:
    return _Parser(iter_tokens(text, source), source).module()


class _Parser:
    """Reads the tokens as they come (one token ahead): a large module is never held as a
    token list beside its model."""

    def __init__(self, toks, source: str):
        self.stream, self.source, self.depth, self.count = iter(toks), source, 0, 0
        self.tok = next(self.stream)

    # -- tokens
    def next(self) -> Token:
        tok = self.tok
        if tok.kind is not Kind.END:
            self.tok = next(self.stream)
        return tok

    def is_punct(self, text: str) -> bool:
        return self.tok.kind is Kind.PUNCT and self.tok.text == text

    def is_word(self, *words: str) -> bool:
        return self.tok.kind is Kind.NAME and self.tok.word in words

    def fail(self, allowed: str, tok: Token | None = None):
        tok = tok or self.tok
        found = tok.kind.value if tok.kind is Kind.END else repr(tok.text[:40])
        raise RapidError(self.source, tok.line, tok.column, found, allowed)

    def expect(self, text: str) -> Token:
        if not self.is_punct(text):
            self.fail(f"'{text}'")
        return self.next()

    def word(self, *words: str) -> Token:
        if not self.is_word(*words):
            self.fail(" or ".join(w.upper() for w in words))
        return self.next()

    def name(self, what: str = "a name") -> Token:
        if self.tok.kind is not Kind.NAME:
            self.fail(what)
        return self.next()

    def deeper(self, tok: Token) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise RapidError(self.source, tok.line, tok.column, f"nesting deeper than "
                             f"{MAX_DEPTH}", f"at most {MAX_DEPTH} nested records, "
                             "parentheses or loops")

    # -- module
    def module(self) -> Module:
        self.word("module")
        name = self.name("the module's name")
        if self.is_punct("("):  # attributes: SYSMODULE, NOSTEPIN, ...
            self.next()
            while not self.is_punct(")"):
                self.name("a module attribute")
                if self.is_punct(","):
                    self.next()
            self.next()
        data, procs, skipped = [], {}, []
        while not self.is_word("endmodule"):
            start = self.tok
            local = self.is_word("local", "task")
            if local:
                self.next()
            if self.is_word(*_STORAGE):
                data.append(self.declaration())
            elif self.is_word("proc"):
                proc = self.proc()
                if proc.name in procs:
                    self.fail(f"one PROC {proc.text} (it is declared twice)", start)
                procs[proc.name] = proc
            elif self.is_word("func", "trap"):
                skipped.append(self.skip_routine())
            else:
                self.fail("CONST, PERS, VAR, PROC, FUNC, TRAP or ENDMODULE")
        self.next()
        if self.tok.kind is not Kind.END:
            self.fail("nothing after ENDMODULE (one module per file)")
        return Module(name.text, tuple(data), procs, tuple(skipped))

    def declaration(self) -> Data:
        self.counted(self.tok)
        storage = self.next()
        type_ = self.name("a data type (robtarget, tooldata, wobjdata, num, ...)")
        name = self.name("the data's name")
        if self.is_punct("{"):
            self.fail("a single value (arrays are not supported)")
        value = None
        if self.is_punct(":="):
            self.next()
            value = self.expr()
        self.expect(";")
        return Data(storage.word, type_.word, name.word, name.text, value, name.line,
                    name.column)

    def skip_routine(self):
        start = self.next()
        kind = start.word
        end = "end" + kind
        if kind == "func":
            self.name("the function's type")
        name = self.name("the routine's name")
        while not self.is_word(end):
            if self.tok.kind is Kind.END:
                self.fail(end.upper(), self.tok)
            self.next()
        self.next()
        return kind.upper(), name.text, start.line

    def proc(self) -> Proc:
        start = self.word("proc")
        name = self.name("the procedure's name")
        self.expect("(")
        params = []
        while not self.is_punct(")"):
            if self.is_punct("\\") or self.is_word("var", "pers", "inout"):
                self.fail("parameters 'type name' passed by value (no optional, VAR, PERS "
                          "or INOUT parameters)")
            type_ = self.name("a parameter's type")
            pname = self.name("a parameter's name")
            params.append(Param(type_.word, pname.word, pname.line, pname.column))
            if not self.is_punct(")"):
                self.expect(",")
        self.next()
        data, body = [], self.block(("endproc",))
        for stmt in body:
            if isinstance(stmt, Data):
                data.append(stmt)
        self.next()
        return Proc(name.word, name.text, tuple(params), tuple(data),
                    tuple(s for s in body if not isinstance(s, Data)), start.line)

    # -- statements
    def block(self, ends: tuple) -> list:
        body = []
        while not self.is_word(*ends):
            body.append(self.statement())
        return body

    def counted(self, tok: Token) -> None:
        self.count += 1
        if self.count > MAX_STATEMENTS:
            raise RapidError(self.source, tok.line, tok.column, f"more than {MAX_STATEMENTS} "
                             "declarations and statements", f"at most {MAX_STATEMENTS} in a "
                             "module")

    def statement(self):
        tok = self.tok
        self.counted(tok)
        if tok.kind is not Kind.NAME:
            self.fail(_STATEMENTS)
        if tok.word in _UNSUPPORTED:
            raise RapidError(self.source, tok.line, tok.column, _UNSUPPORTED[tok.word],
                             f"{_STATEMENTS} (the importer does not run "
                             f"{_UNSUPPORTED[tok.word]})")
        if tok.word in ("local", "task") or tok.word in _STORAGE:
            if tok.word in ("local", "task"):
                self.next()
            return self.declaration()
        if tok.word == "for":
            return self.for_loop()
        self.next()
        if self.is_punct(":="):
            self.next()
            value = self.expr()
            self.expect(";")
            return Assign(tok.word, value, tok.line, tok.column)
        if self.is_punct(".") or self.is_punct("{"):
            self.fail("a whole value (component access and arrays are not supported)")
        args = self.arguments(end=";")
        self.next()
        return Instr(tok.word, tok.text, tuple(args), tok.line, tok.column)

    def for_loop(self) -> For:
        start = self.next()
        self.deeper(start)
        var = self.name("the loop's counter")
        self.word("from")
        first = self.expr()
        self.word("to")
        last = self.expr()
        step = None
        if self.is_word("step"):
            self.next()
            step = self.expr()
        self.word("do")
        body = self.block(("endfor",))
        self.next()
        self.depth -= 1
        if any(isinstance(s, Data) for s in body):
            self.fail("declarations at the start of the PROC, not inside FOR", start)
        return For(var.word, first, last, step, tuple(body), start.line, start.column)

    def arguments(self, end: str) -> list[Arg]:
        """Arguments up to (not including) ``end``: positional ones separated by commas,
        optional ones '\\Name[:=value]' with or without a comma before them."""
        args = []
        while not self.is_punct(end):
            tok = self.tok
            if self.is_punct("\\"):
                self.next()
                name = self.name("an optional argument's name after '\\'")
                value = None
                if self.is_punct(":="):
                    self.next()
                    value = self.expr()
                args.append(Arg(name.word, value, tok.line, tok.column))
            else:
                args.append(Arg(None, self.expr(), tok.line, tok.column))
            if self.is_punct(","):
                self.next()
                if self.is_punct(end):
                    self.fail("an argument after ','")
            elif not (self.is_punct("\\") or self.is_punct(end)):
                self.fail(f"',', an optional argument '\\Name' or '{end}'")
        return args

    # -- values
    def expr(self) -> Expr:
        left = self.term()
        while self.is_punct("+") or self.is_punct("-"):
            op = self.next()
            left = Binary(op.line, op.column, op.text, left, self.term())
        return left

    def term(self) -> Expr:
        left = self.factor()
        while self.is_punct("*") or self.is_punct("/"):
            op = self.next()
            left = Binary(op.line, op.column, op.text, left, self.factor())
        return left

    def factor(self) -> Expr:
        if self.is_punct("-") or self.is_punct("+"):
            op = self.next()
            self.deeper(op)
            operand = self.factor()
            self.depth -= 1
            return Unary(op.line, op.column, op.text, operand)
        return self.primary()

    def primary(self) -> Expr:
        tok = self.tok
        if tok.kind is Kind.NUMBER:
            self.next()
            return Num(tok.line, tok.column, tok.value)
        if tok.kind is Kind.STRING:
            self.next()
            return Str(tok.line, tok.column, tok.value)
        if tok.kind is Kind.NAME:
            self.next()
            if tok.word in ("true", "false"):
                return Bool(tok.line, tok.column, tok.word == "true")
            if self.is_punct("("):
                self.next()
                self.deeper(tok)
                args = self.arguments(end=")")
                self.next()
                self.depth -= 1
                return Call(tok.line, tok.column, tok.word, tok.text, tuple(args))
            if self.is_punct(".") or self.is_punct("{"):
                self.fail("a whole value (component access and arrays are not supported)")
            return Name(tok.line, tok.column, tok.word, tok.text)
        if self.is_punct("(") or self.is_punct("["):
            close = ")" if tok.text == "(" else "]"
            self.next()
            self.deeper(tok)
            items = [self.expr()]
            while close == "]" and self.is_punct(","):
                self.next()
                items.append(self.expr())
                if len(items) > MAX_RECORD:
                    self.fail(f"a record of at most {MAX_RECORD} values (arrays are not "
                              "supported)")
            self.expect(close)
            self.depth -= 1
            return items[0] if close == ")" else Record(tok.line, tok.column, tuple(items))
        self.fail("a value: a number, a string, TRUE/FALSE, a name, a record [..], "
                  "a function call or '(' value ')'")
