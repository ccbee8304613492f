"""Where the terrain barrier binds: never in the paper's experiment 2, often in paper-exp2-water."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import terracover
from terracover.io.results import write_results
from terracover.metrics import summarize


def test_in_the_papers_experiment_2_every_intervention_is_speed_limiting() -> None:
    result = terracover.simulate(terracover.load_scenario("paper-exp2"))
    summary = summarize(result)
    assert result.steps == 241  # reproduce's row
    assert summary.barrier_active == 0
    assert summary.speed_limited == summary.interventions == 590
    np.testing.assert_array_equal(result.speed_limited, result.intervened)


def test_the_density_in_the_water_makes_the_rabbits_barriers_bind(tmp_path: Path) -> None:
    scenario = terracover.load_scenario("paper-exp2-water")
    result = terracover.simulate(scenario, steps=200)
    summary = summarize(result)
    rabbits = np.array([s == "rabbit" for s in result.species])
    right = rabbits & (scenario.positions[:, 0] > 0)
    assert (result.barrier_active[:, right].sum(axis=0) > 0).all()  # each right rabbit's bound
    assert not result.barrier_active[:, ~rabbits].any()  # turtles: the walls never bind here
    assert summary.barrier_active == int(result.barrier_active.sum()) > 50
    assert summary.fallbacks == 0 and summary.stayed(1e-9).all()
    assert 0.0 <= summary.min_barrier[rabbits].min() < 0.06
    # a robot-step can be both; each is one of the interventions
    both = result.barrier_active | result.speed_limited
    assert not (both & ~result.intervened).any()
    write_results(result, tmp_path, "paper-exp2-water")
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["filter"]["barrier_active"] == summary.barrier_active
    assert data["filter"]["speed_limited"] == summary.speed_limited
