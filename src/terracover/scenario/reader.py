"""Typed access to located scenario data: every failure names the file, line and key path.

:class:`Reader` checks the values of a mapping against the keys of its section
(:mod:`terracover.scenario.keys`); scalar checks are the declarations' own
(:func:`terracover.settings.check`), so a value refused in a file and the same value refused by
the Python API are described in the same words. :meth:`Reader.config` builds a runtime object
(``FilterConfig``, ``Unicycle``...) from its section with no code of its own per setting.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from terracover.errors import ScenarioError
from terracover.scenario.keys import CONFIGS, SECTIONS, variant_class
from terracover.scenario.limits import LABEL, NAME
from terracover.scenario.yamlsource import Located, Path
from terracover.settings import (
    Invalid,
    Key,
    SettingError,
    check,
    check_integer,
    describe_value,
    hint,
)

__all__ = ["Reader"]


class Reader:
    """Typed access to located data; every failure names the key path and its line."""

    def __init__(self, located: Located) -> None:
        self.loc = located

    def fail(self, path: Path, message: str, *, key: bool = False) -> ScenarioError:
        return self.loc.error(path, message, key=key)

    # -- mappings
    def mapping(self, path: Path, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping (key: value), found {describe_value(value)}")
        return value

    def table(self, path: Path, value: Any, section: str) -> dict[str, Any]:
        """The mapping at ``path``, checked against the keys of ``section``."""
        spec = SECTIONS[section]
        t = self.mapping(path, value)
        for key in t:
            if key not in spec.allowed:
                raise self.fail(
                    (*path, key),
                    f"unknown key {key!r} (allowed: {', '.join(spec.allowed)})"
                    f"{hint(key, spec.allowed)}",
                    key=True,
                )
        for key in spec.required:
            if key not in t:
                raise self.fail(path, f"missing required key {key!r}")
        return t

    def value(self, path: Path, section: str, t: dict[str, Any], name: str) -> Any:
        """The scalar ``name`` of the mapping ``t`` at ``path`` (or its default), checked."""
        key = SECTIONS[section].key(name)
        if name not in t:
            return key.default
        return self.check((*path, name), t[name], key)

    def check(self, path: Path, value: Any, key: Key) -> Any:
        """``value`` checked against ``key`` (scalar kinds, names and labels)."""
        if key.kind == "name":
            return self.name(path, value)
        if key.kind == "label":
            return self.label(path, value)
        if key.kind == "shape":
            if not isinstance(value, list) or len(value) != 2:
                raise self.fail(
                    path, f"expected two integers [nx, ny], found {describe_value(value)}"
                )
            return tuple(self.integer((*path, i), v, key) for i, v in enumerate(value))
        try:
            return check(key, value)
        except Invalid as exc:
            raise self.fail(path, str(exc)) from None

    def config(self, path: Path, value: Any, section: str) -> Any:
        """The runtime object of a configuring section (``filter``...), from its declaration."""
        t = self.table(path, value, section)
        cls = CONFIGS[section][1] if section in CONFIGS else variant_class(*section.split("."))
        kwargs: dict[str, Any] = {}
        for key in SECTIONS[section].keys:
            if key.name == "kind" or key.name not in t:
                continue
            p: Path = (*path, key.name)
            if key.kind == "variant":
                kwargs[key.field] = self.variant(p, t[key.name], key.ref, key.choices)
            else:
                kwargs[key.field] = self.check(p, t[key.name], key)
        try:
            return cls(**kwargs)
        except SettingError as exc:  # a check across settings (e.g. the grid's cells)
            name = next(k.name for k in SECTIONS[section].keys if k.field == exc.field)
            raise self.fail((*path, name), exc.reason) from None

    def variant(self, path: Path, value: Any, family: str, kinds: Sequence[str]) -> Any:
        """The object a ``{kind: ..., ...}`` mapping of a variant family describes."""
        d = self.mapping(path, value)
        if "kind" not in d:
            raise self.fail(path, f"missing required key 'kind' (one of {', '.join(kinds)})")
        kind = self.choice((*path, "kind"), d["kind"], kinds)
        return self.config(path, d, f"{family}.{kind}")

    # -- scalars
    def number(self, path: Path, value: Any, key: Key | None = None) -> float:
        return float(self.check(path, value, key or Key("", "number", "")))

    def integer(self, path: Path, value: Any, key: Key) -> int:
        try:
            return check_integer(key, value)
        except Invalid as exc:
            raise self.fail(path, str(exc)) from None

    def string(self, path: Path, value: Any, what: str = "a string") -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        return value

    def choice(self, path: Path, value: Any, choices: Sequence[str]) -> str:
        return str(self.check(path, value, Key("", "choice", "", choices=tuple(choices))))

    def name(self, path: Path, value: Any) -> str:
        expected = (
            "expected a name (1-64 letters, digits, '_' or '-', starting with a letter or '_')"
        )
        if not isinstance(value, str):
            raise self.fail(path, f"{expected}, found {describe_value(value)}")
        if not NAME.fullmatch(value):
            raise self.fail(path, f"{expected}, found {value[:70]!r}")
        return value

    def label(self, path: Path, value: Any) -> str:
        expected = (
            "expected a name of 1-64 characters, without control characters or spaces at the ends"
        )
        s = self.string(path, value)
        if not LABEL.fullmatch(s):
            raise self.fail(path, f"{expected}, found {s[:70]!r}")
        return s

    def species(self, path: Path, value: Any, species: Sequence[str]) -> str:
        """A robot's species: one of ``species``, with a "did you mean" hint."""
        sp = self.string(path, value, "a species name")
        if sp not in species:
            raise self.fail(
                path,
                f"expected one of the species ({', '.join(species)}), found {sp[:40]!r}"
                f"{hint(sp, species)}",
            )
        return sp

    def boolean(self, path: Path, value: Any) -> bool:
        return bool(self.check(path, value, Key("", "boolean", "")))

    # -- lists
    def sequence(
        self, path: Path, value: Any, *, min_len: int = 0, max_len: int, what: str = "a list"
    ) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        if len(value) < min_len:
            raise self.fail(
                path,
                f"expected at least {min_len} entr{'y' if min_len == 1 else 'ies'}, found "
                f"{len(value)}",
            )
        if len(value) > max_len:
            raise self.fail(path, f"expected at most {max_len} entries, found {len(value)}")
        return value

    def point(self, path: Path, value: Any, limit: float | None = None) -> tuple[float, float]:
        what = "a point [x, y] of two numbers"
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        x, y = (self._entry((*path, i), v, limit) for i, v in enumerate(value))
        return (x, y)

    def matrix(self, path: Path, value: Any, limit: float | None = None) -> list[list[float]]:
        what = "a 2 x 2 matrix [[a, b], [c, d]]"
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(path, f"expected {what}, found {describe_value(value)}")
        rows = []
        for i, row in enumerate(value):
            if not isinstance(row, list) or len(row) != 2:
                raise self.fail(
                    (*path, i), f"expected a row [a, b] of {what}, found {describe_value(row)}"
                )
            rows.append([self._entry((*path, i, j), v, limit) for j, v in enumerate(row)])
        return rows

    def _entry(self, path: Path, value: Any, limit: float | None) -> float:
        x = self.number(path, value)
        if limit is not None and abs(x) > limit:
            raise self.fail(path, f"expected a number from {-limit:g} to {limit:g}, found {x!r}")
        return x
