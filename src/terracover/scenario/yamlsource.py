"""Read YAML into plain data while remembering where every value came from.

PyYAML's composer gives nodes with marks (line, column); they are converted here to plain
dicts, lists and scalars, and every value's key path (``team[3].position``) is mapped to its
``(line, column)`` so that an error found later can name both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

from terracover.errors import ScenarioError

__all__ = ["MAX_DOCUMENT_BYTES", "Located", "load_yaml", "path_text"]

#: Larger scenario files are refused before parsing.
MAX_DOCUMENT_BYTES = 10_000_000
_MAX_NODES = 2_000_000
_MAX_DEPTH = 64

Path = tuple[str | int, ...]


def path_text(path: Path) -> str:
    """``("team", 3, "position")`` -> ``"team[3].position"``.

    Examples
    --------
    >>> path_text(("team", 3, "position"))
    'team[3].position'
    """
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


@dataclass(frozen=True)
class Located:
    """Plain data plus the source name and a map from key paths to ``(line, column)``."""

    data: Any
    source: str
    marks: dict[Path, tuple[int, int]] = field(default_factory=dict)

    def where(self, path: Path) -> str:
        """``file:line:col: key.path`` using the nearest recorded ancestor's mark."""
        probe = path
        while probe and probe not in self.marks:
            probe = probe[:-1]
        mark = self.marks.get(probe)
        head = f"{self.source}:{mark[0]}:{mark[1]}" if mark else self.source
        return f"{head}: {path_text(path)}" if path else head

    def error(self, path: Path, message: str) -> ScenarioError:
        return ScenarioError(message, where=self.where(path))


def load_yaml(text: str, source: str = "<string>") -> Located:
    """Parse one YAML document with the safe loader and record each value's position.

    Raises
    ------
    ScenarioError
        Malformed YAML (with its line and column), more than one document, aliases, tags, or a
        document too large or too deeply nested.
    """
    if not isinstance(text, str):
        raise ScenarioError(f"scenario text must be a string, got {type(text).__name__}", source)
    if len(text.encode("utf-8", errors="replace")) > MAX_DOCUMENT_BYTES:
        raise ScenarioError(f"file is larger than {MAX_DOCUMENT_BYTES} bytes", source)
    try:
        nodes = list(yaml.compose_all(text, Loader=yaml.SafeLoader))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        raise ScenarioError(f"malformed YAML: {exc.problem or exc}", where) from None
    except (yaml.YAMLError, RecursionError, ValueError) as exc:
        raise ScenarioError(f"malformed YAML: {exc}", source) from None
    if len(nodes) != 1 or nodes[0] is None:
        raise ScenarioError(
            "expected exactly one YAML document" if nodes else "the file is empty", source
        )
    marks: dict[Path, tuple[int, int]] = {}
    seen: set[int] = set()

    def convert(node: yaml.Node, path: Path, depth: int) -> Any:
        where = f"{source}:{node.start_mark.line + 1}:{node.start_mark.column + 1}"
        if len(seen) > _MAX_NODES or depth > _MAX_DEPTH:
            raise ScenarioError("document too large or too deeply nested", where)
        # An alias is the same node met twice; refusing them also rules out "billion laughs".
        if id(node) in seen:
            raise ScenarioError("YAML aliases (*name) are not allowed in scenarios", where)
        seen.add(id(node))
        marks[path] = (node.start_mark.line + 1, node.start_mark.column + 1)
        if isinstance(node, yaml.MappingNode):
            if node.tag != "tag:yaml.org,2002:map":
                raise ScenarioError(f"unsupported YAML tag {node.tag!r}", where)
            out: dict[str, Any] = {}
            for knode, vnode in node.value:
                if not isinstance(knode, yaml.ScalarNode) or knode.tag != "tag:yaml.org,2002:str":
                    kw = f"{source}:{knode.start_mark.line + 1}:{knode.start_mark.column + 1}"
                    raise ScenarioError("keys must be plain strings", kw)
                key = knode.value
                if key in out:
                    kw = f"{source}:{knode.start_mark.line + 1}:{knode.start_mark.column + 1}"
                    raise ScenarioError(f"key {key!r} appears twice", kw)
                out[key] = convert(vnode, (*path, key), depth + 1)
            return out
        if isinstance(node, yaml.SequenceNode):
            if node.tag != "tag:yaml.org,2002:seq":
                raise ScenarioError(f"unsupported YAML tag {node.tag!r}", where)
            return [convert(v, (*path, i), depth + 1) for i, v in enumerate(node.value)]
        if not node.tag.startswith("tag:yaml.org,2002:") or node.tag.endswith(
            (":binary", ":timestamp", ":set", ":omap", ":pairs")
        ):
            raise ScenarioError(f"unsupported YAML tag {node.tag!r}", where)
        try:
            return yaml.SafeLoader("").construct_object(node)
        except (yaml.YAMLError, ValueError, OverflowError) as exc:
            raise ScenarioError(f"bad value {node.value!r}: {exc}", where) from None

    return Located(convert(nodes[0], (), 0), source, marks)
