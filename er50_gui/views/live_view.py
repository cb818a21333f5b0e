"""The live state panel: each joint against its range, the TCP, tracking, the motion's progress.

Fixed-width monospaced numbers, so the panel never shifts as they change.
"""

from __future__ import annotations

import tkinter as tk
from tkinter import ttk

from er50_gui.controllers.live_state import live_state
from er50_gui.views.widgets import FIXED_FONT, SMALL_FONT, Tooltip

BAR_WIDTH = 200


class LiveView:
    def __init__(self, parent, state):
        self.state = state
        self.box = ttk.LabelFrame(parent, text="Live state", padding=4)
        self._inner = None
        self.bars = []
        self._shown = None

    def robot_changed(self) -> None:
        """The new robot's joint bars, built beside the old ones and swapped in."""
        model = self.state.runner.model
        inner = ttk.Frame(self.box)
        bars = []
        for j, name in enumerate(model.joint_names):
            ttk.Label(inner, text=name, font=SMALL_FONT).grid(row=2 * j, column=0, sticky="w")
            value = ttk.Label(inner, text="", font=FIXED_FONT, width=22, anchor="e")
            value.grid(row=2 * j, column=1, sticky="e")
            bar = tk.Canvas(inner, width=BAR_WIDTH, height=10, highlightthickness=0)
            bar.grid(row=2 * j + 1, column=0, columnspan=2, sticky="w")
            bar.create_rectangle(0, 2, BAR_WIDTH, 8, fill="#e0e0e0", outline="#909090")
            marker = bar.create_rectangle(0, 0, 4, 10, fill="#1565c0", outline="")
            bars.append((value, bar, marker))
        row = 2 * model.n
        self.tcp_label = ttk.Label(inner, text="", font=FIXED_FONT, justify="left", width=33)
        self.tcp_label.grid(row=row, column=0, columnspan=2, sticky="w", pady=(4, 0))
        self.tracking_label = ttk.Label(inner, text="", font=SMALL_FONT, width=34)
        self.tracking_label.grid(row=row + 1, column=0, columnspan=2, sticky="w")
        self.progress = ttk.Progressbar(inner, maximum=1.0, length=BAR_WIDTH)
        self.progress.grid(row=row + 2, column=0, columnspan=2, sticky="w", pady=(2, 0))
        Tooltip(self.progress, "How much of the running motion is done")
        self.fps_label = ttk.Label(inner, text="", font=SMALL_FONT, width=34)
        self.fps_label.grid(row=row + 3, column=0, columnspan=2, sticky="w")
        inner.pack(fill="both")
        if self._inner is not None:
            self._inner.destroy()
        self._inner, self.bars, self._shown = inner, bars, None

    def render(self, fps: float | None) -> None:
        live = live_state(self.state.runner, self.state.program.active_frames())
        if live is None or not self.bars:
            return
        moving = self.state.runner.moving
        self.fps_label.configure(text=f"3D view: {fps:.0f} frames/s" if moving and fps
                                 else "")
        key = (live.joints_deg, live.tracking_error_deg, live.progress)
        if key == self._shown:
            return
        self._shown = key
        for (value, bar, marker), q, (low, high) in zip(self.bars, live.joints_deg,
                                                        live.limits_deg, strict=True):
            value.configure(text=f"{q:9.3f} [{low:5.0f}..{high:4.0f}]")
            x = (q - low) / (high - low) * (BAR_WIDTH - 4)
            bar.coords(marker, x, 0, x + 4, 10)
        tcp = "X {:9.2f} Y {:9.2f}\nZ {:9.2f} mm".format(*live.frame_mm)
        if live.frame_rpy_deg is not None:
            tcp += "\nR {:7.2f} P {:7.2f} Y {:7.2f} deg".format(*live.frame_rpy_deg)
        tcp += f"\n({live.frame})"  # the active tool in the active work object
        self.tcp_label.configure(text=tcp)
        self.tracking_label.configure(
            text="tracking error: -" if live.tracking_error_deg is None
            else f"tracking error: {live.tracking_error_deg:.4f} deg")
        self.progress.configure(value=live.progress or 0.0)
