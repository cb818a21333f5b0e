"""The IK solutions table: every solution, numbered from 1, the selected one highlighted.

Columns carry the robot file's joint names; the table scrolls both ways, and
the selected row's whole note and configuration are written out below it.
"""

from __future__ import annotations

from tkinter import ttk

from er50_gui.views.widgets import WARNING_COLOUR, StatusText

VISIBLE_ROWS = 8  # the ER50 has at most 8 solutions within one turn of each joint
JOINT_COLUMN_PX = 66
TEXT_WIDTH_PX = 620


_NEW_ROBOT = object()  # shown before the first render for a robot: not any view, not None


class SolutionsView:
    def __init__(self, parent, state):
        self.state = state
        box = ttk.LabelFrame(parent, text="IK solutions: joints [deg]; the nearest valid one "
                             "is selected", padding=4)
        box.grid(row=0, column=0, sticky="ew")
        box.columnconfigure(0, weight=1)
        self.table = ttk.Treeview(box, height=VISIBLE_ROWS, show="headings",
                                  selectmode="browse")
        self.table.grid(row=0, column=0, sticky="ew")
        vertical = ttk.Scrollbar(box, orient="vertical", command=self.table.yview)
        vertical.grid(row=0, column=1, sticky="ns")
        horizontal = ttk.Scrollbar(box, orient="horizontal", command=self.table.xview)
        horizontal.grid(row=1, column=0, sticky="ew")
        self.table.configure(yscrollcommand=vertical.set, xscrollcommand=horizontal.set)
        self.table.tag_configure("blocked", foreground="#888888")
        self.table.bind("<<TreeviewSelect>>", self._selected)
        self.solve_label = StatusText(box, lines=1, width_px=TEXT_WIDTH_PX)
        self.solve_label.grid(row=2, column=0, columnspan=2, sticky="ew")
        self.selection_label = StatusText(box, lines=2, width_px=TEXT_WIDTH_PX)
        self.selection_label.grid(row=3, column=0, columnspan=2, sticky="ew")
        self._shown_view = None

    def robot_changed(self) -> None:
        model = self.state.runner.model
        columns = ["#", *model.joint_names, "limits", "dist. [s]", "configuration"]
        self.table.configure(columns=columns)
        widths = [32] + [JOINT_COLUMN_PX] * model.n + [150, 72, 170]
        for column, width in zip(columns, widths, strict=True):
            self.table.heading(column, text=column)
            self.table.column(column, width=width, minwidth=width,
                              anchor="e" if column in model.joint_names else "w",
                              stretch=column == "configuration")
        self._shown_view = _NEW_ROBOT  # the next render clears the old robot's rows

    def _selected(self, _event) -> None:
        chosen = self.table.selection()
        target = self.state.target
        if chosen and target.selected != int(chosen[0]):
            target.select(int(chosen[0]))

    def render(self) -> None:
        target = self.state.target
        view = target.view
        if view is not self._shown_view:
            self._shown_view = view
            self.table.delete(*self.table.get_children())
            if view is None:
                self.solve_label.show("Type a target and press Solve.")
            else:
                for row in view.rows:
                    values = ([row.number] + [f"{v:.3f}" for v in row.joints_deg]
                              + [row.note, f"{row.distance_s:.3f}", row.configuration])
                    self.table.insert("", "end", iid=str(row.index), values=values,
                                      tags=() if row.valid else ("blocked",))
                stale = "" if target.shows_solved() else " The form has changed since."
                self.solve_label.show(f"{view.message} ({len(view.rows)} solutions, solved in "
                                      f"{view.elapsed_s * 1000:.1f} ms).{stale}")
        if view is not None and not target.shows_solved():
            self.solve_label.show(f"{view.message} The form has changed since: Solve again "
                                  "(Move with MoveJ solves and asks again).", WARNING_COLOUR)
        iid = None if target.selected is None else str(target.selected)
        if iid is not None and self.table.exists(iid) and self.table.selection() != (iid,):
            self.table.selection_set(iid)
            self.table.see(iid)
        self._render_selection()

    def _render_selection(self) -> None:
        target = self.state.target
        info = target.selection_info()
        if info is None:
            self.selection_label.show("")
            return
        row = target.view.rows[info.index]
        text = (f"Selected {row.number} ({row.configuration}; {row.note}): manipulability "
                f"{info.manipulability:.4f}, condition number {info.condition_number:.1f}"
                + ("" if info.valid else "; blocked, cannot move there"))
        if info.warning:
            text += f"\nWARNING: {info.warning}"
        self.selection_label.show(text, WARNING_COLOUR if info.warning or not info.valid
                                  else "black")
