"""Tests of terracover.partition.clip: rings clipped by convex cells keep the right integrals."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from terracover.partition.clip import clip_rings
from terracover.partition.ringtree import RingTree

Array = NDArray[np.float64]
SEEDS = st.integers(0, 2**32 - 1)


def signed_area_and_moment(
    coords: Array, rid: NDArray[np.intp], group: NDArray[np.intp], k: int
) -> tuple[Array, Array]:
    """``∮ x dy`` (area) and ``∮ x²/2 dy`` (first moment in x) of the rings ``rid`` (closed,
    taken as they run), summed per ``group[rid]``."""
    nxt = np.arange(1, len(rid) + 1)
    last = np.flatnonzero(np.append(rid[1:] != rid[:-1], True))
    nxt[last] = np.concatenate([[0], last[:-1] + 1])
    a, b = coords, coords[nxt]
    dy = b[:, 1] - a[:, 1]
    area = 0.5 * (a[:, 0] + b[:, 0]) * dy
    mx = (a[:, 0] ** 2 + a[:, 0] * b[:, 0] + b[:, 0] ** 2) / 6.0 * dy
    return np.bincount(group[rid], area, k), np.bincount(group[rid], mx, k)


def convex_cell(rng: np.random.Generator) -> tuple[shapely.Polygon, Array, Array]:
    """A random convex polygon (counter-clockwise) and its edges' half-planes."""
    hull = shapely.convex_hull(shapely.multipoints(rng.uniform(-1.2, 1.2, size=(8, 2))))
    ring = np.asarray(shapely.orient_polygons(hull).exterior.coords)[:-1]
    edge = np.roll(ring, -1, axis=0) - ring
    normal = np.column_stack([edge[:, 1], -edge[:, 0]])
    normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
    return hull, normal, np.einsum("ij,ij->i", normal, ring)


def piece(rng: np.random.Generator) -> shapely.Geometry:
    """A non-convex polygon with a hole."""
    n = int(rng.integers(3, 300))
    t = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    r = rng.uniform(0.3, 1.0, n)
    # Nearly equal angles can make the star polygon cross itself by a hair: made valid first.
    outer = shapely.make_valid(shapely.Polygon(np.column_stack([r * np.cos(t), r * np.sin(t)])))
    hole = shapely.Point(rng.uniform(-0.1, 0.1, 2)).buffer(0.15)
    return shapely.make_valid(shapely.difference(outer, hole))


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS)
@example(seed=2477483)  # a cell that misses the piece: an empty intersection
def test_clipped_rings_integrate_to_the_intersection(seed: int) -> None:
    rng = np.random.default_rng(seed)
    geom = piece(rng)
    cells = [convex_cell(rng) for _ in range(5)]
    tree = RingTree(geom)
    boxes = np.array([shapely.bounds(c[0]) for c in cells])
    coords, rid, cell = tree.near(boxes)
    counts = np.array([len(c[2]) for c in cells])
    lo = np.concatenate([[0], np.cumsum(counts)[:-1]])
    normal = np.concatenate([c[1] for c in cells])
    offset = np.concatenate([c[2] for c in cells])
    for box in (None, boxes[cell]):
        clipped, crid, _ = clip_rings(coords, rid, lo[cell], counts[cell], normal, offset, box)
        area, mx = signed_area_and_moment(clipped, crid, cell, len(cells))
        want = shapely.intersection(geom, np.array([c[0] for c in cells]))
        np.testing.assert_allclose(area, shapely.area(want), atol=1e-12)
        # GEOS has no centroid of an empty intersection: its moment is 0.
        cx = [shapely.centroid(g).x if not g.is_empty else 0.0 for g in want]
        np.testing.assert_allclose(mx, np.multiply(cx, shapely.area(want)), atol=1e-12)


def test_a_ring_around_the_cell_keeps_it_whole_and_a_far_ring_vanishes() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    normal = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    offset = np.array([-0.4, 0.6, 0.6, -0.4])  # the cell [0.4, 0.6]^2
    rings = np.vstack([square, square + 5.0])
    rid = np.repeat([0, 1], 4)
    clipped, crid, _ = clip_rings(rings, rid, np.zeros(2, np.intp), np.full(2, 4), normal, offset)
    area, _ = signed_area_and_moment(clipped, crid, np.arange(2), 2)
    np.testing.assert_allclose(area, [0.04, 0.0], atol=1e-15)
    assert set(crid.tolist()) == {0}
