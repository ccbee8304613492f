"""docs/scenarios.md: its examples are valid, and its key tables and limits match the code."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from scenario_cases import DOCS, doc_yaml_blocks, load_checked

from terracover.expr import CONSTANTS, FUNCTIONS, MAX_DEPTH, MAX_EXPONENT, MAX_LENGTH
from terracover.io.team import read_team_csv
from terracover.scenario import LIMITS, SECTIONS
from terracover.scenario.jsonschema import markdown_table

TEXT = DOCS.read_text(encoding="utf-8")


def test_the_docs_have_examples() -> None:
    blocks = doc_yaml_blocks()
    assert len(blocks) >= 2
    assert any("kind: mixture" in b for b in blocks)


@pytest.mark.parametrize("index", range(len(doc_yaml_blocks())))
def test_every_yaml_example_is_valid(index: int) -> None:
    load_checked(doc_yaml_blocks()[index], f"docs/scenarios.md block {index}")


def test_the_csv_example_is_a_valid_team(tmp_path: Path) -> None:
    csv_text = TEXT.split("```csv\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "team.csv"
    path.write_text(csv_text, encoding="utf-8")
    scenario = load_checked(doc_yaml_blocks()[0]).with_team(read_team_csv(path))
    assert len(scenario.locate_team()) == 2


@pytest.mark.parametrize("section", list(SECTIONS))
def test_every_key_table_is_current(section: str) -> None:
    """Each section's table is in the docs, exactly as generated from the declaration."""
    marker = f"<!-- table:{section} -->\n"
    assert marker in TEXT, f"no table for {section}"
    assert marker + markdown_table(section) + "\n" in TEXT, (
        f"the table of {section} is out of date; regenerate the tables with "
        "python -m terracover.doctables docs/scenarios.md"
    )


def test_every_key_is_documented_once() -> None:
    tables = re.findall(r"<!-- table:([\w.-]+) -->", TEXT)
    assert sorted(tables) == sorted(SECTIONS)


def _limits_row(what: str) -> str:
    m = re.search(rf"^\| {re.escape(what)} \| (.+) \|$", TEXT, re.M)
    assert m, what
    return m[1].replace(" ", "")


@pytest.mark.parametrize(
    ("what", "key"),
    [
        ("robots in a team (scenario or CSV)", "robots"),
        ("simulation steps", "steps"),
        ("terrains", "terrains"),
        ("regions, in all terrains together", "regions"),
        ("inequalities in one region", "inequalities"),
        ("inequalities, in all terrains together", "inequalities_total"),
        ("pieces of terrain boundary on the geometry grid, all together", "boundary_curves"),
        ("characters of an inequality", "expression_length"),
        ("species", "species"),
        ("mixture components", "mixture_components"),
    ],
)
def test_limits_table_matches(what: str, key: str) -> None:
    assert _limits_row(what) == str(LIMITS[key])


def test_expression_language_matches_the_parser() -> None:
    section = TEXT.split("## Inequalities", 1)[1].split("## Limits", 1)[0]
    for name in (*FUNCTIONS, *CONSTANTS):
        assert f"`{name}`" in section, name
    assert f"at most {MAX_LENGTH} characters" in section
    assert f"at most {MAX_DEPTH} nesting levels" in section
    assert f"at most {MAX_EXPONENT:g}" in section


def test_the_paper_assumptions_are_stated() -> None:
    paper = TEXT.split("## The paper's scenarios", 1)[1]
    for phrase in (
        "`2*x**2 - y**2 - 1 >= 0` and `x < 0`",
        "`x + y**2 - 1 >= 0` and\n  `x + y - 0.7 >= 0`",
        "5 rabbits and 5\nturtles",
        "3 rabbits on each of the two ground\nregions and 4 turtles",
    ):
        assert phrase in paper, phrase
