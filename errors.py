"""The project's one exception family.

Every error raised on purpose derives from :class:`ControllerError`, so the CLI
and the GUI can turn any of them into one sentence for the operator without
ever showing a traceback. Each message says what was given and what is allowed.
"""

from __future__ import annotations


class ControllerError(Exception):
    """Base class of every error this project raises deliberately."""


class RobotFileError(ControllerError):
    """A robot YAML file is missing, unreadable or invalid."""


class InputError(ControllerError):
    """A value typed by an operator or read from a file is not acceptable."""


class DataFileError(ControllerError):
    """A data file (poses, paths, scenes) cannot be read or written safely."""


class OutputFileError(DataFileError):
    """A file cannot be written at the path given (a directory, a device, no such directory)."""


class OutputError(ControllerError):
    """An output cannot deliver: not reachable, lost mid-stream, already busy."""
