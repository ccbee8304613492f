"""The JSON Schema (draft 2020-12) of scenario files, printed by ``terracover schema``.

Editors use it to validate and complete scenario files (YAML language servers read JSON
Schemas). It is generated from :data:`terracover.scenario.keys.SECTIONS`, the same declaration
the reader checks against, so the two cannot drift apart: every section lists exactly the keys
the reader accepts (``additionalProperties: false``), with their types, enumerations, bounds,
defaults and a description that states the unit.

Some checks need more than one value or the geometry and are not expressible in a JSON Schema:
terrains that overlap or leave a hole, species naming unknown terrains, robots outside the arena
or on a terrain they cannot use, the density's mass in the arena, bounds relative to the arena's
size, and the inequality grammar itself. ``terracover check`` makes all of them.
"""

from __future__ import annotations

from typing import Any

from terracover import __version__
from terracover.expr import MAX_LENGTH
from terracover.scenario.keys import SECTIONS, Section
from terracover.scenario.limits import LABEL_PATTERN, LIMITS, NAME_PATTERN
from terracover.settings import Key

__all__ = ["SCHEMA_ID", "markdown_table", "scenario_json_schema", "type_text"]

SCHEMA_ID = "urn:terracover:scenario"
_DRAFT = "https://json-schema.org/draft/2020-12/schema"


def _ref(name: str) -> dict[str, Any]:
    return {"$ref": f"#/$defs/{name}"}


def _describe(key: Key) -> str:
    text = key.doc
    if key.unit:
        text += f" Unit: {key.unit}."
    return text


def _number(key: Key, integer: bool = False) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "integer" if integer else "number"}
    if key.minimum is not None:
        out["exclusiveMinimum" if key.exclusive_minimum else "minimum"] = (
            int(key.minimum) if integer else key.minimum
        )
    if key.maximum is not None:
        out["maximum"] = int(key.maximum) if integer else key.maximum
    return out


def _entry(key: Key) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "number"}
    if key.maximum is not None:
        out["minimum"] = -key.maximum
        out["maximum"] = key.maximum
    return out


def _pair(item: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": item, "minItems": 2, "maxItems": 2}


def _key(key: Key) -> dict[str, Any]:
    """The schema of one key's value."""
    kind = key.kind
    out: dict[str, Any]
    if kind == "number":
        out = _number(key)
    elif kind == "integer":
        out = _number(key, integer=True)
    elif kind == "boolean":
        out = {"type": "boolean"}
    elif kind == "string":
        out = {"type": "string"}
        if key.max_items is not None:
            out["maxLength"] = key.max_items
    elif kind == "choice":
        out = {"type": "string", "enum": list(key.choices)}
    elif kind == "name":
        out = _ref("name")
    elif kind == "label":
        out = {"type": "string", "pattern": LABEL_PATTERN, "minLength": 1, "maxLength": 64}
    elif kind == "point":
        out = _pair(_entry(key))
    elif kind == "matrix":
        out = _pair(_pair(_entry(key)))
    elif kind == "shape":
        out = _pair(_number(key, integer=True))
    elif kind == "names":
        out = {"type": "array", "items": _ref("name"), "uniqueItems": True}
    elif kind == "regions":
        out = {"type": "array", "items": _ref("region"), "maxItems": LIMITS["regions"]}
    elif kind == "colors":
        out = {
            "type": "object",
            "propertyNames": _ref("name"),
            "additionalProperties": {"type": "string", "pattern": "^#[0-9a-fA-F]{6}$"},
        }
    elif kind == "labels":
        out = {
            "type": "object",
            "propertyNames": _ref("name"),
            "additionalProperties": {"type": "integer"},
        }
    elif kind in ("section", "variant"):
        out = _ref(key.ref)
    elif kind == "list":
        out = {"type": "array", "items": _ref(key.ref)}
    elif kind == "map":
        out = {
            "type": "object",
            "propertyNames": _ref("name"),
            "additionalProperties": _ref(key.ref),
        }
    else:  # pragma: no cover - a new kind in SECTIONS needs a line here
        raise ValueError(f"no JSON Schema for kind {kind!r} of key {key.name!r}")
    if kind in ("names", "regions", "list"):
        if key.min_items:
            out["minItems"] = key.min_items
        if key.max_items is not None:
            out["maxItems"] = key.max_items
    if kind == "map":
        out["minProperties"] = key.min_items
        if key.max_items is not None:
            out["maxProperties"] = key.max_items
    if kind == "choice" and len(key.choices) == 1 and key.name == "kind":
        out = {"const": key.choices[0]}
    out["description"] = _describe(key)
    if key.default is not None:
        out["default"] = key.default
    return out


def _object(section: Section) -> dict[str, Any]:
    """A section as a closed JSON object."""
    out: dict[str, Any] = {
        "type": "object",
        "description": f"{section.where}: {section.doc}",
        "properties": {k.name: _key(k) for k in section.keys},
        "additionalProperties": False,
    }
    if section.required:
        out["required"] = list(section.required)
    return out


def scenario_json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (draft 2020-12), as a JSON-ready dict.

    Examples
    --------
    >>> schema = scenario_json_schema()
    >>> schema["$schema"]
    'https://json-schema.org/draft/2020-12/schema'
    >>> sorted(schema["required"])
    ['density', 'name', 'species', 'team']
    >>> schema["$defs"]["simulation"]["properties"]["dt"]["exclusiveMinimum"]
    0.0
    """
    defs: dict[str, Any] = {}
    for name, section in SECTIONS.items():
        if name != "scenario":
            defs[name] = _object(section)
    # Variants: the value of 'kind' picks one closed object.
    variants = (
        SECTIONS["scenario"].key("density"),
        SECTIONS["scenario"].key("dynamics"),
        SECTIONS["filter"].key("alpha"),
    )
    for key in variants:
        defs[key.ref] = {
            "description": key.doc,
            "type": "object",
            "required": ["kind"],
            "oneOf": [_ref(f"{key.ref}.{c}") for c in key.choices],
        }
    # A terrain has regions, 'rest: true' or a map: exactly one of them.
    defs["terrain"]["oneOf"] = [
        {
            "required": ["regions"],
            "properties": {"rest": {"const": False}},
            "not": {"required": ["map"]},
        },
        {
            "required": ["rest"],
            "properties": {"rest": {"const": True}},
            "not": {"anyOf": [{"required": ["regions"]}, {"required": ["map"]}]},
        },
        {
            "required": ["map"],
            "properties": {"rest": {"const": False}},
            "not": {"required": ["regions"]},
        },
    ]
    defs["name"] = {
        "type": "string",
        "pattern": NAME_PATTERN,
        "description": "A species or terrain name: 1-64 letters, digits, '_' or '-', starting "
        "with a letter or '_'.",
    }
    defs["inequality"] = {
        "type": "string",
        "minLength": 1,
        "maxLength": MAX_LENGTH,
        "description": "An inequality in x and y (m), e.g. '2*x**2 - y**2 - 1 >= 0'; see "
        "docs/scenarios.md for the grammar.",
    }
    defs["region"] = {
        "description": "Inequalities that must all hold (one may be written as a bare string).",
        "anyOf": [
            _ref("inequality"),
            {
                "type": "array",
                "items": _ref("inequality"),
                "minItems": 1,
                "maxItems": LIMITS["inequalities"],
            },
        ],
    }
    root = _object(SECTIONS["scenario"])
    # Terrains are listed, or come from a raster image: exactly one of the two.
    root["oneOf"] = [
        {"required": ["terrains"], "not": {"required": ["raster"]}},
        {"required": ["raster"], "not": {"required": ["terrains"]}},
    ]
    root["description"] = (
        "A terracover scenario: a multi-terrain arena, species, a density and a team "
        f"(terracover {__version__}; see docs/scenarios.md)."
    )
    return {
        "$schema": _DRAFT,
        "$id": SCHEMA_ID,
        "title": "terracover scenario",
        **root,
        "$defs": dict(sorted(defs.items())),
    }


# --- the documentation's key tables ---------------------------------------------------------


def _num(value: float) -> str:
    if float(value).is_integer() and abs(value) <= 1e7:
        return str(int(value))
    return f"{value:g}"


def type_text(key: Key) -> str:
    """A key's type and bounds in words, as the documentation's tables give them."""
    kind = key.kind
    if kind in ("number", "integer"):
        low, high = key.minimum, key.maximum
        if low is not None and high is not None and not key.exclusive_minimum:
            return f"{kind}, {_num(low)} to {_num(high)}"
        parts = []
        if low is not None:
            parts.append(f"{'>' if key.exclusive_minimum else '≥'} {_num(low)}")
        if high is not None:
            parts.append(f"≤ {_num(high)}")
        return f"{kind} {', '.join(parts)}".strip()
    if kind == "choice":
        return " \\| ".join(f"`{c}`" for c in key.choices)
    if kind in ("section", "variant"):
        return "mapping" + (" with `kind`" if kind == "variant" else "")
    if kind == "list":
        return f"list of `{SECTIONS[key.ref].where}`"
    if kind == "map":
        return f"mapping of name to `{SECTIONS[key.ref].where}`"
    if kind == "shape":
        return f"[nx, ny], integers {_num(key.minimum or 0)} to {_num(key.maximum or 0)}"
    return {
        "boolean": "boolean",
        "string": "text",
        "label": "text",
        "name": "name",
        "point": "[x, y]",
        "matrix": "[[a, b], [c, d]]",
        "names": "list of names",
        "regions": "list of regions",
        "colors": "mapping of name to `#rrggbb`",
        "labels": "mapping of name to integer",
    }[kind]


def _default_text(key: Key) -> str:
    if key.required:
        return "required"
    if key.default is None:
        return "—"
    if isinstance(key.default, bool):
        return f"`{str(key.default).lower()}`"
    if isinstance(key.default, str):
        return f"`{key.default!r}`" if key.default == "" else f"`{key.default}`"
    if isinstance(key.default, dict):  # a variant: YAML's flow style
        return "`{" + ", ".join(f"{k}: {v}" for k, v in key.default.items()) + "}`"
    return f"`{key.default}`"


def markdown_table(section: str) -> str:
    """The table of a section's keys in ``docs/scenarios.md`` (a test keeps the two equal).

    Examples
    --------
    >>> print(markdown_table("controller").splitlines()[2])
    | `gain` | number > 0 | 1/s | `1.0` | The gain k. |
    """
    rows = [
        "| key | type | unit | default | meaning |",
        "|---|---|---|---|---|",
    ]
    for key in SECTIONS[section].keys:
        rows.append(
            f"| `{key.name}` | {type_text(key)} | {key.unit or '—'} | {_default_text(key)} "
            f"| {key.doc} |"
        )
    return "\n".join(rows)
