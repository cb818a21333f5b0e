"""What the operator wrote, quoted in an error briefly: at most 80 characters of it.

An error names the bad token or value so the operator finds it; a 5 MB token
quoted whole makes a 5 MB error line (and its repr may cost more than the
check did). Strings are cut at :data:`MAX_QUOTED` characters with the length
said; other values (a list or mapping from a YAML file) are shown by
:mod:`reprlib`, which never walks more than a few items of each level.
"""

from __future__ import annotations

import reprlib

MAX_QUOTED = 80  # characters of a bad token an error quotes

_BRIEF = reprlib.Repr()
_BRIEF.maxstring = MAX_QUOTED
_BRIEF.maxother = MAX_QUOTED
_BRIEF.maxlong = 40
_BRIEF.maxlevel = 3
_BRIEF.maxlist = _BRIEF.maxtuple = _BRIEF.maxset = _BRIEF.maxdict = 6


def quoted(value) -> str:
    """``repr(value)`` for short values; a string longer than :data:`MAX_QUOTED` as its first
    80 characters and its length; anything else bounded by :mod:`reprlib`."""
    if isinstance(value, str):
        if len(value) <= MAX_QUOTED:
            return repr(value)
        return f"{value[:MAX_QUOTED]!r}... ({len(value)} characters)"
    text = _BRIEF.repr(value)
    return text if len(text) <= 2 * MAX_QUOTED else text[:2 * MAX_QUOTED] + "..."


def shortened(value) -> str:
    """``str(value)`` unquoted (a key inside the sentence's own quotes), cut like
    :func:`quoted`."""
    text = str(value) if isinstance(value, str | int | float) else quoted(value)
    return text if len(text) <= MAX_QUOTED else f"{text[:MAX_QUOTED]}... ({len(text)} characters)"
