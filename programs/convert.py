"""A seam CSV (``config/paths/*.csv``, see :mod:`programs.weld_path`) written as a weld program.

The first row becomes a joint move (its nearest configuration is chosen when
the program runs), every further row a linear move at the given speed,
stopping at each point as ``replay`` does (``zone fine``). The CSV says
nothing of the arc: add ``arc on`` and ``arc off`` where the weld begins and ends.

Only what ``run`` accepts is written: the speed within the program syntax's
bounds, every number as the syntax reads it (ASCII digits and a point, never an
exponent: ``1e-05`` is no program number), and the program text parsed, resolved
and planned as ``run`` does with its defaults (from home, at 100 Hz) before it is
returned. A seam too long for its speed is refused from its length first, before
anything is sampled.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from errors import InputError
from units import m_to_mm, pose_to_operator

COORDINATE_DECIMALS = 3  # mm and deg, as the seam files give them


class ConversionStatus(enum.Enum):
    OK = "ok"
    INFEASIBLE = "infeasible"  # a valid program the robot cannot run (run would exit 1)


@dataclass(frozen=True)
class Conversion:
    status: ConversionStatus
    message: str
    text: str | None  # the program, only when it is OK

    @property
    def ok(self) -> bool:
        return self.status is ConversionStatus.OK


def seam_to_program(path: Path, model, robot: str, speed_mm_s: float) -> Conversion:
    """The program of the seam at ``path`` for ``model`` (named ``robot`` on the command line)
    at ``speed_mm_s`` [mm/s], checked as ``run`` checks it; InputError for what ``run`` would
    refuse as bad input."""
    from programs.syntax import MAX_SPEED_MM_S, parse_program
    from programs.weld_path import load_path_csv

    if model.position_only:
        raise InputError(f"a weld program moves an arm with a full TCP pose; {model.name} is "
                         "position only (replay its paths with 'replay')")
    if not 0 < speed_mm_s <= MAX_SPEED_MM_S:
        raise InputError(f"--speed {speed_mm_s:g} mm/s: allowed 0 < speed <= "
                         f"{MAX_SPEED_MM_S:g} mm/s")
    name = Path(robot).stem
    waypoints = load_path_csv(path, model, reference_pose=model.fk(model.home))
    _check_length(waypoints, speed_mm_s)
    lines = [f"# Converted from {path.name}: one move per row, stopping at each (zone fine).",
             "# Add 'arc on schedule=N' and 'arc off' where the weld begins and ends.",
             f"robot {name}", f"speed {decimal(speed_mm_s)}", "zone fine"]
    for i, pose in enumerate(waypoints):
        xyz, rpy = pose_to_operator(pose)
        values = ", ".join(decimal(v, COORDINATE_DECIMALS) for v in (*xyz, *rpy))
        lines.append(f"movej p=[{values}] speed=50%" if i == 0 else f"movel p=[{values}]")
    text = "\n".join(lines) + "\n"
    try:
        instructions = parse_program(text, f"the program for {path.name}")
    except InputError as exc:  # the robot file's name is no program word: 'robot my arm'
        raise InputError(f"cannot write a program run accepts (its robot line names the robot "
                         f"file): {exc}") from None
    return _planned(instructions, text, model, robot)


def decimal(value: float, decimals: int | None = None) -> str:
    """``value`` as the program syntax reads a number: digits, a point, no exponent; rounded
    to ``decimals`` places when given, else the shortest text that reads back as ``value``."""
    if decimals is not None:
        value = round(float(value), decimals)
    text = np.format_float_positional(float(value), trim="-")
    return "0" if text in ("-0", "") else text


def _check_length(waypoints, speed_mm_s: float) -> None:
    """Refused before planning when the moves alone, at the speed, outlast a trajectory: a
    linear move never goes faster than its speed, so ``length / speed`` is the least it takes."""
    from motion.trajectory import MAX_DURATION_S

    points = np.array([pose[:3, 3] for pose in waypoints])
    length_mm = float(np.sum(np.linalg.norm(m_to_mm(np.diff(points, axis=0)), axis=1)))
    if length_mm / speed_mm_s > MAX_DURATION_S:
        raise InputError(f"--speed {speed_mm_s:g} mm/s: the seam's {length_mm:.1f} mm would take "
                         f"{length_mm / speed_mm_s:.4g} s, allowed at most {MAX_DURATION_S:g} s; "
                         f"allowed a speed of at least {length_mm / MAX_DURATION_S:.3g} mm/s")


def _planned(instructions, text: str, model, robot: str) -> Conversion:
    """The program resolved and planned as ``run`` does with its defaults."""
    from programs.cell import load_cell
    from programs.plan import plan_program
    from programs.resolve import resolve

    program = resolve(instructions, "the converted program", model, load_cell(),
                      robot_arg=robot)
    plan = plan_program(model, program, model.home.copy())
    if not plan.ok:
        return Conversion(ConversionStatus.INFEASIBLE,
                          f"run would not complete it: {plan.message}", None)
    return Conversion(ConversionStatus.OK, plan.message, text)
