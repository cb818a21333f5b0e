"""The statements run: loops, ifs and calls unrolled into the instructions the resolver takes.

Every instruction comes out as a :class:`programs.syntax.Instruction` with its values
computed, so nothing after this module knows about expressions. Bounds, before the
work they bound: the statements run (instructions, assignments, every loop's and
call's own line) are at most :data:`MAX_UNROLLED`; a ``for`` multiplies its count of
iterations by the statements of its body (those of the loops inside it multiplied
out where their bounds are known then) before it runs once, so ``for i from 1 to 1e9``
is refused at once; a ``while`` runs at most :data:`MAX_WHILE_ITERATIONS` times.
"""

from __future__ import annotations

import math

from programs import syntax
from programs.language.expressions import (
    Context,
    evaluate,
    number,
    pose,
    truth,
)
from programs.language.poses import Target
from programs.language.statements import (
    For,
    If,
    Instr,
    Let,
    Parsed,
    Proc,
    While,
    converted,
    typed,
)
from programs.language.structure import Origin, Span, Structure
from programs.syntax import _FORMS, Instruction, ProgramError
from quoting import quoted

MAX_UNROLLED = syntax.MAX_INSTRUCTIONS
MAX_WHILE_ITERATIONS = 10_000
MAX_CALL_DEPTH = 32  # recursion is refused; this bounds deep chains of calls


class _Scope:
    """Names in force: a procedure call's own (arguments, its vars, counters), then the
    program's."""

    def __init__(self, names: dict, outer=None):
        self.names, self.outer = names, outer

    def find(self, name):
        scope = self
        while scope is not None:
            if name in scope.names:
                return scope
            scope = scope.outer
        return None


class Unroller:
    def __init__(self, parsed: Parsed, inputs: dict[str, int] | None):
        self.parsed = parsed
        self.inputs = dict(inputs or {})
        self.instructions: list[Instruction] = []
        self.origins: list[Origin] = []
        self.count = 0
        self.frames: list[str] = []  # outermost first
        self.calls: list = []  # the call statements we are in, outermost first
        self.top_line = 0
        self.statement = None  # the one running (for errors)
        self.kinds: dict[str, str] = {}  # name -> var, target, counter, argument
        self.globals = _Scope({})
        self.expected = None  # what the value being computed may be (for an unknown name)

    # ------------------------------------------------------------ errors
    def stack(self) -> tuple[str, ...]:
        return tuple(reversed(self.frames))

    def fail(self, column, found, allowed) -> ProgramError:
        s = self.statement
        return ProgramError(s.source, s.line, column, found, allowed, self.stack())

    def context(self, scope: _Scope) -> Context:
        def lookup(name, column):
            found = scope.find(name)
            if found is None:
                expected = f"{self.expected}, or " if self.expected else ""
                raise self.fail(column, f"the name {quoted(name)}, which nothing defines here",
                                f"{expected}a name of a var, target, loop counter or procedure "
                                "argument defined before it is used")
            return found.names[name]

        def di(name, column):
            if name not in self.inputs:
                given = ", ".join(sorted(self.inputs)) or "none given"
                raise self.fail(column, f"di({name}) with no --input {name}",
                                f"an input fixed at the start, --input {name}=0|1 "
                                f"(given: {given})")
            return bool(self.inputs[name])

        return Context(lookup, di, self.fail)

    # ------------------------------------------------------------ running
    def run(self):
        for statement in self.parsed.body:
            self.top_line = statement.listing_line
            self.block([statement], self.globals)
        return self.instructions

    def tick(self, statement) -> None:
        self.statement = statement
        self.count += 1
        if self.count > MAX_UNROLLED:
            raise self.fail(statement.column, f"more than {MAX_UNROLLED} instructions unrolled",
                            f"at most {MAX_UNROLLED} instructions in the unrolled program "
                            "(loops and calls counted out)")

    def block(self, statements, scope: _Scope) -> None:
        for statement in statements:
            self.tick(statement)
            if isinstance(statement, Instr):
                self.emit(statement, scope)
            elif isinstance(statement, Let):
                self.let(statement, scope)
            elif isinstance(statement, For):
                self.loop(statement, scope)
            elif isinstance(statement, While):
                self.repeat(statement, scope)
            elif isinstance(statement, If):
                taken = truth(evaluate(statement.condition, self.context(scope)),
                              statement.condition, self.context(scope))
                self.block(statement.body if taken else statement.other, scope)
            else:
                self.call(statement, scope)

    def emit(self, statement: Instr, scope: _Scope) -> None:
        key = len(self.instructions) + 1 if self.parsed.structured else statement.line
        if statement.literal is not None:
            ins = statement.literal
            if ins.line != key:
                ins = Instruction(key, ins.column, ins.keyword, ins.args, ins.text)
        else:
            ctx = self.context(scope)
            args = dict(statement.fixed)
            for key_name, (kind, node, col, text) in statement.computed.items():
                self.expected = syntax._ALLOWED.get(kind)
                value = typed(kind, evaluate(node, ctx), node, ctx, col, text)
                self.expected = None
                value_col = col if key_name == "" else col + len(key_name) + 1
                args[key_name] = converted(kind, value, text, value_col, col, statement.line,
                                           statement.source, self.stack())
                if key_name in ("p", "to") and getattr(value, "conf", None) is not None:
                    self.configured(args, value, text, value_col)
            bare_kind, keys, required = _FORMS[statement.keyword]
            try:
                syntax._check_form(statement.keyword, args, bare_kind, required, keys,
                                   statement.line, statement.column, len(statement.text) + 1,
                                   statement.source)
            except ProgramError as exc:
                raise self.fail(exc.column, exc.found, exc.allowed) from None
            ins = Instruction(key, statement.column, statement.keyword, args, statement.text)
        self.instructions.append(ins)
        if self.parsed.structured:
            self.origins.append(Origin(statement.source, statement.line, statement.column,
                                       self.stack(), self.listing_line(statement),
                                       self.top_line))

    def configured(self, args, target, text, column) -> None:
        """A move to a target with a configuration: the move's conf= (one only)."""
        if "conf" in args:
            raise self.fail(args["conf"].column, f"conf= on a move to {text}, which has "
                            f"conf={target.conf} (at {target.conf_at}) already",
                            "one configuration: the target's, or conf= on a move to a pose "
                            "without one")
        args["conf"] = syntax.Value(target.conf, column, text, target.conf_at)

    def listing_line(self, statement) -> int:
        """The main file's line to highlight: the statement's own when it is written there,
        else the innermost call written there, else the include that brought it."""
        if statement.source == self.parsed.main:
            return statement.line
        for call in reversed(self.calls):
            if call.source == self.parsed.main:
                return call.line
        return statement.listing_line

    def let(self, statement: Let, scope: _Scope) -> None:
        ctx = self.context(scope)
        value = evaluate(statement.expr, ctx)
        if statement.kind == "target":
            value = pose(value, statement.expr, ctx)
            self.globals.names[statement.name] = value if statement.conf is None else \
                Target(value, statement.conf, f"{statement.source}:{statement.line}")
            self.kinds[statement.name] = "target"
            return
        value = number(value, statement.expr, ctx)
        if statement.kind == "var":
            scope.names[statement.name] = value
            self.kinds[statement.name] = "var"
            return
        found = scope.find(statement.name)
        kind = self.kinds.get(statement.name)
        if found is None or kind != "var":
            what = "nothing defined" if found is None else f"a {kind}"
            raise self.fail(statement.column, f"an assignment to {quoted(statement.name)} "
                            f"({what})", f"an assignment to a var declared before it "
                            f"(var {statement.name} = ...)")
        found.names[statement.name] = value

    def loop(self, statement: For, scope: _Scope) -> None:
        ctx = self.context(scope)
        first = number(evaluate(statement.first, ctx), statement.first, ctx)
        last = number(evaluate(statement.last, ctx), statement.last, ctx)
        step = 1.0 if statement.step is None else \
            number(evaluate(statement.step, ctx), statement.step, ctx)
        if step == 0.0:
            raise self.fail(statement.column, "a for with step 0", "a step that is not 0")
        span = (last - first) / step
        if not math.isfinite(span) or span > 1e15:  # far beyond any count allowed
            raise self.fail(statement.column, f"a for of about {span:.3g} iterations",
                            f"at most {MAX_UNROLLED:,} instructions in the unrolled program "
                            "(loops and calls counted out)")
        iterations = 0 if span < -1e-9 else math.floor(span + 1e-9) + 1
        each = self.statements_in(statement.body, scope, statement.name, first)
        total = self.count + iterations * each
        if total > MAX_UNROLLED:
            raise self.fail(statement.column, f"a for of {iterations:,} iterations of "
                            f"{each:,} instructions each ({iterations * each:,.0f} unrolled, "
                            f"{self.count:,} before it)",
                            f"at most {MAX_UNROLLED:,} instructions in the unrolled program "
                            "(loops and calls counted out)")
        self.kinds[statement.name] = "counter"
        for k in range(iterations):
            value = first + k * step
            scope.names[statement.name] = value
            self.frames.append(f"{statement.name}={value:g}")
            try:
                self.block(statement.body, scope)
            finally:
                self.frames.pop()
        scope.names.pop(statement.name, None)

    def repeat(self, statement: While, scope: _Scope) -> None:
        for k in range(MAX_WHILE_ITERATIONS + 1):
            self.statement = statement
            ctx = self.context(scope)
            if not truth(evaluate(statement.condition, ctx), statement.condition, ctx):
                return
            if k == MAX_WHILE_ITERATIONS:
                raise self.fail(statement.column, f"a while still true after "
                                f"{MAX_WHILE_ITERATIONS:,} iterations",
                                f"at most {MAX_WHILE_ITERATIONS:,} iterations of a while (a "
                                "condition that becomes false; a for counts)")
            self.frames.append(f"while iteration {k + 1} of line {statement.line}")
            try:
                self.block(statement.body, scope)
            finally:
                self.frames.pop()

    def call(self, statement, scope: _Scope) -> None:
        proc: Proc = self.parsed.procs[statement.name]
        ctx = self.context(scope)
        values = [evaluate(arg, ctx) for arg in statement.args]
        for value, arg in zip(values, statement.args):
            if isinstance(value, bool):
                number(value, arg, ctx)  # a number or a pose, never a condition
        if len(self.calls) >= MAX_CALL_DEPTH:
            raise self.fail(statement.column, f"calls {MAX_CALL_DEPTH} deep",
                            f"calls at most {MAX_CALL_DEPTH} deep")
        for param in proc.params:
            self.kinds[param] = "argument"
        local = _Scope(dict(zip(proc.params, values)), self.globals)
        shown = ", ".join(f"{v:g}" if isinstance(v, float) else "[..]" for v in values)
        self.frames.append(f"in proc {proc.name}({shown}) called at {statement.source}:"
                           f"{statement.line}")
        self.calls.append(statement)
        try:
            self.block(proc.body, local)
        finally:
            self.frames.pop()
            self.calls.pop()

    # ------------------------------------------------------------ bounds
    def statements_in(self, body, scope, counter, first) -> int:
        """The statements one pass of ``body`` runs at least (loops inside multiplied out
        where their bounds are known now, an if by its shorter branch, a call by its
        procedure's body): what a for multiplies by its iterations before it runs."""
        names = dict(scope.names)
        names[counter] = first
        probe = _Scope(names, scope.outer)
        return self._least(body, probe, depth=0)

    def _least(self, body, scope, depth) -> int:
        total = 0
        for statement in body:
            total += 1
            if isinstance(statement, For):
                try:
                    ctx = Context(lambda n, c: _known(scope, n), lambda n, c: False,
                                  lambda c, f, a: _Unknown())
                    first = number(evaluate(statement.first, ctx), statement.first, ctx)
                    last = number(evaluate(statement.last, ctx), statement.last, ctx)
                    step = 1.0 if statement.step is None else \
                        number(evaluate(statement.step, ctx), statement.step, ctx)
                    span = (last - first) / step if step else -1.0
                    n = 0 if span < -1e-9 else MAX_UNROLLED + 1 if not span < 1e15 \
                        else math.floor(span + 1e-9) + 1
                except _Unknown:
                    continue
                inner = _Scope({**scope.names, statement.name: first}, scope.outer)
                total += n * self._least(statement.body, inner, depth)
            elif isinstance(statement, If):
                total += min(self._least(statement.body, scope, depth),
                             self._least(statement.other, scope, depth))
            elif hasattr(statement, "args") and depth < MAX_CALL_DEPTH:  # a call
                proc = self.parsed.procs[statement.name]
                total += self._least(proc.body, _Scope({}, self.globals), depth + 1)
            if total > MAX_UNROLLED:
                return total
        return total


class _Unknown(Exception):
    """A bound not known before the loop runs: counted as its own line only."""


def _known(scope, name):
    found = scope.find(name)
    if found is None:
        raise _Unknown()
    return found.names[name]


def unroll(parsed: Parsed, inputs) -> tuple[list[Instruction], Structure | None]:
    unroller = Unroller(parsed, inputs)
    instructions = unroller.run()
    if not parsed.structured:
        return instructions, None
    spans = tuple(Span(first, last, what) for first, last, what in parsed.spans)
    return instructions, Structure(parsed.main, tuple(unroller.origins), spans)
