"""What every C fragment of the export relies on: the scalar type, math, layout, constants.

The fragments are written once for both precisions: every floating-point literal is
``RL(x)``, every math call an ``R_*`` macro, so that a float build has no double in it
(``-Wdouble-promotion``, ``-Wconversion`` clean) and runs on a single-precision FPU.
Tolerances that are set against double round-off are ``R_TOL(x)``: the same in double;
in float, scaled by the square root of the ratio of the two machine epsilons (about 2.3e4:
a tolerance of 1e-9 becomes 2.3e-5), what a check against round-off scales by when every
operand loses that much precision.
"""

from __future__ import annotations

import enum

import numpy as np

from kinematics.analytic import layout


class Precision(enum.Enum):
    DOUBLE = "double"
    FLOAT = "float"


_MATH = ("sqrt", "sin", "cos", "atan", "atan2", "acos", "asin", "fabs", "floor", "ceil", "fmod",
         "fmin", "fmax", "hypot", "round", "rint")


def scalar_block(precision: Precision) -> str:
    """``real``, ``RL``, ``R_TOL``, ``R_EPS``, ``R_NAN``, ``R_ISFINITE``, ``FAST_PATHS``
    and the ``R_*`` math macros for one precision."""
    is_float = precision is Precision.FLOAT
    lines = ["#include <math.h>", "",
             f"typedef {precision.value} real;",
             f"#define REAL_IS_FLOAT {int(is_float)}",
             # 1: the host's fast paths (compares before roundings, and the like: the same
             # numbers); 0 in a float build, whose MCU's flash budget is the smaller code's
             f"#define FAST_PATHS {int(not is_float)}",
             # a literal of the build's type: (float)1e-9 is a constant, no double at run time
             "#define RL(x) ((real)(x))",
             "#define R_TOL(x) ((real)((x) * 2.3e4))" if is_float else "#define R_TOL(x) RL(x)",
             "#define R_EPS RL(1.1920928955078125e-07)" if is_float else
             "#define R_EPS RL(2.220446049250313e-16)",
             "#define R_NAN ((real)NAN)",
             "#define R_ISFINITE(x) (isfinite(x))",
             "#define R_PI RL(3.14159265358979323846)"]
    suffix = "f" if is_float else ""
    lines += [f"#define R_{name.upper()}(...) {name}{suffix}(__VA_ARGS__)" for name in _MATH]
    # ceil and floor of a variable x with |x| < R_SMALL, as an int: ceil(x) and floor(x)
    # exactly, from a truncation and a compare (whole numbers below 1e6 are exact in float
    # too). x86-64's baseline SSE2 has no rounding instruction, -O2 spells ceil and floor
    # as a dozen, and a Cortex-M4F's FPU has none either: the joint ranges' hot path.
    lines += ["#define R_SMALL RL(1e6)",
              "#define R_CEIL_SMALL(x) ((int)(x) + ((real)(int)(x) < (x)))",
              "#define R_FLOOR_SMALL(x) ((int)(x) - ((x) < (real)(int)(x)))"]
    return "\n".join(lines) + "\n"


def layout_block() -> str:
    """``G_<NAME>`` for every index of the flat geometry and ``KIND_*`` for its kinds."""
    lines = []
    for name in dir(layout):
        value = getattr(layout, name)
        if name.isupper() and isinstance(value, int):
            lines.append(f"#define {name if name.startswith('KIND_') else 'G_' + name} "
                         f"{value}")
    return "\n".join(lines) + "\n"


def array_block(name: str, values, comments: dict[int, str] | None = None) -> str:
    """``static const real NAME[n] = {...};`` with every value exact in double (17
    significant digits; a float build rounds each once) and a comment before the entries
    that ``comments`` names (their meaning and units)."""
    values = np.asarray(values, dtype=float).ravel()
    comments = comments or {}
    lines = [f"static const real {name}[{len(values)}] = {{"]
    for i, v in enumerate(values):
        if i in comments:
            lines.append(f"    /* {comments[i]} */")
        lines.append(f"    RL({float(v)!r}),")
    lines.append("};")
    return "\n".join(lines) + "\n"


def geometry_comments() -> dict[int, str]:
    """What each part of the geometry array is, from :mod:`kinematics.analytic.layout`'s
    names (its docstring says their units: metres, radians, unit vectors)."""
    starts = sorted((getattr(layout, n), n) for n in dir(layout)
                    if n.isupper() and not n.startswith("KIND_") and n != "SIZE"
                    and isinstance(getattr(layout, n), int))
    return {index: f"G_{name}" for index, name in starts}
