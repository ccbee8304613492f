"""A tiny JSON Schema (draft 2020-12) validator for the keywords our scenario schema uses.

``jsonschema`` is not a dependency; this covers exactly the keywords that
:func:`terracover.scenario.jsonschema.scenario_json_schema` emits, and refuses any other
keyword, so a new keyword in the schema cannot be silently ignored by the tests.
"""

from __future__ import annotations

import math
import re
from typing import Any

ANNOTATIONS = {"$schema", "$id", "$defs", "$comment", "title", "description", "default"}
ASSERTIONS = {
    "$ref",
    "type",
    "properties",
    "required",
    "additionalProperties",
    "propertyNames",
    "minProperties",
    "maxProperties",
    "items",
    "minItems",
    "maxItems",
    "uniqueItems",
    "enum",
    "const",
    "minimum",
    "exclusiveMinimum",
    "maximum",
    "minLength",
    "maxLength",
    "pattern",
    "oneOf",
    "anyOf",
    "not",
}


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _type_ok(v: Any, t: str) -> bool:
    return {
        "object": lambda: isinstance(v, dict),
        "array": lambda: isinstance(v, list),
        "string": lambda: isinstance(v, str),
        "boolean": lambda: isinstance(v, bool),
        "null": lambda: v is None,
        "number": lambda: _is_number(v) and math.isfinite(v),
        "integer": lambda: _is_number(v) and math.isfinite(v) and float(v).is_integer(),
    }[t]()


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    return bool(a == b)


def errors(instance: Any, schema: dict[str, Any] | bool, root: dict[str, Any], at: str = "$"):
    """Yield ``(where, problem)`` for every violation of ``schema`` by ``instance``."""
    if schema is True:
        return
    if schema is False:
        yield at, "no value is allowed here"
        return
    unknown = set(schema) - ANNOTATIONS - ASSERTIONS
    if unknown:
        raise ValueError(f"schema_lite does not know the keywords {sorted(unknown)} (at {at})")
    s = schema
    if "$ref" in s:
        target: Any = root
        for part in s["$ref"].removeprefix("#/").split("/"):
            target = target[part]
        yield from errors(instance, target, root, at)
    if "type" in s and not _type_ok(instance, s["type"]):
        yield at, f"expected {s['type']}, found {instance!r}"
        return
    if "enum" in s and not any(_equal(instance, e) for e in s["enum"]):
        yield at, f"expected one of {s['enum']}, found {instance!r}"
    if "const" in s and not _equal(instance, s["const"]):
        yield at, f"expected {s['const']!r}, found {instance!r}"
    if _is_number(instance):
        if "minimum" in s and not instance >= s["minimum"]:
            yield at, f"expected >= {s['minimum']}, found {instance}"
        if "exclusiveMinimum" in s and not instance > s["exclusiveMinimum"]:
            yield at, f"expected > {s['exclusiveMinimum']}, found {instance}"
        if "maximum" in s and not instance <= s["maximum"]:
            yield at, f"expected <= {s['maximum']}, found {instance}"
    if isinstance(instance, str):
        if "minLength" in s and len(instance) < s["minLength"]:
            yield at, "too short"
        if "maxLength" in s and len(instance) > s["maxLength"]:
            yield at, "too long"
        if "pattern" in s and not re.search(s["pattern"], instance):
            yield at, f"{instance!r} does not match {s['pattern']}"
    if isinstance(instance, list):
        if "minItems" in s and len(instance) < s["minItems"]:
            yield at, "too few items"
        if "maxItems" in s and len(instance) > s["maxItems"]:
            yield at, "too many items"
        if s.get("uniqueItems") and len({repr(v) for v in instance}) != len(instance):
            yield at, "items are not unique"
        if "items" in s:
            for i, v in enumerate(instance):
                yield from errors(v, s["items"], root, f"{at}[{i}]")
    if isinstance(instance, dict):
        props = s.get("properties", {})
        for key in s.get("required", []):
            if key not in instance:
                yield at, f"missing {key!r}"
        if "minProperties" in s and len(instance) < s["minProperties"]:
            yield at, "too few properties"
        if "maxProperties" in s and len(instance) > s["maxProperties"]:
            yield at, "too many properties"
        for key, v in instance.items():
            if "propertyNames" in s:
                yield from errors(key, s["propertyNames"], root, f"{at}.{key}(name)")
            if key in props:
                yield from errors(v, props[key], root, f"{at}.{key}")
            elif "additionalProperties" in s:
                yield from errors(v, s["additionalProperties"], root, f"{at}.{key}")
    for keyword, count_ok in (("oneOf", lambda n: n == 1), ("anyOf", lambda n: n >= 1)):
        if keyword in s:
            ok = sum(1 for sub in s[keyword] if not list(errors(instance, sub, root, at)))
            if not count_ok(ok):
                yield at, f"{keyword}: {ok} of {len(s[keyword])} alternatives match"
    if "not" in s and not list(errors(instance, s["not"], root, at)):
        yield at, "matches a schema it must not match"


def validate(instance: Any, schema: dict[str, Any]) -> list[tuple[str, str]]:
    """Every violation of ``schema`` (a root schema with ``$defs``) by ``instance``."""
    return list(errors(instance, schema, schema))
