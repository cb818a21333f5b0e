"""The argparse types of every number an option takes: ASCII digits only, text bounded.

argparse's ``type=float`` and ``type=int`` take '1_0', '\u0661\u0664' (Arabic-Indic
digits) and '\uff11' (a fullwidth one), as the program syntax does not: every
numeric option of ``main.py`` and the window parses through :func:`finite_float`
or :func:`whole_number` (tests/test_cli_options_strict.py finds the options by
walking the parsers). An error quotes at most 80 characters of what was typed.
No numpy here: the monitor's process parses its port with :func:`whole_number`.
"""

from __future__ import annotations

import argparse
import re

from quoting import quoted

# A number's text is bounded before it is parsed: no option needs more than this.
MAX_NUMBER_CHARS = 100
MAX_WHOLE_DIGITS = 18  # below 2**63: every count, line and port an option takes is far smaller
_WHOLE = re.compile(rf"[+-]?[0-9]{{1,{MAX_WHOLE_DIGITS}}}")


def _bounded(text: str) -> str:
    if len(text) > MAX_NUMBER_CHARS:
        raise argparse.ArgumentTypeError(f"{quoted(text)}: allowed a number of at most "
                                         f"{MAX_NUMBER_CHARS} characters")
    return text


def finite_float(text: str) -> float:
    """A finite ASCII decimal number with an optional exponent (:func:`units.parse_decimal`)."""
    from units import parse_decimal

    try:
        return parse_decimal(_bounded(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def whole_number(text: str) -> int:
    """ASCII digits with an optional sign."""
    if not _WHOLE.fullmatch(_bounded(text).strip()):
        raise argparse.ArgumentTypeError(f"{quoted(text)} is not a whole number (ASCII digits "
                                         f"with an optional sign, at most {MAX_WHOLE_DIGITS})")
    return int(text)
