"""Settings declared once, on the field of the runtime object that uses them.

A setting's name in the scenario file, its doc, unit, bounds, choices and default live in one
:class:`Key`, attached to the dataclass field by :func:`setting`::

    @dataclass(frozen=True)
    class FilterConfig:
        speed_limit: float = setting(0.2, "Largest robot speed.", unit="m/s", positive=True)

        def __post_init__(self) -> None:
            validate(self)

Everything else is derived from that declaration: the object's own checks (:func:`validate`,
raising :class:`~terracover.errors.ArgumentError`), the scenario reader's located checks
(:mod:`terracover.scenario.reader`, the same words), the scenario sections and their JSON
Schema and documentation tables (:mod:`terracover.scenario.keys`), plain data
(:func:`to_data`) and the parameters a study may vary (:mod:`terracover.study.spec`).

The scalar checks (:func:`check`) return the canonical value or raise :class:`Invalid` with the
words "expected ..., found ..."; callers add where the value came from.

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Motor:
...     torque: float = setting(1.0, "Peak torque.", unit="N m", positive=True)
...     def __post_init__(self) -> None:
...         validate(self)
>>> Motor(2).torque
2.0
>>> Motor(-1)
Traceback (most recent call last):
...
terracover.settings.SettingError: Motor.torque: expected a number > 0, found -1
>>> [k.name for k in keys_of(Motor)], to_data(Motor())
(['torque'], {'torque': 1.0})
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from terracover.errors import ArgumentError

__all__ = [
    "Invalid",
    "Key",
    "SettingError",
    "check",
    "describe_value",
    "hint",
    "keys_of",
    "setting",
    "show",
    "to_data",
    "validate",
    "variant_data",
]

#: Kinds :func:`check` knows; the other kinds of :class:`Key` are structural (read by the
#: scenario reader: names, points, lists, sections).
SCALAR_KINDS = ("number", "integer", "boolean", "choice", "string", "shape", "variant")


@dataclass(frozen=True)
class Key:
    """One key of a section: its kind, meaning, unit, default and bounds.

    ``kind`` is one of ``number``, ``integer``, ``boolean``, ``string``, ``choice``, ``name``
    (a species or terrain name), ``label`` (the scenario name), ``point`` (``[x, y]``),
    ``matrix`` (2 x 2), ``shape`` (two integers), ``names`` (a list of names), ``regions``,
    ``section`` (a mapping described by the section ``ref``), ``list`` (a list of those),
    ``map`` (names to those) or ``variant`` (a mapping whose ``kind`` picks the section
    ``ref.<kind>``; at run time an instance of ``base``). ``positive`` is short for
    ``minimum=0, exclusive_minimum=True``. ``default`` ``None`` means "none" (the key is
    optional and its absence has the meaning given in ``doc``). For ``point`` and ``matrix``,
    ``maximum`` bounds the absolute value of each entry; for lists and maps
    ``min_items``/``max_items`` bound the length, for strings ``max_items`` bounds the number of
    characters. ``field`` is the attribute of the runtime object (default: ``name``), and
    ``alias`` a short name a study or :func:`terracover.simulate` override may use.
    """

    name: str
    kind: str
    doc: str
    unit: str = ""
    default: Any = None
    required: bool = False
    minimum: float | None = None
    exclusive_minimum: bool = False
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    ref: str = ""
    min_items: int = 0
    max_items: int | None = None
    positive: bool = False
    field: str = ""
    alias: str = ""
    base: type | None = None

    def __post_init__(self) -> None:
        if self.positive:  # shorthand for "> 0"
            object.__setattr__(self, "minimum", 0.0)
            object.__setattr__(self, "exclusive_minimum", True)
        if not self.field:
            object.__setattr__(self, "field", self.name)


def setting(
    default: Any,
    doc: str,
    *,
    unit: str = "",
    kind: str | None = None,
    name: str | None = None,
    factory: Callable[[], Any] | None = None,
    **bounds: Any,
) -> Any:
    """A dataclass field that declares its setting (see :class:`Key` for ``bounds``).

    ``kind`` is inferred from the default where it is a bool, int, float or str with
    ``choices``; ``name`` is the key in the scenario file when it differs from the field's
    name; ``factory`` makes the default (for variants such as ``alpha``).
    """
    sample = factory() if factory is not None else default
    if kind is None:
        kind = _infer_kind(sample, bounds)
    # ``name`` and ``field`` are filled in by :func:`keys_of`, which knows the field's name.
    key = Key(name or "", kind, doc, unit, _data(sample), **bounds)
    meta = {"key": key}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _infer_kind(default: Any, bounds: dict[str, Any]) -> str:
    if bounds.get("choices"):
        return "choice"
    if isinstance(default, bool):
        return "boolean"
    if isinstance(default, int):
        return "integer"
    if isinstance(default, float):
        return "number"
    raise TypeError(f"cannot infer the kind of a setting with default {default!r}; give kind=")


def keys_of(cls: type) -> tuple[Key, ...]:
    """The declared settings of a dataclass, in field order, with their names filled in."""
    out = []
    for f in dataclasses.fields(cls):
        key = f.metadata.get("key")
        if key is not None:
            out.append(dataclasses.replace(key, name=key.name or f.name, field=f.name))
    return tuple(out)


class SettingError(ArgumentError):
    """A declared setting given a value it refuses: ``"Class.field: expected ..., found ..."``.

    ``field`` and ``reason`` let a reader of files point at the key instead (see
    :meth:`terracover.scenario.reader.Reader.config`).
    """

    def __init__(self, owner: type, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{owner.__name__}.{field}: {reason}")


def validate(obj: Any) -> None:
    """Check and canonicalise every declared setting of a frozen dataclass instance.

    Call it from ``__post_init__``. Raises :class:`SettingError` (an
    :class:`~terracover.errors.ArgumentError`) naming the class, the field and the value.
    """
    for key in keys_of(type(obj)):
        value = getattr(obj, key.field)
        if value is None and key.default is None and not key.required:
            continue  # an optional setting left unset
        try:
            canonical = check(key, value)
        except Invalid as exc:
            raise SettingError(type(obj), key.field, str(exc)) from None
        if canonical is not value:
            object.__setattr__(obj, key.field, canonical)


def to_data(obj: Any) -> dict[str, Any]:
    """The declared settings of ``obj`` as plain data, by their scenario key.

    Optional settings that are unset (``None``) are left out; variants become their own data
    (``{"kind": ..., ...}``), shapes lists.
    """
    out: dict[str, Any] = {}
    for key in keys_of(type(obj)):
        value = _data(getattr(obj, key.field))
        if value is not None:
            out[key.name] = value
    return out


def variant_data(obj: Any) -> dict[str, Any]:
    """A variant object (``Cubic``, ``Unicycle``...) as data: its ``kind`` and its settings."""
    kind = getattr(obj, "kind", None)
    return ({"kind": kind} if kind else {}) | to_data(obj)


def _data(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return variant_data(value)
    if isinstance(value, tuple):
        return list(value)
    return value


# --- the scalar checks ---------------------------------------------------------------------


class Invalid(Exception):
    """A value a key refuses; the message reads "expected ..., found ..."."""


def check(key: Key, value: Any) -> Any:
    """``value`` in canonical form (numbers as floats, shapes as tuples), or :class:`Invalid`.

    Examples
    --------
    >>> check(Key("dt", "number", "", positive=True), 1)
    1.0
    >>> check(Key("combine", "choice", "", choices=("each", "min")), "eahc")
    Traceback (most recent call last):
    ...
    terracover.settings.Invalid: expected one of each, min, found 'eahc'; did you mean 'each'?
    """
    kind = key.kind
    if kind == "number":
        return check_number(key, value)
    if kind == "integer":
        return check_integer(key, value)
    if kind == "boolean":
        if not isinstance(value, bool):
            raise Invalid(f"expected true or false, found {describe_value(value)}")
        return value
    if kind == "choice":
        return check_choice(key.choices, value)
    if kind == "string":
        if not isinstance(value, str):
            raise Invalid(f"expected a string, found {describe_value(value)}")
        return value
    if kind == "shape":
        if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
            raise Invalid(f"expected two integers [nx, ny], found {describe_value(value)}")
        return tuple(check_integer(key, v) for v in value)
    if kind == "variant":
        if key.base is None or not isinstance(value, key.base):
            what = key.base.__name__ if key.base is not None else key.ref
            raise Invalid(f"expected {what} ({', '.join(key.choices)}), found {value!r}")
        return value
    raise TypeError(f"{key.name}: kind {kind!r} has no scalar check")  # a bug, not input


def check_number(key: Key, value: Any) -> float:
    """A finite number within the key's bounds, as a float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        extra = ""
        if isinstance(value, str):
            try:
                float(value)
                extra = "; write it without quotes"
            except ValueError:
                pass
        raise Invalid(f"expected a number, found {describe_value(value)}{extra}")
    try:
        x = float(value)
    except OverflowError:
        raise Invalid(f"expected a number, found {show(value)} (too large)") from None
    if not math.isfinite(x):
        raise Invalid(f"expected a finite number, found {show(value)}")
    low, high = key.minimum, key.maximum
    if (low is not None and (x <= low if key.exclusive_minimum else x < low)) or (
        high is not None and x > high
    ):
        raise Invalid(f"expected a number {bounds_text(key)}, found {show(value)}")
    return x


def check_integer(key: Key, value: Any) -> int:
    """An integer within the key's bounds (a float with an integer value is taken)."""
    low, high = key.minimum, key.maximum
    if low is not None and high is not None:
        expected = f"expected an integer from {int(low)} to {int(high)}"
    elif low is not None:
        expected = f"expected an integer >= {int(low)}"
    else:
        expected = "expected an integer"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise Invalid(f"{expected}, found {describe_value(value)}")
    ok = isinstance(value, int) or (math.isfinite(value) and float(value).is_integer())
    if not ok or (low is not None and value < low) or (high is not None and value > high):
        raise Invalid(f"{expected}, found {show(value)}")
    return int(value)


def check_choice(choices: Sequence[str], value: Any) -> str:
    """One of ``choices``, with a "did you mean" hint for a near miss."""
    expected = f"expected one of {', '.join(choices)}"
    if not isinstance(value, str):
        raise Invalid(f"{expected}, found {describe_value(value)}")
    if value not in choices:
        raise Invalid(f"{expected}, found {value[:40]!r}{hint(value, choices)}")
    return value


def bounds_text(key: Key) -> str:
    """The key's bounds in words (``> 0``, ``from 0 to 10``)."""
    low, high = key.minimum, key.maximum
    if low is not None and high is not None and not key.exclusive_minimum:
        return f"from {low:g} to {high:g}"
    parts = []
    if low is not None:
        parts.append(f"{'>' if key.exclusive_minimum else '>='} {low:g}")
    if high is not None:
        parts.append(f"<= {high:g}")
    return " and ".join(parts)


def hint(word: str, options: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest option, or nothing."""
    close = difflib.get_close_matches(str(word), list(options), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def describe_value(value: Any) -> str:
    """What a value is, for "found ..." in error messages.

    Examples
    --------
    >>> describe_value("yes"), describe_value(None), describe_value([1, 2])
    ("a string ('yes')", 'nothing (null)', 'a list of 2')
    """
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, int | float):
        return f"a number ({show(value)})"
    if isinstance(value, str):
        return f"a string ({value[:40]!r})"
    if isinstance(value, list | tuple):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


def show(value: Any) -> str:
    """A number as YAML would write it (``.nan``, ``.inf``), shortened if huge."""
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    text = repr(value)
    return text if len(text) <= 24 else f"{text[:12]}...({len(text)} digits)"
