"""Shared fixtures: the paper's two worlds (built once) and a sampler of valid robot starts."""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
import pytest
import shapely
from hypothesis import settings

from terracover.scenario import Scenario
from terracover.scenario.load import load_scenario
from terracover.world.world import World

# CI runs the property tests on a fixed seed, so that a run is reproducible; local runs keep
# exploring new examples (and save the failing ones in .hypothesis/).
# Hypothesis's default 200 ms deadline per example is a wall-clock assertion, which fails on a
# loaded machine for no fault of the code: no test has one (time belongs in benchmarks/).
settings.register_profile("default", deadline=None)
settings.register_profile("ci", derandomize=True, print_blob=True, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "default")

#: A point in a domain from three numbers in [0, 1]: ``sampler(domain_index, u0, u1, u2)``.
Sampler = Callable[[int, float, float, float], tuple[float, float]]


@pytest.fixture(scope="session")
def exp1() -> Scenario:
    return load_scenario("paper-exp1")


@pytest.fixture(scope="session")
def exp2() -> Scenario:
    return load_scenario("paper-exp2")


@pytest.fixture(scope="session")
def exp2_world(exp2: Scenario) -> World:
    return exp2.world


@pytest.fixture(scope="session")
def domain_sampler(exp2_world: World) -> Sampler:
    """Area-uniform points of an accessible domain of the exp-2 world.

    Each domain is triangulated once; ``u0`` picks a triangle (by cumulative area) and ``u1, u2``
    a point in it, so hypothesis can shrink the numbers and every point is a valid start.
    """
    tables = []
    for d in exp2_world.domains:
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(d.geometry))
        corners = shapely.get_coordinates(tris).reshape(-1, 4, 2)[:, :3]
        area = shapely.area(tris)
        tables.append((corners, np.cumsum(area) / area.sum()))

    def sample(domain: int, u0: float, u1: float, u2: float) -> tuple[float, float]:
        corners, cum = tables[domain]
        k = min(int(np.searchsorted(cum, u0)), len(cum) - 1)
        if u1 + u2 > 1.0:
            u1, u2 = 1.0 - u1, 1.0 - u2
        a, b, c = corners[k]
        p = a + u1 * (b - a) + u2 * (c - a)
        return float(p[0]), float(p[1])

    return sample
