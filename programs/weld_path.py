"""Weld seams and foot paths from CSV files, and the check before a replay.

File format (operator units), one waypoint per row::

    # comments and blank lines are ignored
    x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg
    1200,  -300, 800, 180, 0, 0
    1200,   300, 800            # orientation absent: the first waypoint's holds

The header names the columns: ``x_mm``, ``y_mm``, ``z_mm`` and, optionally, all
three of ``roll_deg``, ``pitch_deg``, ``yaw_deg`` (RPY = Rz(yaw) Ry(pitch) Rx(roll)),
in any order and any letter case; a column named twice, an unknown column or
part of the orientation is refused, naming the columns allowed. A row without
orientation (its orientation cells empty, or left off when they are the last
three columns) keeps the first waypoint's, or the current pose's when the
first has none. A leg's path is positions only. The file is UTF-8, with or
without the byte order mark Excel's "CSV UTF-8" writes. Rows are numbered from
1 = the first data row and lines as an editor numbers them (a lone CR, as old
Mac files end lines, counts as a line end; so does CRLF); errors name that
row, the file line and the column, and nothing is planned.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from errors import DataFileError, InputError
from motion.plan_checks import check_override, check_rate, check_speed
from motion.plan_result import unreachable_status
from regular_file import NotReadable, read_regular_bytes
from trajectory_planner import DEFAULT_RATE_HZ, PlanResult, PlanStatus, plan_path
from units import MAX_ANGLE_DEG, MAX_COORDINATE_MM, mm_to_m, parse_decimal, pose_from_operator

POSITION_COLUMNS = ("x_mm", "y_mm", "z_mm")
ORIENTATION_COLUMNS = ("roll_deg", "pitch_deg", "yaw_deg")
# A seam sampled every millimetre for 100 m is about 5 MB; beyond this a file is not a path.
MAX_FILE_BYTES = 16 * 1024 * 1024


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
        text = read_regular_bytes(path, MAX_FILE_BYTES).decode("utf-8-sig")
    except NotReadable as exc:
        raise DataFileError(f"path file {path}: {exc}") from None
    except UnicodeDecodeError:
        raise DataFileError(f"path file {path}: cannot be read (not UTF-8 text)") from None
    return parse_path_csv(text, model, reference_pose, str(path))


def parse_path_csv(text: str, model, reference_pose=None, source="path file") -> list[np.ndarray]:
    """Like :func:`load_path_csv`, from the file's text (a leading byte order mark is dropped)."""
    rows = list(_data_lines(text.removeprefix("\ufeff")))
    if not rows:
        raise InputError(f"{source}: no header; the first line must name the columns "
                         f"{_allowed_text()}")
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
    """(line number, cells) of every line that is neither blank nor a comment.

    Lines end at LF, CRLF or a lone CR, and only there (str.splitlines also
    breaks at form feeds, vertical tabs and Unicode separators, and its line
    numbers would not be the editor's).
    """
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    for number, raw in enumerate(lines, start=1):
        content = raw.split("#", 1)[0].strip()
        if content:
            cells = next(csv.reader(io.StringIO(content)))
            yield number, [c.strip() for c in cells]


def _allowed_text() -> str:
    return (f"{', '.join(POSITION_COLUMNS)} and optionally all of "
            f"{', '.join(ORIENTATION_COLUMNS)}, in any order")


def _check_header(header, line, model, source) -> tuple[str, ...]:
    """The header's columns, lower case, in file order; refuses what is not allowed."""
    known = POSITION_COLUMNS + ORIENTATION_COLUMNS
    if len(header) > len(known):
        raise InputError(f"{source} line {line}: the header has {len(header)} columns; allowed "
                         f"at most {len(known)}: {_allowed_text()}")
    where = f"{source} line {line}: header {','.join(header)!r}"
    columns = tuple(name.lower() for name in header)
    repeated = sorted({c for c in columns if columns.count(c) > 1})
    if repeated:
        raise InputError(f"{where} names {', '.join(repeated)} more than once; allowed: "
                         f"{_allowed_text()}, each once")
    unknown = [name for name, c in zip(header, columns, strict=True) if c not in known]
    if unknown:
        raise InputError(f"{where}: unknown column {', '.join(repr(u) for u in unknown)}; "
                         f"allowed: {_allowed_text()}")
    missing = [c for c in POSITION_COLUMNS if c not in columns]
    if missing:
        raise InputError(f"{where} lacks {', '.join(missing)}; allowed: {_allowed_text()}")
    orientation = [c for c in ORIENTATION_COLUMNS if c in columns]
    if orientation and len(orientation) < len(ORIENTATION_COLUMNS):
        absent = [c for c in ORIENTATION_COLUMNS if c not in columns]
        raise InputError(f"{where} has {', '.join(orientation)} without "
                         f"{', '.join(absent)}: give all three orientation columns or none")
    if orientation and model.position_only:
        raise InputError(f"{source} line {line}: {model.name} follows positions only; "
                         f"the header must be {','.join(POSITION_COLUMNS)} (in any order)")
    return columns


def _row_values(cells, columns, row, line, source) -> np.ndarray:
    """x, y, z [mm] and, when given, roll, pitch, yaw [deg] of one row, in that order."""
    where = f"{source} row {row} (line {line})"
    # The orientation may be left off a row only when it is the header's last three columns.
    trailing = set(columns[3:]) == set(ORIENTATION_COLUMNS)
    allowed = (3, len(columns)) if trailing else (len(columns),)
    if len(cells) not in allowed:
        counts = " or ".join(str(a) for a in allowed)
        raise InputError(f"{where}: {len(cells)} values, expected {counts} "
                         f"({','.join(columns)})")
    given = dict(zip(columns, cells, strict=False))  # orientation left off: absent
    rpy = [given.get(c, "") for c in ORIENTATION_COLUMNS]
    wanted = POSITION_COLUMNS
    if any(rpy):
        if not all(rpy):
            empty = [c for c, cell in zip(ORIENTATION_COLUMNS, rpy, strict=True) if not cell]
            raise InputError(f"{where}: {', '.join(empty)} empty; give all three orientation "
                             "values or leave all three empty")
        wanted = POSITION_COLUMNS + ORIENTATION_COLUMNS
    values = []
    for column in wanted:
        cell = given[column]
        try:
            value = parse_decimal(cell)
        except ValueError as exc:
            raise InputError(f"{where}, column {column}: {exc}") from None
        bound = MAX_COORDINATE_MM if column in POSITION_COLUMNS else MAX_ANGLE_DEG
        if abs(value) > bound:
            raise InputError(f"{where}, column {column}: {cell} is beyond the allowed "
                             f"-{bound:g} .. {bound:g}")
        values.append(value)
    return np.array(values)


def check_path(model, waypoints, q_start, speed_m_s, rate_hz=DEFAULT_RATE_HZ,
               speed_override=1.0) -> PathCheck:
    """Every waypoint's reachability, then the whole path's feasibility.

    The first failing row (1 = first data row) and the reason are reported;
    ``plan`` holds the planned path (or its feasible part). Start joints outside
    their ranges are INVALID with no failing row (``failed_row`` None).
    """
    # Bad values are bad input whether or not the path is reachable: checked first.
    check_speed(speed_m_s)
    check_rate(rate_hz)
    check_override(speed_override)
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
        return k + 1, unreachable_status(explained.status), explained.message
    return None
