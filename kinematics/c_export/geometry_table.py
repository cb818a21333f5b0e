"""The geometry array of one export: only the parts its fragments read.

The flat geometry (:mod:`kinematics.analytic.layout`) holds every kind's parts, 203 values;
a 3R chain reads about a quarter of them and an MCU's flash holds what is emitted. So the
export's ``G`` keeps each part whose ``G_<NAME>`` the kind's fragments name outside their
comments and outside the ``#if`` branches the export's constants leave out, whole and in
the layout's order, and ``G_<NAME>`` indexes it there. A part read but left out would be an
undefined ``G_<NAME>``: the compiler refuses it, nothing reads a wrong value. A part the
layout pads to six joints keeps the chain's joints' entries (a 3R chain's solver and FK
check index them by joint, below ``G_NJ``): the padding is never read.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from kinematics.analytic import layout
from kinematics.c_export.prelude import array_block

_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
_NAME = re.compile(r"\bG_([A-Z][A-Z0-9_]*)\b")
_DIRECTIVE = re.compile(r"\s*#\s*(if|ifdef|ifndef|elif|else|endif)\b(.*)")
_WORD = re.compile(r"\b[A-Za-z_][A-Za-z0-9_]*\b")
# The parts padded to six joints: (values a joint, values besides), as layout.py lays them.
_PER_JOINT = {"CA": (1, 0), "SA": (1, 0), "A": (1, 0), "D": (1, 0), "SIGN": (1, 0),
              "CH": (3, 0), "CP": (3, 3), "SHIFT": (1, 0), "PERM": (1, 0), "OFFSET": (1, 0)}


def parts() -> dict[str, tuple[int, int]]:
    """Each part of the layout: name -> (start, length)."""
    starts = sorted((getattr(layout, n), n) for n in dir(layout)
                    if n.isupper() and not n.startswith("KIND_") and n != "SIZE"
                    and isinstance(getattr(layout, n), int))
    ends = [start for start, _ in starts[1:]] + [layout.SIZE]
    return {name: (start, end - start) for (start, name), end in zip(starts, ends, strict=True)}


def _evaluate(condition: str, macros: dict[str, int]) -> bool | None:
    """A #if condition over the known integer macros; None when it names another."""
    if not set(_WORD.findall(condition)) <= macros.keys():
        return None
    expression = re.sub(r"!(?!=)", " not ", condition.replace("&&", " and ")
                        .replace("||", " or "))
    return bool(eval(expression, {"__builtins__": {}}, dict(macros)))  # noqa: S307


def active_text(source: str, macros: dict[str, int]) -> str:
    """``source`` without its comments and the #if branches that ``macros`` decide against
    (a condition naming any other macro keeps its branches)."""
    kept: list[str] = []
    # per open #if: [undecided (a condition named another macro), a branch taken, outer]
    stack: list[list[bool]] = []
    active = True
    for line in _COMMENT.sub(" ", source).splitlines():
        found = _DIRECTIVE.match(line)
        if found is None:
            if active:
                kept.append(line)
            continue
        word, condition = found.group(1), found.group(2).strip()
        if word in ("if", "ifdef", "ifndef"):
            value = _evaluate(condition, macros) if word == "if" else None
            stack.append([value is None, bool(value), active])
            active = active and value is not False
            continue
        level = stack[-1]
        undecided, taken, outer = level
        if word == "endif":
            stack.pop()
            active = outer
        elif word == "else":
            active = outer and (undecided or not taken)
        elif undecided or taken:  # elif
            active = outer and undecided
        else:
            value = _evaluate(condition, macros)
            level[0], level[1] = value is None, bool(value)
            active = outer and value is not False
    return "\n".join(kept)


def used_parts(sources: list[str], macros: dict[str, int]) -> list[str]:
    """The layout's parts that the sources read under ``macros``, in layout order."""
    named = {name for text in sources for name in _NAME.findall(active_text(text, macros))}
    return [name for name in parts() if name in named]


def table_block(geometry: np.ndarray, fragments: list[Path]) -> str:
    """The kinds (``KIND_*``), the geometry's switches as constants (``CHAIN_CASE``,
    ``CHAIN_VERIFY``, ``CHAIN_DIRECT``: the preprocessor and the compiler leave out what
    the chain never runs, as its G decides at run time in Python), ``#define G_<NAME>
    index`` for each part that ``fragments`` read and ``static const real G[...]``."""
    kinds = {n: getattr(layout, n) for n in dir(layout) if n.startswith("KIND_")}
    switches = {"CHAIN_CASE": int(geometry[layout.CASE]),
                "CHAIN_VERIFY": int(geometry[layout.VERIFY] > 0.5),
                "CHAIN_DIRECT": int(geometry[layout.DIRECT] > 0.5)}
    macros = {"CHAIN_KIND": int(geometry[layout.KIND]), **kinds, **switches}
    names = used_parts([path.read_text() for path in fragments], macros)
    layout_parts = parts()
    lines = [f"#define {name} {value}" for name, value in kinds.items()]
    lines += ["/* PositionCase of the 3R positioning chain (G_CASE) */",
              f"#define CHAIN_CASE {switches['CHAIN_CASE']}",
              "/* 1: each solution's FK is checked (G_VERIFY: polynomial roots) */",
              f"#define CHAIN_VERIFY {switches['CHAIN_VERIFY']}",
              "/* 1: the solver's joints are the chain's (G_DIRECT) */",
              f"#define CHAIN_DIRECT {switches['CHAIN_DIRECT']}",
              "/* The prepared chain's geometry (kinematics/analytic/layout.py: metres, "
              "radians, unit\n * vectors): the parts this kind's solver reads, G_<NAME> "
              "their indices. */"]
    joints = int(geometry[layout.NJ])
    values: list[float] = []
    comments = {}
    for name in names:
        start, length = layout_parts[name]
        if name in _PER_JOINT:
            per_joint, besides = _PER_JOINT[name]
            length = min(length, per_joint * joints + besides)
        lines.append(f"#define G_{name} {len(values)}")
        comments[len(values)] = f"G_{name}" + (f" ({length})" if length > 1 else "")
        values.extend(geometry[start:start + length])
    return "\n".join(lines) + "\n" + array_block("G", values, comments)
