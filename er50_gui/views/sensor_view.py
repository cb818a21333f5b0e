"""The Sensor tab: every reading source's tables (touches found, shifts applied, ...).

Draws only; :class:`~er50_gui.controllers.sensors.SensorController` decides what is
shown. The tables are rebuilt when the sources' readings change (their key), and
their layout when a section's title or columns do, so a new source needs nothing here.
"""

from __future__ import annotations

import math
import tkinter as tk
from tkinter import ttk

COLUMN_WIDTH_PX = 66
CHARACTER_PX = 7  # about one character of the headings' font
ROWS_SHOWN = 4
PLOT_W_PX, PLOT_H_PX, PLOT_MARGIN_PX = 320, 140, 12  # the laser profile's plot


class SensorView:
    def __init__(self, parent, state):
        self.state = state
        self.frame = ttk.Frame(parent)
        self.frame.pack(fill="both", expand=True)
        self.tables: dict[str, ttk.Treeview] = {}  # by section title
        self.plot: tk.Canvas | None = None  # the laser profile, when there is one
        self.plotted: list[tuple[float, float]] = []  # the points drawn [px], for tests
        self._layout = None
        self._key = None

    def render(self) -> None:
        sensors = self.state.sensors
        key = sensors.key()
        if key == self._key:
            return
        self._key = key
        sections = sensors.sections()
        layout = tuple((s.title, s.columns) for s in sections)
        if layout != self._layout:
            self._build(sections)
            self._layout = layout
        for section in sections:
            table = self.tables[section.title]
            table.delete(*table.get_children())
            for row in section.rows:
                table.insert("", "end", values=row)
        self._draw_profile(sensors.profile())

    def _draw_profile(self, profile) -> None:
        """The latest laser profile (the hits across the groove, sensor frame, mm: depth
        down), its root marked red."""
        if profile is None:
            if self.plot is not None:
                self.plot.master.destroy()
                self.plot, self.plotted = None, []
            return
        if self.plot is None:
            box = ttk.Frame(self.frame)
            box.pack(anchor="w", pady=(4, 0))
            ttk.Label(box, text="Laser profile (across [mm], depth [mm] down; root red)"
                      ).pack(anchor="w")
            self.plot = tk.Canvas(box, width=PLOT_W_PX, height=PLOT_H_PX,
                                  background="white", highlightthickness=0)
            self.plot.pack(anchor="w")
        plot = self.plot
        plot.delete("all")
        points = [(a, d) for a, d in zip(profile.across_mm, profile.depth_mm, strict=True)
                  if not math.isnan(d)]
        if profile.root_mm is not None:
            points_all = points + [profile.root_mm]
        else:
            points_all = points
        if not points_all:
            self.plotted = []
            return
        a_lo, a_hi = float(min(profile.across_mm)), float(max(profile.across_mm))
        d_lo = min(d for _a, d in points_all)
        d_hi = max(d for _a, d in points_all)
        d_hi = d_lo + 1.0 if d_hi - d_lo < 1e-9 else d_hi

        def px(a, d):
            x = PLOT_MARGIN_PX + (a - a_lo) / max(a_hi - a_lo, 1e-9) * (PLOT_W_PX - 2 *
                                                                       PLOT_MARGIN_PX)
            y = PLOT_MARGIN_PX + (d - d_lo) / (d_hi - d_lo) * (PLOT_H_PX - 2 * PLOT_MARGIN_PX)
            return x, y

        self.plotted = [px(a, d) for a, d in points]
        if len(self.plotted) > 1:
            plot.create_line(*[v for p in self.plotted for v in p], fill="#1f77b4")
        if profile.root_mm is not None:
            x, y = px(*profile.root_mm)
            plot.create_oval(x - 4, y - 4, x + 4, y + 4, outline="red", width=2, tags="root")

    def _build(self, sections) -> None:
        for child in self.frame.winfo_children():
            child.destroy()
        self.tables, self.plot, self.plotted = {}, None, []  # the plot follows the tables
        for section in sections:
            ttk.Label(self.frame, text=section.title).pack(anchor="w", pady=(4, 0))
            box = ttk.Frame(self.frame)
            box.pack(fill="x")
            table = ttk.Treeview(box, columns=section.columns, show="headings",
                                 height=ROWS_SHOWN)
            for column in section.columns:
                table.heading(column, text=column)
                width = max(COLUMN_WIDTH_PX, CHARACTER_PX * len(column) + 14)  # its heading
                table.column(column, width=width, anchor="e", stretch=False)
            scroll = ttk.Scrollbar(box, orient="horizontal", command=table.xview)
            table.configure(xscrollcommand=scroll.set)
            table.pack(fill="x")
            scroll.pack(fill="x")
            self.tables[section.title] = table

    def shown(self) -> dict[str, list[tuple[str, ...]]]:
        """What each table shows now, as text (its rows' values), by title."""
        return {title: [tuple(str(v) for v in table.item(item, "values"))
                         for item in table.get_children()]
                for title, table in self.tables.items()}
