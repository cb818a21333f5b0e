"""Joint positions and velocities against time, with their limits: for a file or a window."""

from __future__ import annotations

import io
import shutil
from pathlib import Path

import numpy as np

from atomic_file import write_bytes_atomically
from errors import OutputFileError
from units import rad_to_deg


def draw_trajectory(figure, model, trajectory, speed_override=1.0, fontsize=10.0) -> None:
    """Two stacked axes on ``figure``: joints [deg] and joint velocities [deg/s] over time [s].

    Dashed lines are each joint's range and speed limit times the override, in
    the joint's colour; the position axis is fitted to the motion so that
    far-away limits do not flatten it. Used by the export and the GUI's Plots tab.
    """
    figure.clear()
    positions, velocities = figure.subplots(2, 1, sharex=True)
    if trajectory is None or len(trajectory) == 0:
        positions.set_title("No trajectory yet: move the robot or replay a path",
                            fontsize=fontsize)
        return
    times = trajectory.times
    colours = [f"C{i}" for i in range(model.n)]
    for j, name in enumerate(trajectory.joint_names):
        positions.plot(times, rad_to_deg(trajectory.q[:, j]), color=colours[j], label=name)
        velocities.plot(times, rad_to_deg(trajectory.qd[:, j]), color=colours[j])
        for limit in rad_to_deg(model.limits[j]):
            positions.axhline(limit, color=colours[j], linestyle="--", linewidth=0.7)
        speed = float(rad_to_deg(model.max_speed[j] * speed_override))
        for limit in (-speed, speed):
            velocities.axhline(limit, color=colours[j], linestyle="--", linewidth=0.7)
    span = rad_to_deg(np.array([np.min(trajectory.q), np.max(trajectory.q)]))
    margin = max(10.0, 0.2 * float(span[1] - span[0]))
    positions.set_ylim(span[0] - margin, span[1] + margin)
    positions.set_ylabel("joint position [deg]", fontsize=fontsize)
    velocities.set_ylabel("joint velocity [deg/s]", fontsize=fontsize)
    velocities.set_xlabel("time [s]", fontsize=fontsize)
    positions.set_title(f"{model.name}: {len(trajectory)} samples at {trajectory.rate_hz:g} Hz, "
                        f"{trajectory.duration:.2f} s (dashed: limits)", fontsize=fontsize)
    positions.legend(loc="upper right", fontsize=0.8 * fontsize, ncols=min(model.n, 6))
    for axes in (positions, velocities):
        axes.grid(True, linewidth=0.3)
        axes.tick_params(labelsize=0.8 * fontsize)


def plot_format(path) -> str:
    """The image format ``path``'s suffix names (png without one); OutputFileError if none."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    supported = set(FigureCanvasAgg.get_supported_filetypes())
    if shutil.which(matplotlib.rcParams["pgf.texsystem"]) is None:
        supported.discard("pgf")  # written by running LaTeX, which is not installed
    suffix = Path(path).suffix.lstrip(".").lower() or "png"
    if suffix not in supported:
        allowed = ", ".join(f".{name}" for name in sorted(supported))
        raise OutputFileError(f"{path}: .{suffix} is not an image format a plot can be written "
                              f"in; allowed: {allowed}")
    return suffix


def plot_trajectory(trajectory, model, path, speed_override=1.0) -> None:
    """Writes a PNG (or another format :func:`plot_format` accepts) of the trajectory.

    Uses the Agg backend and no pyplot: no display, no global state.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    image_format = plot_format(path)
    figure = Figure(figsize=(10, 7), layout="constrained")
    FigureCanvasAgg(figure)
    draw_trajectory(figure, model, trajectory, speed_override)
    image = io.BytesIO()
    figure.savefig(image, format=image_format, dpi=100)
    write_bytes_atomically(path, image.getvalue())
