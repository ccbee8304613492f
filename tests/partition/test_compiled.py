"""The compiled kernels against the numpy code they replace, which stays the reference."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
import shapely
from benchmarks.step import random_team
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover import Controller, load_scenario
from terracover.partition import compiled
from terracover.partition.arcs import (
    cap_moments,
    carried_twins,
    clip_to_discs,
    leaving_rings,
    ring_starts,
)
from terracover.partition.clip import clip_rings
from terracover.partition.kinetic import _in_order
from terracover.partition.limited import polygon_rings
from terracover.partition.pieces import PieceIndex
from terracover.partition.quadrature import oriented_ring_moments
from terracover.partition.ringtree import RingTree
from terracover.partition.voronoi import Triangulation, circumcentres, delaunay, fans
from terracover.scenario import RobotSpec
from terracover.world.density import Gaussian, GaussianMixture

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="numba is not installed")


def numpy_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(compiled, "ENABLED", False)


@contextmanager
def numpy_only() -> Iterator[None]:
    """The numpy path for the block (hypothesis tests cannot take ``monkeypatch``)."""
    flag = compiled.ENABLED
    compiled.ENABLED = False
    try:
        yield
    finally:
        compiled.ENABLED = flag


def random_polygon(rng: np.random.Generator, n: int) -> shapely.Polygon:
    angle = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    radius = rng.uniform(0.3, 1.0, n)
    ring = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    hole = shapely.Point(0.0, 0.0).buffer(0.1)
    return shapely.make_valid(shapely.Polygon(ring, [hole.exterior.coords]))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 60), boxes=st.integers(1, 20))
def test_near_equals_the_level_walk(seed, n, boxes):
    rng = np.random.default_rng(seed)
    tree = RingTree(random_polygon(rng, n))
    lo = rng.uniform(-1.2, 1.0, (boxes, 2))
    query = np.column_stack([lo, lo + rng.uniform(0.01, 0.8, (boxes, 2))])
    got = compiled.near(tree._flat, tree._ring_level, tree.ring, tree.coords, query)
    with numpy_only():
        want = tree.near_vertices(query)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


def clipped_areas(tree, boxes, planes):
    """The area of each box's convex region (``planes``) inside the tree's piece: the near
    walk with the planes, the clip, the shoelace."""
    lo, n, normal, offset = planes
    near, nrid, cell, _ = tree.near_vertices(boxes, planes)
    out, orid, _ = clip_rings(near, nrid, lo[cell], n[cell], normal, offset, boxes[cell])
    nxt = np.arange(1, len(out) + 1)
    ends = np.flatnonzero(np.diff(np.append(orid, -1)))
    nxt[ends] = np.concatenate([[0], ends[:-1] + 1])
    cross = out[:, 0] * out[nxt, 1] - out[nxt, 0] * out[:, 1]
    return np.bincount(cell[orid], cross, minlength=len(boxes)) / 2


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 80), sites=st.integers(2, 30))
def test_near_with_the_cells_planes_clips_to_the_same_cells(seed, n, sites):
    """Leaving out what lies beyond one of a cell's half-planes changes nothing clipped."""
    rng = np.random.default_rng(seed)
    piece = random_polygon(rng, n)
    tree = RingTree(piece)
    tri = delaunay(rng.uniform(-1.0, 1.0, (sites, 2)), (-1.0, -1.0, 1.0, 1.0))
    assert tri is not None
    rings = tri.rings()
    normal, offset = rings.half_planes()
    planes = (rings.start[:-1], rings.counts, normal, offset)
    bounds = rings.bounds
    got = clipped_areas(tree, bounds, planes)
    no_planes = compiled.near(tree._flat, tree._ring_level, tree.ring, tree.coords, bounds)
    assert len(tree.near_vertices(bounds, planes)[0]) <= len(no_planes[0])
    cells = rings.polygons()
    want = shapely.area(shapely.intersection(cells, piece))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), rings=st.integers(1, 12))
def test_clip_equals_the_pass_by_pass_clip(seed, rings):
    rng = np.random.default_rng(seed)
    counts = rng.integers(3, 30, rings)
    rid = np.repeat(np.arange(rings), counts)
    coords = rng.uniform(-1.0, 1.0, (len(rid), 2))
    plane_n = rng.integers(0, 7, rings)
    plane_lo = np.concatenate([[0], np.cumsum(plane_n)[:-1]])
    m = int(plane_n.sum())
    angle = rng.uniform(0.0, 2 * np.pi, m)
    normal = np.column_stack([np.cos(angle), np.sin(angle)])
    offset = rng.uniform(-0.3, 0.8, m)
    lo = rng.uniform(-1.0, 0.5, (rings, 2))
    box = np.column_stack([lo, lo + rng.uniform(0.1, 1.0, (rings, 2))]) if seed % 2 else None
    got = clip_rings(coords, rid, plane_lo, plane_n, normal, offset, box)
    with numpy_only():
        want = clip_rings(coords, rid, plane_lo, plane_n, normal, offset, box)
    # The numpy path returns rings grouped by their number of planes: compare ring by ring.
    for r in range(rings):
        np.testing.assert_array_equal(got[0][got[1] == r], want[0][want[1] == r])
        np.testing.assert_array_equal(got[2][got[1] == r], want[2][want[1] == r])
    # A tag names the input vertex an output vertex is; crossing points have none.
    kept = got[2] >= 0
    np.testing.assert_array_equal(got[0][kept], coords[got[2][kept]])


@pytest.mark.parametrize(
    "density",
    [
        Gaussian([0.1, -0.2], [[0.3, 0.1], [0.1, 0.2]]),
        GaussianMixture(
            [1.0, 2.5],
            (
                Gaussian([0.5, 0.0], [[0.05, 0.0], [0.0, 0.2]]),
                Gaussian([-1.0, 0.3], [[0.4, -0.1], [-0.1, 0.1]]),
            ),
        ),
    ],
)
def test_edge_sums_equal_the_primitives(density, monkeypatch):
    rng = np.random.default_rng(5)
    rid = np.repeat(np.arange(40), rng.integers(3, 12, 40))
    coords = rng.uniform(-2.0, 2.0, (len(rid), 2))
    owner = rng.integers(0, 7, 40)
    got = oriented_ring_moments(coords, rid, owner, 7, density, max_edge=0.3)
    numpy_path(monkeypatch)
    want = oriented_ring_moments(coords, rid, owner, 7, density, max_edge=0.3)
    for name in ("mass", "first", "second"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-12, atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 150), keep=st.floats(0.0, 1.0))
def test_shared_edges_are_summed_once_to_the_same_moments(seed, n, keep):
    """Twin edges run each other backwards; summing each once changes nothing but rounding,
    whichever branch of the x-primitive each ring takes (the mixture straddles the cells)."""
    rng = np.random.default_rng(seed)
    tri = random_triangulation(rng, n)
    rings = tri.rings()
    cells = np.flatnonzero(rng.random(n) < keep)
    twin = compiled.twin_edges(rings.start, rings.other, cells)
    sub = rings.subset(cells)
    has = np.flatnonzero(twin >= 0)
    np.testing.assert_array_equal(twin[twin[has]], has)
    np.testing.assert_array_equal(sub.coords[twin[has]], sub.coords[sub.next[has]])
    np.testing.assert_array_equal(sub.coords[sub.next[twin[has]]], sub.coords[has])
    density = GaussianMixture(
        [1.0, 0.5],
        (
            Gaussian([0.5, 0.5], [[0.02, 0.005], [0.005, 0.03]]),
            Gaussian([0.2, 0.8], [[0.1, 0.0], [0.0, 0.05]]),
        ),
    )
    owner = rng.integers(0, 5, sub.n)
    got = oriented_ring_moments(sub.coords, sub.ring, owner, 5, density, twin=twin)
    want = oriented_ring_moments(sub.coords, sub.ring, owner, 5, density)
    for name in ("mass", "first", "second"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-11, atol=1e-14)


@pytest.mark.parametrize("chord", [1, 7])
def test_a_shared_edge_left_out_of_one_ring_is_summed_in_the_other(chord: int) -> None:
    """Two squares sharing the edge x = 1, that edge tagged ARC_CHORD (left out) in one of
    them: the other still sums it, as without twins and as numpy does. (The twin that is not
    a chord once deferred to the chord, which was skipped, or the chord summed it for both:
    the rectangle's mass came out -4e-5 instead of 0.32, or 0.32 instead of -4e-5.)"""
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    wide = np.array([[1.0, 0.0], [3.0, 0.0], [3.0, 1.0], [1.0, 1.0]])
    coords, rid = np.concatenate([sq, wide]), np.repeat([0, 1], 4)
    twin = np.array([-1, 7, -1, -1, -1, -1, -1, 1])  # edge 1 is edge 7 run backwards
    tag = np.full(8, -1)
    tag[chord] = -2
    owner = np.array([0, 1])
    density = Gaussian([0.9, 0.4], [[0.3, 0.05], [0.05, 0.2]])
    got = oriented_ring_moments(coords, rid, owner, 2, density, tag=tag, twin=twin)
    want = oriented_ring_moments(coords, rid, owner, 2, density, tag=tag)
    np.testing.assert_allclose(got.mass, want.mass, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got.first, want.first, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("definition", ["capable", "paper"])
def test_a_controlled_run_is_the_same_either_way(definition, monkeypatch):
    """Twenty closed-loop steps of paper-exp2 with 120 robots (diagrams of more sites than
    GEOS is left with): the same centroids and commands to rounding."""
    base = load_scenario("paper-exp2").with_settings({"partition": definition})
    species, start = random_team(base.world, 120, np.random.default_rng(2))
    sc = base.with_team(
        [RobotSpec(s, (x, y)) for s, (x, y) in zip(species, start.tolist(), strict=True)]
    )

    def run() -> list[np.ndarray]:
        ctrl = Controller(sc)
        p, out = sc.start_poses, []
        for _ in range(20):
            cmd = ctrl.step(p)
            out.append(np.concatenate([cmd.partition.centroid.ravel(), cmd.velocity.ravel()]))
            p = p + sc.simulation.dt * cmd.velocity
        return out

    got = run()
    numpy_path(monkeypatch)
    want = run()
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=0, atol=1e-12)


def random_triangulation(rng: np.random.Generator, n: int) -> Triangulation:
    tri = delaunay(rng.uniform(0.0, 1.0, (n, 2)), (0.0, 0.0, 1.0, 1.0))
    assert tri is not None
    return tri


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 200))
def test_fans_equal_the_pointer_jumping(seed, n):
    tri = random_triangulation(np.random.default_rng(seed), n)
    got = compiled.fans(tri.simplices, tri.neighbors, n)
    with numpy_only():
        want = fans(tri.simplices, tri.neighbors, n)
    assert got is not None and want is not None
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 200))
def test_cells_in_order_and_bisectors_equal_the_numpy_code(seed, n):
    """Circumcentres, rings in a shuffled order and their bisectors: the same numbers."""
    rng = np.random.default_rng(seed)
    tri = random_triangulation(rng, n)
    local = rng.permutation(n)  # the caller's site i is the triangulation's local[i]
    got = compiled.cells_in_order(
        tri.points, tri.simplices, tri.start, tri.fan_tri, tri.other, local
    )
    np.testing.assert_array_equal(got[0], circumcentres(tri.points, tri.simplices))
    want = _in_order(tri, local, tri.points[local], tri.points[n:])
    np.testing.assert_array_equal(got[1], want.coords)
    np.testing.assert_array_equal(got[2], want.start)
    np.testing.assert_array_equal(got[3], want.other)
    assert want.points is not None
    pick = rng.integers(0, n, rng.integers(0, 2 * n))
    for cells in (np.arange(n), pick):
        normal, offset = compiled.bisectors(want.points, want.start, got[3], cells)
        with numpy_only():
            w_normal, w_offset = want.half_planes(cells)
        np.testing.assert_allclose(normal, w_normal, rtol=0, atol=1e-15)
        np.testing.assert_allclose(offset, w_offset, rtol=0, atol=1e-15)
    sub = want.subset(pick)
    np.testing.assert_array_equal(compiled.ring_bounds(sub.coords, sub.start), sub.bounds)
    with numpy_only():
        w_sub = want.subset(pick)
        w_bounds = w_sub.bounds
    np.testing.assert_array_equal(sub.coords, w_sub.coords)
    np.testing.assert_array_equal(sub.start, w_sub.start)
    np.testing.assert_array_equal(compiled.ring_bounds(w_sub.coords, w_sub.start), w_bounds)


def test_a_fan_that_does_not_close_is_refused():
    sites = np.array([[0.2, 0.2], [0.8, 0.3], [0.5, 0.9], [0.4, 0.5]])
    tri = delaunay(sites, (0.0, 0.0, 1.0, 1.0))
    assert tri is not None
    nbr = tri.neighbors.copy()
    nbr[nbr >= 0] = 0  # every neighbour the first triangle: no proper fans
    assert compiled.fans(tri.simplices, nbr, 4) is None


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 40))
def test_classify_equals_the_table_lookups(seed, n):
    rng = np.random.default_rng(seed)
    index = PieceIndex(random_polygon(rng, n), (-1.0, -1.0, 1.0, 1.0))
    lo = rng.uniform(-1.5, 1.2, (50, 2))
    boxes = np.column_stack([lo, lo + rng.uniform(0.0, 0.9, (50, 2))])
    got = index.classify(boxes)
    with numpy_only():
        want = index.classify(boxes)
    np.testing.assert_array_equal(got, want)


def test_classify_of_huge_and_infinite_boxes():
    """A box reaching far out of the arena is never called outside (numpy says mixed)."""
    index = PieceIndex(shapely.box(0.0, 0.0, 1.0, 1.0), (-1.0, -1.0, 1.0, 1.0))
    boxes = np.array([[-0.1, -0.1, 1e19, 0.1], [-0.1, -0.1, np.inf, 0.1], [-np.inf, 0, 0.5, 0.5]])
    got = index.classify(boxes)
    with numpy_only():
        want = index.classify(boxes)
    np.testing.assert_array_equal(got, want)


DISC_DENSITY = GaussianMixture(
    [0.7, 0.3],
    (
        Gaussian([0.2, -0.1], [[0.2, 0.05], [0.05, 0.1]]),
        Gaussian([-0.4, 0.3], [[0.05, 0.0], [0.0, 0.05]]),
    ),
)


def holed_regions(rng: np.random.Generator) -> np.ndarray:
    """A few star-shaped polygons with holes."""
    out = []
    for _ in range(int(rng.integers(1, 5))):
        t = np.sort(rng.uniform(0.0, 2.0 * np.pi, int(rng.integers(3, 30))))
        rho = rng.uniform(0.2, 1.0, len(t))
        shell = shapely.make_valid(
            shapely.Polygon(np.column_stack([rho * np.cos(t), rho * np.sin(t)]))
        )
        hole = shapely.Point(rng.uniform(-0.3, 0.3, 2)).buffer(rng.uniform(0.01, 0.15), 4)
        out.append(shapely.difference(shell, hole))
    return np.array(out, dtype=object)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_compiled_cut_is_the_numpy_cut(seed: int) -> None:
    rng = np.random.default_rng(seed)
    coords, rid, _ = polygon_rings(holed_regions(rng))
    k = int(rid.max()) + 1
    centre = rng.uniform(-0.8, 0.8, (k, 2))
    radius = np.where(rng.random(k) < 0.2, np.inf, rng.uniform(0.05, 1.2, k))
    got = clip_to_discs(coords, rid, centre, radius)
    with numpy_only():
        want = clip_to_discs(coords, rid, centre, radius)
    # The same rings, vertex for vertex (each lists the untouched rings first).
    g_order, w_order = np.argsort(got[1], kind="stable"), np.argsort(want[1], kind="stable")
    np.testing.assert_array_equal(got[1][g_order], want[1][w_order])
    np.testing.assert_array_equal(got[2][g_order], want[2][w_order])
    np.testing.assert_allclose(got[0][g_order], want[0][w_order], rtol=0, atol=1e-14)
    # The same caps: per ring, the same arcs in the same order.
    gc, wc = got[3], want[3]
    g_by, w_by = np.argsort(gc.ring, kind="stable"), np.argsort(wc.ring, kind="stable")
    np.testing.assert_array_equal(gc.ring[g_by], wc.ring[w_by])
    np.testing.assert_array_equal(gc.full[g_by], wc.full[w_by])
    np.testing.assert_allclose(gc.start[g_by], wc.start[w_by], atol=1e-14)
    np.testing.assert_allclose(gc.end[g_by], wc.end[w_by], atol=1e-14)
    np.testing.assert_allclose(gc.sweep[g_by], wc.sweep[w_by], atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 0.3))
def test_the_compiled_caps_integrate_as_the_numpy_caps(seed: int, edge: float) -> None:
    rng = np.random.default_rng(seed)
    coords, rid, _ = polygon_rings(holed_regions(rng))
    k = int(rid.max()) + 1
    centre = rng.uniform(-0.8, 0.8, (k, 2))
    radius = rng.uniform(0.05, 1.2, k)
    caps = clip_to_discs(coords, rid, centre, radius)[3]
    owner = rng.integers(0, 3, k).astype(np.intp)
    got = cap_moments(caps, centre, radius, owner, 3, DISC_DENSITY, edge, 4)
    with numpy_only():
        want = cap_moments(caps, centre, radius, owner, 3, DISC_DENSITY, edge, 4)
    np.testing.assert_allclose(got.mass, want.mass, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(got.first, want.first, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(got.second, want.second, rtol=1e-11, atol=1e-14)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_compiled_twins_carried_through_a_cut_are_the_numpy_ones(seed: int) -> None:
    # Rings cut to random discs, twins in random pairs of edges across rings: the same edges are
    # kept, and a kept edge came out whole, as did its twin.
    rng = np.random.default_rng(seed)
    coords, rid, _ = polygon_rings(holed_regions(rng))
    k = int(rid.max()) + 1
    centre = rng.uniform(-0.8, 0.8, (k, 2))
    radius = np.where(rng.random(k) < 0.3, np.inf, rng.uniform(0.05, 1.2, k))
    _, out_rid, source, _ = clip_to_discs(coords, rid, centre, radius, np.arange(len(rid)))
    twin = np.full(len(rid), -1, dtype=np.intp)
    free = rng.permutation(len(rid))
    for a, b in zip(free[0::2][:40], free[1::2][:40], strict=False):
        if rid[a] != rid[b]:
            twin[a], twin[b] = b, a
    got = carried_twins(twin, rid, source)
    with numpy_only():
        want = carried_twins(twin, rid, source)
    np.testing.assert_array_equal(got, want)
    kept = np.flatnonzero(got >= 0)
    np.testing.assert_array_equal(got[got[kept]], kept)  # pairs still name each other
    np.testing.assert_array_equal(twin[source[kept]], source[got[kept]])  # the same pairs
    # Whole: the next vertex out is the next vertex in, on both sides.
    nxt_in = np.where(np.append(rid[1:] == rid[:-1], False), np.arange(1, len(rid) + 1), 0)
    firsts = np.searchsorted(rid, rid)
    nxt_in = np.where(nxt_in > 0, nxt_in, firsts)
    same = np.append(out_rid[1:] == out_rid[:-1], False)
    nxt_out = np.where(same, np.arange(1, len(out_rid) + 1), np.searchsorted(out_rid, out_rid))
    for o in kept:
        assert source[nxt_out[o]] == nxt_in[source[o]]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_the_compiled_scan_for_rings_leaving_is_the_numpy_one(seed: int, masked: bool) -> None:
    rng = np.random.default_rng(seed)
    coords, rid, _ = polygon_rings(holed_regions(rng))
    k = int(rid.max()) + 1
    centre = rng.uniform(-0.8, 0.8, (k, 2))
    radius = np.where(rng.random(k) < 0.2, np.inf, rng.uniform(0.05, 1.2, k))
    only = rng.random(k) < 0.5 if masked else None
    start = ring_starts(rid, k)
    got = leaving_rings(coords, start, centre, radius, only)
    with numpy_only():
        want = leaving_rings(coords, start, centre, radius, only)
    np.testing.assert_array_equal(got, want)
    # The definition: a vertex at or beyond the radius, in the rings scanned.
    far = np.hypot(*(coords - centre[rid]).T) >= radius[rid]
    expect = np.bincount(rid, far, minlength=k) > 0
    np.testing.assert_array_equal(got, expect if only is None else expect & only)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.booleans())
def test_the_compiled_split_of_leaving_rings_is_the_numpy_one(
    seed: int, tagged: bool, twinned: bool
) -> None:
    from terracover.partition.limited import split_leaving

    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 12))
    rid = np.repeat(np.arange(k), rng.integers(3, 8, k)).astype(np.intp)
    leaving = rng.random(k) < 0.4
    tag = rng.integers(-2, 50, len(rid)).astype(np.intp) if tagged else None
    twin = None
    if twinned:
        twin = np.full(len(rid), -1, dtype=np.intp)
        free = rng.permutation(len(rid))
        for a, b in zip(free[0::2][:6], free[1::2][:6], strict=False):
            if rid[a] != rid[b]:
                twin[a], twin[b] = b, a
    got = split_leaving(rid, leaving, tag, twin)
    with numpy_only():
        want = split_leaving(rid, leaving, tag, twin)
    for g, w in zip(got, want, strict=True):
        assert (g is None) == (w is None)
        if g is not None:
            np.testing.assert_array_equal(g, w)
