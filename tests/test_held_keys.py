"""Held keys as a pendant's buttons (er50_gui/views/held_keys.py), display-free: X's
auto-repeat is one press, and a quick tap is never lost to a busy event loop."""

from __future__ import annotations

from types import SimpleNamespace

from er50_gui.views.held_keys import HeldKey


class FakeToplevel:
    """Records the bindings and the timers; the test runs the timers when it chooses (a busy
    Tk loop runs them late)."""

    def __init__(self):
        self.bindings, self.timers = {}, []

    def bind_all(self, sequence, callback, add=None):
        self.bindings[sequence] = callback

    def after(self, ms, callback, *args):
        self.timers.append((callback, args))

    def run_timers(self):
        timers, self.timers = self.timers, []
        for callback, args in timers:
            callback(*args)


def _keys():
    top, heard = FakeToplevel(), []
    HeldKey(top, lambda e: e.keysym if e.keysym.startswith("F") else None,
            lambda key: heard.append(("press", key)), lambda key: heard.append(("release", key)))

    def press(time, keysym="F1"):
        top.bindings["<KeyPress>"](SimpleNamespace(keysym=keysym, time=time))

    def release(time, keysym="F1"):
        top.bindings["<KeyRelease>"](SimpleNamespace(keysym=keysym, time=time))
    return top, heard, press, release


def test_auto_repeat_is_one_press_and_the_real_release_ends_it():
    top, heard, press, release = _keys()
    press(0)
    for t in (500, 533, 566):  # X repeats: a release and a press with one time
        release(t)
        press(t)
    top.run_timers()
    assert heard == [("press", "F1")]
    release(600)
    top.run_timers()
    assert heard == [("press", "F1"), ("release", "F1")]


def test_a_tap_while_the_last_tap_s_release_waits_for_its_timer_is_not_lost():
    """Seen: five quick taps moved four steps under load: the next press came before the
    release's 15 ms timer ran and was dropped as 'another key held'."""
    top, heard, press, release = _keys()
    for t in (0, 100, 200, 300, 400):  # each tap's release timer runs late: after the next
        press(t)
        release(t + 20)
    top.run_timers()
    assert heard == [("press", "F1"), ("release", "F1")] * 5
