"""Expressions of the weld language: numbers, names, ``+ - * /``, parentheses, unary minus,
comparisons, ``and``/``or``/``not``, ``[..]`` lists and the functions ``offs``,
``reltool`` and ``di``.

An expression is compiled once (:func:`compile_expression`, errors at its column) into a
tree of small tuples and evaluated as often as its statement runs (:func:`evaluate`).
Values are floats (mm, deg, s as the operator writes them), booleans (conditions) and
tuples of floats (lists; a pose is six of them, x, y, z [mm], roll, pitch, yaw [deg]).
Arithmetic is Python's float arithmetic in the same order (left to right, unary minus
binding tighter than ``*``), so ``1 - 2 * 3 / 7`` is the same float as in Python; a
division by zero or a result that is not finite is an error at its operator.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from programs.language import poses
from quoting import quoted

# A number: ASCII digits, a decimal point, an exponent (1e9); names: letters, digits, '_'.
_TOKEN = re.compile(r"\s*(?:(?P<num>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)"
                    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
                    r"|(?P<op><=|>=|==|!=|[-+*/<>()\[\],]))")
_GLUED = re.compile(r"[A-Za-z0-9_.]")
_WORD = re.compile(r"[A-Za-z0-9_.+-]*")
_WORDS = ("and", "or", "not")
COMPARISONS = ("<", "<=", ">", ">=", "==", "!=")
FUNCTIONS = {"offs": "offs(P, dx, dy, dz)", "reltool": "reltool(P, dx, dy, dz[, rx, ry, rz])",
             "di": "di(NAME)"}
ALLOWED = ("numbers, names, + - * /, parentheses, comparisons < <= > >= == !=, and, or, "
           "not, [..] lists, offs(..), reltool(..), di(NAME)")


class ExpressionSyntaxError(Exception):
    """Raised while compiling: (column, found, allowed); the caller names file and line."""

    def __init__(self, column: int, found: str, allowed: str):
        super().__init__(found)
        self.column, self.found, self.allowed = column, found, allowed


@dataclass(frozen=True)
class Context:
    """What an evaluation needs: names, the inputs fixed at the start, and how to fail."""

    lookup: Callable[[str, int], object]  # (name, column) -> value; fails itself if unknown
    di: Callable[[str, int], bool]  # (input name, column) -> its value
    fail: Callable[[int, str, str], Exception]  # (column, found, allowed) -> the error


def compile_expression(text: str, column: int = 1):
    """The tree of ``text`` (its first character at ``column``); ExpressionSyntaxError."""
    tokens = _tokenize(text, column)
    parser = _Parser(tokens, column + len(text))
    node = parser.condition()
    if parser.at < len(tokens):
        kind, value, col = tokens[parser.at]
        raise ExpressionSyntaxError(col, f"{quoted(value)} after a complete expression",
                                    "an operator between values: " + ALLOWED)
    return node


def names_read(node, found: set[str], inputs: set[str]) -> None:
    """Every name the tree reads into ``found``, every di(NAME) into ``inputs``."""
    kind = node[0]
    if kind == "name":
        found.add(node[1])
    elif kind == "di":
        inputs.add(node[1])
    elif kind in ("neg", "pos", "not"):
        names_read(node[2], found, inputs)
    elif kind in ("bin", "cmp", "and", "or"):
        names_read(node[3], found, inputs)
        names_read(node[4], found, inputs)
    elif kind in ("list", "call"):
        for item in node[-1]:
            names_read(item, found, inputs)


def _tokenize(text: str, column: int):
    tokens, at = [], 0
    while at < len(text):
        if not text[at:].strip():
            break
        match = _TOKEN.match(text, at)
        if match is None:
            bad = text[at:].lstrip()
            col = column + len(text) - len(bad)
            raise ExpressionSyntaxError(col, quoted(bad[:1]), ALLOWED)
        kind = match.lastgroup
        value = match.group(kind)
        col = column + match.start(kind)
        if kind == "num" and _GLUED.match(text, match.end()):  # 1_0, 1.2.3, 5mm
            word = _WORD.match(text, match.start(kind)).group(0)
            raise ExpressionSyntaxError(col, quoted(word), "a number of ASCII digits, a "
                                        "decimal point and an exponent (1.5, 2e3)")
        if kind == "name" and value.lower() in _WORDS:
            kind, value = "op", value.lower()
        tokens.append((kind, value, col))
        at = match.end()
    return tokens


class _Parser:
    """Recursive descent over the tokens; each node carries its column for errors."""

    def __init__(self, tokens, end_column: int):
        self.tokens, self.at, self.end = tokens, 0, end_column

    def peek(self):
        return self.tokens[self.at] if self.at < len(self.tokens) else (None, None, self.end)

    def take(self, *ops):
        kind, value, col = self.peek()
        if kind == "op" and value in ops:
            self.at += 1
            return value, col
        return None, col

    def expect(self, op: str, what: str):
        got, col = self.take(op)
        if got is None:
            kind, value, col = self.peek()
            found = "the end of the expression" if kind is None else quoted(value)
            raise ExpressionSyntaxError(col, found, f"{quoted(op)} {what}")
        return col

    def condition(self):
        node = self.conjunction()
        while True:
            op, col = self.take("or")
            if op is None:
                return node
            node = ("or", col, None, node, self.conjunction())

    def conjunction(self):
        node = self.negation()
        while True:
            op, col = self.take("and")
            if op is None:
                return node
            node = ("and", col, None, node, self.negation())

    def negation(self):
        op, col = self.take("not")
        if op is not None:
            return ("not", col, self.negation())
        return self.comparison()

    def comparison(self):
        node = self.sum()
        op, col = self.take(*COMPARISONS)
        if op is None:
            return node
        node = ("cmp", col, op, node, self.sum())
        again, col2 = self.take(*COMPARISONS)
        if again is not None:
            raise ExpressionSyntaxError(col2, f"a second comparison {again!r}",
                                        "one comparison, joined to another by and / or")
        return node

    def sum(self):
        node = self.term()
        while True:
            op, col = self.take("+", "-")
            if op is None:
                return node
            node = ("bin", col, op, node, self.term())

    def term(self):
        node = self.unary()
        while True:
            op, col = self.take("*", "/")
            if op is None:
                return node
            node = ("bin", col, op, node, self.unary())

    def unary(self):
        op, col = self.take("-", "+")
        if op == "-":
            return ("neg", col, self.unary())
        if op == "+":
            return ("pos", col, self.unary())
        return self.atom()

    def atom(self):
        kind, value, col = self.peek()
        if kind == "num":
            self.at += 1
            number = float(value)
            if not math.isfinite(number):
                raise ExpressionSyntaxError(col, quoted(value), "a finite number")
            return ("num", col, number)
        if kind == "name":
            self.at += 1
            if self.take("(")[0] is not None:
                return self.call(value, col)
            return ("name", value, col)
        if kind == "op" and value == "(":
            self.at += 1
            node = self.condition()
            self.expect(")", f"closing the '(' at column {col}")
            return node
        if kind == "op" and value == "[":
            self.at += 1
            items = self.items("]")
            return ("list", col, items)
        found = "the end of the expression" if kind is None else quoted(value)
        raise ExpressionSyntaxError(col, found, "a value: a number, a name, (..), [..] or "
                                    "offs(..), reltool(..), di(NAME)")

    def items(self, close: str):
        items = []
        if self.take(close)[0] is not None:
            return items
        while True:
            items.append(self.condition())
            if self.take(close)[0] is not None:
                return items
            self.expect(",", f"or {quoted(close)} between the items")

    def call(self, name: str, col: int):
        lowered = name.lower()
        if lowered not in FUNCTIONS:
            raise ExpressionSyntaxError(col, f"a call of {quoted(name)} in an expression",
                                        "the functions " + ", ".join(FUNCTIONS.values())
                                        + " (procedures are called on a line of their own)")
        if lowered == "di":
            kind, value, at = self.peek()
            if kind != "name":
                raise ExpressionSyntaxError(at, "di() without an input name", FUNCTIONS["di"])
            self.at += 1
            self.expect(")", "after the input name of di(NAME)")
            return ("di", value, col)
        items = self.items(")")
        if len(items) not in ((4,) if lowered == "offs" else (4, 7)):
            raise ExpressionSyntaxError(col, f"{lowered} with {len(items)} arguments",
                                        FUNCTIONS[lowered])
        return ("call", col, lowered, items)


# ------------------------------------------------------------ evaluation
def evaluate(node, ctx: Context):
    kind = node[0]
    if kind == "num":
        return node[2]
    if kind == "name":
        return ctx.lookup(node[1], node[2])
    if kind == "bin":
        left = number(evaluate(node[3], ctx), node[3], ctx)
        right = number(evaluate(node[4], ctx), node[4], ctx)
        op, col = node[2], node[1]
        if op == "+":
            value = left + right
        elif op == "-":
            value = left - right
        elif op == "*":
            value = left * right
        else:
            if right == 0.0:
                raise ctx.fail(col, f"a division by zero ({left:g} / 0)",
                               "a divisor that is not zero")
            value = left / right
        if not math.isfinite(value):
            raise ctx.fail(col, f"a result that is not finite ({left:g} {op} {right:g})",
                           "results within the range of a float")
        return value
    if kind == "neg":
        return -number(evaluate(node[2], ctx), node[2], ctx)
    if kind == "pos":
        return +number(evaluate(node[2], ctx), node[2], ctx)
    if kind == "cmp":
        left = comparable(evaluate(node[3], ctx), node[3], ctx)
        right = comparable(evaluate(node[4], ctx), node[4], ctx)
        op = node[2]
        return {"<": left < right, "<=": left <= right, ">": left > right,
                ">=": left >= right, "==": left == right, "!=": left != right}[op]
    if kind == "not":
        return not truth(evaluate(node[2], ctx), node[2], ctx)
    if kind == "and":
        return truth(evaluate(node[3], ctx), node[3], ctx) and \
            truth(evaluate(node[4], ctx), node[4], ctx)
    if kind == "or":
        return truth(evaluate(node[3], ctx), node[3], ctx) or \
            truth(evaluate(node[4], ctx), node[4], ctx)
    if kind == "di":
        return ctx.di(node[1], node[2])
    if kind == "list":
        return tuple(number(evaluate(item, ctx), item, ctx) for item in node[2])
    if kind == "call":
        return _call(node, ctx)
    raise AssertionError(kind)  # every kind the parser makes is above


def column_of(node) -> int:
    return node[2] if node[0] in ("name", "di") else node[1]


def describe(value) -> str:
    if isinstance(value, bool):
        return f"a condition ({str(value).lower()})"
    if isinstance(value, tuple):
        return f"a list of {len(value)} values"
    return f"the number {value:g}"


def number(value, node, ctx: Context) -> float:
    if isinstance(value, float) and not isinstance(value, bool):
        return value
    raise ctx.fail(column_of(node), describe(value), "a number here")


def comparable(value, node, ctx: Context) -> float:
    if isinstance(value, bool):
        return 1.0 if value else 0.0  # di(x) == 1
    return number(value, node, ctx)


def truth(value, node, ctx: Context) -> bool:
    if isinstance(value, bool):
        return value
    raise ctx.fail(column_of(node), describe(value),
                   "a condition: a comparison, di(NAME), and / or / not of them")


def pose(value, node, ctx: Context) -> tuple[float, ...]:
    if isinstance(value, tuple) and len(value) == 6:
        return value
    raise ctx.fail(column_of(node), describe(value),
                   "a pose: a target, [x, y, z, roll, pitch, yaw], offs(..) or reltool(..)")


def _call(node, ctx: Context):
    _, col, name, items = node
    target = pose(evaluate(items[0], ctx), items[0], ctx)
    values = [number(evaluate(item, ctx), item, ctx) for item in items[1:]]
    result = poses.offs(target, *values) if name == "offs" else poses.reltool(target, *values)
    if not all(math.isfinite(v) for v in result):
        raise ctx.fail(col, f"{name} giving a pose that is not finite",
                       "offsets within the range of a float")
    return poses.configured_as(target, result)
