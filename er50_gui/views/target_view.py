"""The target panel: the XYZ(+RPY) form, Solve and Move with their settings (draws only).

The fields and their labels come from :class:`~er50_gui.controllers.target.TargetController`
(the robot's own fields) and :mod:`~er50_gui.controllers.settings`; every
keystroke goes to the controller, and the marks shown are the controller's,
computed from the texts as they are.
"""

from __future__ import annotations

import tkinter as tk
from tkinter import ttk

from er50_gui.controllers.settings import MOVE_FIELDS
from er50_gui.controllers.target import MoveMode
from er50_gui.views.widgets import FieldRow


class TargetView:
    def __init__(self, parent, state, on_solve, on_move, on_use_current):
        self.state = state
        self.box = ttk.LabelFrame(parent, text="Target: TCP in the base frame", padding=4)
        self.box.pack(fill="x")
        self._fields_frame = None
        self.rows: dict[str, FieldRow] = {}
        buttons = ttk.Frame(self.box)
        buttons.pack(side="bottom", fill="x", pady=(4, 0))
        self.use_button = ttk.Button(buttons, text="Use current pose", underline=0,
                                     command=on_use_current)
        self.use_button.pack(side="left")
        self.solve_button = ttk.Button(buttons, text="Solve", underline=0, command=on_solve)
        self.solve_button.pack(side="left", padx=6)

        move = ttk.LabelFrame(parent, text="Move", padding=4)
        move.pack(fill="x", pady=(6, 0))
        self.move_box = move
        self.mode_var = tk.StringVar(value=state.target.mode.value)
        modes = ttk.Frame(move)
        modes.grid(row=0, column=0, columnspan=3, sticky="w")
        for mode in MoveMode:
            ttk.Radiobutton(modes, text=mode.value, value=mode.value, variable=self.mode_var,
                            command=lambda: state.target.set_mode(MoveMode(self.mode_var.get()))
                            ).pack(side="left", padx=(0, 12))
        self.move_button = ttk.Button(modes, text="Move", underline=0, command=on_move)
        self.move_button.pack(side="left", padx=(12, 0))
        self.setting_rows = {}
        for row, field in enumerate(MOVE_FIELDS, start=1):
            self.setting_rows[field.key] = self._setting_row(move, row, field)

    def _setting_row(self, parent, row, field) -> FieldRow:
        settings = self.state.settings
        widget = FieldRow(parent, row, field.label, width=8, label_width=17,
                          on_change=lambda text, k=field.key: settings.set_text(k, text))
        widget.set_text(settings.texts[field.key])
        return widget

    def robot_changed(self) -> None:
        """The new robot's fields, built beside the old ones and swapped in at once."""
        target = self.state.target
        frame = ttk.Frame(self.box)
        rows = {}
        for row, field in enumerate(target.fields):
            rows[field.key] = FieldRow(frame, row, field.label, width=12, label_width=11,
                                       on_change=lambda text, k=field.key:
                                       target.set_text(k, text))
            rows[field.key].entry.bind("<Return>", lambda _e: self.solve_button.invoke())
        frame.pack(side="top", fill="x")
        if self._fields_frame is not None:
            self._fields_frame.destroy()
        self._fields_frame, self.rows = frame, rows
        self.fill()

    def fill(self) -> None:
        """The form shows the controller's texts (a robot change, Use current pose)."""
        for key, row in self.rows.items():
            row.set_text(self.state.target.texts.get(key, ""))

    def sync(self) -> None:
        """Every entry's text to its controller (typing, pasting, xdotool)."""
        target, settings = self.state.target, self.state.settings
        for key, row in self.rows.items():
            target.set_text(key, row.entry.get())
        for key, row in self.setting_rows.items():
            settings.set_text(key, row.entry.get())

    def render(self) -> None:
        errors = self.state.target.errors
        for key, row in self.rows.items():
            row.mark(errors.get(key, ""))
        errors = self.state.settings.errors
        for key, row in self.setting_rows.items():
            row.mark(errors.get(key, ""))
        self.mode_var.set(self.state.target.mode.value)

    def focus_first(self) -> None:
        if "x" in self.rows:
            self.rows["x"].entry.focus_set()
            self.rows["x"].entry.select_range(0, "end")
