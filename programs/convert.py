"""A seam CSV (``config/paths/*.csv``, see :mod:`programs.weld_path`) written as a weld program.

The first row becomes a joint move (its nearest configuration is chosen when
the program runs), every further row a linear move at the given speed,
stopping at each point as ``replay`` does (``zone fine``). The CSV says
nothing of the arc: add ``arc on`` and ``arc off`` where the weld begins and ends.
"""

from __future__ import annotations

from pathlib import Path

from units import pose_to_operator


def seam_to_program(path: Path, model, robot: str, speed_mm_s: float) -> str:
    from programs.syntax import MAX_SPEED_MM_S
    from programs.weld_path import load_path_csv

    if not 0 < speed_mm_s <= MAX_SPEED_MM_S:
        from errors import InputError

        raise InputError(f"--speed {speed_mm_s:g} mm/s: allowed 0 < speed <= "
                         f"{MAX_SPEED_MM_S:g} mm/s")
    waypoints = load_path_csv(path, model, reference_pose=model.fk(model.home))
    lines = [f"# Converted from {path.name}: one move per row, stopping at each (zone fine).",
             "# Add 'arc on schedule=N' and 'arc off' where the weld begins and ends.",
             f"robot {Path(robot).stem}", f"speed {speed_mm_s:g}", "zone fine"]
    for i, pose in enumerate(waypoints):
        xyz, rpy = pose_to_operator(pose)
        values = ", ".join(_number(v) for v in (*xyz, *rpy))
        lines.append(f"movej p=[{values}] speed=50%" if i == 0 else f"movel p=[{values}]")
    return "\n".join(lines) + "\n"


def _number(value: float) -> str:
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text
