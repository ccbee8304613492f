"""Events of a density that moves are drawn from the density of their arrival time."""

from __future__ import annotations

import math

import numpy as np

import terracover as tc
from terracover.mission import EventsConfig, draw_arrivals
from terracover.scenario.load import scenario_from_text
from terracover.world.motion import MovingComponent, MovingDensity, Waypoint

SIGMA = 0.1
A, B = (-1.0, 0.0), (1.0, 0.0)
JUMP = 20.0  # the Gaussian is at A until JUMP, at B from JUMP + 0.01 s
ARENA = tc.Arena(-1.6, 1.6, -1.0, 1.0)
#: Probability that a correct sampler fails one of the checks below.
ALPHA = 1e-6
#: The mean of n draws from N(mu, s^2 I) has n |mean - mu|^2 / s^2 ~ chi^2 with 2 degrees of
#: freedom, whose survival function is exp(-x / 2): its 1 - ALPHA quantile.
CHI2_2 = -2.0 * math.log(ALPHA)


def _jumping() -> MovingDensity:
    path = (Waypoint(0.0, A), Waypoint(JUMP, A), Waypoint(JUMP + 0.01, B))
    return MovingDensity((MovingComponent(np.eye(2) * SIGMA**2, path),))


def _near(points: np.ndarray, mean: tuple[float, float]) -> bool:
    """Whether ``points`` could be draws of N(mean, SIGMA^2 I), at the level ALPHA.

    The arena's walls are more than 6 sigma from both means, so the truncation to the arena
    changes the mean by less than 1e-8 m: the untruncated law is the reference.
    """
    d = points.mean(axis=0) - np.asarray(mean)
    return bool(len(points) * float(d @ d) / SIGMA**2 < CHI2_2)


def test_events_after_a_jump_are_drawn_near_the_new_mean() -> None:
    times, points = draw_arrivals(EventsConfig(rate=5.0, seed=3), _jumping(), ARENA, 40.0)
    before, after = points[times < JUMP], points[times > JUMP + 0.01]
    assert len(before) > 50 and len(after) > 50
    assert _near(before, A) and _near(after, B)
    assert not _near(after, A)  # the old sampler, phi(0) throughout, fails here
    # every single point is on its own side: 1 m is 10 sigma
    assert np.all(before[:, 0] < 0) and np.all(after[:, 0] > 0)


def test_a_moving_densitys_draws_are_prefix_stable_and_seeded() -> None:
    phi = _jumping()
    t, q = draw_arrivals(EventsConfig(rate=5.0, seed=3), phi, ARENA, 40.0)
    t2, q2 = draw_arrivals(EventsConfig(rate=5.0, seed=3), phi, ARENA, 25.0)
    assert np.array_equal(t2, t[: len(t2)]) and np.array_equal(q2, q[: len(q2)])
    other = draw_arrivals(EventsConfig(rate=5.0, seed=4), phi, ARENA, 25.0)[1]
    assert not np.array_equal(other[:5], q[:5])


def test_the_events_own_density_is_kept_when_phi_moves() -> None:
    own = tc.Gaussian((0.0, 0.5), np.eye(2) * SIGMA**2)
    times, points = draw_arrivals(
        EventsConfig(rate=5.0, seed=3, density=own), _jumping(), ARENA, 40.0
    )
    assert _near(points[times > JUMP + 0.01], (0.0, 0.5))


def test_a_simulated_run_draws_its_events_where_the_density_is() -> None:
    text = f"""
name: jump
arena: {{xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}}
terrains: [{{name: ground, rest: true}}]
species: {{r: {{terrains: [ground]}}}}
density:
  kind: moving
  components:
    - covariance: [[{SIGMA**2}, 0.0], [0.0, {SIGMA**2}]]
      path:
        - {{time: 0.0, mean: [{A[0]}, {A[1]}]}}
        - {{time: 1.0, mean: [{A[0]}, {A[1]}]}}
        - {{time: 1.01, mean: [{B[0]}, {B[1]}]}}
team: [{{species: r, position: [0.0, 0.0]}}, {{species: r, position: [0.5, 0.5]}}]
simulation: {{dt: 0.05, steps: 60}}
events: {{rate: 20.0, seed: 5}}
mission: {{reference_every: 0}}
"""
    log = tc.simulate(scenario_from_text(text)).events
    assert log is not None
    after = log.points[log.t_arrival > 1.01]
    assert len(after) > 20 and _near(after, B)
