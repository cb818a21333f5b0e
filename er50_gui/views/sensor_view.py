"""The Sensor tab: every reading source's tables (touches found, shifts applied, ...).

Draws only; :class:`~er50_gui.controllers.sensors.SensorController` decides what is
shown. The tables are rebuilt when the sources' readings change (their key), and
their layout when a section's title or columns do, so a new source needs nothing here.
"""

from __future__ import annotations

from tkinter import ttk

COLUMN_WIDTH_PX = 66
CHARACTER_PX = 7  # about one character of the headings' font
ROWS_SHOWN = 4


class SensorView:
    def __init__(self, parent, state):
        self.state = state
        self.frame = ttk.Frame(parent)
        self.frame.pack(fill="both", expand=True)
        self.tables: dict[str, ttk.Treeview] = {}  # by section title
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

    def _build(self, sections) -> None:
        for child in self.frame.winfo_children():
            child.destroy()
        self.tables = {}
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
