"""Tests of terracover.partition.ringtree: rings cut down to boxes keep their winding numbers."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from terracover.partition.ringtree import LEAF, RingTree

Array = NDArray[np.float64]
SEEDS = st.integers(0, 2**32 - 1)


def winding(coords: Array, rid: NDArray[np.intp], points: Array) -> NDArray[np.intp]:
    """Winding number of all rings (implicitly closed) around each point."""
    nxt = np.arange(1, len(rid) + 1)
    last = np.flatnonzero(np.append(rid[1:] != rid[:-1], True))
    first = np.concatenate([[0], last[:-1] + 1])
    nxt[last] = first
    a, b = coords, coords[nxt]
    px, py = points[:, :1], points[:, 1:]
    cross = (b[:, 0] - a[:, 0]) * (py - a[:, 1]) - (px - a[:, 0]) * (b[:, 1] - a[:, 1])
    up = (a[:, 1] <= py) & (b[:, 1] > py) & (cross > 0)
    down = (a[:, 1] > py) & (b[:, 1] <= py) & (cross < 0)
    return (up.sum(axis=1) - down.sum(axis=1)).astype(np.intp)


def wobbly(rng: np.random.Generator, centre: tuple[float, float], radius: float, n: int) -> Array:
    """A star-shaped ring of ``n`` vertices (counter-clockwise)."""
    t = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    r = radius * rng.uniform(0.4, 1.0, n)
    return np.column_stack([centre[0] + r * np.cos(t), centre[1] + r * np.sin(t)])


def random_piece(seed: int) -> shapely.Geometry:
    """A polygon with a hole, and a second polygon: several rings of many vertices."""
    rng = np.random.default_rng(seed)
    # Nearly equal angles can make a star polygon cross itself by a hair: made valid first.
    outer, hole, other = (
        shapely.make_valid(shapely.Polygon(wobbly(rng, c, r, int(rng.integers(3, m)))))
        for c, r, m in (((0.0, 0.0), 1.0, 400), ((0.0, 0.0), 0.3, 60), ((2.5, 0.5), 0.8, 200))
    )
    return shapely.make_valid(shapely.union(shapely.difference(outer, hole), other))


@settings(max_examples=40, deadline=None)
@given(seed=SEEDS)
@example(seed=251614)  # a star polygon that crosses itself
def test_winding_numbers_in_each_box_are_the_pieces(seed: int) -> None:
    piece = random_piece(seed)
    tree = RingTree(piece)
    rng = np.random.default_rng(seed + 1)
    lo = rng.uniform([-1.5, -1.5], [3.0, 1.5], size=(12, 2))
    size = rng.uniform(0.01, 2.0, size=(12, 2)) ** 2
    boxes = np.column_stack([lo, lo + size])
    coords, rid, box_of = tree.near(boxes)
    assert np.all(np.diff(rid) >= 0) and np.all(np.diff(box_of) >= 0)
    for b, box in enumerate(boxes):
        pts = rng.uniform(box[:2], box[2:], size=(200, 2))
        # Points on the boundary have no winding number to compare.
        pts = pts[shapely.distance(piece.boundary, shapely.points(pts)) > 1e-9]
        rings = np.flatnonzero(box_of == b)
        mine = np.isin(rid, rings)
        got = winding(coords[mine], rid[mine], pts) if mine.any() else np.zeros(len(pts))
        want = shapely.contains_xy(piece, pts[:, 0], pts[:, 1]).astype(np.intp)
        np.testing.assert_array_equal(got, want)


def ponds(n: int, seed: int) -> shapely.Geometry:
    """The unit square less ``n x n`` small jittered square ponds: ``n^2 + 1`` rings."""
    rng = np.random.default_rng(seed)
    c = (np.arange(n) + 0.5) / n
    x, y = np.meshgrid(c, c)
    x, y = (
        x.ravel() + rng.uniform(-0.1, 0.1, n * n) / n,
        y.ravel() + rng.uniform(-0.1, 0.1, n * n) / n,
    )
    holes = shapely.box(x - 0.2 / n, y - 0.2 / n, x + 0.2 / n, y + 0.2 / n)
    return shapely.difference(shapely.box(0.0, 0.0, 1.0, 1.0), shapely.union_all(holes))


@settings(max_examples=10, deadline=None)
@given(seed=SEEDS)
def test_many_rings_small_boxes_get_only_the_rings_near_them(seed: int) -> None:
    piece = ponds(30, seed)
    tree = RingTree(piece)
    assert tree.n_rings == 901
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0.0, 0.98, size=(50, 2))
    boxes = np.column_stack([lo, lo + 0.02])
    coords, rid, box_of = tree.near(boxes)
    # A 2 cm box meets at most a few of the ponds (3.3 cm apart): the rest are left out whole.
    assert np.bincount(box_of, minlength=len(boxes)).max() <= 6
    for b, box in enumerate(boxes[:10]):
        pts = rng.uniform(box[:2], box[2:], size=(100, 2))
        pts = pts[shapely.distance(piece.boundary, shapely.points(pts)) > 1e-9]
        mine = np.isin(rid, np.flatnonzero(box_of == b))
        got = winding(coords[mine], rid[mine], pts) if mine.any() else np.zeros(len(pts))
        want = shapely.contains_xy(piece, pts[:, 0], pts[:, 1]).astype(np.intp)
        np.testing.assert_array_equal(got, want)


def test_far_box_gets_nothing_and_a_near_one_little() -> None:
    ring = wobbly(np.random.default_rng(0), (0.0, 0.0), 1.0, 2000)
    tree = RingTree(shapely.Polygon(ring))
    coords, _rid, box_of = tree.near(np.array([[5.0, 5.0, 6.0, 6.0], [0.9, -0.01, 1.1, 0.01]]))
    assert box_of.tolist() == [1]
    # The boundary near a small box, and the chords of the runs around it: far fewer than 2000.
    assert 3 <= len(coords) < 200


def test_a_box_holding_everything_keeps_every_vertex_in_order() -> None:
    piece = random_piece(7)
    tree = RingTree(piece)
    coords, rid, box_of = tree.near(np.array([[-10.0, -10.0, 10.0, 10.0]]))
    np.testing.assert_array_equal(coords, tree.coords)
    assert len(np.unique(rid)) == tree.n_rings and box_of.tolist() == [0] * tree.n_rings


def test_short_rings_and_empty_input() -> None:
    tree = RingTree(shapely.box(0.0, 0.0, 1.0, 1.0))
    assert tree.n_vertices == 4 < LEAF
    coords, rid, box_of = tree.near(np.empty((0, 4)))
    assert coords.shape == (0, 2) and len(rid) == len(box_of) == 0
    empty = RingTree(shapely.Polygon())
    assert empty.near(np.array([[0.0, 0.0, 1.0, 1.0]]))[0].shape == (0, 2)
