"""What the operator is told: the status line and the log pane.

One sentence per event, in operator language. Details an engineer wants
(sample counts, milliseconds of lateness, job names) are logged at
:attr:`Level.DETAIL`: they reach the log pane and the program log, never the
status line.
"""

from __future__ import annotations

import enum
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

log = logging.getLogger("er50_gui")

LOG_LENGTH = 500  # entries kept for the log pane


class Level(enum.Enum):
    DETAIL = "detail"  # for engineers: the log pane only
    INFO = "info"
    WARNING = "warning"
    ERROR = "error"


_LOGGING_LEVELS = {Level.DETAIL: logging.DEBUG, Level.INFO: logging.INFO,
                   Level.WARNING: logging.WARNING, Level.ERROR: logging.ERROR}


@dataclass(frozen=True)
class LogEntry:
    time_s: float  # the log's clock [s]
    level: Level
    text: str


class OperatorLog:
    def __init__(self, clock: Callable[[], float] = time.monotonic):
        self._clock = clock
        self.started_s = clock()  # log times are shown from here
        self.entries: list[LogEntry] = []
        self.status_line = ""
        self.status_level = Level.INFO
        self.revision = 0  # bumps with every entry

    def say(self, level: Level, text: str) -> None:
        """One sentence for the operator (the status line unless it is a DETAIL)."""
        self.entries.append(LogEntry(self._clock(), level, text))
        if len(self.entries) > LOG_LENGTH:
            del self.entries[: len(self.entries) - LOG_LENGTH]
        if level is not Level.DETAIL:
            self.status_line, self.status_level = text, level
        self.revision += 1
        log.log(_LOGGING_LEVELS[level], "%s", text)

    def tail(self, count: int = 10) -> list[str]:
        return [entry.text for entry in self.entries[-count:]]
