"""Located YAML: positions of values and keys, the number syntax, and what is refused."""

from __future__ import annotations

import pytest

from terracover.errors import ScenarioError
from terracover.scenario.yamlsource import (
    MAX_DOCUMENT_BYTES,
    Located,
    dump_yaml,
    load_yaml,
    path_text,
)

TEXT = """\
a:
  b: [1, 2.5, 1e-3]
  c: {d: true, e: null}
list:
  - x: 1
"""


def test_marks_of_values_and_keys() -> None:
    loc = load_yaml(TEXT, "t.yaml")
    assert loc.data == {
        "a": {"b": [1, 2.5, 0.001], "c": {"d": True, "e": None}},
        "list": [{"x": 1}],
    }
    assert loc.where(("a", "b", 2)) == "t.yaml:2:15: a.b[2]"
    assert loc.where(("a", "c", "e")) == "t.yaml:3:19: a.c.e"
    assert loc.where(("a", "c", "e"), key=True) == "t.yaml:3:16: a.c.e"
    assert loc.where(("list", 0, "x")) == "t.yaml:5:8: list[0].x"
    # A path below a recorded one uses its nearest recorded ancestor.
    assert loc.where(("list", 0, "x", "deeper")) == "t.yaml:5:8: list[0].x.deeper"
    assert loc.where(()) == "t.yaml:1:1"


def test_data_without_marks() -> None:
    loc = Located({"a": 1}, "data")
    assert loc.where(("a",)) == "data: a"
    assert str(loc.error(("a",), "bad")) == "data: a: bad"


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("1e-3", 0.001),
        ("1.5e3", 1500.0),
        ("-2E+2", -200.0),
        (".5e1", 5.0),
        ("1.0e-3", 0.001),
        ("1_000", 1000),
        ("0.25", 0.25),
        ("'1e3'", "1e3"),
        ("1e", "1e"),
        ("e5", "e5"),
        (".inf", float("inf")),
    ],
)
def test_numbers(text: str, value: object) -> None:
    assert load_yaml(f"v: {text}").data["v"] == value


@pytest.mark.parametrize(
    "value", ["1e3", "1.5E-2", "true", "null", "~", "0x1F", "12", "yes", "-.inf"]
)
def test_dump_quotes_strings_that_read_as_other_things(value: str) -> None:
    assert load_yaml(dump_yaml({"v": value})).data == {"v": value}


def test_dump_round_trips_odd_strings() -> None:
    for value in [
        "",
        " lead",
        "trail ",
        "a: b",
        "#x",
        "- x",
        "\x00\x85\u2028 end",
        "é ☃ 𝄞",
        "\t\n",
    ]:
        assert load_yaml(dump_yaml({"v": value})).data == {"v": value}, value


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "a: &x 1\nb: *x\n",
            "s:2:4: expected plain data, found a YAML alias (*name); write the value out",
        ),
        ("a: !!binary aGk=\n", "s:1:4: expected plain data, found the YAML tag '!!binary'"),
        (
            "a: !!timestamp 2001-12-14\n",
            "s:1:4: expected plain data, found the YAML tag '!!timestamp'",
        ),
        ("a: 2001-12-14\n", "s:1:4: expected plain data, found the YAML tag '!!timestamp'"),
        ("a: !custom x\n", "s:1:4: expected plain data, found the YAML tag '!custom'"),
        ("a: !!set {x}\n", "s:1:4: expected plain data, found the YAML tag '!!set'"),
        ("? [a]\n: 1\n", "s:1:3: expected a string as key, found a collection (put it in quotes)"),
        ("true: 1\n", "s:1:1: expected a string as key, found true (put it in quotes)"),
        ("a: 1\na: 2\n", "s:2:1: a: expected each key once, found 'a' again (first on line 1)"),
        ("a: " + "[" * 100_000, "s:1:67: document too deeply nested (at most 64 levels)"),
        ("a: " + "[" * 64 + "]" * 64, "s:1:67: document too deeply nested (at most 64 levels)"),
        ("null\n", "s: the file is empty"),
        (
            "\x00",
            "s: malformed YAML: unacceptable character #x0000: special characters are not allowed "
            'in "<unicode string>", position 0',
        ),
    ],
)
def test_refused(text: str, message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        load_yaml(text, "s")
    assert str(info.value) == message


def test_billion_laughs_is_refused_at_once() -> None:
    lol = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n"
        for p, c in zip("abcdefgh", "bcdefghi", strict=True)
    )
    with pytest.raises(ScenarioError, match="alias"):
        load_yaml(lol, "s")


def test_too_large() -> None:
    with pytest.raises(ScenarioError, match=f"larger than {MAX_DOCUMENT_BYTES} bytes"):
        load_yaml("a: " + "x" * MAX_DOCUMENT_BYTES, "s")


def test_path_text() -> None:
    assert path_text(("team", 3, "position")) == "team[3].position"
    assert path_text(("species", "rab bit", "terrains", 0)) == "species['rab bit'].terrains[0]"
    assert path_text(("a.b",)) == "['a.b']"


@pytest.mark.parametrize(
    ("text", "reads_as"), [("yes", "true"), ("No", "false"), ("ON", "true"), ("off", "false")]
)
def test_yaml_1_1_booleans_are_refused_with_a_hint(text: str, reads_as: str) -> None:
    with pytest.raises(ScenarioError) as info:
        load_yaml(f"terrain:\n  rest: {text}\n", "s.yaml")
    assert str(info.value) == (
        f"s.yaml:2:9: terrain.rest: expected true or false, found {text!r}, which YAML 1.1 "
        f"reads as {reads_as}; write true or false (or quote it for a string)"
    )


@pytest.mark.parametrize("text", ["true", "false", "True", "FALSE"])
def test_true_and_false_are_booleans(text: str) -> None:
    assert load_yaml(f"v: {text}").data == {"v": text.lower() == "true"}


def test_quoted_yes_is_a_string() -> None:
    assert load_yaml("v: 'yes'").data == {"v": "yes"}
