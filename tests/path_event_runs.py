"""A trigger's run on a real output, checked from the samples the output delivered.

``run PROGRAM --trace`` writes each delivered sample with its monotonic time and ends with
the events the engine kept (``# event monotonic_s=..``). The trigger is due at the first
delivered sample whose TCP (through the toolbox's fkine, not the planner) has travelled its
distance along the move; the engine keeps it once that sample is out, before the next.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from units import deg_to_rad, pose_to_operator


def trigger_program(model, tmp_path, length_mm=60.0, at_mm=30.0, speed_mm_s=100.0) -> Path:
    """A MoveL of ``length_mm`` along y from home whose trigger sets /io/clamp ``at_mm``
    along it."""
    xyz, rpy = pose_to_operator(model.fk(model.home))
    pose = "[" + ", ".join(f"{v:.4f}" for v in (xyz[0], xyz[1] + length_mm, xyz[2], *rpy)) + "]"
    program = tmp_path / "trigger.weld"
    program.write_text(f"trigger at={at_mm:g} do=clamp value=1\n"
                       f"movel p={pose} speed={speed_mm_s:g}\n")
    return program


def trigger_sample_times(model, trace: Path, at_mm=30.0):
    """(the trace's monotonic time of the sample before the one the trigger is due at, of
    that one, of the one after, the time the engine kept the event)."""
    rows = np.loadtxt(trace, delimiter=",", skiprows=1)
    tcp = np.array([model.robot.fkine(q).t for q in deg_to_rad(rows[:, 2:])])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tcp, axis=0), axis=1))])
    k = int(np.searchsorted(s, at_mm / 1000 - 1e-9))
    kept = [line for line in trace.read_text().splitlines() if line.startswith("# event")]
    assert len(kept) == 1 and f"kind=set name=clamp value=1 path_mm={at_mm:.3f}" in kept[0], \
        kept
    kept_s = float(kept[0].split("monotonic_s=")[1].split()[0])
    return rows[k - 1, 0], rows[k, 0], rows[k + 1, 0], kept_s
