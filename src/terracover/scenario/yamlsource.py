"""Read YAML into plain data while remembering where every value came from.

PyYAML's composer gives nodes with marks (line, column); they are converted here to plain
dicts, lists and scalars, and every value's key path (``team[3].position``) is mapped to its
``(line, column)`` (and every mapping key to the position of the key itself) so that an error
found later can name both.

Only plain data is accepted: mappings with string keys, sequences, strings, numbers, booleans
(``true`` and ``false``; YAML 1.1's ``yes``, ``no``, ``on`` and ``off`` are refused with a hint)
and null. Aliases, merge keys, every other tag (``!!python/...``, ``!!binary``, custom tags, and
dates such as ``2001-12-14``, which YAML reads as timestamps) and more than one document are
refused. Numbers follow YAML 1.1 as PyYAML
reads them, with one extension: ``1e-3`` and ``1.5e3`` (an exponent without a dot or without
a sign) are numbers too, not strings. :func:`dump_yaml` writes text that reads back the same.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml
from yaml.constructor import SafeConstructor

from terracover.errors import ScenarioError

__all__ = ["MAX_DOCUMENT_BYTES", "Located", "Path", "dump_yaml", "load_yaml", "path_text"]

#: Larger scenario files are refused before parsing.
MAX_DOCUMENT_BYTES = 10_000_000
_MAX_NODES = 2_000_000
_MAX_DEPTH = 64

Path = tuple[str | int, ...]
_PLAIN_KEY = re.compile(r"[A-Za-z0-9_+<>-]+")

_CORE = "tag:yaml.org,2002:"
#: The booleans accepted as written: YAML 1.2's (YAML 1.1's yes/no/on/off, which PyYAML also
#: reads as booleans, are refused with a hint: ``rest: yes`` works by accident, ``country: no``
#: surprises).
_BOOLEANS = frozenset({"true", "false", "True", "False", "TRUE", "FALSE"})
_TRUE_WORDS = frozenset({"yes", "on", "y"})
_SCALAR_TAGS = {f"{_CORE}{t}" for t in ("str", "int", "float", "bool", "null")}
# YAML 1.1 floats need a dot and a signed exponent ("1.0e-3"); also accept "1e-3", "1.5e3".
_EXPONENT_FLOAT = re.compile(
    r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)"  # mantissa
    r"[eE][-+]?[0-9]+$"  # exponent
)


class _Refused(Exception):
    """An alias or too deep a nesting, met while composing (before any recursion limit)."""

    def __init__(self, message: str, mark: Any) -> None:
        self.message = message
        self.mark = mark


class _Loader(yaml.SafeLoader):
    """The safe loader with the extended float syntax; it stops at aliases and deep nesting."""

    _depth = 0
    _nodes = 0

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            # Refusing aliases also rules out "billion laughs" documents.
            raise _Refused(
                "expected plain data, found a YAML alias (*name); write the value out",
                event.start_mark,
            )
        if self._depth >= _MAX_DEPTH:
            raise _Refused(
                f"document too deeply nested (at most {_MAX_DEPTH} levels)", event.start_mark
            )
        self._nodes += 1
        if self._nodes > _MAX_NODES:
            raise _Refused(f"document too large (more than {_MAX_NODES} values)", event.start_mark)
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):  # type: ignore[misc]
    """The safe dumper; it quotes every string that :class:`_Loader` would read as non-string.

    libyaml's emitter where PyYAML has it (a run's ``scenario.yaml`` is written at the end of
    every run: see the writing share in ``benchmarks/README.md``), the same representer and
    resolver either way.
    """


for _cls in (_Loader, _Dumper):
    _cls.add_implicit_resolver(f"{_CORE}float", _EXPONENT_FLOAT, list("-+.0123456789"))


def path_text(path: Path) -> str:
    """``("team", 3, "position")`` -> ``"team[3].position"``.

    Examples
    --------
    >>> path_text(("team", 3, "position"))
    'team[3].position'
    >>> path_text(())
    '(top level)'
    >>> path_text(("species", "two\\nlines"))
    "species['two\\\\nlines']"
    """
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _PLAIN_KEY.fullmatch(part):
            out += f".{part}" if out else part
        else:  # a key that would make the path ambiguous or span lines
            out += f"[{part[:40]!r}]"
    return out or "(top level)"


@dataclass(frozen=True)
class Located:
    """Plain data plus the source name and maps from key paths to ``(line, column)``.

    ``marks`` gives the position of each value, ``key_marks`` that of the key naming a value of
    a mapping (both 1-based). Data built in code has no marks; errors then name the source and
    the key path only.
    """

    data: Any
    source: str
    marks: dict[Path, tuple[int, int]] = field(default_factory=dict)
    key_marks: dict[Path, tuple[int, int]] = field(default_factory=dict)

    def where(self, path: Path, *, key: bool = False) -> str:
        """``file:line:col: key.path``, using the nearest recorded ancestor's mark.

        With ``key=True`` the position is that of the key itself (for unknown keys), when known.
        """
        mark = self.key_marks.get(path) if key else None
        probe = path
        while mark is None and probe and probe not in self.marks:
            probe = probe[:-1]
        if mark is None:
            mark = self.marks.get(probe)
        head = f"{self.source}:{mark[0]}:{mark[1]}" if mark else self.source
        return f"{head}: {path_text(path)}" if path else head

    def error(self, path: Path, message: str, *, key: bool = False) -> ScenarioError:
        """A :class:`ScenarioError` located at ``path``."""
        return ScenarioError(message, where=self.where(path, key=key))


def _syntax_error(exc: yaml.MarkedYAMLError, source: str) -> ScenarioError:
    mark = exc.problem_mark or exc.context_mark
    where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
    message = str(exc.problem or exc.context or "syntax error")
    if "'\\t'" in message:
        message += " (YAML does not allow tabs for indentation; use spaces)"
    if exc.context and exc.context_mark is not None and exc.problem_mark is not None:
        c = exc.context_mark
        message += f" ({exc.context} that starts at line {c.line + 1}, column {c.column + 1})"
    return ScenarioError(f"malformed YAML: {message}", where)


def _tag_error(node: yaml.Node, where: str) -> ScenarioError:
    tag = node.tag.replace(_CORE, "!!", 1) if node.tag.startswith(_CORE) else node.tag
    return ScenarioError(f"expected plain data, found the YAML tag {tag[:60]!r}", where)


def load_yaml(text: str, source: str = "<string>") -> Located:
    """Parse one YAML document with the safe loader and record each value's position.

    Raises
    ------
    ScenarioError
        Malformed YAML (with its line and column), more than one document, aliases, tags, keys
        that are not strings or appear twice, or a document too large or too deeply nested.

    Examples
    --------
    >>> loc = load_yaml("team:\\n  - {species: rabbit, position: [1e-3, 0.5]}\\n", "t.yaml")
    >>> loc.data["team"][0]["position"]
    [0.001, 0.5]
    >>> loc.where(("team", 0, "position"))
    't.yaml:2:33: team[0].position'
    """
    if not isinstance(text, str):
        raise ScenarioError(f"scenario text must be a string, got {type(text).__name__}", source)
    if len(text) > MAX_DOCUMENT_BYTES or len(text.encode("utf-8", "replace")) > MAX_DOCUMENT_BYTES:
        raise ScenarioError(f"file is larger than {MAX_DOCUMENT_BYTES} bytes", source)
    try:
        nodes = list(yaml.compose_all(text, Loader=_Loader))
    except yaml.MarkedYAMLError as exc:
        raise _syntax_error(exc, source) from None
    except _Refused as exc:
        mark = exc.mark
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark is not None else source
        raise ScenarioError(exc.message, where) from None
    except (yaml.YAMLError, RecursionError, ValueError) as exc:
        message = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
        raise ScenarioError(f"malformed YAML: {' '.join(message.split())}", source) from None
    if len(nodes) != 1 or nodes[0] is None:
        raise ScenarioError(
            "expected exactly one YAML document" if nodes else "the file is empty", source
        )
    if isinstance(nodes[0], yaml.ScalarNode) and nodes[0].tag == f"{_CORE}null":
        raise ScenarioError("the file is empty", source)
    marks: dict[Path, tuple[int, int]] = {}
    key_marks: dict[Path, tuple[int, int]] = {}
    seen: set[int] = set()
    constructor = SafeConstructor()

    def at(node: yaml.Node) -> tuple[int, int]:
        return (node.start_mark.line + 1, node.start_mark.column + 1)

    def here(node: yaml.Node) -> str:
        line, col = at(node)
        return f"{source}:{line}:{col}"

    def convert(node: yaml.Node, path: Path) -> Any:
        if id(node) in seen:  # an alias: the same node met twice (the loader refuses them)
            raise ScenarioError("expected plain data, found a YAML alias (*name)", here(node))
        seen.add(id(node))
        marks[path] = at(node)
        if isinstance(node, yaml.MappingNode):
            if node.tag != f"{_CORE}map":
                raise _tag_error(node, here(node))
            out: dict[str, Any] = {}
            for knode, vnode in node.value:
                if knode.tag == f"{_CORE}merge":
                    raise ScenarioError(
                        "expected plain data, found a YAML merge key (<<)", here(knode)
                    )
                if not isinstance(knode, yaml.ScalarNode) or knode.tag != f"{_CORE}str":
                    found = knode.value if isinstance(knode, yaml.ScalarNode) else "a collection"
                    raise ScenarioError(
                        f"expected a string as key, found {str(found)[:40]} (put it in quotes)",
                        here(knode),
                    )
                key = knode.value
                if key in out:
                    first = key_marks[(*path, key)][0]
                    raise ScenarioError(
                        f"expected each key once, found {key!r} again (first on line {first})",
                        f"{here(knode)}: {path_text((*path, key))}",
                    )
                key_marks[(*path, key)] = at(knode)
                out[key] = convert(vnode, (*path, key))
            return out
        if isinstance(node, yaml.SequenceNode):
            if node.tag != f"{_CORE}seq":
                raise _tag_error(node, here(node))
            return [convert(v, (*path, i)) for i, v in enumerate(node.value)]
        if node.tag not in _SCALAR_TAGS:
            raise _tag_error(node, here(node))
        if node.tag == f"{_CORE}bool" and node.value not in _BOOLEANS:
            reads = "true" if node.value.lower() in _TRUE_WORDS else "false"
            raise ScenarioError(
                f"expected true or false, found {node.value[:40]!r}, which YAML 1.1 reads as "
                f"{reads}; write true or false (or quote it for a string)",
                f"{here(node)}: {path_text(path)}",
            )
        try:
            return constructor.construct_object(node)
        except (yaml.YAMLError, ValueError, OverflowError) as exc:
            raise ScenarioError(f"bad value {node.value[:40]!r}: {exc}", here(node)) from None

    return Located(convert(nodes[0], ()), source, marks, key_marks)


def dump_yaml(data: Any) -> str:
    """YAML text (block style, keys in their order) that :func:`load_yaml` reads back as ``data``.

    Examples
    --------
    >>> print(dump_yaml({"a": [1.0e-3, "1e3"], "b": True}), end="")
    a:
    - 0.001
    - '1e3'
    b: true
    """
    # PyYAML writes NEL and the Unicode line and paragraph separators raw when it may write
    # Unicode, and reads them back as line breaks; escape everything then.
    plain = not _has(data, ("\x85", "\u2028", "\u2029"))
    return yaml.dump(
        data, Dumper=_Dumper, sort_keys=False, allow_unicode=plain, default_flow_style=False
    )


def _has(data: Any, chars: tuple[str, ...]) -> bool:
    """Whether a string (or key) anywhere in ``data`` holds one of ``chars``."""
    if isinstance(data, str):
        return any(c in data for c in chars)
    if isinstance(data, dict):
        return any(_has(k, chars) or _has(v, chars) for k, v in data.items())
    if isinstance(data, list):
        return any(_has(v, chars) for v in data)
    return False
