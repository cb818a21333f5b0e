"""The Kinematics tab: the Jacobian and its singular conditions as text, the manipulability slice.

Draws only; :class:`~er50_gui.controllers.kinematics.KinematicsController`
derives (in a process of its own) and says what is shown. Nothing is drawn
while the tab is hidden.
"""

from __future__ import annotations

import tkinter as tk
from tkinter import ttk

from matplotlib.backends.backend_tkagg import FigureCanvasTkAgg
from matplotlib.figure import Figure

from er50_gui.controllers.kinematics import KinematicsState, LineStyle
from er50_gui.views.widgets import ERROR_COLOUR, StatusText

UNREACHABLE_COLOUR = "#d9d9d9"  # slice points without an in-limit configuration
TEXT_STYLES = {  # tag options of the text, by LineStyle
    LineStyle.HEADING: {"font": ("TkDefaultFont", 9, "bold"), "spacing1": 6},
    LineStyle.BODY: {},
    LineStyle.FORMULA: {"font": ("TkFixedFont", 9), "lmargin2": 24},
    LineStyle.DETAIL: {"font": ("TkFixedFont", 8), "lmargin1": 12, "lmargin2": 24},
    LineStyle.MEANING: {"foreground": "#1b5e20", "lmargin1": 12, "lmargin2": 12},
    LineStyle.NOTE: {"foreground": "#616161"},
}


class KinematicsView:
    def __init__(self, tab, state):
        self.state = state
        self.kinematics = state.kinematics
        bar = ttk.Frame(tab)
        bar.pack(side="bottom", fill="x", pady=(2, 0))
        self.button = ttk.Button(bar, text="Recompute slice", command=self._refresh)
        self.button.pack(side="right")
        self.label = StatusText(bar, lines=3, width_px=330, font=("TkDefaultFont", 8))
        self.label.pack(side="left", fill="x", expand=True)
        panes = ttk.PanedWindow(tab, orient="horizontal")
        panes.pack(fill="both", expand=True)
        text_box = ttk.Frame(panes)
        self.text = tk.Text(text_box, width=26, wrap="word", state="disabled",
                            font=("TkDefaultFont", 8), padx=3)
        scroll = ttk.Scrollbar(text_box, orient="vertical", command=self.text.yview)
        self.text.configure(yscrollcommand=scroll.set)
        scroll.pack(side="right", fill="y")
        self.text.pack(side="left", fill="both", expand=True)
        for style, options in TEXT_STYLES.items():
            self.text.tag_configure(style.value, **options)
        plot_box = ttk.Frame(panes)
        self.figure = Figure(figsize=(3.2, 3.0), dpi=80, layout="constrained")
        self.canvas = FigureCanvasTkAgg(self.figure, master=plot_box)
        self.canvas.get_tk_widget().pack(fill="both", expand=True)
        panes.add(text_box, weight=2)
        panes.add(plot_box, weight=3)
        self._revision = None
        self._lines = None
        self._slice_drawn = None  # the SliceView on the figure
        self._marker_drawn = None  # the Marker on the figure
        self._marker_artist = self._marker_text = None

    def _refresh(self) -> None:
        self.kinematics.refresh()
        self.render()

    def shown(self) -> None:
        self.kinematics.tab_shown()
        self.render(force=True)

    def render(self, force: bool = False) -> None:
        """Text and slice when they change, the marker when the joints move."""
        kinematics = self.kinematics
        if kinematics.revision != self._revision or force:
            self._revision = kinematics.revision
            failed = kinematics.state is KinematicsState.FAILED
            self.label.show(kinematics.message, ERROR_COLOUR if failed else "black")
            self.button.configure(text="Derive again" if failed else "Recompute slice")
            if kinematics.lines is not self._lines or force:
                self._lines = kinematics.lines
                self._render_text()
        if kinematics.slice is not self._slice_drawn or force:
            self._draw_slice()
        marker = kinematics.marker()
        if marker is not self._marker_drawn and self._marker_artist is not None:
            self._marker_drawn = marker
            if marker is None:
                self._marker_artist.set_data([], [])
                self._marker_text.set_text("")
            else:
                self._marker_artist.set_data([marker.x], [marker.y])
                self._marker_text.set_text(f"current: {marker.manipulability:.4f}, "
                                           f"condition number {marker.condition_number:.1f}")
            self.canvas.draw_idle()

    def _render_text(self) -> None:
        kinematics, text = self.kinematics, self.text
        text.configure(state="normal")
        text.delete("1.0", "end")
        if not kinematics.lines:
            text.insert("end", "deriving..." if kinematics.state is KinematicsState.DERIVING
                        else kinematics.message)
        for line in kinematics.lines:
            text.insert("end", line.text + "\n", (line.style.value,))
        text.configure(state="disabled")

    def _draw_slice(self) -> None:
        """The whole figure: the slice as an image with its colour bar, the marker on top."""
        import matplotlib

        view = self.kinematics.slice
        self._slice_drawn, self._marker_drawn = view, None
        figure = self.figure
        figure.clear()
        axes = figure.add_subplot()
        if view is None:
            self._marker_artist = self._marker_text = None
            axes.set_axis_off()
            busy = self.kinematics.state in (KinematicsState.DERIVING, KinematicsState.READY)
            axes.text(0.5, 0.5, "deriving..." if busy else "no slice", ha="center",
                      va="center", transform=axes.transAxes, fontsize=11, color="#616161")
            self.canvas.draw_idle()
            return
        half_x = (view.x[1] - view.x[0]) / 2
        half_y = (view.y[1] - view.y[0]) / 2
        colours = matplotlib.colormaps["viridis"].with_extremes(bad=UNREACHABLE_COLOUR)
        image = axes.imshow(view.values, origin="lower", cmap=colours, interpolation="nearest",
                            extent=(view.x[0] - half_x, view.x[-1] + half_x,
                                    view.y[0] - half_y, view.y[-1] + half_y),
                            aspect="equal" if view.unit == "mm" else "auto")
        bar = figure.colorbar(image, ax=axes, fraction=0.08, pad=0.02)
        bar.set_label(view.value_label, fontsize=7, labelpad=2)
        bar.ax.tick_params(labelsize=7)
        axes.set_xlabel(view.x_label, fontsize=8)
        axes.set_ylabel(view.y_label, fontsize=8)
        axes.tick_params(labelsize=7)
        axes.set_title(view.title, fontsize=8)
        (self._marker_artist,) = axes.plot([], [], linestyle="none", marker="o", markersize=9,
                                           markerfacecolor="none", markeredgecolor="red",
                                           markeredgewidth=2, label="current configuration")
        self._marker_text = axes.text(0.02, 0.02, "", transform=axes.transAxes, fontsize=7,
                                      bbox={"facecolor": "white", "alpha": 0.8,
                                            "edgecolor": "none"})
        self.canvas.draw_idle()
