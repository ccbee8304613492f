"""A density that moves: phi(t) is followed, and a slow Gaussian is tracked with a bounded lag."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import terracover as tc
from terracover.errors import ArgumentError
from terracover.mission.tracking import converged_cost
from terracover.scenario.load import scenario_from_text
from terracover.simulate import Recorder, Sample
from terracover.world.density import Density, GaussianMixture
from terracover.world.motion import MovingComponent, MovingDensity, Waypoint

#: A Gaussian moving along the x axis at 0.02 m/s for 60 s, one terrain, three robots, k = 3.
SLOW = """
name: slow-line
arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}
terrains: [{name: ground, rest: true}]
species: {rover: {terrains: [ground]}}
density:
  kind: moving
  components:
    - covariance: [[0.1, 0.0], [0.0, 0.1]]
      path:
        - {time: 0.0, mean: [-0.6, 0.0]}
        - {time: 60.0, mean: [0.6, 0.0]}
team:
  - {species: rover, position: [-1.4, 0.8]}
  - {species: rover, position: [-1.4, 0.6]}
  - {species: rover, position: [-1.2, 0.8]}
controller: {gain: 3.0}
filter: {speed_limit: 0.2}
simulation: {dt: 0.1, steps: 600, tolerance: 0.0}
mission: {reference_every: 0}
"""
#: The documented figure (terracover.mission.tracking): after the first 10 s, every robot is
#: within 1.5 v / k of its cell's centroid while the Gaussian moves at v = 0.02 m/s (measured:
#: 0.0070 m, against v / k = 0.0067 m).
LAG = 1.5 * 0.02 / 3.0


class Gaps(Recorder):
    """Each sample's time and largest robot-to-centroid distance."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float]] = []

    def record(self, sample: Sample) -> None:
        part = sample.partition
        assert part is not None
        gap = np.linalg.norm(part.positions - part.centroid, axis=1).max()
        self.rows.append((sample.time, float(gap)))


def test_a_slow_gaussian_is_tracked_with_a_bounded_lag() -> None:
    gaps = Gaps()
    result = tc.simulate_to(scenario_from_text(SLOW), [gaps])
    rows = np.array(gaps.rows)
    late = rows[rows[:, 0] >= 10.0, 1]
    assert len(late) > 400 and late.max() < LAG
    assert rows[0, 1] > 50 * LAG  # it starts far from its centroids: the bound is not vacuous
    # The team went along: its mean moved with the Gaussian's.
    assert np.mean(result.positions[-1, :, 0]) > np.mean(result.positions[0, :, 0]) + 0.6


def test_a_static_scenario_ignores_time() -> None:
    sc = tc.load_scenario("paper-exp2")
    ctrl = tc.Controller(sc)
    before = ctrl.partitioner
    ctrl.step(sc.positions, 5.0)
    assert ctrl.partitioner is before and ctrl.density is sc.world.density


@pytest.mark.parametrize("backend", ["exact", "grid"])
def test_the_controller_partitions_with_the_density_at_t(backend: str) -> None:
    """Against an independent reference: a partitioner built for phi(t) from scratch."""
    sc = scenario_from_text(SLOW).with_settings(backend=backend, **{"simulation.grid": [160, 100]})
    ctrl = tc.Controller(sc)
    p = sc.positions
    options = sc.simulation.partition_options()
    for t in (0.0, 12.5, 30.0, 75.0):
        got = ctrl.step(p, t).partition
        world = _world(sc.world, sc.density.at(t))
        fresh = tc.partition(world, sc.species_of_team, p, backend=backend, **options)
        np.testing.assert_allclose(got.centroid, fresh.centroid, atol=1e-10)
        np.testing.assert_allclose(got.cost, fresh.cost, rtol=1e-9)


def _world(world: tc.World, density: Density) -> tc.World:
    return dataclasses.replace(world, density=density)


@given(
    times=st.lists(st.floats(0.0, 100.0), min_size=1, max_size=4, unique=True),
    t=st.floats(-10.0, 120.0),
)
def test_the_path_is_piecewise_linear(times: list[float], t: float) -> None:
    """``at(t)`` against numpy's interp, component by component, weights too."""
    times = sorted(times)
    rng = np.random.default_rng(len(times))
    means = rng.uniform(-1, 1, (len(times), 2))
    weights = rng.uniform(0.5, 2.0, len(times))
    path = tuple(
        Waypoint(tt, (float(m[0]), float(m[1])), float(w))
        for tt, m, w in zip(times, means, weights, strict=True)
    )
    phi = MovingDensity((MovingComponent(np.eye(2) * 0.2, path),))
    now = phi.at(t)
    assert isinstance(now, GaussianMixture)
    k = np.searchsorted(times, t)
    if t <= times[0]:
        expected = means[0], weights[0]
    elif t >= times[-1]:
        expected = means[-1], weights[-1]
    else:
        s = (t - times[k - 1]) / (times[k] - times[k - 1])
        expected = (
            (1 - s) * means[k - 1] + s * means[k],
            (1 - s) * weights[k - 1] + s * weights[k],
        )
    np.testing.assert_allclose(now.components[0].mean, expected[0], atol=1e-12)
    np.testing.assert_allclose(now.weights[0], expected[1], rtol=1e-12)


def test_bad_paths_are_refused() -> None:
    with pytest.raises(ArgumentError, match="increase"):
        MovingComponent(np.eye(2), (Waypoint(1.0, (0, 0)), Waypoint(1.0, (1, 0))))
    with pytest.raises(ArgumentError, match="finite"):
        MovingDensity((MovingComponent(np.eye(2), (Waypoint(0.0, (0, 0)),)),)).at(float("nan"))


def test_the_converged_reference_is_below_the_start_and_a_fixed_point() -> None:
    sc = scenario_from_text(SLOW)
    access = sc.locate_team()
    ref = converged_cost(sc.world, sc.positions, access, time=30.0, tolerance=1e-4, iterations=2000)
    assert ref.converged
    again = converged_cost(
        sc.world, ref.positions, access, time=30.0, tolerance=1e-4, iterations=2000
    )
    assert again.iterations <= 2 and again.cost == pytest.approx(ref.cost, rel=1e-4)
    start = tc.partition(_world(sc.world, sc.density.at(30.0)), sc.species_of_team, sc.positions)
    assert ref.cost < start.total_cost
