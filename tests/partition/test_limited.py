"""r-limited cells (limited communication): against independent references."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import terracover as tc
from terracover.errors import ArgumentError
from terracover.partition import make_partitioner
from terracover.partition.limited import LimitedPartitioner, communication_graph, disc_sides
from terracover.partition.quadrature import polygon_moments
from terracover.partition.raster import pixel_centres
from terracover.scenario.load import dump_scenario, scenario_from_text

SCENARIO = tc.load_scenario("paper-exp2")
WORLD = SCENARIO.world
ARENA = WORLD.arena
DIAGONAL = math.hypot(ARENA.width, ARENA.height)
CASES = [(b, d) for b in ("exact", "grid") for d in ("capable", "paper")]
PARTITIONERS = {c: make_partitioner(WORLD, *c) for c in CASES}


def team(n: int, seed: int) -> tuple[list[str], np.ndarray, np.ndarray]:
    """``n`` robots of paper-exp2's species, uniform in their accessible domains."""
    rng = np.random.default_rng(seed)
    species, points = [], []
    for k in range(n):
        name = ("rabbit", "turtle")[k % 2]
        domains = [d for d in WORLD.domains if d.species == name]
        region = shapely.buffer(domains[rng.integers(len(domains))].geometry, -1e-3)
        x0, y0, x1, y1 = region.bounds
        while True:
            q = rng.uniform([x0, y0], [x1, y1])
            if region.contains(shapely.Point(q)):
                break
        species.append(name)
        points.append(q)
    p = np.array(points)
    return species, p, WORLD.locate(species, p)


def polygon_disc(centre: np.ndarray, radius: float, n: int | None = None) -> shapely.Polygon:
    """The inscribed regular polygon the module draws (``n`` sides: another one)."""
    n = disc_sides() if n is None else n
    t = 2.0 * np.pi * np.arange(n) / n
    return shapely.Polygon(centre + radius * np.column_stack([np.cos(t), np.sin(t)]))


@pytest.mark.parametrize(("backend", "definition"), CASES)
def test_a_radius_beyond_twice_the_diagonal_is_the_centralised_partition(
    backend: str, definition: str
) -> None:
    _, p, acc = team(24, 1)
    inner = PARTITIONERS[(backend, definition)]
    central = inner(p, acc)
    limited = LimitedPartitioner(inner, 2.0 * DIAGONAL * 1.0001)(p, acc)
    np.testing.assert_allclose(limited.mass, central.mass, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(limited.centroid, central.centroid, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(limited.cost, central.cost, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize(("backend", "definition"), CASES)
def test_discs_twice_the_diagonal_are_no_discs(backend: str, definition: str) -> None:
    """r / 2 at least twice the diagonal (disc_radii: inf): the centralised partition, bit for
    bit, and for its price (no disc work)."""
    _, p, acc = team(24, 2)
    inner = PARTITIONERS[(backend, definition)]
    central = inner(p, acc)
    limited = LimitedPartitioner(inner, [4.0 * DIAGONAL] * 23 + [np.inf])(p, acc)
    for name in ("mass", "centroid", "cost"):
        np.testing.assert_array_equal(getattr(limited, name), getattr(central, name))
    assert all(a.equals(b) for a, b in zip(limited.cells, central.cells, strict=True))


@settings(max_examples=15, deadline=None)
@given(
    st.floats(0.1, 2.5 * DIAGONAL),
    st.sampled_from(["capable", "paper"]),
    st.integers(0, 2**16),
)
def test_exact_cells_are_the_centralised_cells_cut_to_the_disc(
    radius: float, definition: str, seed: int
) -> None:
    _, p, acc = team(20, seed)
    inner = PARTITIONERS[("exact", definition)]
    central = inner(p, acc)
    limited = LimitedPartitioner(inner, radius)(p, acc)
    ref = np.array(
        [
            shapely.intersection(c, polygon_disc(q, radius / 2))
            for c, q in zip(central.cells, p, strict=True)
        ],
        dtype=object,
    )
    for i, (got, want) in enumerate(zip(limited.cells, ref, strict=True)):
        assert shapely.symmetric_difference(got, want).area <= 1e-9, i
        # No cell reaches beyond r/2 of its robot.
        if not got.is_empty:
            assert shapely.hausdorff_distance(got, shapely.Point(p[i])) <= radius / 2 + 1e-12
    # Moments: the disc is integrated exactly (partition.arcs), inside a terrain component and
    # across its boundary alike: they are the cell's cut to the circle (a 20,000-gon here, short
    # of the circle by 1.6e-8), not to the 71-gon of the polygons.
    fine = np.array(
        [
            shapely.intersection(c, polygon_disc(q, radius / 2, 20000))
            for c, q in zip(central.cells, p, strict=True)
        ],
        dtype=object,
    )
    want = polygon_moments(fine, WORLD.density)
    slack = 1e-7 * want.mass + 1e-14
    assert (np.abs(limited.mass - want.mass) <= slack).all()
    assert (np.abs(limited.mass[:, None] * limited.centroid - want.first) <= slack[:, None]).all()


@pytest.mark.parametrize("definition", ["capable", "paper"])
def test_grid_cells_are_its_raster_cut_to_the_disc(definition: str) -> None:
    _, p, acc = team(20, 3)
    radius = 0.5
    inner = PARTITIONERS[("grid", definition)]
    central = inner(p, acc).raster().owner.ravel()
    limited = LimitedPartitioner(inner, radius)(p, acc)
    owner = limited.raster().owner.ravel()
    assert limited.extent is not None and limited.raster_shape is not None
    centres = pixel_centres(limited.extent, limited.raster_shape)
    mine = owner >= 0
    d = np.hypot(*(centres[mine] - p[owner[mine]]).T)
    assert (d <= radius / 2 + 1e-12).all()
    # Exactly the centralised raster cells within r/2 of their robot.
    keep = central >= 0
    keep[keep] = np.hypot(*(centres[keep] - p[central[keep]]).T) <= radius / 2
    np.testing.assert_array_equal(owner, np.where(keep, central, -1))


@pytest.mark.parametrize("definition", ["capable", "paper"])
def test_each_robot_needs_only_the_robots_within_its_radius(definition: str) -> None:
    _, p, acc = team(30, 4)
    radius = 0.7
    inner = PARTITIONERS[("exact", definition)]
    full = LimitedPartitioner(inner, radius)(p, acc)
    graph = communication_graph(p, radius)
    for i in range(0, 30, 5):
        local = np.concatenate([[i], graph[graph[:, 0] == i, 1]])
        alone = LimitedPartitioner(inner, radius)(p[local], acc[local])
        assert alone.mass[0] == pytest.approx(full.mass[i], rel=1e-9, abs=1e-14)
        np.testing.assert_allclose(alone.centroid[0], full.centroid[i], rtol=1e-9, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0.0, 3.0), st.floats(0.0, 2.0)), min_size=0, max_size=40, unique=True
    ),
    st.lists(st.floats(0.05, 4.0), min_size=40, max_size=40),
    st.booleans(),
)
def test_the_communication_graph_is_all_pairs_within_each_radius(
    points: list[tuple[float, float]], radius: list[float], one: bool
) -> None:
    p = np.array(points, dtype=float).reshape(-1, 2)
    r = np.full(len(p), radius[0]) if one else np.array(radius[: len(p)])
    got = {tuple(e) for e in communication_graph(p, r).tolist()}
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    want = {(i, j) for i in range(len(p)) for j in range(len(p)) if i != j and d[i, j] <= r[i]}
    assert got == want


def test_bad_radii_are_refused() -> None:
    _, p, acc = team(3, 5)
    with pytest.raises(ArgumentError, match="robot 1"):
        LimitedPartitioner(PARTITIONERS[("exact", "capable")], [0.5, -1.0, 0.5])(p, acc)
    with pytest.raises(ArgumentError, match="one per robot"):
        LimitedPartitioner(PARTITIONERS[("exact", "capable")], [0.5, 0.5])(p, acc)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.05, 2.0 * DIAGONAL), st.sampled_from(CASES))
def test_the_terrain_guarantee_holds_for_any_radius(radius: float, case: tuple[str, str]) -> None:
    backend, definition = case
    sc = SCENARIO.with_settings(
        communication_radius=radius,
        **{"simulation.backend": backend, "simulation.partition": definition},
    )
    ctrl = tc.Controller(sc)
    domains = [WORLD.domains[int(d)].geometry for d in ctrl.access]
    p = sc.positions
    for _ in range(8):
        cmd = ctrl.step(p)
        assert (cmd.h >= 0.0).all()
        p = p + ctrl.dt * cmd.velocity
        out = shapely.distance(np.array(domains, dtype=object), shapely.points(p))
        assert (out <= WORLD.locate_tolerance).all()  # zero terrain violations
    # Every r-limited cell lies in its robot's accessible domain and its disc.
    # (The grid's cells are unions of raster cells: up to a raster cell's diagonal more.)
    slack = 1e-6 if backend == "exact" else 0.01
    for i, cell in enumerate(cmd.partition.cells):
        if not cell.is_empty:
            assert shapely.difference(cell, shapely.buffer(domains[i], slack)).area <= 1e-9
            reach = shapely.hausdorff_distance(cell, shapely.Point(cmd.partition.positions[i]))
            assert reach <= radius / 2 + slack


def test_a_species_radius_overrides_the_controllers() -> None:
    text = SCENARIO.to_data()
    text["species"]["turtle"]["communication_radius"] = 0.4
    text["controller"]["communication_radius"] = 0.9
    sc = scenario_from_text(json.dumps(text))
    assert sc.species[1].communication_radius == 0.4
    assert scenario_from_text(dump_scenario(sc)).communication_radii is not None  # round trip
    radius = sc.communication_radii
    assert radius is not None
    want = [0.4 if s == "turtle" else 0.9 for s in sc.species_of_team]
    np.testing.assert_array_equal(radius, want)
    assert SCENARIO.communication_radii is None  # centralised unless a radius is set


def test_robots_that_fail_or_join_keep_their_radii() -> None:
    sc = tc.load_scenario("paper-exp2-comm")
    ctrl = tc.Controller(sc)
    radius = sc.communication_radii
    assert radius is not None
    p = sc.positions
    ctrl.fail(0)
    cmd = ctrl.step(p)
    assert cmd.partition.n == ctrl.n - 1
    # The working robots' cells are their r-limited cells: within r_i / 2 of each.
    for i, cell in zip(np.flatnonzero(ctrl.active), cmd.partition.cells, strict=True):
        if not cell.is_empty:
            assert shapely.hausdorff_distance(cell, shapely.Point(p[i])) <= radius[i] / 2 + 1e-12
    row = ctrl.join("turtle", [0.0, -0.8])
    assert (
        ctrl.radius is not None and ctrl.radius[row] == radius[sc.species_of_team.index("turtle")]
    )
    cmd = ctrl.step(np.vstack([p, [[0.0, -0.8]]]))
    assert (cmd.h[ctrl.active] >= 0.0).all()


def test_a_moving_density_keeps_the_radii() -> None:
    sc = tc.load_scenario("paper-exp2-moving").with_settings(communication_radius=0.8, steps=6)
    result = tc.simulate(sc)
    assert result.steps == 6
    p = result.positions[-1]
    for i, cell in enumerate(result.final.cells):
        if not cell.is_empty:
            assert shapely.hausdorff_distance(cell, shapely.Point(p[i])) <= 0.4 + 0.02


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.floats(0.1, 1.5),
    st.sampled_from(["capable", "paper"]),
    st.integers(0, 2**16),
    st.floats(1.0, 1.6, exclude_min=True),
    st.booleans(),
)
def test_robots_beyond_the_radius_do_not_change_a_cell(
    radius: float, definition: str, seed: int, stretch: float, remove: bool
) -> None:
    # Robot 0's cell and centroid, with a robot beyond its radius that bounds its centralised
    # cell (or else the nearest one beyond) moved away from it, or taken away: the same.
    _, p, acc = team(40, seed)
    inner = PARTITIONERS[("exact", definition)]
    before = LimitedPartitioner(inner, radius)(p, acc)
    d = np.hypot(*(p - p[0]).T)
    beyond = np.flatnonzero(d > radius)
    if len(beyond) == 0:
        return
    v = shapely.get_coordinates(inner(p, acc).cells[0])
    gap = np.abs(
        np.hypot(*(v[None] - p[beyond, None]).transpose(2, 0, 1)) - np.hypot(*(v - p[0]).T)
    ).min(axis=1, initial=np.inf)
    j = int(beyond[np.argmin(gap)] if (gap < 1e-9).any() else beyond[np.argmin(d[beyond])])
    moved = p[0] + stretch * (p[j] - p[0])
    q, q_acc = p.copy(), acc
    q[j] = moved
    inside = ARENA.xmin < moved[0] < ARENA.xmax and ARENA.ymin < moved[1] < ARENA.ymax
    if remove or not inside:
        keep = np.arange(len(p)) != j
        q, q_acc = p[keep], acc[keep]
    after = LimitedPartitioner(inner, radius)(q, q_acc)
    assert after.mass[0] == pytest.approx(before.mass[0], rel=1e-9, abs=1e-14)
    np.testing.assert_allclose(after.centroid[0], before.centroid[0], rtol=1e-9, atol=1e-12)
    assert shapely.symmetric_difference(after.cells[0], before.cells[0]).area <= 1e-12


@pytest.mark.parametrize("radius", [0.08, 0.3])
def test_shared_edges_summed_once_through_the_cut_change_nothing(
    radius: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Edges shared by two cells that come out of the cut whole are summed once (their twins
    carried through it, arcs.carried_twins): the same moments as every edge summed."""
    from terracover.partition import make_partitioner
    from terracover.partition.voronoi import Rings

    _, p, acc = team(400, 5)
    once = LimitedPartitioner(make_partitioner(WORLD), radius)(p, acc)
    monkeypatch.setattr(Rings, "twins", lambda self, index: None)
    every = LimitedPartitioner(make_partitioner(WORLD), radius)(p, acc)
    np.testing.assert_allclose(once.mass, every.mass, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(once.centroid, every.centroid, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(once.cost, every.cost, rtol=1e-10, atol=1e-15)


@pytest.mark.parametrize(
    ("radius", "seed", "spread"), [(0.05, 3, 1.0), (0.12, 4, 1.0), (0.05, 5, 3.0)]
)
def test_one_pass_cuts_as_the_cut_rings_are_integrated(
    radius: float, seed: int, spread: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At 400 robots (twins between cells that stay in their discs and cells that leave them,
    static terrain edges, holes, which rings may leave decided before the cut), the compiled
    pass that cuts and integrates at once (arcs.cut_ring_moments) gives the moments of the cut
    rings laid out and integrated with their arcs (Discs.cut_then_integrated). With radii
    from ``radius`` to ``spread`` times it, an edge two cells share can come out whole in one
    disc and cut in the other (with one radius a point of it is as far from both robots)."""
    from terracover.partition import compiled, make_partitioner
    from terracover.partition.limited import Discs

    if not compiled.ENABLED:
        pytest.skip("the kernels are off")
    _, p, acc = team(400, seed)
    radius = radius * np.random.default_rng(seed).uniform(1.0, spread, 400)
    one = LimitedPartitioner(make_partitioner(WORLD), radius)(p, acc)
    monkeypatch.setattr(Discs, "ring_moments", Discs.cut_then_integrated)
    laid = LimitedPartitioner(make_partitioner(WORLD), radius)(p, acc)
    np.testing.assert_allclose(one.mass, laid.mass, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(one.centroid, laid.centroid, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(one.cost, laid.cost, rtol=1e-8, atol=1e-15)


@pytest.mark.parametrize("kernels", [True, False])
@pytest.mark.parametrize(("radius", "seed"), [(0.06, 7), (0.25, 8)])
def test_a_large_team_cut_to_its_discs_matches_shapely(
    radius: float, seed: int, kernels: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At 400 robots (pieces with kept triangulations, cells inside and across terrain
    boundaries, which cells may leave their discs decided before the cut), with the compiled
    kernels and with numpy alone: the moments of 60 cells are the centralised cells cut to the
    circle (a 20,000-gon)."""
    from terracover.partition import compiled, make_partitioner

    monkeypatch.setattr(compiled, "ENABLED", kernels and compiled.ENABLED)
    _, p, acc = team(400, seed)
    inner = make_partitioner(WORLD)
    central = inner(p, acc)
    limited = LimitedPartitioner(inner, radius)(p, acc)
    pick = np.random.default_rng(seed).choice(400, 60, replace=False)
    fine = np.array(
        [
            shapely.intersection(central.cells[i], polygon_disc(p[i], radius / 2, 20000))
            for i in pick
        ],
        dtype=object,
    )
    want = polygon_moments(fine, WORLD.density)
    slack = 1e-7 * want.mass + 1e-14
    assert (np.abs(limited.mass[pick] - want.mass) <= slack).all()
    got_first = limited.mass[pick, None] * limited.centroid[pick]
    assert (np.abs(got_first - want.first) <= slack[:, None]).all()


@pytest.mark.parametrize(("n", "pairs"), [(30, 1), (400, 20)])
def test_robots_at_one_place_share_the_smallest_disc(n: int, pairs: int) -> None:
    """Robots put at one point (one site) with radii 0.3 and 0.04 m: their shared fragment is
    cut to the disc of 0.04 m, as if both had it (the module's rule), and not to 0.3 m; at 30
    robots on GEOS's cells, at 400 on the kept triangulations (where which cells leave their
    discs is decided before the cut)."""
    species, p, acc = team(n, 4)
    radii = np.full(n, 0.3)
    moved = []
    for a in range(pairs):
        b = next(i for i in range(n - 1, a, -1) if species[i] == species[a] and i not in moved)
        p[b], acc[b] = p[a], acc[a]
        radii[a] = 0.04
        moved.append(b)
    inner = make_partitioner(WORLD)
    got = LimitedPartitioner(inner, radii)(p, acc)
    small, large = radii.copy(), radii.copy()
    small[moved], large[:pairs] = 0.04, 0.3
    want = LimitedPartitioner(make_partitioner(WORLD), small)(p, acc)
    other = LimitedPartitioner(make_partitioner(WORLD), large)(p, acc)
    np.testing.assert_allclose(got.mass, want.mass, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got.centroid, want.centroid, rtol=1e-12, atol=1e-14)
    assert (got.mass[:pairs] < other.mass[:pairs]).any()


def test_the_rings_of_nothing_but_empty_geometries_are_none() -> None:
    from terracover.partition.limited import polygon_rings

    xy, rid, of = polygon_rings(np.array([shapely.Polygon(), shapely.Polygon()], dtype=object))
    assert xy.shape == (0, 2) and len(rid) == 0 and len(of) == 0


@pytest.mark.parametrize("kernels", [True, False])
def test_empty_fragments_cut_to_discs_have_no_moments(
    kernels: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Fragments with no rings at all (empty geometries) cut to finite discs weigh nothing,
    with the kernels and without (the one pass once read the first vertex of no ring:
    IndexError)."""
    from terracover.partition import compiled
    from terracover.partition.limited import Discs

    monkeypatch.setattr(compiled, "ENABLED", kernels and compiled.ENABLED)
    discs = Discs(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([0.5, 0.2]))
    density = tc.Gaussian([0.1, -0.2], [[0.3, 0.05], [0.05, 0.2]])
    geoms = np.array([shapely.Polygon(), shapely.Polygon()], dtype=object)
    got = discs.polygon_moments(geoms, density, max_edge=None, order=4)
    assert got.mass.tolist() == [0.0, 0.0]
    assert got.first.shape == (2, 2) and not got.first.any()
    none = np.empty(0, dtype=np.intp)
    got = discs.ring_moments(np.empty((0, 2)), none, none, 2, density)
    assert got.mass.tolist() == [0.0, 0.0] and not got.second.any()


@pytest.mark.parametrize(("seed", "radius"), [(0, 0.1), (5, 0.3)])
def test_numpy_alone_cuts_as_the_kernels_do(
    seed: int, radius: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """400 robots: the r-limited partition with numpy alone (no numba, or TERRACOVER_COMPILED=0)
    is the compiled one. (numpy's ring clip once gave its rings out of order, and the scan for
    rings leaving their discs then read each vertex against another ring's disc: 0.08 and 21 %
    off in mass on these two teams.)"""
    from terracover.partition import compiled

    _, p, acc = team(400, seed)
    fast = LimitedPartitioner(make_partitioner(WORLD), radius)(p, acc)
    monkeypatch.setattr(compiled, "ENABLED", False)
    slow = LimitedPartitioner(make_partitioner(WORLD), radius)(p, acc)
    np.testing.assert_allclose(slow.mass, fast.mass, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(slow.centroid, fast.centroid, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize(
    ("radius", "message"),
    [
        ([0.5, -1.0], "communication radius of robot 1: expected a number > 0 (m), found -1.0"),
        ([0.5, float("nan")], "robot 1: expected a number > 0 (m), found nan"),
        ([0.5, 0.5, 0.5], "a number or one per robot (2), got shape (3,)"),
        ("x", "communication radius must be numbers (m)"),
    ],
)
def test_bad_radii_are_refused_where_they_are(radius: object, message: str) -> None:
    """Per-robot radii are checked when the partitioner is made, a radius for all at a call;
    either way one located ArgumentError."""
    inner = PARTITIONERS[("exact", "capable")]
    _, p, acc = team(2, 0)
    with pytest.raises(ArgumentError) as err:
        LimitedPartitioner(inner, radius)(p, acc)  # type: ignore[arg-type]
    assert message in str(err.value)
