"""YAML for the operator's files (robots, cells, scenes): one loader, bounded before it expands.

``yaml.safe_load`` builds whatever a document describes: 400 bytes of aliases
("billion laughs") stand for 9**9 strings, which any check or error message
that walks them expands; ``[`` a hundred thousand times deep exhausts the
recursion; a 5,000-digit integer fails inside the constructor; a key given
twice silently keeps its last value. This loader composes the document itself
and counts as it goes, so each of those is refused before anything is built:

- :data:`MAX_NODES` values in all, every alias counted as the values it
  repeats (an alias of a collection still being composed is refused);
- :data:`MAX_DEPTH` levels of nesting;
- integers of at most :data:`MAX_INT_DIGITS` characters;
- each key of a mapping once (merge keys ``<<`` may still be overridden).

A refusal is :class:`YamlRefused`, a :class:`regular_file.NotReadable` whose
text is a short phrase naming the bound and the line; the caller names the
file and its role, as it does for a file that cannot be read.
"""

from __future__ import annotations

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.events import AliasEvent
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import Resolver
from yaml.scanner import Scanner

from quoting import quoted
from regular_file import NotReadable, read_regular_bytes

# A robot file holds a few hundred values, a scene with a thousand obstacles about 15,000.
MAX_NODES = 50_000
MAX_DEPTH = 32
MAX_INT_DIGITS = 30
_MERGE = "tag:yaml.org,2002:merge"


class YamlRefused(NotReadable):
    """A document over one of the bounds, duplicate keys or not YAML: a short phrase."""


def load_yaml(text: str):
    """The one document of ``text``, within the bounds; YamlRefused otherwise."""
    loader = None
    try:
        loader = _LOADER(text)  # PyYAML's reader checks the characters here
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        raise YamlRefused(_yaml_problem(exc)) from None
    except (ValueError, OverflowError) as exc:  # a tagged value its type refuses (2001-13-45)
        raise YamlRefused(f"a value that is not what its type allows ({quoted(str(exc))})") \
            from None
    finally:
        if loader is not None:
            loader.dispose()


def read_yaml_file(path, max_bytes: int):
    """The document of the regular file at ``path`` (UTF-8, at most ``max_bytes``);
    NotReadable (YamlRefused for its text) saying why not."""
    data = read_regular_bytes(path, max_bytes)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise YamlRefused(f"not UTF-8 text (at byte {exc.start})") from None
    return load_yaml(text)


def _yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or ""
    if "nesting depth" in problem:  # libyaml's own limit, met while scanning ahead
        return f"nested deeper than {MAX_DEPTH} levels{where}; allowed at most {MAX_DEPTH}"
    return f"not valid YAML{where}" + (f" ({problem})" if problem else "")


def _line(mark) -> str:
    return f"line {mark.line + 1}" if mark is not None else "an unknown line"


class _BoundedComposer(Composer, SafeConstructor, Resolver):
    """The composer that counts values, depth and aliases, and the safe constructor that
    checks integers and keys (see the module); a parser class adds the events. Composer
    comes first, so that its Python methods compose even over libyaml's parser."""

    def __init__(self):
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)
        self._values = 0  # composed so far, aliases counted as what they repeat
        self._depth = 0
        self._sizes: dict = {}  # anchored node -> the values it stands for

    def compose_node(self, parent, index):
        event = self.peek_event()
        if self.check_event(AliasEvent):
            target = self.anchors.get(event.anchor)
            if target is not None:  # an undefined one is the composer's error
                size = self._sizes.get(target)
                if size is None:
                    raise YamlRefused(f"the alias *{event.anchor} at {_line(event.start_mark)} "
                                      "repeats a collection it is inside; allowed aliases of "
                                      "finished values only")
                self._count(size, event)
            return Composer.compose_node(self, parent, index)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise YamlRefused(f"nested deeper than {MAX_DEPTH} levels at "
                              f"{_line(event.start_mark)}; allowed at most {MAX_DEPTH}")
        before = self._values
        self._count(1, event)
        node = Composer.compose_node(self, parent, index)
        self._depth -= 1
        if getattr(event, "anchor", None) is not None:
            self._sizes[node] = self._values - before
        return node

    def _count(self, values: int, event) -> None:
        self._values += values
        if self._values > MAX_NODES:
            raise YamlRefused(f"holds more than {MAX_NODES} values by {_line(event.start_mark)} "
                              "(an alias counts as the values it repeats); allowed at most "
                              f"{MAX_NODES}")

    def construct_yaml_int(self, node):
        digits = len(node.value.lstrip("+-"))
        if digits > MAX_INT_DIGITS:
            raise YamlRefused(f"an integer of {digits} digits at {_line(node.start_mark)}; "
                              f"allowed at most {MAX_INT_DIGITS} digits")
        return SafeConstructor.construct_yaml_int(self, node)

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == _MERGE:
                continue
            key = self.construct_object(key_node, deep=deep)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # unhashable: the constructor says so below
                continue
            if first is not key_node:
                raise YamlRefused(f"key {quoted(key)} at {_line(key_node.start_mark)} given "
                                  f"twice (first at {_line(first.start_mark)}); allowed each "
                                  "key once")
        return SafeConstructor.construct_mapping(self, node, deep=deep)


_BoundedComposer.add_constructor("tag:yaml.org,2002:int", _BoundedComposer.construct_yaml_int)


class _PythonLoader(_BoundedComposer, Reader, Scanner, Parser):
    """Events from PyYAML's own parser (when it is built without libyaml)."""

    def __init__(self, text: str):
        Reader.__init__(self, text)
        Scanner.__init__(self)
        Parser.__init__(self)
        _BoundedComposer.__init__(self)


try:
    from yaml._yaml import CParser

    class _LibyamlLoader(_BoundedComposer, CParser):
        """Events from libyaml's parser, at C speed."""

        def __init__(self, text: str):
            CParser.__init__(self, text)
            _BoundedComposer.__init__(self)

    _LOADER = _LibyamlLoader
except ImportError:  # PyYAML without libyaml
    _LOADER = _PythonLoader
