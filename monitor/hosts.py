"""Which ``Host`` headers the monitor answers: its bound address, and the names it is told.

A page of another site can make the operator's browser send requests to the
monitor under the site's own name (DNS rebinding: the name is re-pointed to
127.0.0.1 after the page loaded), and read the answers as same-origin. The
browser always sends the name it used in ``Host``, so a monitor that answers
only the names it is reached by (the bound address, ``localhost`` on
loopback, and each ``--allow-host NAME``) serves none of it.
"""

from __future__ import annotations

import argparse
import ipaddress
import re

from errors import InputError

_LABEL = r"[a-z0-9_](?:[a-z0-9_-]{0,61}[a-z0-9_])?"
_NAME = re.compile(rf"{_LABEL}(?:\.{_LABEL})*\Z")
WILDCARD_BINDS = ("0.0.0.0", "::", "")


def _address(text: str) -> str | None:
    """``text`` as a normalised IP address (IPv6 compressed, without brackets), or None."""
    try:
        return ipaddress.ip_address(text).compressed
    except ValueError:
        return None


def host_name(header: str | None) -> str | None:
    """The name in a ``Host`` header, lower case, without its port or a final dot; None for
    a header that is not ``name[:port]``, ``address[:port]`` or ``[v6 address][:port]``."""
    if header is None:
        return None
    text = header.strip().lower()
    if text.startswith("["):
        end = text.find("]")
        rest = text[end + 1:] if end > 0 else None
        if rest is None or (rest and not (rest[:1] == ":" and rest[1:].isdigit())):
            return None
        return _address(text[1:end]) if ":" in text[1:end] else None
    name, colon, port = text.partition(":")
    if colon and not port.isdigit():  # a second colon, an empty or non-numeric port
        return None
    name = name[:-1] if name.endswith(".") else name
    address = _address(name)
    if address is not None:
        return address
    return name if _NAME.match(name) and len(name) <= 253 else None


def _normal(text: str) -> str | None:
    """A bare name or address (``[v6]`` bracketed or not), normalised; None if it is neither."""
    plain = text.strip()
    address = _address(plain[1:-1] if plain[:1] == "[" and plain[-1:] == "]" else plain)
    if address is not None:
        return address
    name = plain.lower()
    name = name[:-1] if name.endswith(".") else name
    return name if _NAME.match(name) and len(name) <= 253 else None


def allowed_host(text: str) -> str:
    """An argparse type for ``--allow-host``: a host name or an IP address, no port."""
    name = _normal(text)
    if name is None:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed a host name (cell-3.example) or "
                                         "an IP address, without a port")
    return name


def served_names(bind: str, allow_hosts=()) -> frozenset[str]:
    """The names this monitor answers to: the bound address (``localhost`` too when it is a
    loopback one) and ``allow_hosts``. A wildcard bind answers only the names given: it has
    no name of its own (InputError without any)."""
    names = set(allow_hosts)
    if bind in WILDCARD_BINDS:
        if not names:
            raise InputError(f"--bind {bind or '(all)'} serves on every address of this "
                             "machine: name each one viewers use with --allow-host NAME "
                             "(repeatable)")
        return frozenset(names)
    own = _normal(bind)
    if own is None:
        raise InputError(f"--bind {bind!r}: allowed an IP address or a host name")
    names.add(own)
    address = _address(own)
    if address is not None and ipaddress.ip_address(address).is_loopback:
        names.add("localhost")
    elif own == "localhost":
        names.update(("127.0.0.1", "::1"))
    return frozenset(names)
