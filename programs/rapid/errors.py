"""The one error of the importer: a RAPID line that cannot be converted, and why."""

from __future__ import annotations

from errors import InputError


class RapidError(InputError):
    """Where in the module (file:line:column), what was found and what is allowed."""

    def __init__(self, source: str, line: int, column: int, found: str, allowed: str):
        super().__init__(f"{source}:{line}:{column}: found {found}; allowed {allowed}")
        self.source, self.line, self.column = source, line, column
