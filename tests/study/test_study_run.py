"""Running studies sequentially: resume, recorded failures, interruption, stored files."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest
from study_helpers import TINY, make_study, records, table_without_wall_time

from terracover.errors import OutputError
from terracover.study import run_study
from terracover.study.runner import RunTask, execute_run

pytest.importorskip("pyarrow")


def test_sequential_study_stores_one_record_per_run(tiny, sequential):
    stored = records(sequential)
    assert set(stored) == {r.key for r in tiny.runs()}
    assert all(r["status"] == "ok" for r in stored.values())
    table = table_without_wall_time(sequential)
    assert table.num_rows == 12
    assert table.column("run").to_pylist() == list(range(12))
    assert table.column("key").to_pylist() == [r.key for r in tiny.runs()]
    for col in (
        "seed",
        "mix",
        "partition",
        "final_cost",
        "steps_run",
        "min_barrier_rabbit",
        "terrain_violations",
        "arena_violations",
        "interventions",
        "speed_limited",
        "barrier_active",
        "fallbacks",
        "terracover_version",
    ):
        assert col in table.column_names
    assert set(table.column("terrain_violations").to_pylist()) == {0}
    assert min(table.column("min_barrier_rabbit").to_pylist()) >= 0.0
    assert not list((sequential / "runs").glob(".*"))  # no temporary files left
    umask = os.umask(0)
    os.umask(umask)
    for path in (sequential / "results.parquet", next((sequential / "runs").iterdir())):
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def test_rerunning_a_finished_study_runs_nothing(tiny, sequential, tmp_path):
    out = tmp_path / "again"
    shutil.copytree(sequential, out)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    seen = []
    outcome = run_study(tiny, out, workers=0, on_result=seen.append)
    assert (outcome.ran, outcome.skipped, outcome.total) == (0, 12, 12) and not seen
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()} == before
    assert table_without_wall_time(out).equals(table_without_wall_time(sequential))


def test_a_run_is_deterministic_given_its_seed(tiny):
    run = tiny.runs()[3]
    task = RunTask(run, tiny.base_hash, tiny.base_data, tiny.species, trajectories=True)
    (a, ta), (b, tb) = execute_run(task), execute_run(task)
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b and ta == tb


def test_interrupted_study_keeps_its_runs_and_resumes(tiny, sequential, tmp_path):
    out = tmp_path / "interrupted"
    seen: list[str] = []

    def stop_after_three(record):
        seen.append(record["key"])
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(tiny, out, workers=0, on_result=stop_after_three)
    assert len(list((out / "runs").glob("*.json"))) == 3
    assert not (out / "results.parquet").exists()
    outcome = run_study(tiny, out, workers=0)
    assert (outcome.skipped, outcome.ran) == (3, 9)
    assert records(out) == records(sequential)
    assert table_without_wall_time(out).equals(table_without_wall_time(sequential))


FAILING = """\
name: failing
base: paper-exp2
seed: 1
replicates: 2
fixed: {team_size: 4, steps: 5}
grid:
  min_separation: [0.1, 5.0]
"""


def test_a_failing_run_is_recorded_and_the_study_goes_on(tmp_path):
    study = make_study(tmp_path, FAILING)
    out = tmp_path / "out"
    outcome = run_study(study, out, workers=0)
    assert (outcome.ran, outcome.failed) == (4, 2) and outcome.complete
    table = table_without_wall_time(out).to_pydict()
    assert table["status"] == ["ok", "ok", "error", "error"]
    assert table["error"][:2] == [None, None]
    assert all(e.startswith("StudyError: could not place robot") for e in table["error"][2:])
    assert table["final_cost"][2:] == [None, None]
    assert run_study(study, out, workers=0).ran == 0  # failures are stored, not retried...
    again = run_study(study, out, workers=0, retry_failed=True)  # ...unless asked
    assert (again.ran, again.failed, again.skipped) == (2, 2, 2)


def test_trajectories_are_stored_per_run_and_starts_are_valid(tmp_path):
    text = TINY.replace("replicates: 3", "replicates: 1\ntrajectories: true")
    study = make_study(tmp_path, text)
    out = tmp_path / "out"
    run_study(study, out, workers=0)
    table = table_without_wall_time(out).to_pydict()
    world = study.base.world
    for key, path, n_rabbit in zip(
        table["key"], table["trajectory"], table["n_rabbit"], strict=True
    ):
        assert path == f"runs/{key}.npz"
        with np.load(out / path) as z:
            p0, species = z["positions"][0], list(z["species"])
            assert z["positions"].shape[1:] == (4, 2)
        assert species.count("rabbit") == n_rabbit
        world.locate(species, p0)  # raises if a start is not valid for its species
        gaps = np.linalg.norm(p0[:, None] - p0[None], axis=2) + np.eye(4) * 9
        assert gaps.min() >= 0.1


def test_base_starts_use_the_base_team(tmp_path):
    study = make_study(
        tmp_path,
        "name: b\nbase: paper-exp2\nfixed: {starts: base, steps: 3}\n"
        "grid: {gain: [1, 2]}\ntrajectories: true\n",
    )
    out = tmp_path / "out"
    run_study(study, out, workers=0)
    t = table_without_wall_time(out).to_pydict()
    with np.load(out / t["trajectory"][0]) as z:
        np.testing.assert_array_equal(z["positions"][0], study.base.positions)


def test_base_starts_of_unicycles_keep_their_headings_and_match_a_run(tmp_path):
    """A study changes settings exactly as the scenario would: same start, same trajectory."""
    from terracover import simulate
    from terracover.scenario import load_scenario

    study = make_study(
        tmp_path,
        "name: u\nbase: paper-exp2-robotarium\nfixed: {starts: base, steps: 25}\n"
        "trajectories: true\n",
    )
    out = tmp_path / "out"
    run_study(study, out, workers=0)
    t = table_without_wall_time(out).to_pydict()
    assert t["status"] == ["ok"]
    base = load_scenario("paper-exp2-robotarium")
    assert np.ptp(base.headings) > 0  # the scenario's headings are not all 0
    expected = simulate(base, steps=25)
    with np.load(out / t["trajectory"][0]) as z:
        np.testing.assert_array_equal(z["poses"][0, :, 2], base.headings)
        np.testing.assert_array_equal(z["poses"], expected.poses)
        np.testing.assert_array_equal(z["positions"], expected.positions)
        # each definition's cost with the samples it was recorded at
        for d in ("capable", "paper"):
            np.testing.assert_array_equal(z[f"cost_{d}"], expected.cost[d])
            np.testing.assert_array_equal(z[f"cost_samples_{d}"], expected.cost_samples[d])
        assert z["cost_samples_paper"].tolist() == [0, 10, 20, 25]


def test_a_folder_of_something_else_is_refused(tiny, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="holds no study"):
        run_study(tiny, tmp_path, workers=0)
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="not a folder"):
        run_study(tiny, tmp_path / "file", workers=0)
