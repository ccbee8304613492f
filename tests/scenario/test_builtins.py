"""Every built-in scenario loads, builds its world and places its team."""

from __future__ import annotations

import pytest
import yaml
from scenario_cases import PAPER
from schema_lite import validate

from terracover.scenario.jsonschema import scenario_json_schema
from terracover.scenario.load import builtin_names, load_scenario
from terracover.scenario.summary import describe


def _undeclared_keys(name: str) -> list[str]:
    """Keys of a built-in scenario that the scenario schema does not declare."""
    from importlib import resources

    text = (resources.files("terracover.scenario") / "builtin" / f"{name}.yaml").read_text("utf-8")
    problems = validate(yaml.safe_load(text), scenario_json_schema())
    return sorted({where for where, problem in problems if problem == "no value is allowed here"})


def test_the_paper_scenarios_are_built_in() -> None:
    assert set(PAPER) <= set(builtin_names())


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_keys_are_in_the_schema(name: str) -> None:
    assert _undeclared_keys(name) == []


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_loads(name: str) -> None:
    scenario = load_scenario(name)
    text = describe(scenario)  # builds the world (and synthesised barriers), locates the team
    assert text.startswith(f"scenario {name}: valid (builtin:{name})")


@pytest.mark.parametrize("name", PAPER)
def test_paper_teams(name: str) -> None:
    scenario = load_scenario(name)
    world = scenario.world
    domains = [world.domains[int(k)].name for k in scenario.locate_team()]
    counts = {(s, d): 0 for s, d in zip(scenario.species_of_team, domains, strict=True)}
    for key in zip(scenario.species_of_team, domains, strict=True):
        counts[key] += 1
    if name == "paper-exp1":  # 5 rabbits and 5 turtles, all on the ground
        assert counts == {("rabbit", "ground"): 5, ("turtle", "ground+water"): 5}
        assert all(p[0] >= 0 for p in scenario.positions.tolist())
    else:  # 3 rabbits on each ground region, 4 turtles starting on the ground
        assert counts == {
            ("rabbit", "ground.1"): 3,
            ("rabbit", "ground.2"): 3,
            ("turtle", "ground+water"): 4,
        }
        turtles = [i for i, s in enumerate(scenario.species_of_team) if s == "turtle"]
        atoms = world.atom_at(scenario.positions[turtles])
        assert {world.atoms[int(a)].terrain for a in atoms} == {"ground"}
