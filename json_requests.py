"""Strict JSON for requests from other programs: ``serve --stdio`` and the ROS 2 IK server.

Standard JSON only: ``json.loads`` takes NaN and Infinity, these are refused. A request
nested deeper than Python's recursion limit is refused like any text that is not JSON
(:class:`NotJson`), never a crash. An id, echoed in the answer so a client can match it,
is null, a string or a finite number; a bool is not (JSON's ``true`` is not 1).
"""

from __future__ import annotations

import json
import math

from errors import InputError


class NotJson(InputError):
    """A request that is not standard JSON; the message is the reason, in a few words."""


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


# Made once: json.loads and json.dumps with options build a new coder per call.
_DECODER = json.JSONDecoder(parse_constant=_no_constant)
# An answer holds no cycles (it is built from lists and dicts), so no check for them.
encode = json.JSONEncoder(allow_nan=False, check_circular=False).encode


def decode(data: bytes):
    """The JSON value of ``data`` (UTF-8, -16 or -32); :class:`NotJson` says why not."""
    try:
        return _DECODER.decode(data.decode(json.detect_encoding(data), "surrogatepass"))
    except ValueError as exc:  # UnicodeDecodeError is a ValueError
        raise NotJson(str(exc).split(":")[0]) from None
    except RecursionError:
        raise NotJson("nested too deep") from None


def valid_id(value) -> bool:
    """A request's id as it is echoed: null, a string, or a finite number (not a bool)."""
    if value is None or type(value) is str or type(value) is int:
        return True
    return type(value) is float and math.isfinite(value)


def id_problem(value) -> str | None:
    """None for a valid id, else the sentence that says what an id may be."""
    if valid_id(value):
        return None
    try:
        shown = repr(value) if type(value) is float else json.dumps(value)
    except RecursionError:  # an id nested nearly as deep as a request may be
        shown = "a value nested too deep"
    return f"id must be null, a string or a finite number, got {shown[:40]}"
