"""The JSON Schema of ``terracover schema`` agrees with the reader, section by section.

Documents are validated with the small validator of ``schema_lite.py`` (and with the
``jsonschema`` package too when it is installed; it is not a dependency). The cross-checks feed
the reader unknown keys, missing keys and out-of-range values in every section and compare what
it accepts with what the schema says, so the two cannot drift apart.
"""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from scenario_cases import BASE, PAPER, doc_yaml_blocks, valid_scenarios
from schema_lite import validate

from terracover.errors import ScenarioError
from terracover.scenario import SECTIONS, parse_scenario
from terracover.scenario.jsonschema import scenario_json_schema
from terracover.scenario.load import load_scenario
from terracover.scenario.yamlsource import Located, load_yaml, path_text

SCHEMA = scenario_json_schema()
BASE_DATA: dict[str, Any] = yaml.safe_load(BASE)
MIXTURE = {
    "kind": "mixture",
    "components": [{"weight": 1.0, "mean": [0.0, 0.0], "covariance": [[0.3, 0.0], [0.0, 0.3]]}],
}

# Where each section lives: a function that puts a mapping of that section into scenario data
# and returns it, and the JSON pointer of its schema.


def _at(path: tuple[Any, ...], setup: dict[str, Any] | None = None):  # type: ignore[no-untyped-def]
    def place(data: dict[str, Any]) -> dict[str, Any]:
        parent: Any = data
        for part in path[:-1]:
            parent = parent[part]
        if setup is not None:
            parent[path[-1]] = copy.deepcopy(setup)
        if isinstance(parent, dict):
            parent.setdefault(path[-1], {})
        return parent[path[-1]]

    return place


PLACES = {
    "scenario": (lambda data: data, ()),
    "arena": (_at(("arena",)), ("arena",)),
    "geometry": (_at(("geometry",)), ("geometry",)),
    "terrain": (_at(("terrains", 0)), ("terrains", 0)),
    "species": (_at(("species", "rabbit")), ("species", "rabbit")),
    "density.gaussian": (_at(("density",)), ("density",)),
    "density.mixture": (_at(("density",), MIXTURE), ("density",)),
    "component": (
        lambda d: _at(("density",), MIXTURE)(d)["components"][0],
        ("density", "components", 0),
    ),
    "density.uniform": (_at(("density",), {"kind": "uniform"}), ("density",)),
    "robot": (_at(("team", 0)), ("team", 0)),
    "controller": (_at(("controller",)), ("controller",)),
    "filter": (_at(("filter",)), ("filter",)),
    "alpha.cubic": (_at(("filter", "alpha"), {"kind": "cubic"}), ("filter", "alpha")),
    "alpha.linear": (_at(("filter", "alpha"), {"kind": "linear"}), ("filter", "alpha")),
    "simulation": (_at(("simulation",)), ("simulation",)),
}


def resolve(schema: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in node:
        target: Any = schema
        for part in node["$ref"].removeprefix("#/").split("/"):
            target = target[part]
        node = target
    return node


def schema_at(path: tuple[Any, ...], data: Any) -> dict[str, Any]:
    """The closed object schema that applies to the value at ``path`` of ``data``."""

    def pick(node: dict[str, Any], value: Any) -> dict[str, Any]:
        node = resolve(SCHEMA, node)
        if "oneOf" in node and isinstance(value, dict) and "kind" in value:  # a variant
            for alt in node["oneOf"]:
                alt = resolve(SCHEMA, alt)
                if alt["properties"]["kind"].get("const") == value["kind"]:
                    return alt
        return node

    node, value = pick(SCHEMA, data), data
    for part in path:
        if isinstance(part, int):
            child = node["items"]
        elif part in node.get("properties", {}):
            child = node["properties"][part]
        else:
            child = node["additionalProperties"]
        value = value[part]
        node = pick(child, value)
    return node


def reader_error(data: dict[str, Any]) -> ScenarioError | None:
    try:
        parse_scenario(Located(data, "d"))
    except ScenarioError as exc:
        return exc
    return None


def all_documents() -> list[tuple[str, Any]]:
    docs = []
    for name in PAPER:
        docs.append((name, load_yaml(_builtin_text(name)).data))
        docs.append((f"{name} (saved)", load_scenario(name).to_data()))
    for i, text in enumerate(doc_yaml_blocks()):
        docs.append((f"docs block {i}", load_yaml(text).data))
    docs.append(("base", BASE_DATA))
    return docs


def _builtin_text(name: str) -> str:
    from importlib import resources

    return (resources.files("terracover.scenario") / "builtin" / f"{name}.yaml").read_text("utf-8")


# --- the schema itself -------------------------------------------------------------------


def test_schema_is_json_of_draft_2020_12() -> None:
    assert json.loads(json.dumps(SCHEMA)) == SCHEMA
    assert SCHEMA["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert SCHEMA["type"] == "object"


def _objects(node: Any, where: str = "$"):  # type: ignore[no-untyped-def]
    if isinstance(node, dict):
        if "properties" in node and node.get("type") == "object":
            yield where, node
        for k, v in node.items():
            yield from _objects(v, f"{where}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _objects(v, f"{where}[{i}]")


def test_every_section_is_closed_and_described() -> None:
    objects = dict(_objects(SCHEMA))
    assert len(objects) == len(SECTIONS)
    for where, node in objects.items():
        assert node["additionalProperties"] is False, where
        assert node["description"], where
        for key, prop in node["properties"].items():
            assert prop.get("description"), f"{where}.{key}"


def test_units_are_in_the_descriptions() -> None:
    sim = SCHEMA["$defs"]["simulation"]["properties"]
    assert sim["dt"]["description"].endswith("Unit: s.")
    assert SCHEMA["$defs"]["robot"]["properties"]["position"]["description"].endswith("Unit: m.")
    assert SCHEMA["$defs"]["filter"]["properties"]["speed_limit"]["description"].endswith(
        "Unit: m/s."
    )


def test_defaults_in_the_schema_are_what_the_reader_uses() -> None:
    data = copy.deepcopy(BASE_DATA)
    for key in ("controller", "filter", "simulation"):
        del data[key]
    saved = parse_scenario(Located(data, "d")).to_data()
    for section in ("controller", "filter", "simulation", "geometry", "arena"):
        props = SCHEMA["$defs"][section]["properties"]
        for key, prop in props.items():
            if "default" in prop and key in saved[section]:
                assert saved[section][key] == prop["default"], f"{section}.{key}"


# --- documents validate ------------------------------------------------------------------


@pytest.mark.parametrize(("name", "document"), all_documents(), ids=[n for n, _ in all_documents()])
def test_known_good_documents_validate(name: str, document: Any) -> None:
    assert validate(document, SCHEMA) == []


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_scenarios())
def test_generated_scenarios_validate(data: dict[str, Any]) -> None:
    assert validate(data, SCHEMA) == []


@pytest.mark.parametrize(
    ("change", "where"),
    [
        (lambda d: d.update(zzz=1), "$"),
        (lambda d: d["team"][0].update(positon=[0, 0]), "$.team[0]"),
        (lambda d: d["team"][0].update(position=[0, 0, 0]), "$.team[0].position"),
        (lambda d: d["density"].update(kind="gauss"), "$.density"),
        (lambda d: d["density"].update(weight=1.0), "$.density"),
        (lambda d: d["simulation"].update(dt=0), "$.simulation.dt"),
        (lambda d: d["simulation"].update(steps=1.5), "$.simulation.steps"),
        (lambda d: d["terrains"][1].update(regions=["x < 0"]), "$.terrains[1]"),
        (lambda d: d["terrains"][0].pop("regions"), "$.terrains[0]"),
        (lambda d: d["species"].update({"rab+bit": {"terrains": ["ground"]}}), "$.species"),
        (lambda d: d.pop("team"), "$"),
    ],
)
def test_bad_documents_do_not_validate(change: Any, where: str) -> None:
    data = copy.deepcopy(BASE_DATA)
    change(data)
    problems = validate(data, SCHEMA)
    assert problems, "the schema accepted a bad document"
    assert any(w.startswith(where) for w, _ in problems), problems
    assert reader_error(data) is not None  # and so does the reader


def test_with_the_jsonschema_package() -> None:
    jsonschema = pytest.importorskip("jsonschema", reason="the test extra installs jsonschema")
    validator = jsonschema.Draft202012Validator
    validator.check_schema(SCHEMA)
    for name, document in all_documents():
        errors = list(validator(SCHEMA).iter_errors(document))
        assert errors == [], name
    bad = copy.deepcopy(BASE_DATA)
    bad["filter"]["speed_limt"] = 0.2
    assert list(validator(SCHEMA).iter_errors(bad))


# --- the reader and the schema agree, section by section ----------------------------------


@pytest.mark.parametrize("section", list(PLACES))
def test_allowed_keys_agree(section: str) -> None:
    place, path = PLACES[section]
    data = copy.deepcopy(BASE_DATA)
    mapping = place(data)
    mapping["zz_not_a_key"] = 1
    exc = reader_error(data)
    assert exc is not None
    m = re.search(r"unknown key 'zz_not_a_key' \(allowed: ([^)]*)\)", str(exc))
    assert m, str(exc)
    allowed = m[1].split(", ")
    mapping.pop("zz_not_a_key")
    assert allowed == list(schema_at(path, data)["properties"])
    assert allowed == list(SECTIONS[section].allowed)


@pytest.mark.parametrize("section", list(PLACES))
def test_required_keys_agree(section: str) -> None:
    place, path = PLACES[section]
    full = load_scenario_data_with_every_key()
    prepared = copy.deepcopy(full)
    place(prepared)
    schema = schema_at(path, prepared)
    for key in list(schema["properties"]):
        data = copy.deepcopy(full)
        m = place(data)
        if key not in m:
            continue
        m.pop(key)
        exc = reader_error(data)
        if key in schema.get("required", []):
            assert exc is not None and f"missing required key {key!r}" in str(exc), (key, exc)
        elif (section, key) not in (("terrain", "regions"), ("scenario", "terrains")):
            # regions: required unless 'rest' or 'map'; terrains: unless 'raster' (oneOfs)
            assert exc is None, (key, exc)


def load_scenario_data_with_every_key() -> dict[str, Any]:
    data = copy.deepcopy(BASE_DATA)
    data["team"][0]["gain"] = 2.0
    data["simulation"]["max_edge"] = 0.05
    data["description"] = "every key"
    full = parse_scenario(Located(data, "d")).to_data()
    return full


def _number_keys() -> list[tuple[str, str]]:
    return [
        (s, k.name)
        for s in PLACES
        for k in SECTIONS[s].keys
        if k.kind in ("number", "integer", "shape")
    ]


@pytest.mark.parametrize(("section", "key"), _number_keys())
def test_bounds_agree(section: str, key: str) -> None:
    place, path = PLACES[section]
    prepared = copy.deepcopy(BASE_DATA)
    place(prepared)
    prop = schema_at(path, prepared)["properties"][key]
    if prop.get("type") == "array":  # [nx, ny]
        prop = prop["items"]
    bad = []
    if "minimum" in prop:
        bad.append(
            prop["minimum"]
            - (1 if prop["type"] == "integer" else 1e-9 * max(1, abs(prop["minimum"])))
        )
    if "exclusiveMinimum" in prop:
        bad.append(prop["exclusiveMinimum"])
    if "maximum" in prop:
        bad.append(prop["maximum"] + (1 if prop["type"] == "integer" else 1e-9 * prop["maximum"]))
    if prop["type"] == "integer":
        bad.append(1.5)
    bad.extend([True, "1", None])
    assert len(bad) >= 4
    for value in bad:
        data = copy.deepcopy(BASE_DATA)
        mapping = place(data)
        mapping[key] = [value, 10] if key == "grid" else value
        assert validate(data, SCHEMA), (key, value)
        exc = reader_error(data)
        assert exc is not None, (key, value)
        at = (*path, key, 0) if key == "grid" else (*path, key)
        assert exc.where == f"d: {path_text(at)}", (key, value, str(exc))


@pytest.mark.parametrize(
    ("section", "key"),
    [(s, k.name) for s in PLACES for k in SECTIONS[s].keys if k.kind == "choice"],
)
def test_choices_agree(section: str, key: str) -> None:
    place, path = PLACES[section]
    prepared = copy.deepcopy(BASE_DATA)
    place(prepared)
    prop = schema_at(path, prepared)["properties"][key]
    choices = [prop["const"]] if "const" in prop else prop["enum"]
    assert choices == list(SECTIONS[section].key(key).choices)
    for value in choices:
        data = copy.deepcopy(BASE_DATA)
        place(data)[key] = value
        assert validate(data, SCHEMA) == [] and reader_error(data) is None, value
    data = copy.deepcopy(BASE_DATA)
    place(data)[key] = "not-a-choice"
    assert validate(data, SCHEMA) and reader_error(data) is not None
