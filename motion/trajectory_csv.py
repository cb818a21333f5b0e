"""A trajectory as CSV for other tools: ``t_s`` then one column per joint in degrees."""

from __future__ import annotations

import io

from atomic_file import write_text_atomically
from units import rad_to_deg


def trajectory_to_csv(trajectory) -> str:
    """Header ``t_s,<joint>_deg,...`` in joint order, one row per sample."""
    out = io.StringIO()
    out.write(",".join(["t_s"] + [f"{name}_deg" for name in trajectory.joint_names]) + "\n")
    degrees = rad_to_deg(trajectory.q)
    for t, row in zip(trajectory.times, degrees, strict=True):
        out.write(f"{t:.6f}," + ",".join(f"{v:.9f}" for v in row) + "\n")
    return out.getvalue()


def export_trajectory_csv(trajectory, path) -> None:
    write_text_atomically(path, trajectory_to_csv(trajectory))
