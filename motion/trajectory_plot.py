"""Joint positions and velocities against time, with their limits, as an image file."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from motion.atomic_file import write_bytes_atomically
from units import rad_to_deg


def plot_trajectory(trajectory, model, path, speed_override=1.0) -> None:
    """Writes a PNG (or any format matplotlib knows by the suffix) of the trajectory.

    Dashed lines are each joint's range [deg] and speed limit times the
    override [deg/s], in the joint's colour. Uses the Agg backend: no display.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global state

    figure = Figure(figsize=(10, 7), layout="constrained")
    FigureCanvasAgg(figure)
    positions, velocities = figure.subplots(2, 1, sharex=True)
    times = trajectory.times
    colors = [f"C{i}" for i in range(model.n)]
    for j, name in enumerate(trajectory.joint_names):
        positions.plot(times, rad_to_deg(trajectory.q[:, j]), color=colors[j], label=name)
        velocities.plot(times, rad_to_deg(trajectory.qd[:, j]), color=colors[j], label=name)
        for limit in rad_to_deg(model.limits[j]):
            positions.axhline(limit, color=colors[j], linestyle="--", linewidth=0.7)
        speed = float(rad_to_deg(model.max_speed[j] * speed_override))
        for limit in (-speed, speed):
            velocities.axhline(limit, color=colors[j], linestyle="--", linewidth=0.7)
    span = rad_to_deg(np.array([np.min(trajectory.q), np.max(trajectory.q)]))
    margin = max(10.0, 0.2 * float(span[1] - span[0]))
    positions.set_ylim(span[0] - margin, span[1] + margin)  # limits far away stay off the plot
    positions.set_ylabel("joint position [deg]")
    velocities.set_ylabel("joint velocity [deg/s]")
    velocities.set_xlabel("time [s]")
    positions.set_title(f"{model.name}: {len(trajectory)} samples at {trajectory.rate_hz:g} Hz, "
                        f"{trajectory.duration:.2f} s (dashed: limits)")
    positions.legend(loc="upper right", fontsize="small", ncols=min(model.n, 6))
    for axes in (positions, velocities):
        axes.grid(True, linewidth=0.3)
    image = io.BytesIO()
    figure.savefig(image, format=Path(path).suffix.lstrip(".") or "png", dpi=100)
    write_bytes_atomically(path, image.getvalue())
