"""Weld seams and foot paths from CSV files, and the check before a replay.

File format (operator units), one waypoint per row::

    # comments and blank lines are ignored
    x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg
    1200,  -300, 800, 180, 0, 0
    1200,   300, 800            # orientation absent: the first waypoint's holds

The header is ``x_mm,y_mm,z_mm`` or ``x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg``
(RPY = Rz(yaw) Ry(pitch) Rx(roll)). A row without orientation keeps the first
waypoint's, or the current pose's when the first has none. A leg's path is
positions only. Rows are numbered from 1 = the first data row; errors name
that row, the file line and the column, and nothing is planned.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from errors import DataFileError, InputError
from trajectory_planner import DEFAULT_RATE_HZ, PlanResult, PlanStatus, plan_path
from units import mm_to_m, pose_from_operator

POSITION_COLUMNS = ("x_mm", "y_mm", "z_mm")
ORIENTATION_COLUMNS = ("roll_deg", "pitch_deg", "yaw_deg")


@dataclass(frozen=True)
class PathCheck:
    status: PlanStatus
    message: str
    failed_row: int | None  # 1 = first data row
    plan: PlanResult | None

    @property
    def ok(self) -> bool:
        return self.status is PlanStatus.OK


def load_path_csv(path, model, reference_pose=None) -> list[np.ndarray]:
    """Waypoints of a path file: (4, 4) poses [m] for an arm, (3,) positions [m] for a leg.

    reference_pose: the (4, 4) pose whose orientation holds when the file has
    none (default: the robot's home pose). Raises InputError for a malformed
    file (naming row, line and column), DataFileError when it cannot be read.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise DataFileError(f"path file {path}: cannot be read ({reason})") from exc
    return parse_path_csv(text, model, reference_pose, str(path))


def parse_path_csv(text: str, model, reference_pose=None, source="path file") -> list[np.ndarray]:
    """Like :func:`load_path_csv`, from the file's text."""
    rows = list(_data_lines(text))
    if not rows:
        raise InputError(f"{source}: no header; the first line must be "
                         f"{','.join(POSITION_COLUMNS + ORIENTATION_COLUMNS)}")
    (header_line, header), data = rows[0], rows[1:]
    columns = _check_header(header, header_line, model, source)
    if not data:
        raise InputError(f"{source}: no waypoints after the header (line {header_line})")
    if reference_pose is None:
        reference_pose = model.fk(model.home)
    values = [_row_values(cells, columns, row, line, source)
              for row, (line, cells) in enumerate(data, start=1)]
    if model.position_only:
        return [mm_to_m(v[:3]) for v in values]
    first_rpy = values[0][3:] if len(values[0]) == 6 else None
    waypoints = []
    for v in values:
        if len(v) == 6:
            waypoints.append(pose_from_operator(v[:3], v[3:]))
        elif first_rpy is not None:
            waypoints.append(pose_from_operator(v[:3], first_rpy))
        else:
            pose = np.array(reference_pose, dtype=float)
            pose[:3, 3] = mm_to_m(v)
            waypoints.append(pose)
    return waypoints


def _data_lines(text: str):
    """(line number, cells) of every line that is neither blank nor a comment."""
    for number, raw in enumerate(text.splitlines(), start=1):
        content = raw.split("#", 1)[0].strip()
        if content:
            cells = next(csv.reader(io.StringIO(content)))
            yield number, [c.strip() for c in cells]


def _check_header(header, line, model, source) -> tuple[str, ...]:
    full = POSITION_COLUMNS + ORIENTATION_COLUMNS
    if tuple(header) == POSITION_COLUMNS:
        return POSITION_COLUMNS
    if tuple(header) == full:
        if model.position_only:
            raise InputError(f"{source} line {line}: {model.name} follows positions only; "
                             f"the header must be {','.join(POSITION_COLUMNS)}")
        return full
    raise InputError(f"{source} line {line}: header {','.join(header)!r} is not one of "
                     f"{','.join(POSITION_COLUMNS)!r} or {','.join(full)!r}")


def _row_values(cells, columns, row, line, source) -> np.ndarray:
    where = f"{source} row {row} (line {line})"
    if len(cells) == len(columns) == 6 and all(c == "" for c in cells[3:]):
        cells = cells[:3]  # orientation cells left empty: the first waypoint's holds
    allowed = (3,) if len(columns) == 3 else (3, 6)
    if len(cells) not in allowed:
        counts = " or ".join(str(a) for a in allowed)
        raise InputError(f"{where}: {len(cells)} values, expected {counts} "
                         f"({','.join(columns[: max(allowed)])})")
    values = []
    for column, cell in zip(columns, cells, strict=False):
        try:
            value = float(cell)
        except ValueError:
            raise InputError(f"{where}, column {column}: {cell!r} is not a number") from None
        if not math.isfinite(value):
            raise InputError(f"{where}, column {column}: {cell!r} is not a finite number")
        values.append(value)
    return np.array(values)


def check_path(model, waypoints, q_start, speed_m_s, rate_hz=DEFAULT_RATE_HZ,
               speed_override=1.0) -> PathCheck:
    """Every waypoint's reachability, then the whole path's feasibility.

    The first failing row (1 = first data row) and the reason are reported;
    ``plan`` holds the planned path (or its feasible part).
    """
    reach = _first_unreachable(model, waypoints, q_start)
    if reach is not None:
        row, status, message = reach
        return PathCheck(status, f"Row {row}: {message}", row, None)
    plan = plan_path(model, q_start, waypoints, speed_m_s, rate_hz,
                     speed_override=speed_override)
    if plan.ok:
        return PathCheck(PlanStatus.OK, plan.message, None, plan)
    row = None if plan.failed_index is None else plan.failed_index + 1
    return PathCheck(plan.status, plan.message, row, plan)


def _first_unreachable(model, waypoints, q_start):
    """(row, status, message) of the first waypoint with no in-limit solution, or None."""
    targets = np.asarray([np.asarray(w, float) for w in waypoints])
    found = model.ik_all_detailed(targets, respect_limits=False, q_ref=q_start)
    for k in range(len(targets)):
        if found.counts[k] > 0 and found.within[k, : found.counts[k]].any():
            continue
        explained = model.ik(targets[k], q_start)
        status = (PlanStatus.JOINT_LIMITS if explained.status.name == "JOINT_LIMITS"
                  else PlanStatus.UNREACHABLE)
        return k + 1, status, explained.message
    return None
