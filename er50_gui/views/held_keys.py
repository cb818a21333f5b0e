"""Keys held down as a pendant's buttons are: a press starts, the real release ends.

X repeats a held key as release-press pairs with one timestamp: such a release is
recognised when its press follows within :data:`AUTOREPEAT_WINDOW_MS` and is not passed
on, so a held key is one press and one release (a real release is passed on that much
later). One key at a time per :class:`HeldKey`: its release ends what its press began.
"""

from __future__ import annotations

from collections.abc import Callable

# X sends a held key's auto-repeat as a release and a press with one timestamp, read from
# the server one after the other; a release not followed by its press this soon is real.
AUTOREPEAT_WINDOW_MS = 15


class HeldKey:
    """``match(event)`` gives a payload for the keys this one serves (None: not one of
    them); ``on_press(payload)`` and ``on_release(payload)`` hear the held key."""

    def __init__(self, toplevel, match: Callable[[object], object | None],
                 on_press: Callable[[object], None], on_release: Callable[[object], None]):
        self._toplevel = toplevel
        self._match, self._on_press, self._on_release = match, on_press, on_release
        self._held = None  # (keysym, payload) of the key held
        self._released_at = None  # X time of the last release not yet passed on
        toplevel.bind_all("<KeyPress>", self._key_press, add="+")
        toplevel.bind_all("<KeyRelease>", self._key_release, add="+")

    @property
    def held(self) -> bool:
        return self._held is not None

    def _key_press(self, event) -> None:
        found = self._match(event)
        if found is None:
            return
        if self._held is not None:
            if event.keysym == self._held[0] and event.time == self._released_at:
                self._released_at = None  # X's auto-repeat: still held
                return
            if self._released_at is None:
                return  # one key at a time: its release ends what it began
            # Its release came (with another time: a real one) and its timer has not run
            # yet (a busy event loop): that release first, then this press, never lost.
            held, self._held, self._released_at = self._held, None, None
            self._on_release(held[1])
        self._held = (event.keysym, found)
        self._on_press(found)

    def _key_release(self, event) -> None:
        # By the key alone: Ctrl or Shift may come up first, the press is still this key's.
        if self._held is None or event.keysym != self._held[0]:
            return
        self._released_at = event.time
        self._toplevel.after(AUTOREPEAT_WINDOW_MS, self._released, self._held, event.time)

    def _released(self, held, time) -> None:
        if self._held != held or self._released_at != time:
            return  # a press with the same time followed: auto-repeat
        self._released_at = self._held = None
        self._on_release(held[1])

    def focus_lost(self) -> None:
        """The window lost the keyboard: a held key's release would never arrive."""
        if self._held is not None:
            held, self._held, self._released_at = self._held, None, None
            self._on_release(held[1])
