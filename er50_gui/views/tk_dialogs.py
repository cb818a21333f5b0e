"""Tk's stock dialogs, with STOP alive while they are open.

A stock dialog (a file chooser, a yes/no question) runs its own event loop and grabs the
pointer for itself: every click on the main window is dropped, the STOP button's too (a
MoveJ went on to its end 10 s after STOP was clicked). Here the grab is released as soon as
the dialog shows, and again whenever it takes it back (a sub-dialog): the window's STOP
button, Escape and its tick keep running while the dialog waits for its answer. One dialog
at a time: asking for a second while one is open rings the bell and answers nothing (the
stock dialogs are not re-entrant).
"""

from __future__ import annotations

from tkinter import filedialog, messagebox

# How often the grab is looked for and released while a dialog is open [ms].
RELEASE_EVERY_MS = 20

_open_in: set[str] = set()  # the toplevels that have a dialog open


def ask_open_file(parent, **options) -> str:
    """A file to open ('' when cancelled); ``options`` as filedialog.askopenfilename's."""
    return _stoppable(parent, filedialog.askopenfilename, **options) or ""


def ask_save_file(parent, **options) -> str:
    return _stoppable(parent, filedialog.asksaveasfilename, **options) or ""


def ask_directory(parent, **options) -> str:
    return _stoppable(parent, filedialog.askdirectory, **options) or ""


def ask_yes_no(parent, title: str, question: str) -> bool:
    return bool(_stoppable(parent, messagebox.askyesno, title=title, message=question))


def _stoppable(parent, show, **options):
    toplevel = parent.winfo_toplevel()
    key = str(toplevel)
    if key in _open_in:
        toplevel.bell()
        return None
    _open_in.add(key)
    pending: list = []
    pending.append(toplevel.after(RELEASE_EVERY_MS, _release, toplevel, pending))
    try:
        return show(parent=toplevel, **options)
    finally:
        _open_in.discard(key)
        toplevel.after_cancel(pending[0])


def _release(toplevel, pending: list) -> None:
    grabbed = toplevel.tk.call("grab", "current")
    if grabbed:
        toplevel.tk.call("grab", "release", grabbed)
    pending[0] = toplevel.after(RELEASE_EVERY_MS, _release, toplevel, pending)
