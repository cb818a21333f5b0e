"""The monitor's state: the latest controller state, and a one-message slot per viewer.

A controller's datagram is merged into the latest state (a new session, a
restarted controller, starts it afresh) and offered to every viewer. A
viewer holds at most one message not yet sent: a slow viewer skips to the
newest one, so no viewer can make the monitor's memory grow or hold up the
others.
"""

from __future__ import annotations

import asyncio
import json
import time

MAX_VIEWERS = 64


class Viewer:
    def __init__(self):
        self.pending: str | None = None
        self.ready = asyncio.Event()
        self.skipped = 0

    def offer(self, text: str) -> None:
        if self.pending is not None:
            self.skipped += 1
        self.pending = text
        self.ready.set()

    async def next(self) -> str:
        await self.ready.wait()
        self.ready.clear()
        text, self.pending = self.pending, None
        return text


class Hub:
    def __init__(self, clock=time.monotonic):
        self.latest: dict = {}
        self.received = 0
        self.invalid = 0
        self.received_at: float | None = None
        self.viewers: set[Viewer] = set()
        self._clock = clock

    def take(self, data: bytes) -> None:
        """One datagram from the controller: merged and offered to every viewer."""
        try:
            message = json.loads(data)
        except ValueError:
            self.invalid += 1
            return
        if not isinstance(message, dict):
            self.invalid += 1
            return
        if message.get("session") != self.latest.get("session"):
            self.latest = {}
        self.latest.update(message)
        self.received += 1
        self.received_at = self._clock()
        text = data.decode()
        for viewer in self.viewers:
            viewer.offer(text)

    def full_state(self) -> str | None:
        return json.dumps(self.latest, separators=(",", ":")) if self.latest else None

    def full(self) -> bool:
        return len(self.viewers) >= MAX_VIEWERS

    def join(self) -> Viewer | None:
        """A new viewer, offered the whole latest state; None when there are too many."""
        if self.full():
            return None
        viewer = Viewer()
        full = self.full_state()
        if full is not None:
            viewer.offer(full)
        self.viewers.add(viewer)
        return viewer

    def leave(self, viewer: Viewer) -> None:
        self.viewers.discard(viewer)
