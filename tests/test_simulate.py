"""The closed loop on the paper's scenarios and on random teams."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover import SimulationConfig, load_scenario, simulate, simulate_world
from terracover.metrics import summarize


@pytest.fixture(scope="module", params=["paper-exp1", "paper-exp2"])
def paper_run(request):
    sc = load_scenario(request.param)
    return sc, simulate(sc)


def test_the_front_door_runs_a_scenario_as_terracover_run_does(paper_run):
    """The step counts of `terracover reproduce`'s table (capable cells): the same gain,
    dynamics, filter and partition as the CLI, with nothing unpacked by hand."""
    sc, result = paper_run
    assert result.steps == {"paper-exp1": 958, "paper-exp2": 241}[sc.name]
    assert result.converged and result.definition == "capable"
    assert np.abs(result.u).max() > 0


def test_paper_runs_converge(paper_run):
    sc, result = paper_run
    assert result.converged
    assert result.steps < sc.simulation.steps
    gap = np.linalg.norm(result.final.positions - result.final.centroid, axis=1)
    assert gap.max() < sc.simulation.tolerance


def test_paper_runs_keep_every_robot_in_its_domain_at_every_sample(paper_run):
    _, result = paper_run
    world = result.world
    for i in range(result.n):
        geom = world.domains[int(result.access[i])].geometry
        d = shapely.distance(geom, shapely.points(result.positions[:, i]))
        assert d.max() <= world.locate_tolerance, f"robot {i} left its domain by {d.max()}"
    assert np.all(result.h >= 0.0)
    summary = summarize(result)
    assert summary.stayed(world.locate_tolerance).all()
    assert summary.fallbacks == 0


def test_capable_cost_never_rises(paper_run):
    _, result = paper_run
    cost = result.cost["capable"]
    assert np.all(np.diff(cost) <= 1e-12 * cost[0])
    assert cost[-1] < 0.5 * cost[0]


def test_both_costs_recorded(paper_run):
    _, result = paper_run
    assert set(result.cost) == {"capable", "paper"}
    assert result.cost["paper"].shape == result.times.shape
    assert result.cost["capable"].shape == result.times.shape
    # Under the paper's cells some accessible mass is owned by nobody, so its cost is lower.
    assert np.all(result.unassigned["capable"] < 1e-9)
    assert np.all(result.unassigned["paper"] > 0.01)
    assert np.all(result.cost["paper"] < result.cost["capable"])


def test_run_is_deterministic():
    sc = load_scenario("paper-exp2")
    cfg = dataclasses.replace(sc.simulation, steps=40)
    a = simulate_world(
        sc.world, sc.species_of_team, sc.positions, config=cfg, filter_config=sc.filter
    )
    b = simulate_world(
        sc.world, sc.species_of_team, sc.positions, config=cfg, filter_config=sc.filter
    )
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.cost["capable"], b.cost["capable"])


def random_team(world, rng, n_rabbits, n_turtles):
    species, pts = [], []
    rabbit_domains = [d for d in world.domains if d.species == "rabbit"]
    turtle = next(d for d in world.domains if d.species == "turtle")
    for k in range(n_rabbits + n_turtles):
        domain = rabbit_domains[k % len(rabbit_domains)] if k < n_rabbits else turtle
        geom = domain.geometry
        xmin, ymin, xmax, ymax = geom.bounds
        while True:
            p = rng.uniform([xmin, ymin], [xmax, ymax])
            if shapely.contains_xy(geom, p[0], p[1]):
                break
        species.append("rabbit" if k < n_rabbits else "turtle")
        pts.append(p)
    return species, np.array(pts)


@settings(max_examples=8, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_rabbits=st.integers(1, 6),
    n_turtles=st.integers(0, 4),
    definition=st.sampled_from(["capable", "paper"]),
    gain=st.floats(0.5, 8.0),
)
def test_random_teams_stay_safe(seed, n_rabbits, n_turtles, definition, gain):
    sc = load_scenario("paper-exp2")
    rng = np.random.default_rng(seed)
    species, p = random_team(sc.world, rng, n_rabbits, n_turtles)
    cfg = SimulationConfig(steps=80, definition=definition, record_both=False)
    result = simulate_world(sc.world, species, p, gain=gain, config=cfg, filter_config=sc.filter)
    assert np.all(result.h >= 0.0)
    summary = summarize(result)
    assert summary.stayed(sc.world.locate_tolerance).all()
    a = sc.world.arena
    xy = result.positions
    assert xy[..., 0].min() >= a.xmin and xy[..., 0].max() <= a.xmax
    assert xy[..., 1].min() >= a.ymin and xy[..., 1].max() <= a.ymax
    if definition == "capable":
        rises = np.diff(result.cost["capable"])
        quiet = ~result.intervened.any(axis=1)
        assert np.all(rises[quiet] <= 1e-10)
