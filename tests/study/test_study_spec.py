"""Study files: validation with located errors, expansion into runs, keys and seeds."""

from __future__ import annotations

import hashlib
import json
import re

import pytest
from study_helpers import TINY, make_study

from terracover.errors import ScenarioError
from terracover.scenario import load_scenario
from terracover.study import DYNAMICS, study_from_text
from terracover.study.spec import KEY_VERSION, canonical_json


def test_tiny_study_expands_to_its_grid_times_replicates(tiny):
    runs = tiny.runs()
    assert len(runs) == 2 * 2 * 3
    assert [r.index for r in runs] == list(range(12))
    assert len({r.key for r in runs}) == 12
    assert tiny.varied == ("mix", "partition")
    assert runs[0].params == {
        "team_size": 4,
        "steps": 20,
        "mix": {"rabbit": 1.0, "turtle": 1.0},
        "partition": "capable",
    }
    assert runs[0].counts == {"rabbit": 2, "turtle": 2}
    assert runs[-1].counts == {"rabbit": 1, "turtle": 3}


def test_key_is_the_hash_of_the_canonical_json_of_params_and_seed(tiny):
    run = tiny.runs()[5]
    payload = {"v": KEY_VERSION, "base": tiny.base_hash, "params": run.params, "seed": run.seed}
    assert run.key == hashlib.sha256(canonical_json(payload).encode()).hexdigest()[:20]
    assert canonical_json({"b": [1.5, "x"], "a": None}) == '{"a":null,"b":[1.5,"x"]}'


def test_keys_are_stable_across_loads_and_when_the_study_grows(tmp_path, tiny):
    again = make_study(tmp_path, TINY)
    assert [r.key for r in again.runs()] == [r.key for r in tiny.runs()]
    bigger = make_study(tmp_path, TINY.replace("replicates: 3", "replicates: 5"), "big.yaml")
    assert {r.key for r in tiny.runs()} < {r.key for r in bigger.runs()}
    other_seed = make_study(tmp_path, TINY.replace("seed: 11", "seed: 12"), "seed.yaml")
    assert not {r.key for r in tiny.runs()} & {r.key for r in other_seed.runs()}


def test_runs_that_differ_only_in_controller_settings_share_their_starts(tiny):
    runs = tiny.runs()
    by = {(r.params["mix"]["turtle"], r.params["partition"], r.replicate): r for r in runs}
    for mix in (1.0, 3.0):
        for rep in range(3):
            assert by[(mix, "capable", rep)].seed == by[(mix, "paper", rep)].seed
            assert by[(mix, "capable", rep)].key != by[(mix, "paper", rep)].key
    assert len({r.seed for r in runs}) == 6


def test_key_changes_with_the_base_scenario(tmp_path):
    from importlib import resources

    text = (resources.files("terracover.scenario") / "builtin" / "paper-exp2.yaml").read_text()
    (tmp_path / "mine.yaml").write_text(text.replace("gain: 3.0", "gain: 2.0"))
    a = make_study(tmp_path, TINY)
    b = make_study(tmp_path, TINY.replace("base: paper-exp2", "base: mine.yaml"), "b.yaml")
    assert a.base_hash != b.base_hash
    assert not {r.key for r in a.runs()} & {r.key for r in b.runs()}


def test_sampling_is_seeded_bounded_and_typed(tmp_path):
    text = """\
    name: sampled
    base: paper-exp2
    seed: 5
    sample:
      samples: 6
      gain: {uniform: [1.0, 4.0]}
      alpha: {loguniform: [10, 1000]}
      team_size: {integers: [3, 5]}
      partition: {choice: [capable, paper]}
    fixed: {dynamics: single-integrator}
    """
    a, b = make_study(tmp_path, text), make_study(tmp_path, text, "again.yaml")
    assert a.draws() == b.draws()
    assert len(a.runs()) == 6
    for d in a.draws():
        assert 1.0 <= d["gain"] <= 4.0 and isinstance(d["gain"], float)
        assert d["alpha"]["kind"] == "cubic" and 10 <= d["alpha"]["coefficient"] <= 1000
        assert d["team_size"] in (3, 4, 5) and isinstance(d["team_size"], int)
        assert d["partition"] in ("capable", "paper")
    assert a.varied == ("gain", "alpha", "team_size", "partition")


def test_base_starts_keep_the_base_team(tmp_path):
    s = make_study(
        tmp_path, "name: b\nbase: paper-exp2\nfixed: {starts: base}\ngrid: {gain: [1, 2.5]}\n"
    )
    runs = s.runs()
    assert [r.params["gain"] for r in runs] == [1.0, 2.5]
    assert runs[0].counts == {"rabbit": 6, "turtle": 4}


def test_dynamics_is_checked_against_the_scenario_kinds(tmp_path):
    ok = make_study(
        tmp_path, "name: d\nbase: paper-exp2\ngrid: {dynamics: [single-integrator, unicycle]}\n"
    )
    assert ok.grid["dynamics"] == ["single-integrator", "unicycle"]
    assert DYNAMICS == ("single-integrator", "unicycle")
    with pytest.raises(
        ScenarioError,
        match=r"study.yaml:3:\d+: grid.dynamics\[1\]: expected one of single-integrator, "
        r"unicycle, found 'unicycel'; did you mean 'unicycle'\?",
    ):
        make_study(
            tmp_path, "name: d\nbase: paper-exp2\ngrid: {dynamics: [single-integrator, unicycel]}\n"
        )


BAD = [
    # (text, location, message)
    (
        "name: x\nbase: paper-exp2\nreplicate: 3\n",
        r"study.yaml:3:12: replicate",
        "unknown key 'replicate'; did you mean 'replicates'",
    ),
    (
        "name: x\nbase: paper-exp2\ngrid:\n  partition: [capable, papper]\n",
        r"study.yaml:4:24: grid.partition\[1\]",
        "did you mean 'paper'",
    ),
    (
        "name: x\nbase: paper-exp2\ngrid:\n  mix:\n    - {rabit: 1, turtle: 2}\n",
        r"study.yaml:5:15: grid.mix\[0\].rabit",
        "unknown species 'rabit'",
    ),
    (
        "name: x\nbase: paper-exp2\nfixed:\n  gain: -1\n",
        r"study.yaml:4:9: fixed.gain",
        "expected a number > 0, found -1",
    ),
    (
        "name: x\nbase: paper-exp2\ngrid:\n  temperature: [1]\n",
        r"study.yaml:4:16: grid.temperature",
        "unknown parameter 'temperature'",
    ),
    (
        "name: x\nbase: paper-exp2\nfixed: {steps: 10}\ngrid: {steps: [5, 6]}\n",
        r"study.yaml:4:\d+: grid.steps",
        "already given in 'fixed'",
    ),
    (
        "name: x\nbase: paper-exp2\nsample:\n  samples: 2\n  partition: {uniform: [0, 1]}\n",
        r"study.yaml:5:\d+: sample.partition.uniform",
        "use choice",
    ),
    (
        "name: x\nbase: paper-exp2\nsample:\n  gain: {uniform: [0, 1]}\n",
        r"study.yaml:4:3: sample",
        "missing required key 'samples'",
    ),
    (
        "name: x\nbase: paper-exp2\nsample:\n  samples: 2\n  gain: {uniform: [2, 1]}\n",
        r"study.yaml:5:\d+: sample.gain.uniform",
        "low < high",
    ),
    (
        "name: x\nbase: paper-exp2\nfixed: {starts: base}\ngrid: {team_size: [3, 4]}\n",
        r"study.yaml:4:\d+: grid.team_size",
        "cannot be set with 'starts: base'",
    ),
    ("name: x\nbase: paper-exp9\n", r"study.yaml:2:7: base", "no built-in scenario 'paper-exp9'"),
    ("name: x\nbase: paper-exp2\nreplicates: 0\n", r"study.yaml:3:13: replicates", "from 1 to"),
    (
        "name: x\nbase: paper-exp2\nmetrics: [final_cost, cost]\n",
        r"study.yaml:3:\d+: metrics\[1\]",
        "expected one of",
    ),
    (
        "name: x\nbase: paper-exp2\ngrid: {mix: [{rabbit: 0}]}\n",
        r"study.yaml:3:\d+: grid.mix\[0\]",
        "must not all be zero",
    ),
    ("name: x\nbase: [paper-exp2\n", r"study.yaml:\d+:\d+", "malformed YAML"),
    ("base: paper-exp2\n", r"study.yaml:1:1", "missing required key 'name'"),
]


@pytest.mark.parametrize(("text", "where", "message"), BAD)
def test_a_bad_study_file_gets_a_located_error(tmp_path, text, where, message):
    with pytest.raises(ScenarioError) as info:
        make_study(tmp_path, text)
    assert info.value.where is not None
    full = str(info.value)
    assert re.search(where, full), full
    assert message in full, full


def test_errors_of_the_base_scenario_name_the_base_file(tmp_path):
    (tmp_path / "broken.yaml").write_text("name: broken\nterrains: 3\n")
    with pytest.raises(ScenarioError, match=r"broken.yaml"):
        make_study(tmp_path, "name: x\nbase: broken.yaml\n")


def test_study_from_text_names_its_source():
    with pytest.raises(ScenarioError, match=r"^mine:1:7: name: expected a string"):
        study_from_text("name: 3\nbase: paper-exp2\n", "mine")


def test_manifest_is_json(tiny):
    m = json.loads(json.dumps(tiny.manifest()))
    assert m["grid"]["mix"] == ["rabbit=1,turtle=1", "rabbit=1,turtle=3"]
    assert m["varied"] == ["mix", "partition"]
    assert "min_barrier_rabbit" in m["metric_columns"]


def test_every_named_dynamics_can_be_built():
    base = load_scenario("paper-exp2")
    for kind in DYNAMICS:
        assert base.with_settings(dynamics=kind).dynamics.kind == kind


def test_the_communication_radius_is_a_study_parameter(tmp_path):
    study = make_study(
        tmp_path,
        "name: comm\nbase: paper-exp2\nfixed: {steps: 5}\n"
        "grid:\n  communication_radius: [0.5, 1.0, 8.0]\n",
    )
    assert study.varied == ("communication_radius",)
    assert [r.params["communication_radius"] for r in study.runs()] == [0.5, 1.0, 8.0]
    with pytest.raises(ScenarioError, match=r"communication_radius\[1\]: expected a number > 0"):
        make_study(
            tmp_path,
            "name: comm\nbase: paper-exp2\ngrid:\n  communication_radius: [0.5, -1.0]\n",
            "bad.yaml",
        )
