"""Round trip: a scenario loaded and saved gives the same scenario, and nothing given is lost."""

from __future__ import annotations

import copy
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from scenario_cases import BASE, PAPER, doc_yaml_blocks, load_checked, valid_scenarios

from terracover.scenario import Scenario, parse_scenario
from terracover.scenario.load import dump_scenario, load_scenario, scenario_from_text
from terracover.scenario.yamlsource import Located, dump_yaml, load_yaml


def assert_round_trip(scenario: Scenario) -> None:
    text = dump_scenario(scenario)
    again = scenario_from_text(text, "dumped.yaml")
    assert again.to_data() == scenario.to_data()
    assert dump_scenario(again) == text  # the text is stable too
    # The plain data path (used by the study runner's workers) agrees.
    assert parse_scenario(Located(scenario.to_data(), "data")).to_data() == scenario.to_data()


def normalised(data: dict[str, Any]) -> dict[str, Any]:
    """Scenario data with regions written as bare strings turned into lists (as read)."""
    out = copy.deepcopy(data)
    for t in out.get("terrains", []):
        t["regions"] = [[r] if isinstance(r, str) else r for r in t.get("regions", [])] or None
        if t["regions"] is None:
            del t["regions"]
    return out


def contains(given: Any, full: Any) -> bool:
    """Every value of ``given`` is in ``full`` (which may add defaults)."""
    if isinstance(given, dict):
        return isinstance(full, dict) and all(
            k in full and contains(v, full[k]) for k, v in given.items()
        )
    if isinstance(given, list):
        return (
            isinstance(full, list) and len(given) == len(full) and all(map(contains, given, full))
        )
    return bool(given == full) and isinstance(given, bool) == isinstance(full, bool)


@pytest.mark.parametrize("name", PAPER)
def test_builtin_round_trip(name: str) -> None:
    scenario = load_scenario(name)
    assert_round_trip(scenario)
    raw = yaml.safe_load(load_yaml_text(name))
    assert contains(raw, scenario.to_data())


def load_yaml_text(name: str) -> str:
    from importlib import resources

    return (resources.files("terracover.scenario") / "builtin" / f"{name}.yaml").read_text("utf-8")


@pytest.mark.parametrize("index", range(len(doc_yaml_blocks())))
def test_doc_example_round_trip(index: int) -> None:
    text = doc_yaml_blocks()[index]
    scenario = load_checked(text, "docs.yaml")
    assert_round_trip(scenario)
    assert contains(normalised(load_yaml(text).data), scenario.to_data())


def test_base_round_trip_keeps_the_world() -> None:
    scenario = load_checked(BASE)
    again = scenario_from_text(dump_scenario(scenario))
    assert [d.name for d in again.world.domains] == [d.name for d in scenario.world.domains]
    assert again.locate_team().tolist() == scenario.locate_team().tolist()


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_scenarios())
def test_generated_round_trip(data: dict[str, Any]) -> None:
    scenario = scenario_from_text(dump_yaml(data), "generated.yaml")
    assert contains(data, scenario.to_data())
    assert_round_trip(scenario)


def test_dump_is_plain_safe_yaml() -> None:
    text = dump_scenario(load_scenario("paper-exp2"))
    assert yaml.safe_load(text) == load_scenario("paper-exp2").to_data()
    assert text.startswith("name: paper-exp2\n")
    assert "!!" not in text and "&" not in text


def test_strings_that_look_like_numbers_survive() -> None:
    data = yaml.safe_load(BASE)
    data["description"] = "1e5"
    scenario = scenario_from_text(dump_yaml(data))
    assert scenario.description == "1e5"
    assert scenario_from_text(dump_scenario(scenario)).description == "1e5"


def test_regions_given_as_bare_strings() -> None:
    scenario = scenario_from_text(BASE.replace('      - ["x >= 0"]', '      - "x >= 0"'))
    assert scenario.to_data()["terrains"][0]["regions"] == [["x >= 0"]]
    assert_round_trip(scenario)


def test_with_team_round_trip(base_scenario: Scenario) -> None:
    from terracover.scenario import RobotSpec

    other = base_scenario.with_team([RobotSpec("turtle", (0.1, 0.2), 3.0)])
    assert other.world is base_scenario.world  # shared, not rebuilt
    assert_round_trip(other)
    assert other.to_data()["team"] == [{"species": "turtle", "position": [0.1, 0.2], "gain": 3.0}]
