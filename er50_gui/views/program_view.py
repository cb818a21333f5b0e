"""The Program tab: the listing with the current line, Check, Run, Step, Pause, Resume, Stop,
a start line, the inputs, and the pendant edits (touch-up, insert a point, delete a line).

Draws only; :class:`~er50_gui.controllers.program.ProgramController` decides. Clicking a
line of the listing makes it the current line (the one the edits act on).
"""

from __future__ import annotations

import tkinter as tk
from pathlib import Path
from tkinter import ttk

from er50_gui.controllers.operator_log import Level
from er50_gui.views import tk_dialogs
from er50_gui.views.widgets import StatusText

STATUS_WIDTH_PX = 360
LISTING_LINES = 10
CURRENT_COLOUR = "#ffe08a"


class ProgramView:
    def __init__(self, parent, state, folders):
        self.state = state
        self.folders = folders
        program = state.program
        row = ttk.Frame(parent)
        row.pack(fill="x")
        ttk.Button(row, text="Open...", command=self._open).pack(side="left")
        ttk.Button(row, text="Check", command=program.check).pack(side="left", padx=2)
        ttk.Label(row, text="from line").pack(side="left", padx=(6, 1))
        self.from_line = ttk.Entry(row, width=5)
        self.from_line.pack(side="left")
        row = ttk.Frame(parent)
        row.pack(fill="x", pady=2)
        for text, command in (("Run", self._run), ("Step", self._step),
                              ("Pause", program.pause), ("Resume", program.resume),
                              ("Stop", state.stop)):
            ttk.Button(row, text=text, command=command, width=7).pack(side="left", padx=1)
        box = ttk.Frame(parent)
        box.pack(fill="both", expand=True)
        self.listing = tk.Listbox(box, height=LISTING_LINES, font=("TkFixedFont", 9),
                                  activestyle="none", exportselection=False)
        scroll = ttk.Scrollbar(box, orient="vertical", command=self.listing.yview)
        self.listing.configure(yscrollcommand=scroll.set)
        self.listing.pack(side="left", fill="both", expand=True)
        scroll.pack(side="left", fill="y")
        self.listing.bind("<<ListboxSelect>>", self._select)
        row = ttk.Frame(parent)
        row.pack(fill="x", pady=2)
        for text, command in (("Touch up", self._touch_up), ("Insert point",
                              program.insert_point), ("Delete line", program.delete_line),
                              ("Undo edit", program.undo_edit)):
            ttk.Button(row, text=text, command=command).pack(side="left", padx=1)
        row = ttk.Frame(parent)
        row.pack(fill="x", pady=2)
        ttk.Label(row, text="input").pack(side="left")
        self.input_name = ttk.Entry(row, width=12)
        self.input_name.pack(side="left", padx=2)
        ttk.Button(row, text="= 1", width=4,
                   command=lambda: program.set_input(self.input_name.get().strip(), 1)).pack(
            side="left")
        ttk.Button(row, text="= 0", width=4,
                   command=lambda: program.set_input(self.input_name.get().strip(), 0)).pack(
            side="left", padx=1)
        self.label = StatusText(parent, lines=3, width_px=STATUS_WIDTH_PX)
        self.label.pack(fill="x")
        self._shown = (-1, None)

    def _touch_up(self) -> None:
        """Touch-up asks first, saying how far the point moves."""
        confirmation = self.state.program.touch_up()
        if confirmation is not None and tk_dialogs.ask_yes_no(self.label, "Touch up",
                                                              confirmation.question):
            confirmation.confirm()

    def _open(self) -> None:
        path = tk_dialogs.ask_open_file(self.label, title="Weld program",
                                             initialdir=self.folders.get("program",
                                                                         self.folders.get("path")),
                                             filetypes=[("Weld program", "*.weld"),
                                                        ("All files", "*")])
        if path:
            self.folders["program"] = str(Path(path).parent)
            self.state.program.open(path)

    def _start_line(self) -> bool:
        text = self.from_line.get().strip()
        program = self.state.program
        if not text:
            program.from_line = None
            return True
        if not text.isdigit() or int(text) < 1:
            self.state.log.say(Level.ERROR, f"From line {text!r}: allowed a line number from 1.")
            return False
        program.from_line = int(text)
        return True

    def _run(self) -> None:
        if self._start_line():
            self.state.program.run()

    def _step(self) -> None:
        if self._start_line():
            self.state.program.step()

    def _select(self, _event=None) -> None:
        chosen = self.listing.curselection()
        if chosen:
            self.state.program.choose_line(int(chosen[0]) + 1)

    def render(self) -> None:
        program = self.state.program
        self.label.show(program.summary())
        key = (program.revision, program.current_line)
        if key == self._shown:
            return
        if self._shown[0] != program.revision or self.listing.size() != len(program.listing):
            self.listing.delete(0, "end")
            for number, text in enumerate(program.listing, start=1):
                self.listing.insert("end", f"{number:4d}  {text}")
        for index in range(self.listing.size()):
            self.listing.itemconfigure(index, background="")
        line = program.current_line
        if line is not None and 1 <= line <= self.listing.size():
            self.listing.itemconfigure(line - 1, background=CURRENT_COLOUR)
            self.listing.see(line - 1)
        self._shown = key
