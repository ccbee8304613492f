"""Settings are declared once: the runtime check, the scenario reader, the JSON Schema, the docs
table, plain data and the study parameters all follow one declaration."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from terracover.control.filter import FilterConfig
from terracover.errors import ArgumentError, ScenarioError
from terracover.scenario import keys, load_scenario, scenario_from_text
from terracover.scenario.jsonschema import markdown_table, scenario_json_schema
from terracover.settings import Key, check, keys_of, setting, to_data, validate
from terracover.study import parameters, spec

SCENARIO = """\
name: s
terrains:
  - {name: ground, regions: [["x >= 0"]]}
  - {name: water, rest: true}
species:
  rabbit: {terrains: [ground]}
density: {kind: uniform}
team:
  - {species: rabbit, position: [0.5, 0.5]}
filter: {dither: VALUE}
"""


@dataclass(frozen=True)
class _FilterWithDither(FilterConfig):
    """FilterConfig and one more setting, declared on its field and nowhere else."""

    dither: float = setting(
        0.5, "A setting added by a contributor.", unit="m", minimum=0.0, maximum=2.0
    )

    def __post_init__(self) -> None:
        validate(self)


@pytest.fixture
def with_dither(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The filter section configured by the class above, as if FilterConfig had the field."""
    _, _, doc = keys.CONFIGS["filter"]
    monkeypatch.setitem(keys.CONFIGS, "filter", ("filter", _FilterWithDither, doc))
    keys.rebuild_sections()
    parameters.rebuild_parameters()
    yield
    monkeypatch.undo()
    keys.rebuild_sections()
    parameters.rebuild_parameters()


def test_a_new_setting_is_seen_everywhere(with_dither: None, tmp_path) -> None:  # type: ignore[no-untyped-def]
    # The Python API checks it.
    with pytest.raises(ArgumentError, match=r"_FilterWithDither.dither: expected a number from"):
        _FilterWithDither(dither=3.0)
    # The reader reads it, and refuses a bad value at its line, in the same words.
    sc = scenario_from_text(SCENARIO.replace("VALUE", "1.5"), "s.yaml")
    assert isinstance(sc.filter, _FilterWithDither) and sc.filter.dither == 1.5
    with pytest.raises(ScenarioError) as info:
        scenario_from_text(SCENARIO.replace("VALUE", "3"), "s.yaml")
    assert str(info.value) == "s.yaml:10:18: filter.dither: expected a number from 0 to 2, found 3"
    # Plain data, and back.
    assert sc.to_data()["filter"]["dither"] == 1.5
    # The JSON Schema and the docs table.
    prop = scenario_json_schema()["$defs"]["filter"]["properties"]["dither"]
    assert (prop["minimum"], prop["maximum"], prop["default"]) == (0.0, 2.0, 0.5)
    assert "| `dither` | number, 0 to 2 | m | `0.5` | A setting added by a contributor. |" in (
        markdown_table("filter")
    )
    # Overrides by path, and the study parameters (named by the path: it has no alias).
    assert sc.with_settings({"filter.dither": 0.25}).filter.dither == 0.25
    param = parameters.PARAMETERS["filter.dither"]
    assert (param.column, param.path) == ("float", "filter.dither")
    study = tmp_path / "study.yaml"
    study.write_text("name: d\nbase: paper-exp2\ngrid: {filter.dither: [0.1, 0.2]}\n")
    assert spec.load_study(study).grid == {"filter.dither": [0.1, 0.2]}
    study.write_text("name: d\nbase: paper-exp2\ngrid: {filter.dither: [0.1, 7]}\n")
    with pytest.raises(
        ScenarioError, match=r"grid\['filter.dither'\]\[1\]: expected a number from"
    ):
        spec.load_study(study)


def test_every_configuring_field_is_declared() -> None:
    """No field of a configuring object escapes the declaration (and so the file format)."""
    classes = [cls for _, cls, _ in keys.CONFIGS.values()]
    classes += [cls for kinds in keys.VARIANTS.values() for cls in kinds]
    for cls in classes:
        declared = {k.field for k in keys_of(cls)}
        assert declared == {f.name for f in dataclasses.fields(cls)}, cls


def test_study_aliases_and_paths_name_one_parameter(tmp_path) -> None:  # type: ignore[no-untyped-def]
    study = tmp_path / "study.yaml"
    study.write_text("name: d\nbase: paper-exp2\nfixed: {filter.speed_limit: 0.1}\n")
    assert spec.load_study(study).fixed == {"speed_limit": 0.1}
    study.write_text(
        "name: d\nbase: paper-exp2\nfixed: {speed_limit: 0.1}\ngrid: {filter.speed_limit: [1]}\n"
    )
    with pytest.raises(ScenarioError, match="already given in 'fixed'"):
        spec.load_study(study)


def test_overrides_are_checked_by_the_declaration() -> None:
    sc = load_scenario("paper-exp2")
    assert sc.with_settings(alpha={"kind": "linear", "gamma": 2}).filter.alpha.gamma == 2.0
    assert sc.with_settings({"filter.alpha.coefficient": 50}).filter.alpha.coefficient == 50.0
    uni = sc.with_settings({"dynamics": "unicycle", "dynamics.lookahead": 0.1}).dynamics
    assert (uni.kind, uni.lookahead) == ("unicycle", 0.1)
    cases = {
        "speed_limt": "unknown setting 'speed_limt'; did you mean 'speed_limit'?",
        "filter.speed_limit": "filter.speed_limit: expected a number > 0, found -1",
        "dynamics.lookahead": "dynamics.lookahead: a setting of unicycle dynamics, found single",
        "filter.alpha.gamma": "filter.alpha.gamma: a setting of linear alpha, found cubic",
        "partition": "simulation.partition: expected one of paper, capable, found a number (-1)",
    }
    for name, message in cases.items():
        with pytest.raises(ArgumentError) as info:
            sc.with_settings({name: -1})
        assert str(info.value).startswith(message), str(info.value)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        (Key("x", "number", "", positive=True), 0, "expected a number > 0, found 0"),
        (Key("x", "number", ""), float("nan"), "expected a finite number, found .nan"),
        (Key("x", "number", ""), "1", "expected a number, found a string ('1'); write it"),
        (Key("x", "integer", "", minimum=1, maximum=3), 2.5, "expected an integer from 1 to 3"),
        (Key("x", "boolean", ""), "yes", "expected true or false, found a string ('yes')"),
        (Key("x", "shape", "", minimum=1, maximum=9), (1, 10), "expected an integer from 1 to 9"),
        (Key("x", "variant", "", base=FilterConfig), 1, "expected FilterConfig"),
    ],
)
def test_check_refuses_with_what_it_expected(key: Key, value: object, message: str) -> None:
    from terracover.settings import Invalid

    with pytest.raises(Invalid) as info:
        check(key, value)
    assert str(info.value).startswith(message)


def test_to_data_leaves_out_unset_options_and_writes_variants() -> None:
    data = to_data(FilterConfig(smoothing=None))
    assert "smoothing" not in data and data["alpha"] == {"kind": "cubic", "coefficient": 100.0}
    assert FilterConfig(**{k: v for k, v in data.items() if k != "alpha"}) == FilterConfig()


@pytest.mark.parametrize("doc", ["scenarios.md", "studies.md"])
def test_the_docs_tables_are_generated_from_the_declarations(doc: str) -> None:
    from pathlib import Path

    from terracover.doctables import update_tables

    text = (Path(__file__).resolve().parents[1] / "docs" / doc).read_text(encoding="utf-8")
    assert "<!-- table:" in text
    assert update_tables(text) == text, (
        f"docs/{doc} is out of date: python -m terracover.doctables docs/{doc}"
    )
