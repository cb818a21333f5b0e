"""The target form: operator text in, an SI target or per-field reasons out.

Each field carries its unit on its label. A value is rejected where it was
typed (empty, not a number, NaN or infinite, outside a sane range), so a typo
never reaches the solver and nothing moves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from units import m_to_mm, pose_from_operator, pose_to_operator

# Angles beyond one turn either way are typos, not orientations.
ANGLE_BOUND_DEG = 360.0
# Positions farther than this many reaches from the base are typos (mm for m).
REACH_FACTOR = 2.0


@dataclass(frozen=True)
class FieldSpec:
    key: str  # "x", "roll", ...
    label: str  # "X [mm]", shown on the form
    unit: str  # "mm" or "deg"
    lower: float
    upper: float


@dataclass(frozen=True)
class FormCheck:
    """The parsed form: values in operator units, or the reason per bad field."""

    values: dict[str, float]
    errors: dict[str, str]

    @property
    def ok(self) -> bool:
        return not self.errors


def reach_m(spec) -> float:
    """An upper bound [m] of the distance from the world origin to the TCP."""
    links = sum(math.hypot(j.a, j.d) for j in spec.joints)
    return links + float(np.linalg.norm(spec.base[:3, 3])) + float(np.linalg.norm(spec.tool[:3, 3]))


def target_fields(model) -> tuple[FieldSpec, ...]:
    """X, Y, Z for every robot; roll, pitch, yaw too unless the robot is position-only."""
    bound_mm = math.ceil(float(m_to_mm(REACH_FACTOR * reach_m(model.spec))) / 100.0) * 100.0
    fields = [FieldSpec(axis, f"{axis.upper()} [mm]", "mm", -bound_mm, bound_mm)
              for axis in ("x", "y", "z")]
    if not model.position_only:
        fields += [FieldSpec(name, f"{name.capitalize()} [deg]", "deg",
                             -ANGLE_BOUND_DEG, ANGLE_BOUND_DEG)
                   for name in ("roll", "pitch", "yaw")]
    return tuple(fields)


def parse_number(field: FieldSpec, text: str) -> tuple[float | None, str | None]:
    """(value, None) or (None, the reason in operator words)."""
    text = text.strip()
    if not text:
        return None, f"empty: type a number in {field.unit}"
    try:
        value = float(text)
    except ValueError:
        return None, f"{text!r} is not a number"
    if not math.isfinite(value):
        return None, f"{text!r} is not a finite number"
    if not field.lower <= value <= field.upper:
        return None, (f"{value:g} {field.unit} is outside "
                      f"{field.lower:g}..{field.upper:g} {field.unit}")
    return value, None


def check_form(fields: tuple[FieldSpec, ...], texts: Mapping[str, str]) -> FormCheck:
    values, errors = {}, {}
    for field in fields:
        value, reason = parse_number(field, texts.get(field.key, ""))
        if reason is None:
            values[field.key] = value
        else:
            errors[field.key] = reason
    return FormCheck(values, errors)


def target_from_values(model, values: Mapping[str, float]) -> np.ndarray:
    """The SI target: (4, 4) for an arm, (3,) for a position-only robot."""
    xyz = [values["x"], values["y"], values["z"]]
    if model.position_only:
        return pose_from_operator(xyz)
    return pose_from_operator(xyz, [values["roll"], values["pitch"], values["yaw"]])


def texts_from_pose(model, tcp) -> dict[str, str]:
    """The form's texts for a TCP pose (4, 4): mm to 3 decimals, degrees to 4."""
    xyz_mm, rpy_deg = pose_to_operator(tcp)
    texts = {axis: f"{v + 0.0:.3f}"
             for axis, v in zip(("x", "y", "z"), np.round(xyz_mm, 3), strict=True)}
    if not model.position_only:
        texts.update({name: f"{v + 0.0:.4f}" for name, v in
                      zip(("roll", "pitch", "yaw"), np.round(rpy_deg, 4), strict=True)})
    return texts


def refusal(doing: str, fields: tuple[FieldSpec, ...], errors: Mapping[str, str]) -> str:
    """'Not moved; fix the marked fields. X [mm]: 'abc' is not a number.'"""
    labels = {f.key: f.label for f in fields}
    parts = [f"{labels.get(key, key)}: {reason}" for key, reason in errors.items()]
    return f"Not {doing}; fix the marked fields. " + "; ".join(parts) + "."


def same_values(fields: tuple[FieldSpec, ...], texts: Mapping[str, str],
                values: Mapping[str, float]) -> bool:
    """Whether the texts parse to exactly these values (the form shows what was solved)."""
    check = check_form(fields, texts)
    return check.ok and all(check.values[f.key] == values.get(f.key) for f in fields)
