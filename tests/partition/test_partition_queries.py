"""The questions every partition answers, whichever backend made it: owner, raster, cells.

Random teams on the paper's two worlds. The ``exact`` backend's answers are checked against the
cell definitions themselves (nearest capable robot; nearest robot, if it can reach the point)
and against its own cell polygons; the ``grid`` backend's against its raster; and the two
backends against each other, which may differ only within a raster cell of a cell's edge.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray

from terracover.errors import ArgumentError
from terracover.partition import (
    DEFINITIONS,
    OwnerRaster,
    Partition,
    make_partitioner,
    partition,
)
from terracover.partition.raster import default_shape, pixel_centres
from terracover.world.world import World

#: Raster of the grid partitions here: about 1 cm cells on the Robotarium's arena.
GRID_SHAPE = (320, 200)
SEEDS = range(4)


@pytest.fixture(scope="module", params=["exp1", "exp2"])
def paper_world(request: pytest.FixtureRequest) -> World:
    """The world of ``paper-exp1`` or ``paper-exp2`` (conftest's session scenarios)."""
    world: World = request.getfixturevalue(request.param).world
    return world


def random_team(
    world: World, n: int, seed: int
) -> tuple[list[str], NDArray[np.float64], NDArray[np.intp]]:
    """``n`` robots of random species, uniform on their accessible domains, at least 1 mm inside.

    The accessible domain of each is picked in proportion to its area.
    """
    rng = np.random.default_rng(seed)
    names = list(world.species_names)
    a = world.arena
    species, points = [], []
    while len(points) < n:
        name = names[rng.integers(len(names))]
        doms = [d for d in world.domains if d.species == name]
        area = np.array([d.geometry.area for d in doms])
        dom = doms[rng.choice(len(doms), p=area / area.sum())].geometry
        q = (rng.uniform(a.xmin, a.xmax), rng.uniform(a.ymin, a.ymax))
        if shapely.contains_xy(dom, *q) and dom.boundary.distance(shapely.Point(q)) > 1e-3:
            species.append(name)
            points.append(q)
    p = np.array(points)
    return species, p, world.locate(species, p)


def probes(world: World, m: int, seed: int) -> NDArray[np.float64]:
    a = world.arena
    rng = np.random.default_rng(1000 + seed)
    return np.column_stack([rng.uniform(a.xmin, a.xmax, m), rng.uniform(a.ymin, a.ymax, m)])


def holds(cells: tuple[object, ...], q: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(n, m)``: whether each (closed) cell holds each point, by shapely, cell by cell."""
    return np.array([shapely.intersects_xy(c, q[:, 0], q[:, 1]) for c in cells])


def by_definition(
    world: World, part: Partition, q: NDArray[np.float64]
) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """The owner of each point by the cell definition itself, and which points are clear of
    ties (1e-6 m from every domain boundary and every bisector that could decide them)."""
    p, access = part.positions, part.access
    dist = np.linalg.norm(q[None, :, :] - p[:, None, :], axis=-1)  # (n, m)
    geoms = [world.domains[int(d)].geometry for d in access]
    reach = np.array([shapely.intersects_xy(g, q[:, 0], q[:, 1]) for g in geoms])
    edge = np.array([shapely.distance(g.boundary, shapely.points(q)) for g in geoms])
    clear = (edge > 1e-6).all(axis=0)
    cand = np.where(reach, dist, np.inf) if part.definition == "capable" else dist
    order = np.sort(cand, axis=0)
    best = np.argmin(cand, axis=0)
    if len(p) > 1:
        clear &= ~np.isfinite(order[1]) | (order[1] - order[0] > 1e-6)
    owner = np.where(np.isfinite(order[0]), best, -1)
    if part.definition == "paper":
        owner = np.where(reach[best, np.arange(len(q))], best, -1)
    return owner.astype(np.intp), clear


# ----------------------------------------------------------------------------- owner(points)


@pytest.mark.parametrize("definition", DEFINITIONS)
@pytest.mark.parametrize("seed", SEEDS)
def test_exact_owner_is_the_cell_definition_and_agrees_with_the_cells(
    paper_world, definition, seed
):
    """``owner`` on ``exact`` is the nearest capable robot (``capable``) or the nearest robot if
    it can reach the point (``paper``), and exactly the lowest-indexed cell holding the point."""
    _, p, access = random_team(paper_world, 3 + 4 * seed, seed)
    part = make_partitioner(paper_world, "exact", definition)(p, access)
    q = probes(paper_world, 3000, seed)
    owner = part.owner(q)

    want, clear = by_definition(paper_world, part, q)
    assert clear.mean() > 0.95
    np.testing.assert_array_equal(owner[clear], want[clear])

    inside = holds(part.cells, q)
    first = np.where(inside.any(axis=0), np.argmax(inside, axis=0), -1)
    np.testing.assert_array_equal(owner, first)


@pytest.mark.parametrize("definition", DEFINITIONS)
@pytest.mark.parametrize("seed", SEEDS)
def test_backends_agree_on_owners_but_within_a_raster_cell_of_an_edge(
    paper_world, definition, seed
):
    """The grid's owner of a point is the owner of its raster cell's centre, so it is the exact
    owner unless an edge of the exact cells passes within half a raster cell's diagonal."""
    _, p, access = random_team(paper_world, 4 + 3 * seed, seed)
    exact = make_partitioner(paper_world, "exact", definition)(p, access)
    grid = make_partitioner(paper_world, "grid", definition, shape=GRID_SHAPE)(p, access)
    q = probes(paper_world, 4000, seed)
    a, b = exact.owner(q), grid.owner(q)
    hx, hy = grid.raster().pixel_size
    diag = math.hypot(hx, hy)

    differ = np.flatnonzero(a != b)
    assert len(differ) < 0.05 * len(q)  # edges are a small part of the arena
    pts = shapely.points(q[differ])
    held = shapely.union_all([c for c in exact.cells if not c.is_empty])
    # The edge of the exact cell that holds the point, or of all cells for nobody's points.
    region = np.array([exact.cells[o] if o >= 0 else held for o in a[differ]], dtype=object)
    gap = shapely.distance(shapely.boundary(region), pts)
    assert (gap <= 0.5 * diag * (1 + 1e-9)).all(), gap.max() / diag

    # At the raster cells' own centres the backends decide alike (ties aside).
    r = grid.raster()
    centres = r.centres()
    same = exact.owner(centres) == r.owner.ravel()
    assert same.mean() > 0.999


def test_owner_outside_the_arena_and_on_shared_cells(exp2_world):
    """Points outside the arena are nobody's; robots at one place share a cell, and the points
    of a shared cell go to the lowest index, on both backends."""
    species = ["turtle", "rabbit", "turtle", "turtle"]
    p = np.array([[0.3, -0.2], [-1.2, 0.5], [0.3, -0.2], [-0.5, -0.6]])
    q = np.array([[0.35, -0.25], [2.0, 0.0], [0.0, -1.01], [-1.25, 0.55]])
    for backend, opts in (("exact", {}), ("grid", {"shape": GRID_SHAPE})):
        part = partition(exp2_world, species, p, backend=backend, **opts)
        assert part.owner(q).tolist() == [0, -1, -1, 1]
        assert part.owner(q[0]).tolist() == [0]  # one point
        assert part.cells[0].equals(part.cells[2])
        assert not (part.raster().owner == 2).any()
        swapped = partition(exp2_world, species[::-1], p[::-1], backend=backend, **opts)
        assert swapped.owner(q).tolist() == [1, -1, -1, 2]  # robots 2, 1 are now 1, 2


def test_owner_refuses_what_is_not_points(exp2_world):
    part = partition(exp2_world, ["turtle"], [[0.0, 0.0]])
    with pytest.raises(ArgumentError, match=r"shape \(n, 2\)"):
        part.owner([[0.0, 0.0, 0.0]])
    with pytest.raises(ArgumentError, match="not finite"):
        part.owner([[0.0, math.nan]])
    assert part.owner(np.empty((0, 2))).shape == (0,)


# ----------------------------------------------------------------------------- raster()


@pytest.mark.parametrize("definition", DEFINITIONS)
@pytest.mark.parametrize("seed", SEEDS)
def test_exact_raster_integrates_to_the_masses(paper_world, definition, seed):
    """Pixel counts x pixel area x density of the exact backend's owner raster make the cells'
    masses, to the raster's resolution; the grid's own raster makes the grid's masses exactly
    (its moments are the midpoint rule on that raster)."""
    _, p, access = random_team(paper_world, 5 + 3 * seed, seed)
    phi = paper_world.density
    for backend, opts, tol in (("exact", {}, 1e-3), ("grid", {"shape": GRID_SHAPE}, 1e-12)):
        part = make_partitioner(paper_world, backend, definition, **opts)(p, access)
        r = part.raster()
        assert isinstance(r, OwnerRaster)
        own = r.owner.ravel()
        w = phi(r.centres()) * r.pixel_area
        mass = np.bincount(own[own >= 0], w[own >= 0], minlength=part.n)
        np.testing.assert_allclose(mass, part.mass, rtol=0, atol=tol * max(1, part.n / 10))
        assert abs(mass.sum() - part.mass.sum()) <= tol


def test_raster_shape_and_extent(exp2, exp2_world):
    """The grid's raster is its own (shape and extent kept on the partition, not guessed); the
    exact backend rasterises its cells at the shape asked for, or a default one; a grid asked
    for another shape samples its owners at that raster's centres."""
    a = exp2_world.arena
    access = exp2.locate_team()
    extent = (a.xmin, a.xmax, a.ymin, a.ymax)
    grid = make_partitioner(exp2_world, "grid", "paper", shape=(160, 100))(exp2.positions, access)
    exact = make_partitioner(exp2_world, "exact", "paper")(exp2.positions, access)
    assert grid.raster_shape == (160, 100) and grid.extent == extent
    assert exact.raster_shape is None and exact.extent == extent

    own = grid.raster()
    assert own.owner.shape == (100, 160) and own.shape == (160, 100) and own.extent == extent
    assert grid.raster((160, 100)) is own
    assert own.pixel_size == pytest.approx((0.02, 0.02))
    np.testing.assert_array_equal(grid.owner(own.centres()), own.owner.ravel())

    coarse = grid.raster((40, 25))
    assert coarse.owner.shape == (25, 40)
    want = grid.owner(pixel_centres(extent, (40, 25))).reshape(25, 40)
    np.testing.assert_array_equal(coarse.owner, want)

    r = exact.raster()
    nx, ny = default_shape(extent)
    assert r.owner.shape == (ny, nx) and r.extent == extent
    fine = exact.raster((64, 40))
    np.testing.assert_array_equal(fine.owner.ravel(), exact.owner(fine.centres()))
    assert set(np.unique(fine.owner)) == set(range(-1, exact.n))

    for bad in [(0, 5), (2.5, 3), (3,), "ab", (True, 2)]:
        with pytest.raises(ArgumentError, match="two positive integers"):
            exact.raster(bad)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- cells


@pytest.mark.parametrize("definition", DEFINITIONS)
@pytest.mark.parametrize("seed", SEEDS)
def test_grid_cells_are_the_owned_raster_cells(paper_world, definition, seed):
    """On ``grid``, each robot's cell is the union of its raster cells: its area is their count
    times a raster cell's area, it holds their centres and no other centre, and ``owner``
    agrees with it (point in polygon) away from the raster cells' edges."""
    _, p, access = random_team(paper_world, 3 + 3 * seed, seed)
    part = make_partitioner(paper_world, "grid", definition, shape=GRID_SHAPE)(p, access)
    r = part.raster()
    cells = part.cells
    assert len(cells) == part.n
    owned = (r.owner >= 0).sum() * r.pixel_area
    held = shapely.union_all([c for c in cells if not c.is_empty])
    assert held.area == pytest.approx(owned, rel=1e-9)
    assert sum(c.area for c in cells) == pytest.approx(owned, rel=1e-9)
    count = np.bincount(r.owner[r.owner >= 0], minlength=part.n)
    np.testing.assert_allclose([c.area for c in cells], count * r.pixel_area, rtol=1e-9)

    centres = r.centres()
    mine = r.owner.ravel()[None, :] == np.arange(part.n)[:, None]
    np.testing.assert_array_equal(holds(cells, centres), mine)

    q = probes(paper_world, 3000, seed)
    owner = part.owner(q)
    inside = holds(cells, q)
    # Points on an edge between raster cells are held by both cells there: none are drawn.
    assert (inside.sum(axis=0) <= 1).all()
    first = np.where(inside.any(axis=0), np.argmax(inside, axis=0), -1)
    np.testing.assert_array_equal(owner, first)


def test_cells_of_both_backends_cover_the_same_ground(exp2, exp2_world):
    """The grid's staircase cells differ from the exact ones by a band about a raster cell wide
    along the edges."""
    access = exp2.locate_team()
    exact = make_partitioner(exp2_world, "exact", "capable")(exp2.positions, access)
    grid = make_partitioner(exp2_world, "grid", "capable", shape=GRID_SHAPE)(exp2.positions, access)
    hx, hy = grid.raster().pixel_size
    for e, g in zip(exact.cells, grid.cells, strict=True):
        band = e.boundary.length * max(hx, hy)
        assert shapely.symmetric_difference(e, g).area < band
        assert g.area == pytest.approx(e.area, abs=0.5 * band)
