"""The cyclic garbage collector paused while a program is parsed, resolved and planned.

A 10,000-instruction program makes some 100,000 long-lived objects (instructions, moves,
pieces, blends) in a second, and each time enough of them have survived, the collector
walks every tracked object of the process (the libraries' too, some 250,000): a
quarter to a third of a second of the 10,000-instruction bench, finding no garbage (the
planner's arrays are not tracked, its records hold no cycles). Paused, the same work
runs without those walks; the collector runs again as usual once the outermost pause
ends. (An output's child process pauses it while it streams for the same reason:
``outputs/process_child.py``.)

Pauses nest and may come from several threads (the window plans in a worker): the
collector is paused while any is open and restored as the first found it.
"""

from __future__ import annotations

import functools
import gc
import threading
from contextlib import contextmanager

_lock = threading.Lock()
_open = 0  # pauses open now, in every thread
_was_enabled = False  # the collector's state when the first of them opened


@contextmanager
def paused():
    """The collector off inside (its state restored when the last open pause closes)."""
    global _open, _was_enabled
    with _lock:
        if _open == 0:
            _was_enabled = gc.isenabled()
            gc.disable()
        _open += 1
    try:
        yield
    finally:
        with _lock:
            _open -= 1
            if _open == 0 and _was_enabled:
                gc.enable()


def without_collection(function):
    """``function`` run inside :func:`paused`."""
    @functools.wraps(function)
    def run(*args, **kwargs):
        with paused():
            return function(*args, **kwargs)
    return run
