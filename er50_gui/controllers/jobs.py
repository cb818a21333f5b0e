"""Long work off the event loop: one worker thread at a time, results through a queue.

The window never waits: it calls :meth:`JobRunner.drain` from a periodic
``after()`` tick, which takes whatever the worker has posted with
``get_nowait()``. A job is a function ``work(post)`` run in a thread; ``post``
puts an event (any object) on the queue. An exception that escapes a job is
posted as a :class:`JobFailed` event instead of reaching the window.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JobDone:
    name: str


@dataclass(frozen=True)
class JobFailed:
    name: str
    error: BaseException


class JobRunner:
    def __init__(self):
        self._events: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._name: str | None = None
        self._running = False  # started, and its JobDone or JobFailed not drained yet

    @property
    def busy(self) -> bool:
        """A job is running or its end has not been taken by :meth:`drain` yet.

        Keyed on the drained end event, not on the thread: a caller that took a
        job's last result can start the next job at once, in the same poll.
        """
        return self._running

    @property
    def current(self) -> str | None:
        """The name of the running job, None when idle."""
        return self._name if self.busy else None

    def start(self, name: str, work: Callable[[Callable[[object], None]], None]) -> None:
        """Run ``work(post)`` in a new thread; only one job runs at a time."""
        if self.busy:
            raise RuntimeError(f"job {self._name!r} is still running")
        self._name = name
        self._running = True

        def body():
            try:
                work(self._events.put)
            except BaseException as exc:  # noqa: BLE001 - reported to the operator, not lost
                log.exception("job %s failed", name)
                self._events.put(JobFailed(name, exc))
            else:
                self._events.put(JobDone(name))

        self._thread = threading.Thread(target=body, name=f"er50-{name}", daemon=True)
        self._thread.start()

    def drain(self) -> list[object]:
        """Every event posted since the last call, oldest first; never blocks."""
        events = []
        while True:
            try:
                event = self._events.get_nowait()
            except queue.Empty:
                return events
            if isinstance(event, JobDone | JobFailed):
                self._running = False
            events.append(event)

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the running job (used on close); True when no job is left running."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self._thread is None or not self._thread.is_alive()
