"""Whole sections as study parameters: ``schedule``, ``density``, ``density.speed``.

Valid values run and change what the run does; invalid ones get one error located in the study
file (and exit 2 from the CLI, nothing written); keys are stable under respelling and distinct
for distinct values; the example studies run.
"""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from study_helpers import make_study, records

import terracover as tc
from terracover.errors import ScenarioError
from terracover.scenario.sections import density_at_speed
from terracover.study import study_from_text
from terracover.world.motion import MovingComponent, MovingDensity, Waypoint

pytest.importorskip("pyarrow")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "studies"

#: Four random robots on paper-exp2; robot 3 fails early (sample 3 of dt 0.033 s).
SCHEDULES = """\
name: schedules
base: paper-exp2
seed: 5
fixed: {team_size: 4, steps: 12, mission.reference_every: 4}
grid:
  schedule:
    - []
    - [{time: 0.1, fail: 3}]
    - [{time: 0.1, join: {species: turtle, position: [0.0, 0.0]}}]
"""


def _run(tmp_path: Path, text: str) -> dict[str, dict]:
    from terracover.study import run_study

    study = make_study(tmp_path, text)
    outcome = run_study(study, tmp_path / "out", workers=0)
    recs = records(tmp_path / "out")
    assert outcome.failed == 0, {r["error"] for r in recs.values()}
    return {json.dumps(r["params"], sort_keys=True): r for r in recs.values()}


def test_a_schedule_grid_runs_and_each_run_plays_its_schedule(tmp_path):
    runs = {r["params"]["schedule"][0].keys().__contains__("fail") if r["params"]["schedule"]
            else None: r for r in _run(tmp_path, SCHEDULES).values()}  # fmt: skip
    assert runs[None]["metrics"]["mission_events"] is None  # no schedule: no mission block
    assert runs[False]["metrics"]["mission_events"] == 1  # the join
    m = runs[True]["metrics"]
    assert m["mission_events"] == 1
    # capable cells: the three others reach everything the failed robot held
    assert m["unowned_mass_max"] == pytest.approx(0.0, abs=1e-9) and m["never_reowned"] == 0
    assert m["reowned_after_max_s"] == pytest.approx(0.0)
    # Lloyd's iteration only lowers the cost from where the team is: the reference is below
    assert m["tracking_max_ratio"] >= m["tracking_mean_ratio"] >= 1.0 - 1e-6
    # the three runs differ only in the schedule: one seed, the same starts (a paired design)
    assert len({r["seed"] for r in runs.values()}) == 1


def test_the_table_writes_schedules_in_words_and_the_manifest_maps_them(tmp_path):
    import pyarrow.parquet as pq

    _run(tmp_path, SCHEDULES)
    table = pq.read_table(tmp_path / "out" / "results.parquet").to_pydict()
    assert table["schedule"] == [
        "none",
        "fail 3 at 0.1 s",
        "join turtle (0, 0) at 0.1 s",
    ]
    manifest = json.loads((tmp_path / "out" / "study.json").read_text())
    assert manifest["sections"]["schedule"]["fail 3 at 0.1 s"] == [{"time": 0.1, "fail": 3}]
    assert "unowned_mass_max" in manifest["metric_columns"]


def test_a_density_and_its_speed_change_the_run(tmp_path):
    text = """\
name: moving
base: paper-exp2-moving
fixed: {team_size: 3, steps: 8, mission.reference_every: 4}
grid:
  density.speed: [0.05, 0.5]
"""
    runs = list(_run(tmp_path, text).values())
    costs = {r["params"]["density.speed"]: r["metrics"]["final_cost"] for r in runs}
    assert costs[0.05] != costs[0.5]  # the density is elsewhere at the end
    assert all(r["metrics"]["tracking_mean_ratio"] is not None for r in runs)


def test_a_speed_applies_to_the_studys_moving_densities_not_the_static_base():
    moving = (
        "{kind: moving, components: [{covariance: [[0.3, 0], [0, 0.3]], "
        "path: [{time: 0, mean: [0, 0]}, {time: 10, mean: [0.5, 0]}]}]}"
    )
    text = S + f"grid:\n  density: [{moving}]\n  density.speed: [0.1, 0.01]\n"
    runs = study_from_text(text, "s.yaml").runs()  # paper-exp2's own density does not move
    assert [r.params["density.speed"] for r in runs] == [0.1, 0.01]
    from terracover.study.sections import run_sections

    base = tc.load_scenario("paper-exp2")
    times = [
        [w["time"] for w in run_sections(base, r.params)["density"]["components"][0]["path"]]
        for r in runs
    ]
    assert times == [pytest.approx([0.0, 5.0]), pytest.approx([0.0, 50.0])]  # 0.05 m/s before


def test_a_delay_moves_every_event_and_can_be_sampled():
    text = S + "fixed:\n  schedule: [{time: 0, fail: 3}, {time: 1, join: {species: turtle, "
    text += "position: [0, 0]}}]\nsample:\n  samples: 4\n  schedule.delay: {uniform: [2, 20]}\n"
    study = study_from_text(text, "s.yaml")
    from terracover.study.sections import run_sections

    base = tc.load_scenario("paper-exp2")
    for run in study.runs():
        d = run.params["schedule.delay"]
        assert 2 <= d <= 20
        events = run_sections(base, run.params)["schedule"]
        assert [e["time"] for e in events] == [d, 1.0 + d]
        assert events[1]["join"] == {"species": "turtle", "position": [0.0, 0.0]}
        # and the run's scenario plays it: read back by the schedule's reader
        assert base.with_sections({"schedule": events}).schedule.fails[0].time == d


def test_a_static_density_given_anew_is_the_one_the_run_covers(tmp_path):
    text = """\
name: dens
base: paper-exp2
fixed: {team_size: 3, steps: 0}
grid:
  density:
    - {kind: gaussian, mean: [0.0, 0.0], covariance: [[0.3, 0.0], [0.0, 0.3]]}
    - {kind: uniform, value: 2.0}
"""
    study = make_study(tmp_path, text)
    from terracover.study.runner import RunTask, simulate_run

    costs = {}
    for run in study.runs():
        task = RunTask(run, study.base_hash, study.base_data, study.species, False)
        result = simulate_run(task)
        # the reference: partition the same starts with the density built directly
        density = (
            tc.Uniform(2.0)
            if run.params["density"]["kind"] == "uniform"
            else tc.Gaussian((0.0, 0.0), np.eye(2) * 0.3)
        )
        world = study.base.world
        import dataclasses

        world = dataclasses.replace(world, density=density)
        ref = tc.partition(world, result.species, result.positions[0]).total_cost
        costs[run.params["density"]["kind"]] = result.final_cost
        assert result.final_cost == pytest.approx(ref, rel=1e-9)
    assert costs["uniform"] != costs["gaussian"]


S = "name: x\nbase: paper-exp2\n"
BAD = [
    # (text, location, message): one located error each
    (
        S + "grid:\n  schedule:\n    - []\n    - [{time: -1.0, fail: 0}]\n",
        r"study.yaml:6:\d+: grid.schedule\[1\]\[0\].time: ",
        "expected a number from 0 to 1e+09, found -1.0",
    ),
    (
        S + "fixed:\n  schedule: [{time: 1, fial: 0}]\n",
        r"study.yaml:4:\d+: fixed.schedule\[0\].fial: ",
        "did you mean 'fail'",
    ),
    (
        S + "fixed:\n  schedule: [{time: 1, fail: 0, join: {species: turtle, position: [0, 0]}}]\n",
        r"study.yaml:4:\d+: fixed.schedule\[0\]: ",
        "exactly one of 'fail' and 'join'",
    ),
    (
        S + "grid:\n  team_size: [6, 4]\n  schedule: [[{time: 1, fail: 5}]]\n",
        r"study.yaml:5:\d+: grid.schedule\[0\]\[0\].fail: ",
        "no robot 5 at time 1 (4 robots by then); the study's smallest team has 4",
    ),
    (
        S + "fixed:\n  schedule: [{time: 1, fail: 0}, {time: 2, fail: 0}]\n",
        r"study.yaml:4:\d+: fixed.schedule\[1\].fail: ",
        "robot 0 has already failed",
    ),
    (
        S + "fixed:\n  schedule: [{time: 1, join: {species: rabbit, position: [0.0, 0.0]}}]\n",
        r"study.yaml:4:\d+: fixed.schedule\[0\].join.position: ",
        "the robot that joins (rabbit) at (0, 0) is on terrain 'water'",
    ),
    (
        S + "fixed:\n  schedule: [{time: 1, join: {species: rabit, position: [0.0, 0.0]}}]\n",
        r"study.yaml:4:\d+: fixed.schedule\[0\].join.species: ",
        "did you mean 'rabbit'",
    ),
    (
        S + "sample:\n  samples: 2\n  schedule: {uniform: [0, 1]}\n",
        r"study.yaml:5:\d+: sample.schedule.uniform: ",
        "use choice",
    ),
    (
        S + "sample:\n  samples: 2\n  schedule: {choice: [[], [{time: 1, fail: 99}]]}\n",
        r"study.yaml:5:\d+: sample.schedule.choice\[1\]\[0\].fail: ",
        "no robot 99 at time 1 (10 robots by then)",
    ),
    (
        S + "fixed:\n  density: {kind: gaussian, mean: [0, 0], covariance: [[1, 0], [0, -1]]}\n",
        r"study.yaml:4:\d+: fixed.density.covariance: ",
        "expected a positive-definite matrix",
    ),
    (
        S + "fixed:\n  density: {kind: gausian, mean: [0, 0]}\n",
        r"study.yaml:4:\d+: fixed.density.kind: ",
        "did you mean 'gaussian'",
    ),
    (
        S + "fixed:\n  density: {kind: raster, file: heat.png}\n",
        r"study.yaml:4:\d+: fixed.density.kind: ",
        "a raster density cannot be given anew",
    ),
    (
        S
        + "fixed:\n  density: {kind: gaussian, mean: [90, 0], covariance: [[0.1, 0], [0, 0.1]]}\n",
        r"study.yaml:4:\d+: fixed.density: ",
        "expected a density with mass in the arena",
    ),
    (
        S + "grid:\n  density.speed: [0.1]\n",
        r"study.yaml:4:\d+: grid\['density.speed'\]\[0\]: ",
        "the base scenario's density at 0.1 m/s: the density does not move",
    ),
    (
        "name: x\nbase: paper-exp2-moving\ngrid:\n  density.speed: [0.1, 0]\n",
        r"study.yaml:4:\d+: grid\['density.speed'\]\[1\]: ",
        "must be > 0, found 0",
    ),
    (
        "name: x\nbase: paper-exp2-moving\nfixed:\n  density.speed: 1e-12\n",
        r"study.yaml:4:\d+: fixed\['density.speed'\]: ",
        "the density: components[0].path[1].time: expected a number from 0 to 1e+09",
    ),
    (
        "name: x\nbase: paper-exp2-moving\nsample:\n  samples: 2\n"
        "  density.speed: {loguniform: [1e-12, 0.1]}\n",
        r"study.yaml:5:\d+: sample\['density.speed'\].loguniform\[0\]: ",
        "components[0].path[1].time",
    ),
    (
        S + "grid:\n  density:\n    - {kind: uniform}\n"
        "    - {kind: moving, components: [{covariance: [[0.1, 0], [0, 0.1]], "
        "path: [{time: 0, mean: [0, 0]}]}]}\n"
        "  density.speed: [0.1]\n",
        r"study.yaml:7:\d+: grid\['density.speed'\]\[0\]: ",
        "the density of grid.density[0] at 0.1 m/s: the density does not move",
    ),
    (
        "name: x\nbase: river-failure\nfixed: {starts: base}\ngrid:\n  schedule.delay: [0, -9]\n",
        r"study.yaml:5:\d+: grid\['schedule.delay'\]\[1\]: ",
        "the base scenario's schedule delayed by -9 s: the delayed schedule: schedule[0].time: "
        "expected a number from 0 to 1e+09, found -1.0",
    ),
    (
        S + "grid:\n  schedule.delay: [1.0]\n",
        r"study.yaml:4:\d+: grid\['schedule.delay'\]\[0\]: ",
        "the base scenario's schedule is empty: it has no events to delay",
    ),
    (
        S + "grid:\n  schedule: [[{time: 1, fail: 0}], []]\n  schedule.delay: [1.0]\n",
        r"study.yaml:5:\d+: grid\['schedule.delay'\]\[0\]: ",
        "the schedule of grid.schedule[1] is empty",
    ),
    (
        "name: x\nbase: river-failure\nfixed: {team_size: 4}\n",
        r"study.yaml:2:\d+: base: ",
        "schedule[0].fail: expected a working robot, found: no robot 8 at time 8 (4 robots by "
        "then); the study's smallest team has 4",
    ),
]


@pytest.mark.parametrize(("text", "where", "message"), BAD)
def test_a_bad_section_value_gets_one_located_error(tmp_path, text, where, message):
    with pytest.raises(ScenarioError) as info:
        make_study(tmp_path, text)
    full = str(info.value)
    assert re.match(r".*/" + where, full), full
    assert message in full, full
    assert full.count("study.yaml:") == 1, full  # one error, located once


@pytest.mark.parametrize(("text", "where", "message"), [BAD[3], BAD[13]])
def test_the_cli_exits_2_and_writes_nothing_for_a_bad_section(
    tmp_path, capsys, text, where, message
):
    from terracover import cli

    (tmp_path / "study.yaml").write_text(text)
    out = tmp_path / "o"
    assert cli.main(["study", str(tmp_path / "study.yaml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not out.exists()


def _keys(text: str) -> list[str]:
    return [r.key for r in study_from_text(text, "s.yaml").runs()]


def test_keys_do_not_depend_on_how_a_section_is_spelled():
    flow = S + "fixed:\n  schedule: [{time: 2, fail: 1}, {time: 1.0, join: {species: turtle, "
    flow += "position: [0, 0.5]}}]\n"
    block = (
        S
        + """fixed:
  schedule:
    - time: 1
      join:
        position: [0.0, 0.5]
        species: turtle
    - fail: 1
      time: 2.0
"""
    )
    assert _keys(flow) == _keys(block)
    other = block.replace("time: 2.0", "time: 2.5")
    assert _keys(other) != _keys(block)
    density = "{kind: gaussian, mean: [0, 0], covariance: [[0.3, 0], [0, 0.3]]}"
    a = _keys(S + f"fixed:\n  density: {density}\n")
    b = _keys(S + f"fixed:\n  density: {density.replace('0.3', '0.30')}\n")
    c = _keys(S + f"fixed:\n  density: {density.replace('[0, 0]', '[0, 0.1]')}\n")
    assert a == b != c
    speeds = _keys("name: x\nbase: paper-exp2-moving\ngrid:\n  density.speed: [0.1, 0.2, 0.1]\n")
    assert len(speeds) == 2 and len(set(speeds)) == 2  # a value listed twice runs once


def test_a_key_is_the_hash_of_the_runs_canonical_data():
    """The documented derivation, recomputed: times as floats, the base's hash, the seed."""
    keys = _keys(S + "fixed:\n  schedule: [{time: 2, fail: 1}]\n")
    study = study_from_text(S + "fixed:\n  schedule: [{time: 2, fail: 1}]\n", "s.yaml")
    from terracover.study.spec import KEY_VERSION, _digest

    run = study.runs()[0]
    assert run.params == {"schedule": [{"time": 2.0, "fail": 1}]}
    expected = _digest(
        {"v": KEY_VERSION, "base": study.base_hash, "params": run.params, "seed": run.seed}
    )[:20]
    assert keys == [expected]


#: Failures of distinct robots (of paper-exp2's 10) at distinct times (quarter seconds).
failures = st.lists(
    st.tuples(st.integers(0, 400), st.integers(0, 8)),
    min_size=1,
    max_size=6,
    unique_by=(lambda e: e[0], lambda e: e[1]),
)


@settings(max_examples=25, deadline=None)
@given(events=failures, order=st.randoms(use_true_random=False))
def test_a_schedule_is_canonical_whatever_its_order(events, order):
    """Independent reference: the events sorted by time, times as floats."""
    # distinct times (events at one time keep their written order, which numbers the joins)
    written = [{"time": t // 4 if t % 4 == 0 else t / 4, "fail": r} for t, r in events]
    shuffled = list(written)
    order.shuffle(shuffled)
    text = S + "fixed:\n  schedule: " + json.dumps(shuffled) + "\n"
    study = study_from_text(text, "s.yaml")
    expected = sorted(
        ({"time": float(e["time"]), "fail": e["fail"]} for e in written), key=lambda e: e["time"]
    )
    assert study.fixed["schedule"] == expected
    assert _keys(text) == _keys(S + "fixed:\n  schedule: " + json.dumps(written) + "\n")


paths = st.lists(
    st.tuples(st.floats(0.1, 5.0), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
    min_size=2,
    max_size=5,
)


@settings(max_examples=40, deadline=None)
@given(legs=paths, speed=st.floats(0.01, 2.0))
def test_density_at_speed_keeps_the_path_and_sets_the_fastest_speed(legs, speed):
    t, waypoints = 0.0, []
    for dt, x, y in legs:
        waypoints.append(Waypoint(t, (x, y)))
        t += dt
    phi = MovingDensity((MovingComponent(np.eye(2) * 0.1, tuple(waypoints)),))
    if phi.speed == 0:
        return
    fast = density_at_speed(phi, speed)
    # reference: the fastest leg's length over its scaled duration, computed from the data
    scale = phi.speed / speed
    new = fast.components[0].path
    assert [w.mean for w in new] == [w.mean for w in waypoints]
    assert [w.time for w in new] == pytest.approx([w.time * scale for w in waypoints])
    legs_speed = [
        np.hypot(b.mean[0] - a.mean[0], b.mean[1] - a.mean[1]) / (b.time - a.time)
        for a, b in itertools.pairwise(new)
    ]
    assert max(legs_speed) == pytest.approx(speed, rel=1e-9)
    for w in waypoints:  # the density at a scaled time is the original's at that time
        assert fast.at(w.time * scale).components[0].mean == pytest.approx(
            phi.at(w.time).components[0].mean
        )


def test_with_sections_replaces_the_density_and_keeps_the_terrains():
    base = tc.load_scenario("paper-exp2")
    world = base.world
    new = base.with_sections({"density": {"kind": "uniform", "value": 1.0}})
    assert isinstance(new.density, tc.Uniform) and new.world.density is new.density
    assert new.world.domains is world.domains and base.world.density is base.density
    with pytest.raises(ScenarioError, match=r"schedule\[0\].fail: expected a working robot"):
        base.with_sections({"schedule": [{"time": 1.0, "fail": 10}]})
    small = list(base.team[:2])
    with pytest.raises(ScenarioError, match="no robot 5 at time 1"):
        base.with_sections({"schedule": [{"time": 1.0, "fail": 5}]}, small)
    ok = base.with_sections({"schedule": [{"time": 1.0, "fail": 1}]}, small)
    assert len(ok.team) == 2 and ok.schedule.fails[0].robot == 1
    with pytest.raises(tc.ArgumentError, match="no section 'team'"):
        base.with_sections({"team": []})


def _quick(path: Path, steps: int) -> str:
    """An example study with its steps cut to ``steps`` (the test's one override)."""
    data = yaml.safe_load(path.read_text())
    data["fixed"]["steps"] = steps
    return yaml.safe_dump(data, sort_keys=False)


@pytest.mark.parametrize("name", ["river-failure", "exp2-moving"])
def test_the_example_studies_run(tmp_path, name):
    from terracover.study import run_study

    study = study_from_text(_quick(EXAMPLES / f"{name}.yaml", 2), f"{name}.yaml")
    outcome = run_study(study, tmp_path / "out", workers=0)
    recs = records(tmp_path / "out")
    assert outcome.failed == 0, {r["error"] for r in recs.values()}
    assert outcome.ran == {"river-failure": 8, "exp2-moving": 18}[name]
    assert all(r["metrics"]["tracking_max_ratio"] is not None for r in recs.values())
