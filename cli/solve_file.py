"""``solve --file TARGETS.csv [--out OUT.csv]``: IK of many targets in one kernel call.

Input: one target per line, ``x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg`` for an
arm, ``x_mm,y_mm,z_mm`` for a leg; a first line naming those columns is a header,
blank lines and lines starting with ``#`` are skipped. Output: a CSV with a row
per target line (docs/cli.md, "solve --file"): its line number, a status
(:class:`RowStatus`: the IK statuses and ``bad_row``), the chosen solution in
degrees (the in-limit solution nearest ``--current``, as ``solve`` picks it),
its configuration, how many solutions exist and lie within the limits, the
condition number and the operator's sentence. A bad line gets its own row;
only a file that cannot be read, or has more than :data:`MAX_ROWS` targets,
fails as a whole (exit 2).
"""

from __future__ import annotations

import csv
import enum
import io
import re
import sys
from collections import Counter

import numpy as np

from cli.common import EXIT_CANNOT, EXIT_OK, load_robot_arg, print_json
from errors import InputError
from kinematics.ik_result import IKStatus
from regular_file import NotReadable, read_regular_bytes
from units import (
    DECIMAL_PATTERN,
    DECIMAL_SYNTAX,
    check_operator_pose,
    operator_pose_outside,
    parse_decimal,
    poses_from_operator,
    rad_to_deg,
)

MAX_ROWS = 100_000
MAX_LINE_CHARS = 1000  # a row of six numbers needs under 150
MAX_FILE_BYTES = 16 * 1024 * 1024
# A robot without a closed form solves each target by seeded searches: a few ms for a
# 7-joint arm's reachable target, but every seed runs out on an unreachable one (39 ms
# each on a Panda: 1000 such rows took 38.7 s). A file of such targets is kept to
# MAX_NUMERIC_ROWS rows and solved in chunks within NUMERIC_BUDGET_S of wall clock; the
# rows left when it is spent get the status out_of_time (never silence).
MAX_NUMERIC_ROWS = 1000
NUMERIC_BUDGET_S = 10.0
NUMERIC_CHUNK_ROWS = 25  # the first chunk is always solved
# A row of ASCII decimals (units.parse_decimal's syntax) separated by commas and spaces.
_NUMBER = rf"\s*{DECIMAL_PATTERN}\s*"
_ROW = re.compile(f"{_NUMBER}(?:,{_NUMBER})*")
ARM_COLUMNS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")

RowStatus = enum.Enum("RowStatus", {**{s.name: s.value for s in IKStatus}, "BAD_ROW": "bad_row",
                                    "OUT_OF_TIME": "out_of_time"})
RowStatus.__doc__ = ("A result row's status: the IK statuses, bad_row for a line not read, "
                     "out_of_time for a numeric row left when the file's budget was spent.")


def solve_file(args) -> int:
    from atomic_file import writable_target

    if args.json and args.out is None:
        raise InputError("--json with --file needs --out (the rows are CSV; --json prints "
                         "the summary)")
    if args.out is not None:  # (an --out that is the --file: refused by main)
        writable_target(args.out)  # refused before any work is done
    model = load_robot_arg(args, toolbox=False)
    from cli.kinematics_commands import current_joints

    current = current_joints(model, args.current)
    lines = read_lines(args.file)
    columns = ARM_COLUMNS[:3] if model.position_only else ARM_COLUMNS
    rows, targets, bad = parse_rows(lines, columns, model.position_only)
    if not model.ik_method.closed_form and len(targets) > MAX_NUMERIC_ROWS:
        raise InputError(f"{args.file}: {len(targets)} targets; {model.name} is solved by "
                         f"numeric IK, which takes at most {MAX_NUMERIC_ROWS} per file")
    if model.ik_method.closed_form:
        batch, unsolved = model.ik_batch(targets, current), {}
    else:
        batch, unsolved = _within_budget(model, rows, targets, current)
    text, counts = result_csv(model, rows[:len(batch.status)], batch, bad, unsolved)
    if args.out is None:
        sys.stdout.write(text)
        return _exit_code(counts)
    from atomic_file import write_text_atomically

    write_text_atomically(args.out, text)
    summary = {"out": args.out, "rows": sum(counts.values()), "statuses": dict(counts)}
    if args.json:
        print_json(summary)
    else:
        each = ", ".join(f"{count} {status}" for status, count in sorted(counts.items()))
        print(f"wrote {args.out} ({summary['rows']} rows: {each or 'none'})")
    return _exit_code(counts)



def _within_budget(model, rows, targets, current):
    """Numeric rows solved chunk by chunk until NUMERIC_BUDGET_S is spent: (the batch of the
    rows solved, {line: sentence} for the rows left)."""
    import time

    from kinematics.ik_result import IKBatchResult

    deadline = time.monotonic() + NUMERIC_BUDGET_S
    chunks, done = [], 0
    while done < len(targets) and (not chunks or time.monotonic() < deadline):
        chunks.append(model.ik_batch(targets[done:done + NUMERIC_CHUNK_ROWS], current))
        done += len(chunks[-1].status)
    fields = {}
    for name in IKBatchResult.__dataclass_fields__:
        parts = [getattr(chunk, name) for chunk in chunks]
        fields[name] = (np.concatenate(parts) if isinstance(parts[0], np.ndarray)
                        else tuple(v for part in parts for v in part))
    left = rows[done:]
    sentence = (f"not solved: {model.name} is solved by numeric IK and the file's budget of "
                f"{NUMERIC_BUDGET_S:g} s was spent after {done} of {len(targets)} rows; "
                "solve the rest in a file of its own")
    return IKBatchResult(**fields), {number: sentence for number in left}


def _exit_code(counts: Counter) -> int:
    solved = {RowStatus.OK.value, RowStatus.NEAR_SINGULAR.value}
    return EXIT_OK if set(counts) <= solved else EXIT_CANNOT


def read_lines(path) -> list[bytes]:
    try:
        data = read_regular_bytes(path, MAX_FILE_BYTES)
    except NotReadable as exc:
        raise InputError(f"--file {path}: {exc}") from None
    if data.startswith(b"\xef\xbb\xbf"):  # a byte-order mark from a spreadsheet
        data = data[3:]
    lines = data.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    return lines


def parse_rows(lines, columns, position_only: bool):
    """(line numbers of the target rows, their SI targets (N, 4, 4) or (N, 3),
    {line number: why it is bad})."""
    rows, values, bad = [], [], {}
    header = ",".join(columns)
    for number, raw in enumerate(lines, start=1):
        if len(rows) + len(bad) > MAX_ROWS:
            raise InputError(f"the file has more than {MAX_ROWS} rows, the most allowed")
        if len(raw) > MAX_LINE_CHARS:
            bad[number] = f"line {number}: longer than {MAX_LINE_CHARS} characters"
            continue
        try:
            line = raw.decode("ascii").strip()
        except UnicodeDecodeError:
            bad[number] = f"line {number}: not ASCII text"
            continue
        if not line or line.startswith("#"):
            continue
        if number == 1 and line.replace(" ", "").lower() == header:
            continue
        try:
            values.append(_values(line, columns))
        except InputError as exc:
            bad[number] = f"line {number}: {exc}"
            continue
        rows.append(number)
    if len(rows) + len(bad) > MAX_ROWS:
        raise InputError(f"the file has more than {MAX_ROWS} rows, the most allowed")
    values = np.array(values, dtype=float).reshape(-1, len(columns))
    xyz, rpy = values[:, :3], (None if position_only else values[:, 3:])
    outside = operator_pose_outside(xyz, rpy)
    for k in np.flatnonzero(outside):
        try:
            check_operator_pose(xyz[k], None if rpy is None else rpy[k])
        except InputError as exc:
            bad[rows[k]] = f"line {rows[k]}: {exc}"
    keep = ~outside
    rows = [number for number, kept in zip(rows, keep, strict=True) if kept]
    return rows, poses_from_operator(xyz[keep], None if rpy is None else rpy[keep]), bad


def _values(line: str, columns) -> list[float]:
    fields = line.split(",")
    if len(fields) != len(columns):
        raise InputError(f"{len(fields)} values; allowed {len(columns)}: {','.join(columns)}")
    if _ROW.fullmatch(line):  # the common case in one match; float() takes what it matched
        return [float(field) for field in fields]
    values = []
    for name, field in zip(columns, fields, strict=True):
        try:
            values.append(parse_decimal(field.strip()))
        except ValueError:
            raise InputError(f"{name} is {field.strip()[:40]!r}, not a number "
                             f"({DECIMAL_SYNTAX})") from None
    return values


def result_csv(model, rows, batch, bad, unsolved) -> tuple[str, Counter]:
    """The result rows in line order, and how many rows have each status."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    joint_columns = [f"{name}_deg" for name in model.joint_names]
    writer.writerow(["line", "status", *joint_columns, "configuration", "solutions",
                     "within_limits", "condition_number", "message"])
    joints_deg = rad_to_deg(batch.q) + 0.0  # every digit (repr): FK of a row meets its target
    empty = [""] * model.n
    results = {}
    for k, number in enumerate(rows):
        solved = batch.status[k].has_solution
        condition = batch.condition_number[k]
        results[number] = [
            number, batch.status[k].value,
            *([repr(float(v)) for v in joints_deg[k]] if solved else empty),
            batch.configuration[k], int(batch.solutions[k]), int(batch.within_limits[k]),
            f"{condition:.6g}" if solved else "", batch.message[k]]
    for number, message in bad.items():
        results[number] = [number, RowStatus.BAD_ROW.value, *empty, "", "", "", "", message]
    for number, message in unsolved.items():
        results[number] = [number, RowStatus.OUT_OF_TIME.value, *empty, "", "", "", "",
                           message]
    counts = Counter()
    for number in sorted(results):
        writer.writerow(results[number])
        counts[results[number][1]] += 1
    return out.getvalue(), counts
