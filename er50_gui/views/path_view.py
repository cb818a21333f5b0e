"""The path panel: open, check, replay, pause, resume (regaining the path), stop, export.

Draws only; :class:`~er50_gui.controllers.path.PathController` decides. The
status text has a fixed size, so the step generator below it never moves.
File dialogs start in the operator's home folder, then in the last folder used.
"""

from __future__ import annotations

from pathlib import Path
from tkinter import ttk

from er50_gui.controllers.path import step_fields
from er50_gui.views import tk_dialogs
from er50_gui.views.widgets import StatusText

STATUS_WIDTH_PX = 360


class PathView:
    def __init__(self, parent, state, folders, sync):
        self.state = state
        self.folders = folders  # the window's last-used folders, by purpose
        path = state.path

        def synced(command):  # the settings as the screen shows them, then the command
            return lambda: (sync(), command())

        row = ttk.Frame(parent)
        row.pack(fill="x")
        ttk.Button(row, text="Open CSV...", command=self._open).pack(side="left")
        ttk.Button(row, text="Check", command=synced(path.check)).pack(side="left", padx=2)
        ttk.Button(row, text="Export...", command=self._export).pack(side="left", padx=2)
        row = ttk.Frame(parent)
        row.pack(fill="x", pady=2)
        for text, command in (("Replay", path.replay), ("Pause", path.pause),
                              ("Resume", path.resume), ("Stop", state.stop)):
            ttk.Button(row, text=text, command=synced(command), width=7).pack(side="left",
                                                                              padx=1)
        self.progress = ttk.Progressbar(parent, maximum=1.0, length=300)
        self.progress.pack(fill="x", pady=2)
        self.label = StatusText(parent, lines=4, width_px=STATUS_WIDTH_PX)
        self.label.pack(fill="x")
        self.step_box = ttk.LabelFrame(parent, text="Step generator (leg)", padding=2)
        self._step_entries = None

    def robot_changed(self) -> None:
        if self.state.runner.model.position_only:
            if self._step_entries is None:
                self._build_steps()
            self.step_box.pack(fill="x", pady=(4, 0))
        else:
            self.step_box.pack_forget()

    def _build_steps(self) -> None:
        self._step_entries = {}
        for column, field in enumerate(step_fields()):
            ttk.Label(self.step_box, text=field.label).grid(row=0, column=column)
            entry = ttk.Entry(self.step_box, width=7)
            entry.insert(0, field.default)
            entry.grid(row=1, column=column, padx=2)
            self._step_entries[field.key] = entry
        ttk.Button(self.step_box, text="Generate", command=self._generate).grid(
            row=1, column=len(self._step_entries), padx=2)

    def _generate(self) -> None:
        self.state.path.generate_steps({k: e.get() for k, e in self._step_entries.items()})

    def _open(self) -> None:
        path = tk_dialogs.ask_open_file(self.label, title="Path file",
                                        initialdir=self.folders.get("path"),
                                        filetypes=[("Path CSV", "*.csv"), ("All files", "*")])
        if path:
            self.folders["path"] = str(Path(path).parent)
            self.state.path.open_csv(path)

    def _export(self) -> None:
        path = tk_dialogs.ask_save_file(self.label,
                                        title="Export trajectory (CSV; the plot beside it)",
                                        initialdir=self.folders.get("export"),
                                        defaultextension=".csv",
                                        filetypes=[("Trajectory CSV", "*.csv")])
        if path:
            self.folders["export"] = str(Path(path).parent)
            self.state.path.export(path, Path(path).with_suffix(".png"))

    def render(self) -> None:
        path = self.state.path
        if not path.waypoints:
            text = "No path loaded."
        else:
            text = (f"{path.source}: {len(path.waypoints)} waypoints, "
                    f"{int((~path.reachable).sum())} unreachable; {path.state.value}. "
                    f"{path.check_message}")
        self.label.show(text)
        self.progress.configure(value=path.progress())
