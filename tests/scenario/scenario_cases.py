"""Shared inputs of the scenario tests: a small valid scenario, ways to run the loader, and a
hypothesis strategy of valid scenarios (imported by the tests as ``scenario_cases``)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from hypothesis import assume
from hypothesis import strategies as st

from terracover.scenario import LABEL_PATTERN, NAME_PATTERN, Scenario
from terracover.scenario.load import scenario_from_text

#: A small valid scenario; the bad-input table edits it. Line numbers matter (see the table).
BASE = """\
name: base
arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}
terrains:
  - name: ground
    regions:
      - ["x >= 0"]
  - name: water
    rest: true
species:
  rabbit: {terrains: [ground]}
  turtle: {terrains: [ground, water]}
density:
  kind: gaussian
  mean: [0.0, 0.0]
  covariance: [[0.3, 0.0], [0.0, 0.3]]
team:
  - {species: rabbit, position: [0.4, 0.6]}
  - {species: turtle, position: [-0.5, 0.2]}
controller: {gain: 1.0}
filter:
  speed_limit: 0.2
simulation:
  dt: 0.033
  steps: 100
"""

DOCS = Path(__file__).resolve().parents[2] / "docs" / "scenarios.md"

#: The built-in scenarios written with the keys documented in docs/scenarios.md. (Built-ins
#: that use terrain maps, ``terrains[i].map`` and ``raster``, need reader support that is not
#: written yet; test_builtins.py marks them.)
PAPER = ("paper-exp1", "paper-exp2")


def load_checked(text: str, source: str = "s.yaml") -> Scenario:
    """Parse, build the world and locate the team: every check the loader makes."""
    scenario = scenario_from_text(text, source)
    scenario.world  # noqa: B018 - builds and checks the geometry
    scenario.locate_team()
    return scenario


def doc_yaml_blocks() -> list[str]:
    """The ```yaml blocks of docs/scenarios.md."""
    blocks, current = [], None
    for line in DOCS.read_text(encoding="utf-8").splitlines():
        if current is None and line.strip() == "```yaml":
            current = []
        elif current is not None and line.strip() == "```":
            blocks.append("\n".join(current) + "\n")
            current = None
        elif current is not None:
            current.append(line)
    return blocks


# --- hypothesis: valid scenario data ----------------------------------------------------------


def valid_scenarios() -> st.SearchStrategy[dict[str, Any]]:
    """Plain data of random scenarios that pass :func:`parse_scenario` (the world is not built).

    Optional sections and keys are left out at random, so defaults are exercised too.
    """
    return st.composite(_scenario)()


def _maybe(
    draw: st.DrawFn, out: dict[str, Any], key: str, strategy: st.SearchStrategy[Any]
) -> None:
    if draw(st.booleans()):
        out[key] = draw(strategy)


def _scenario(draw: st.DrawFn) -> dict[str, Any]:
    finite = {"allow_nan": False, "allow_infinity": False}
    names = st.from_regex(NAME_PATTERN, fullmatch=True).filter(lambda s: len(s) <= 12)
    data: dict[str, Any] = {
        "name": draw(
            st.text(min_size=1, max_size=30).filter(lambda s: bool(re.fullmatch(LABEL_PATTERN, s)))
        )
    }
    _maybe(draw, data, "description", st.text(max_size=40))
    xmin = draw(st.floats(-100, 100, **finite))
    ymin = draw(st.floats(-100, 100, **finite))
    width = draw(st.floats(0.01, 100, **finite))
    height = draw(st.floats(0.01, 100, **finite))
    xmax, ymax = xmin + width, ymin + height
    assume(xmax - xmin >= 1e-3 and ymax - ymin >= 1e-3)
    data["arena"] = {"xmin": xmin, "xmax": xmax, "ymin": ymin, "ymax": ymax}
    side = max(xmax - xmin, ymax - ymin)
    if draw(st.booleans()):
        data["geometry"] = {}
        _maybe(
            draw,
            data["geometry"],
            "tolerance",
            st.floats(1e-7, 1e-3).map(lambda f: min(0.1, side * f)),
        )
        _maybe(draw, data["geometry"], "resolution", st.integers(8, 4000))
    inequality = st.floats(-100, 100, **finite).map(lambda c: f"x >= {c!r}") | st.sampled_from(
        [
            "x**2 + y**2 <= 1",
            "2*x**2 - y**2 - 1 >= 0",
            "x < 0",
            "sin(x) + cos(2*y) > 0.5",
            "abs(x - y) <= 0.3",
        ]
    )
    terrain_names = draw(st.lists(names, min_size=1, max_size=3, unique=True))
    rest = draw(st.integers(-1, len(terrain_names) - 1))
    data["terrains"] = [
        {"name": n, "rest": True}
        if k == rest
        else {
            "name": n,
            "regions": draw(
                st.lists(st.lists(inequality, min_size=1, max_size=2), min_size=1, max_size=2)
            ),
        }
        for k, n in enumerate(terrain_names)
    ]
    species_names = draw(st.lists(names, min_size=1, max_size=3, unique=True))
    data["species"] = {
        s: {"terrains": draw(st.lists(st.sampled_from(terrain_names), min_size=1, unique=True))}
        for s in species_names
    }

    def gaussian() -> dict[str, Any]:
        sx = draw(st.floats(0.01, 2.0)) * side
        sy = draw(st.floats(0.01, 2.0)) * side
        rho = draw(st.floats(-0.9, 0.9))
        mean = [
            xmin + draw(st.floats(0, 1)) * (xmax - xmin),
            ymin + draw(st.floats(0, 1)) * (ymax - ymin),
        ]
        return {"mean": mean, "covariance": [[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]]}

    kind = draw(st.sampled_from(["gaussian", "mixture", "uniform"]))
    if kind == "gaussian":
        data["density"] = {"kind": "gaussian", **gaussian()}
    elif kind == "mixture":
        comps = []
        for _ in range(draw(st.integers(1, 3))):
            comp = gaussian()
            _maybe(draw, comp, "weight", st.floats(0.01, 100))
            comps.append(comp)
        data["density"] = {"kind": "mixture", "components": comps}
    else:
        data["density"] = {"kind": "uniform"}
        _maybe(draw, data["density"], "value", st.floats(1e-3, 1e3))
    cells = draw(
        st.lists(
            st.tuples(st.integers(0, 99), st.integers(0, 99)), min_size=1, max_size=6, unique=True
        )
    )
    team = []
    for i, j in cells:
        robot: dict[str, Any] = {
            "species": draw(st.sampled_from(species_names)),
            "position": [
                xmin + (i + 0.5) / 100 * (xmax - xmin),
                ymin + (j + 0.5) / 100 * (ymax - ymin),
            ],
        }
        _maybe(draw, robot, "gain", st.floats(0.01, 10))
        team.append(robot)
    data["team"] = team
    if draw(st.booleans()):
        data["controller"] = {}
        _maybe(draw, data["controller"], "gain", st.floats(0.01, 10))
    if draw(st.booleans()):
        f: dict[str, Any] = {}
        _maybe(
            draw,
            f,
            "alpha",
            st.fixed_dictionaries(
                {"kind": st.just("cubic")}, optional={"coefficient": st.floats(0.1, 1000)}
            )
            | st.fixed_dictionaries(
                {"kind": st.just("linear")}, optional={"gamma": st.floats(0.1, 100)}
            ),
        )
        _maybe(draw, f, "speed_limit", st.floats(0.01, 5))
        _maybe(draw, f, "combine", st.sampled_from(["each", "min"]))
        _maybe(draw, f, "walls", st.booleans())
        _maybe(draw, f, "on_infeasible", st.sampled_from(["hold", "raise"]))
        _maybe(draw, f, "enabled", st.booleans())
        data["filter"] = f
    if draw(st.booleans()):
        s: dict[str, Any] = {}
        _maybe(draw, s, "dt", st.floats(1e-4, 1))
        _maybe(draw, s, "steps", st.integers(0, 10_000))
        _maybe(draw, s, "tolerance", st.floats(0, 0.1))
        _maybe(draw, s, "partition", st.sampled_from(["capable", "paper"]))
        _maybe(draw, s, "backend", st.sampled_from(["exact", "grid"]))
        _maybe(draw, s, "record_both", st.booleans())
        _maybe(draw, s, "grid", st.lists(st.integers(1, 4000), min_size=2, max_size=2))
        _maybe(draw, s, "max_edge", st.floats(1e-4, 1).map(lambda f: f * side))
        _maybe(draw, s, "order", st.integers(1, 64))
        data["simulation"] = s
    return data
