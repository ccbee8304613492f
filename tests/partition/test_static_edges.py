"""The pieces' whole edges, summed once and kept: the same moments as summing every edge."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from benchmarks.step import team_scenario
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover import Controller
from terracover.partition import compiled
from terracover.partition.clip import clip_rings
from terracover.partition.quadrature import oriented_ring_moments
from terracover.partition.ringtree import RingTree
from terracover.partition.static_edges import StaticEdges
from terracover.world.density import Gaussian, GaussianMixture

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="the cache serves the compiled path")

MIXTURE = GaussianMixture(
    [1.0, 2.5],
    (
        Gaussian([0.5, 0.0], [[0.05, 0.0], [0.0, 0.2]]),
        Gaussian([-0.4, 0.3], [[0.4, -0.1], [-0.1, 0.1]]),
    ),
)


def wavy_piece(rng: np.random.Generator, n: int) -> shapely.Polygon:
    """A star-shaped polygon of ``n`` vertices with a hole: many short, whole edges."""
    angle = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    radius = rng.uniform(0.6, 1.0, n)
    ring = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    hole = shapely.Point(0.05, -0.02).buffer(0.2, quad_segs=8)
    return shapely.make_valid(shapely.Polygon(ring, [hole.exterior.coords]))


def clipped_cells(rng: np.random.Generator, tree: RingTree, first: int, cells: int):
    """The tree's rings clipped by random convex cells (as the partition does), tagged."""
    lo = rng.uniform(-1.0, 0.6, (cells, 2))
    boxes = np.column_stack([lo, lo + rng.uniform(0.2, 0.9, (cells, 2))])
    # Each cell: its box's four sides and one random cut.
    angle = rng.uniform(0.0, 2 * np.pi, cells)
    normal = np.repeat(
        np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0], [0.0, 0.0]])[None], cells, 0
    )
    normal[:, 4] = np.column_stack([np.cos(angle), np.sin(angle)])
    mid = 0.5 * (boxes[:, :2] + boxes[:, 2:])
    offset = np.column_stack(
        [-boxes[:, 0], boxes[:, 2], -boxes[:, 1], boxes[:, 3], (normal[:, 4] * mid).sum(1) + 0.05]
    )
    coords, rid, cell, vertex = tree.near_vertices(boxes)
    out, crid, tag = clip_rings(
        coords,
        rid,
        5 * cell,
        np.full(len(cell), 5, dtype=np.intp),
        normal.reshape(-1, 2),
        offset.ravel(),
        boxes[cell],
        vertex + first,
    )
    return out, crid, cell, tag


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 200), cells=st.integers(1, 12))
def test_kept_sums_equal_summing_every_edge(seed: int, n: int, cells: int) -> None:
    rng = np.random.default_rng(seed)
    static = StaticEdges()
    static.add(np.array([1, 0]))  # another piece first: the numbering must be offset
    tree = RingTree(wavy_piece(rng, n))
    first = static.add(tree.successor)
    coords, rid, cell, tag = clipped_cells(rng, tree, first, cells)
    for density in (MIXTURE, Gaussian([0.1, -0.2], [[0.3, 0.1], [0.1, 0.2]])):
        want = oriented_ring_moments(coords, rid, cell, cells, density, max_edge=0.05)
        for _ in range(2):  # the first call fills the table, the second reads it
            got = oriented_ring_moments(
                coords, rid, cell, cells, density, max_edge=0.05, tag=tag, static=static
            )
            for name in ("mass", "first", "second"):
                np.testing.assert_allclose(
                    getattr(got, name), getattr(want, name), rtol=1e-12, atol=1e-15
                )


def test_the_table_is_kept_for_one_density_and_started_anew_for_another() -> None:
    static = StaticEdges()
    static.add(np.array([1, 2, 0]))
    one = MIXTURE.kernel_terms()
    table = static.table(one, 0.1, 4)
    table[:, 0] = 1.0
    assert static.table(one, 0.1, 4) is table  # same density, edge length and order
    assert np.isnan(static.table(one, 0.2, 4)).all()  # another sub-edge length
    other = Gaussian([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]]).kernel_terms()
    assert static.table(other, 0.2, 4).shape == (6, 3 * 1 * 2)
    static.add(np.array([1, 0]))  # a new piece: columns added, the others kept
    kept = static.table(other, 0.2, 4)
    kept[:, 1] = 2.0
    static.add(np.array([0]))
    assert static.table(other, 0.2, 4)[0, 1] == 2.0
    assert static.table(other, 0.2, 4).shape == (6, 6 * 2)


def test_a_100_robot_step_reads_the_terrains_edges_from_the_table() -> None:
    """The kept sums are really used: after a few steps of 100 robots on paper-exp2 the table
    holds the whole terrain edges the cells met (that the moments are the same is
    ``test_compiled``'s closed-loop run, which compares this path with numpy's)."""
    scenario = team_scenario(100)
    controller = Controller(scenario)
    p = scenario.start_poses
    for _ in range(3):
        p = p + scenario.simulation.dt * controller.step(p).velocity
    table = controller.partitioner._static._table  # type: ignore[attr-defined]
    assert np.isfinite(table[0]).sum() > 1000
