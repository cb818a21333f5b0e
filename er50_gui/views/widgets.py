"""Small Tk pieces every panel uses: a scrollable column, tooltips, fixed-size labels, fields.

Geometry never follows the text: labels that change have a fixed width and
wrap (or are cut and carry the whole text in a tooltip), so a longer message
never moves the controls around it.
"""

from __future__ import annotations

import tkinter as tk
from tkinter import ttk

ERROR_COLOUR = "#b00020"
WARNING_COLOUR = "#a05a00"
DETAIL_COLOUR = "#6d6d6d"
SMALL_FONT = ("TkDefaultFont", 8)
FIXED_FONT = ("TkFixedFont", 9)
TOOLTIP_DELAY_MS = 500


class ScrollableColumn(ttk.Frame):
    """A vertical column that scrolls when the window is shorter than its content.

    Put children in :attr:`inner`. The mouse wheel scrolls it while the
    pointer is over it; :meth:`show` scrolls a child into view.
    """

    def __init__(self, parent, width: int):
        super().__init__(parent)
        self.canvas = tk.Canvas(self, width=width, highlightthickness=0, borderwidth=0)
        self.scrollbar = ttk.Scrollbar(self, orient="vertical", command=self.canvas.yview)
        self.canvas.configure(yscrollcommand=self.scrollbar.set)
        self.canvas.grid(row=0, column=0, sticky="nsew")
        self.scrollbar.grid(row=0, column=1, sticky="ns")
        self.rowconfigure(0, weight=1)
        self.columnconfigure(0, weight=1)
        self.inner = ttk.Frame(self.canvas)
        self._window = self.canvas.create_window(0, 0, window=self.inner, anchor="nw")
        self.inner.bind("<Configure>", lambda _e: self._resized())
        self.canvas.bind("<Configure>", lambda e: self.canvas.itemconfigure(
            self._window, width=e.width))
        for sequence in ("<Button-4>", "<Button-5>", "<MouseWheel>"):
            self.bind_all(sequence, self._wheel, add="+")

    def _resized(self) -> None:
        self.canvas.configure(scrollregion=self.canvas.bbox("all"))

    def _wheel(self, event) -> None:
        widget = self.winfo_containing(event.x_root, event.y_root)
        if widget is None or not str(widget).startswith(str(self)):
            return
        step = -1 if getattr(event, "num", 0) == 4 or getattr(event, "delta", 0) > 0 else 1
        self.canvas.yview_scroll(step, "units")

    def show(self, widget) -> None:
        """Scroll so that ``widget`` (a descendant of :attr:`inner`) is in view."""
        self.update_idletasks()
        total = max(self.inner.winfo_height(), 1)
        top = widget.winfo_rooty() - self.inner.winfo_rooty()
        visible = self.canvas.winfo_height()
        if top < self.canvas.canvasy(0) or top + widget.winfo_height() > \
                self.canvas.canvasy(0) + visible:
            self.canvas.yview_moveto(max(top - 8, 0) / total)
        self.update_idletasks()


class Tooltip:
    """The whole text of a widget, shown after the pointer rests on it."""

    def __init__(self, widget, text: str = ""):
        self.widget = widget
        self.text = text
        self._after = None
        self._tip = None
        widget.bind("<Enter>", self._schedule, add="+")
        widget.bind("<Leave>", self._hide, add="+")
        widget.bind("<ButtonPress>", self._hide, add="+")

    def _schedule(self, _event=None) -> None:
        self._cancel()
        self._after = self.widget.after(TOOLTIP_DELAY_MS, self._show)

    def _cancel(self) -> None:
        if self._after is not None:
            self.widget.after_cancel(self._after)
            self._after = None

    def _show(self) -> None:
        self._after = None
        if not self.text or self._tip is not None:
            return
        # Beside the pointer, never under it: where focus follows the pointer (no window
        # manager), a tip under it would take the keyboard from the window.
        x = self.widget.winfo_pointerx() + 16
        y = self.widget.winfo_pointery() + 20
        self._tip = tip = tk.Toplevel(self.widget)
        tip.wm_overrideredirect(True)
        tip.wm_geometry(f"+{x}+{y}")
        tk.Label(tip, text=self.text, justify="left", background="#ffffe0", relief="solid",
                 borderwidth=1, wraplength=420, font=SMALL_FONT).pack()

    def _hide(self, _event=None) -> None:
        self._cancel()
        if self._tip is not None:
            self._tip.destroy()
            self._tip = None


class StatusText(tk.Label):
    """A label of fixed size for a changing text: it wraps within its lines, the rest is cut
    and the whole text is in its tooltip."""

    def __init__(self, parent, lines: int, width_px: int, **options):
        options.setdefault("anchor", "nw")
        options.setdefault("justify", "left")
        super().__init__(parent, height=lines, wraplength=width_px, **options)
        self.tooltip = Tooltip(self)
        self._shown = None

    def show(self, text: str, colour: str = "black") -> None:
        if self._shown == (text, colour):
            return
        self._shown = (text, colour)
        self.configure(text=text, fg=colour)
        self.tooltip.text = text


class FieldRow:
    """A labelled entry marked red while its text is not valid.

    The reason is written beside the entry (``reason_beside``) or, where space
    is short, shown in the entry's tooltip; the status line names it too.
    """

    def __init__(self, parent, row: int, label: str, width: int = 10, on_change=None,
                 label_width: int = 14, column: int = 0, reason_beside: bool = True):
        self.label = ttk.Label(parent, text=label, width=label_width)
        self.entry = ttk.Entry(parent, width=width)
        self.label.grid(row=row, column=column, sticky="w", padx=2)
        self.entry.grid(row=row, column=column + 1, sticky="w", padx=2, pady=1)
        self.error = None
        if reason_beside:
            self.error = tk.Label(parent, text="", fg=ERROR_COLOUR, anchor="w", justify="left",
                                  font=SMALL_FONT, wraplength=190, width=32)
            self.error.grid(row=row, column=column + 2, sticky="w")
        self.tooltip = Tooltip(self.entry if self.error is None else self.error)
        self.reason = ""
        if on_change is not None:
            self.entry.bind("<KeyRelease>", lambda _e: on_change(self.entry.get()), add="+")
            self.entry.bind("<<Paste>>", lambda _e: self.entry.after_idle(
                lambda: on_change(self.entry.get())), add="+")

    @property
    def widgets(self):
        return (self.label, self.entry) + (() if self.error is None else (self.error,))

    def set_text(self, text: str) -> None:
        if self.entry.get() != text:
            self.entry.delete(0, "end")
            self.entry.insert(0, text)

    def mark(self, reason: str) -> None:
        """Show the field's reason (empty: valid); the entry turns red while marked."""
        if reason == self.reason:
            return
        self.reason = reason
        if self.error is not None:
            self.error.configure(text=reason)
        self.tooltip.text = reason
        self.entry.configure(style="Marked.TEntry" if reason else "TEntry")


def configure_styles(root) -> None:
    style = ttk.Style(root)
    style.theme_use("clam")
    style.configure("Treeview", font=("TkDefaultFont", 9), rowheight=18)
    style.configure("Marked.TEntry", fieldbackground="#fde7ea", foreground=ERROR_COLOUR)
    style.map("Treeview", background=[("selected", "#1565c0")],
              foreground=[("selected", "white")])
    style.configure("Stop.TButton", font=("TkDefaultFont", 11, "bold"), foreground="white",
                    background="#c62828")
    style.map("Stop.TButton", background=[("active", "#e53935")])
