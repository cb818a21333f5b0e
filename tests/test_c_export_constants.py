"""The numbers the C fragments copy from the Python solver are its numbers: a change to a
tolerance, a cap or a label bit in Python fails here rather than drifting silently (the
double build's values; a float build's own are measured and commented in the fragment)."""

from __future__ import annotations

import math
import re

import pytest

from kinematics import explain, ik_method, range_rules
from kinematics.analytic import batch, numbers, three_parallel, wrist
from kinematics.c_export.generate import FRAGMENTS

COPIED = {
    "api.c": {"MAX_LISTED_SOLUTIONS": range_rules.MAX_LISTED_SOLUTIONS,
              "NEAR_SINGULAR_CONDITION": explain.NEAR_SINGULAR_CONDITION,
              "SHOULDER_SINGULAR_M": explain.SHOULDER_SINGULAR_M,
              "SIN_5_DEG": math.sin(explain.WRIST_SINGULAR_RAD),
              "ACCURACY_M": ik_method.ACCURACY_M, "ACCURACY_RAD": ik_method.ACCURACY_RAD},
    "batch.c": {"CHECK_M": batch.CHECK_M, "CHECK_RAD": batch.CHECK_RAD},
    "fits_range.c": {"TWO_PI": range_rules.TWO_PI, "TURNS_PER_RAD": range_rules.TURNS_PER_RAD,
                     "LIMIT_SLACK_RAD": range_rules.LIMIT_SLACK_RAD},
    "ranges.c": {"TWO_PI": range_rules.TWO_PI, "TURNS_PER_RAD": range_rules.TURNS_PER_RAD,
                 "LIMIT_SLACK_RAD": range_rules.LIMIT_SLACK_RAD,
                 "DUPLICATE_RAD": range_rules.DUPLICATE_RAD},
    "position.c": {"POSITION_SOLUTIONS": numbers.MAX_POSITION_SOLUTIONS,
                   "SHOULDER_BACK": numbers.SHOULDER_BACK, "ELBOW_DOWN": numbers.ELBOW_DOWN},
    "roots.c": {"GEOMETRY_EPS": numbers.GEOMETRY_EPS, "DOMAIN_EPS": numbers.DOMAIN_EPS,
                "FREE_AXIS_EPS": numbers.FREE_AXIS_EPS},
    "three_parallel.c": {name: getattr(three_parallel, name) for name in (
        "SHOULDER_BIT", "ELBOW_BIT", "WRIST_BIT", "WRIST_FREE", "NEAR_DOUBLE", "POLISHED",
        "KEPT", "POLISH_STEPS", "POLISH_RCOND", "SLIDE_RAD")},
    "wrist.c": {"ARM_SOLUTIONS": numbers.MAX_ARM_SOLUTIONS, "WRIST_FLIP": numbers.WRIST_FLIP,
                "ORTHOGONAL_EPS": wrist.ORTHOGONAL_EPS},
}
_FLOAT_BRANCH = re.compile(r"#if REAL_IS_FLOAT\n.*?#else\n", re.S)
_DEFINE = re.compile(r"^#define (\w+) (?:R_TOL|RL)?\(?([-+0-9.eE]+)\)?", re.M)


def double_defines(name: str) -> dict[str, float]:
    """A fragment's ``#define NAME number`` (RL(x), R_TOL(x) or a bare integer), its double
    branch where the precisions differ."""
    text = _FLOAT_BRANCH.sub("", (FRAGMENTS / name).read_text())
    return {m.group(1): float(m.group(2)) for m in _DEFINE.finditer(text)}


@pytest.mark.parametrize("fragment", sorted(COPIED))
def test_the_fragments_constants_are_the_python_solvers(fragment):
    found = double_defines(fragment)
    for name, value in COPIED[fragment].items():
        assert name in found, f"{fragment} defines no {name}"
        assert found[name] == pytest.approx(value, rel=1e-15), (fragment, name)
