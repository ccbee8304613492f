"""Fuzzing the loader: whatever the text, it raises ScenarioError (one line) or loads.

"The loader" is everything a command does with a scenario file: parse and validate the text,
build the world and locate the team. Random YAML documents, random edits of a built-in
scenario's text, random values put in random places of a valid scenario, and random expression
strings in a terrain region must never raise anything but :class:`ScenarioError`. (How long
loading takes belongs in benchmarks/, not here: a wall-clock limit fails on a loaded machine.)
"""

from __future__ import annotations

import copy
import os
from importlib import resources
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from terracover.errors import ScenarioError
from terracover.expr import CONSTANTS, FUNCTIONS
from terracover.scenario import SECTIONS
from terracover.scenario.load import scenario_from_text

EXP1 = (resources.files("terracover.scenario") / "builtin" / "paper-exp1.yaml").read_text("utf-8")
EXP1_DATA = yaml.safe_load(EXP1)
#: More examples for a deeper search: TERRACOVER_FUZZ_EXAMPLES=5000 pytest tests/scenario.
EXAMPLES = int(os.environ.get("TERRACOVER_FUZZ_EXAMPLES", "150"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
FUZZ_SLOW = settings(
    FUZZ, max_examples=max(1, EXAMPLES * 2 // 5)
)  # examples that usually build a world


def run_loader(text: str) -> None:
    """Load ``text`` as a command would; only a one-line ScenarioError may escape."""
    try:
        scenario = scenario_from_text(text, "fuzz.yaml")
        scenario.world  # noqa: B018 - builds and checks the geometry
        scenario.locate_team()
    except ScenarioError as exc:
        message = str(exc)
        assert message.startswith("fuzz.yaml"), message
        assert "\n" not in message and "\r" not in message, message


def dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


# --- random documents ---------------------------------------------------------------------

KEYS = sorted({k.name for s in SECTIONS.values() for k in s.keys} | {"rabbit", "turtle"})
scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
    | st.sampled_from(["x >= 0", "ground", "water", "rabbit", "gaussian", "mixture", "rest"])
)
keys = st.sampled_from(KEYS) | st.text(max_size=10)
documents = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(keys, inner, max_size=6),
    max_leaves=40,
)


@FUZZ
@given(documents)
def test_random_documents(doc: Any) -> None:
    run_loader(dump(doc))


@FUZZ
@given(st.text(max_size=200))
def test_random_text(text: str) -> None:
    run_loader(text)


# --- random edits of a built-in scenario's text ----------------------------------------------

edit_chars = st.sampled_from(list(" \n\t-:[]{},'\"#&*!|>%@`0123456789.exyz_+=<")) | st.characters()
edits = st.lists(
    st.tuples(
        st.sampled_from(["insert", "delete", "replace"]),
        st.integers(min_value=0, max_value=len(EXP1) - 1),
        edit_chars,
    ),
    min_size=1,
    max_size=6,
)


@FUZZ_SLOW
@given(edits)
def test_edited_builtin_text(changes: list[tuple[str, int, str]]) -> None:
    text = EXP1
    for op, pos, char in changes:
        pos = min(pos, len(text))
        if op == "insert":
            text = text[:pos] + char + text[pos:]
        elif op == "delete":
            text = text[:pos] + text[pos + 1 :]
        else:
            text = text[:pos] + char + text[pos + 1 :]
    run_loader(text)


# --- random values in random places of a valid scenario ---------------------------------------


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(data, dict):
        for k, v in data.items():
            out.extend(_paths(v, (*prefix, k)))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out.extend(_paths(v, (*prefix, i)))
    return out


PATHS = _paths(EXP1_DATA)[1:]


@FUZZ_SLOW
@given(
    st.lists(
        st.tuples(st.sampled_from(PATHS), st.sampled_from(["set", "delete", "add"]), documents),
        min_size=1,
        max_size=3,
    ),
    st.sampled_from(KEYS),
)
def test_mutated_values(changes: list[tuple[tuple[Any, ...], str, Any]], extra: str) -> None:
    data = copy.deepcopy(EXP1_DATA)
    for path, op, value in changes:
        parent = data
        try:
            for part in path[:-1]:
                parent = parent[part]
            if op == "set":
                parent[path[-1]] = value
            elif op == "delete":
                del parent[path[-1]]
            elif isinstance(parent, dict):
                parent[extra] = value
            else:
                parent.append(value)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier change removed the place
    run_loader(dump(data))


# --- expressions in a terrain region ----------------------------------------------------------

expr_chars = st.sampled_from(
    [*"xy0123456789.+-*/()<>= ,^e_[]'\"", "**", ">=", "<=", *FUNCTIONS, *CONSTANTS]
)
expression_text = st.lists(expr_chars, max_size=40).map("".join) | st.text(max_size=60)


def _tree(depth: int) -> st.SearchStrategy[str]:
    leaf = st.sampled_from(["x", "y", "pi", "e"]) | st.floats(
        min_value=-50, max_value=50, allow_nan=False
    ).map(repr)
    if depth == 0:
        return leaf
    sub = _tree(depth - 1)
    return (
        leaf
        | st.tuples(sub, st.sampled_from(["+", "-", "*", "/"]), sub).map(
            lambda t: f"({t[0]} {t[1]} {t[2]})"
        )
        | st.tuples(sub, st.integers(min_value=-4, max_value=4)).map(lambda t: f"{t[0]}**{t[1]}")
        | st.tuples(st.sampled_from(FUNCTIONS), sub).map(lambda t: f"{t[0]}({t[1]})")
        | sub.map(lambda s: f"-{s}")
    )


inequalities = st.tuples(_tree(3), st.sampled_from([">=", ">", "<=", "<"]), _tree(1)).map(" ".join)


def _with_region(texts: list[str]) -> str:
    data = copy.deepcopy(EXP1_DATA)
    data["terrains"][0]["regions"] = [texts]
    return dump(data)


@FUZZ
@given(expression_text)
def test_random_expression_strings(text: str) -> None:
    run_loader(_with_region([text]))


@FUZZ_SLOW
@given(st.lists(inequalities, min_size=1, max_size=2))
def test_random_valid_expressions(texts: list[str]) -> None:
    assume(all(len(t) < 1000 for t in texts))
    run_loader(_with_region(texts))


def test_injection_payloads_are_refused() -> None:
    payloads = [
        "__import__('os').system('ls') >= 0",
        "x.__class__.__mro__[1].__subclasses__() >= 0",
        "(lambda: x)() >= 0",
        "[x for x in (1, 2)] >= 0",
        "{x: 1} >= 0",
        "9**9**9 >= 0",
        "x**(9**9) >= 0",
        "eval('1') >= 0",
        "exec >= 0",
        "x if y else 1 >= 0",
        "x; import os",
        "1e308*10 >= x",
        "(" * 10_000 + "x" + ")" * 10_000 + " >= 0",
        "x" + " + x" * 20_000 + " >= 0",
        "-" * 5000 + "x >= 0",
    ]
    for payload in payloads:
        try:
            scenario_from_text(_with_region([payload]), "fuzz.yaml")
        except ScenarioError as exc:
            assert str(exc).startswith("fuzz.yaml:"), exc
            assert "terrains[0].regions[0][0]: invalid inequality: " in str(exc), exc
        else:
            raise AssertionError(f"accepted {payload[:60]!r}")


@pytest.mark.parametrize("scale", [1e3, 5e5])
def test_huge_arenas_load_like_small_ones(scale: float) -> None:
    """Tolerances are relative: a scaled arena puts every robot in the same region."""
    data = copy.deepcopy(EXP1_DATA)
    data["arena"] = {k: v * scale for k, v in data["arena"].items()}
    data["density"]["covariance"] = [[0.3 * scale**2, 0.0], [0.0, 0.3 * scale**2]]
    data["team"] = [
        {"species": r["species"], "position": [v * scale for v in r["position"]]}
        for r in data["team"]
    ]
    scenario = scenario_from_text(dump(data), "big.yaml")
    small = scenario_from_text(EXP1, "small.yaml")
    assert list(scenario.locate_team()) == list(small.locate_team())
    assert len(scenario.world.domains) == len(small.world.domains)
