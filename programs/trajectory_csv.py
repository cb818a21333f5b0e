"""A trajectory as CSV for other tools: ``t_s`` then one column per joint in degrees.

The feasible part of a plan that cannot be completed is marked by a first line
``# partial: 52.3 % of the path, status joint_limits``: readers skip lines that
start with ``#``, as the project's path files allow (``programs.weld_path``). A
program's events follow the rows as ``# event t_s=.. line=.. kind=.. name=.. value=..``
lines (``path_mm=`` for one on the path), where such readers skip them too.
"""

from __future__ import annotations

import io

from atomic_file import write_text_atomically
from units import m_to_mm, rad_to_deg


def event_line(time_key: str, t_s: float, line: int, kind: str, name: str, value,
               path_mm: float | None = None) -> str:
    """One ``# event`` line (see the module's docstring)."""
    text = f"# event {time_key}={t_s:.6f} line={line} kind={kind} name={name} value={value:g}"
    return text + ("" if path_mm is None else f" path_mm={path_mm:.3f}") + "\n"


def trajectory_to_csv(trajectory, partial_note: str | None = None, events=(),
                      line_of=lambda key: key) -> str:
    """Header ``t_s,<joint>_deg,...`` in joint order, one row per sample.

    partial_note: for the feasible part of an unfinished plan, written first as
    ``# partial: <note>`` (one line). events: the plan's, as ``# event`` lines after the rows,
    ``line_of(key)`` the line each names (an unrolled program's keys: their listing lines).
    """
    out = io.StringIO()
    if partial_note is not None:
        out.write(f"# partial: {' '.join(partial_note.split())}\n")
    out.write(",".join(["t_s"] + [f"{name}_deg" for name in trajectory.joint_names]) + "\n")
    degrees = rad_to_deg(trajectory.q)
    for t, row in zip(trajectory.times, degrees, strict=True):
        out.write(f"{t:.6f}," + ",".join(f"{v:.9f}" for v in row) + "\n")
    for timed in events:  # programs.plan.TimedEvent, the planned times
        event = timed.event
        out.write(event_line("t_s", timed.t_s, line_of(event.line), event.kind.value,
                             event.name,
                             event.value, None if timed.path_m is None
                             else float(m_to_mm(timed.path_m))))
    return out.getvalue()


def export_trajectory_csv(trajectory, path, partial_note: str | None = None,
                          events=(), line_of=lambda key: key) -> None:
    write_text_atomically(path, trajectory_to_csv(trajectory, partial_note, events, line_of))
