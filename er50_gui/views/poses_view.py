"""The named poses panel: the list, save, go to, rename, delete with undo (draws only).

Saving over a name that exists and deleting ask first (the controller's
:class:`~er50_gui.controllers.poses.Confirmation`); :meth:`PosesView.ask`
puts the question, so a test can answer it without a dialog.
"""

from __future__ import annotations

import tkinter as tk
from tkinter import ttk

from er50_gui.controllers.poses import Confirmation
from er50_gui.views import tk_dialogs


class PosesView:
    def __init__(self, parent, state):
        self.state = state
        self.list = tk.Listbox(parent, height=8, exportselection=False,
                               selectbackground="#1565c0", selectforeground="white",
                               activestyle="none")
        self.list.grid(row=0, column=0, rowspan=6, sticky="nsew")
        parent.columnconfigure(0, weight=1)
        self.name = ttk.Entry(parent, width=18)
        self.name.grid(row=0, column=1, sticky="ew", padx=4)
        actions = (("Save current as name", self._save), ("Go to", self._go_to),
                   ("Rename to name", self._rename), ("Delete...", self._delete),
                   ("Undo delete", self._undo))
        self.buttons = {}
        for row, (text, command) in enumerate(actions, start=1):
            button = ttk.Button(parent, text=text, command=command)
            button.grid(row=row, column=1, sticky="ew", padx=4, pady=1)
            self.buttons[text] = button
        self._rendered = None

    def ask(self, confirmation: Confirmation) -> bool:
        """Put the question; True when the operator said yes (and it was done)."""
        if not tk_dialogs.ask_yes_no(self.list, "Named poses", confirmation.question):
            return False
        return confirmation.confirm()

    def _choice(self) -> str | None:
        chosen = self.list.curselection()
        if not chosen:
            from er50_gui.controllers.operator_log import Level

            self.state.log.say(Level.ERROR, "Choose a pose in the list first.")
            return None
        return self.list.get(chosen[0])

    def _save(self) -> None:
        result = self.state.poses.save(self.name.get())
        if isinstance(result, Confirmation):
            self.ask(result)

    def _go_to(self) -> None:
        name = self._choice()
        if name is not None:
            self.state.poses.go_to(name)

    def _rename(self) -> None:
        name = self._choice()
        if name is not None:
            self.state.poses.rename(name, self.name.get())

    def _delete(self) -> None:
        name = self._choice()
        if name is not None:
            self.ask(self.state.poses.delete(name))

    def _undo(self) -> None:
        self.state.poses.undo_delete()

    def render(self, force: bool = False) -> None:
        """The list, read from the store when it (or the robot) changed."""
        poses = self.state.poses
        key = (poses.revision, id(self.state.runner.model))
        if key == self._rendered and not force:
            return
        self._rendered = key
        chosen = self.list.curselection()
        selected = self.list.get(chosen[0]) if chosen else None
        names = poses.names()
        self.list.delete(0, "end")
        for name in names:
            self.list.insert("end", name)
        if selected in names:
            self.list.selection_set(names.index(selected))
        self.buttons["Undo delete"].state(["!disabled"] if poses.deleted else ["disabled"])
