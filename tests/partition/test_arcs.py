"""Convex polygons cut to discs with exact arcs, against shapely with a very fine circle."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.partition.arcs import cap_moments, cut_to_disc
from terracover.partition.quadrature import oriented_ring_moments, polygon_moments
from terracover.world.density import Gaussian, Uniform

DENSITIES = [Uniform(1.0), Gaussian([0.1, -0.2], [[0.3, 0.05], [0.05, 0.2]])]


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.02, 1.5),
    st.floats(0.05, 1.0),
    st.sampled_from([0, 1]),
)
def test_polygon_cut_to_disc_has_the_moments_of_the_intersection(
    seed: int, radius: float, size: float, which: int
) -> None:
    density = DENSITIES[which]
    rng = np.random.default_rng(seed)
    c = rng.uniform(-0.5, 0.5, 2)
    around = c + np.array([[0.01, 0.0], [0.0, 0.01], [-0.01, -0.01]])
    hull = shapely.convex_hull(
        shapely.multipoints(np.vstack([c + rng.uniform(-1, 1, (8, 2)) * size, around]))
    )
    ring = np.array(shapely.geometry.polygon.orient(hull).exterior.coords)[:-1]
    q, rid, caps = cut_to_disc(
        ring, np.zeros(len(ring), dtype=np.intp), c[None], np.array([radius])
    )
    caps_m = cap_moments(caps, c[None], np.array([radius]), np.array([0]), 1, density, 0.05, 4)
    mass, first = caps_m.mass[0], caps_m.first[0]
    if len(q):
        poly = oriented_ring_moments(q, rid, np.array([0]), 1, density)
        mass, first = mass + poly.mass[0], first + poly.first[0]
    t = np.linspace(0.0, 2.0 * np.pi, 20001)[:-1]
    disc = shapely.Polygon(c + radius * np.column_stack([np.cos(t), np.sin(t)]))
    ref = polygon_moments([shapely.intersection(hull, disc)], density)
    assert abs(mass - ref.mass[0]) <= 1e-7 * ref.mass[0]
    assert np.abs(first - ref.first[0]).max() <= 1e-7 * ref.mass[0]


def test_a_disc_inside_the_polygon_is_one_whole_circle() -> None:
    sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    q, _, caps = cut_to_disc(sq, np.zeros(4, dtype=np.intp), np.zeros((1, 2)), np.array([0.5]))
    assert len(q) == 0 and caps.full.tolist() == [True]
    m = cap_moments(caps, np.zeros((1, 2)), np.array([0.5]), np.array([0]), 1, Uniform(1.0), 0.1, 4)
    assert abs(m.mass[0] - np.pi * 0.25) <= 1e-12
