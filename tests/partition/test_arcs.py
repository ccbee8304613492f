"""Regions cut to discs with exact arcs, against shapely with a very fine circle."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.partition import compiled
from terracover.partition.arcs import Caps, cap_moments, clip_to_discs, cut_ring_moments
from terracover.partition.limited import Discs
from terracover.partition.quadrature import _edge_length, oriented_ring_moments, polygon_moments
from terracover.world.density import Gaussian, Uniform

DENSITIES = [Uniform(1.0), Gaussian([0.1, -0.2], [[0.3, 0.05], [0.05, 0.2]])]


def fine_disc(c: np.ndarray, radius: float) -> shapely.Polygon:
    """The circle as a 20,000-gon (short of the disc's area by 1.6e-8)."""
    t = np.linspace(0.0, 2.0 * np.pi, 20001)[:-1]
    return shapely.Polygon(c + radius * np.column_stack([np.cos(t), np.sin(t)]))


def rings_of(region: shapely.Polygon) -> tuple[np.ndarray, np.ndarray]:
    """A polygon's rings, exterior counter-clockwise and holes clockwise, unclosed."""
    parts = shapely.get_parts(shapely.orient_polygons(region))
    coords, rid = [], []
    for ring in shapely.get_rings(parts):
        xy = np.asarray(ring.coords)[:-1]
        coords.append(xy)
        rid.append(np.full(len(xy), len(rid), dtype=np.intp))
    return np.concatenate(coords), np.concatenate(rid)


def cut_moments(
    coords: np.ndarray, rid: np.ndarray, c: np.ndarray, radius: float, density: object
) -> tuple[float, np.ndarray]:
    """Mass and first moment of the region of the rings ``coords`` cut to ``B(c, radius)``."""
    k = int(rid.max()) + 1
    centre, rad = np.tile(c, (k, 1)), np.full(k, radius)
    q, q_rid, q_tag, caps = clip_to_discs(coords, rid, centre, rad)
    owner = np.zeros(k, dtype=np.intp)
    edge = _edge_length(density, None)  # type: ignore[arg-type]  # the partition's, as the one pass
    m = cap_moments(caps, centre, rad, owner, 1, density, edge, 4)  # type: ignore[arg-type]
    mass, first = m.mass[0], m.first[0]
    if len(q):
        poly = oriented_ring_moments(q, q_rid, owner, 1, density, tag=q_tag)  # type: ignore[arg-type]
        mass, first = mass + poly.mass[0], first + poly.first[0]
    return float(mass), first


def one_pass_moments(
    coords: np.ndarray, rid: np.ndarray, c: np.ndarray, radius: float, density: object
) -> tuple[float, np.ndarray] | None:
    """What :func:`cut_moments` gives, from the compiled pass that cuts and integrates at once
    (``None`` where it does not serve: no kernels, or no Gaussian mixture)."""
    terms = density.kernel_terms() if compiled.ENABLED else None  # type: ignore[attr-defined]
    if terms is None:
        return None
    k = int(rid.max()) + 1
    owner = np.zeros(k, dtype=np.intp)
    edge = _edge_length(density, None)  # type: ignore[arg-type]
    m = cut_ring_moments(
        coords, rid, owner, 1, terms, c[None, :], np.array([radius]), edge=edge, order=4
    )
    return float(m.mass[0]), m.first[0]


def assert_near(
    got: tuple[float, np.ndarray] | None, mass: float, first: np.ndarray, tol: float
) -> None:
    """The mass and first moment ``got`` (if any) within ``tol`` of ``mass`` and ``first``."""
    if got is not None:
        assert abs(got[0] - mass) <= tol
        assert np.abs(got[1] - first).max() <= tol


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.02, 1.5),
    st.floats(0.05, 1.0),
    st.sampled_from([0, 1]),
)
def test_a_convex_polygon_cut_to_a_disc_has_the_moments_of_the_intersection(
    seed: int, radius: float, size: float, which: int
) -> None:
    density = DENSITIES[which]
    rng = np.random.default_rng(seed)
    c = rng.uniform(-0.5, 0.5, 2)
    around = c + np.array([[0.01, 0.0], [0.0, 0.01], [-0.01, -0.01]])
    hull = shapely.convex_hull(
        shapely.multipoints(np.vstack([c + rng.uniform(-1, 1, (8, 2)) * size, around]))
    )
    coords, rid = rings_of(hull)
    mass, first = cut_moments(coords, rid, c, radius, density)
    ref = polygon_moments([shapely.intersection(hull, fine_disc(c, radius))], density)
    assert abs(mass - ref.mass[0]) <= 1e-7 * ref.mass[0]
    assert np.abs(first - ref.first[0]).max() <= 1e-7 * ref.mass[0]
    # The pass that cuts and integrates at once: the same, to the quadrature's accuracy (its
    # rings take their discs' centres' branch of the x-primitives, the laid-out cut its cut
    # rings' first vertices': against a fine rule both err by ~1e-12 of the disc's mass).
    assert_near(one_pass_moments(coords, rid, c, radius, density), mass, first, 1e-10)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.05, 1.0),
    st.sampled_from([0, 1]),
)
def test_any_polygon_with_holes_cut_to_a_disc_has_the_moments_of_the_intersection(
    seed: int, radius: float, which: int
) -> None:
    # Star-shaped polygons with holes, anywhere with respect to the disc (its centre in them,
    # in a hole or outside): the excursions turn either way, and some wind round the disc.
    density = DENSITIES[which]
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 2.0 * np.pi, 12))
    rho = rng.uniform(0.2, 1.2, 12)
    shell = shapely.Polygon(np.column_stack([rho * np.cos(t), rho * np.sin(t)]))
    holes = shapely.union_all(
        [shapely.Point(rng.uniform(-0.6, 0.6, 2)).buffer(rng.uniform(0.02, 0.2), 3) for _ in "ab"]
    )
    region = shapely.difference(shapely.make_valid(shell), holes)
    region = shapely.union_all(
        [g for g in shapely.get_parts(region) if shapely.get_type_id(g) == 3]
    )
    c = rng.uniform(-0.8, 0.8, 2)
    ref = polygon_moments([shapely.intersection(region, fine_disc(c, radius))], density)
    if region.is_empty:
        return
    coords, rid = rings_of(region)
    mass, first = cut_moments(coords, rid, c, radius, density)
    scale = max(ref.mass[0], np.pi * radius**2)  # the 20,000-gon errs by 1.6e-8 of the disc
    assert abs(mass - ref.mass[0]) <= 1e-7 * scale
    assert np.abs(first - ref.first[0]).max() <= 1e-7 * scale
    # (As above, the one pass to the quadrature's accuracy: the worst of 8,611 draws was 6.3e-11
    # of the scale.)
    assert_near(one_pass_moments(coords, rid, c, radius, density), mass, first, 3e-10 * scale)


@pytest.mark.parametrize(
    ("centre", "radius", "arcs", "circles"),
    [
        ((0.0, 0.0), 1.2, 4, 0),  # every edge passes through the disc, no vertex in it
        ((0.9, 0.9), 0.5, 1, 0),  # the first vertex outside: the arc across the ring's start
        ((-0.99, -0.99), 0.3, 1, 0),  # the first vertex inside
        ((0.0, 0.0), 0.5, 0, 1),  # the disc inside the square: one whole circle
        ((3.0, 0.0), 0.5, 0, 0),  # the disc outside: nothing
    ],
)
@pytest.mark.parametrize("clockwise", [False, True])
def test_one_pass_cuts_as_the_cut_rings_are_integrated(
    centre: tuple[float, float], radius: float, arcs: int, circles: int, clockwise: bool
) -> None:
    # A square (a hole when clockwise) against discs that meet it in every way the walk
    # tells apart, with the cut rings and their arcs integrated as a reference.
    sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    sq = sq[::-1] if clockwise else sq
    rid, c = np.zeros(4, dtype=np.intp), np.array(centre)
    density = DENSITIES[1]
    _, _, _, caps = clip_to_discs(sq, rid, c[None, :], np.array([radius]))
    assert (int((~caps.full).sum()), int(caps.full.sum())) == (arcs, circles)
    mass, first = cut_moments(sq, rid, c, radius, density)
    got = one_pass_moments(sq, rid, c, radius, density)
    if got is None:
        pytest.skip("the kernels are off")
    assert_near(got, mass, first, 1e-12)
    if circles or not arcs:  # all or nothing of the disc
        whole = polygon_moments([fine_disc(c, radius)], density).mass[0] * circles
        assert abs(got[0] - (-whole if clockwise else whole)) <= 1e-7 * max(whole, 1e-3)


@pytest.mark.parametrize(("cx", "first"), [(0.75, 0), (0.8, 0), (0.85, 1), (0.8, 3)])
def test_one_pass_keeps_a_disc_in_a_tail_accurate_whatever_vertex_comes_first(
    cx: float, first: int
) -> None:
    # A long cell across a narrow Gaussian (sigma_x 0.1), cut to a disc on its top edge seven
    # to eight sigmas out: the cut keeps 2e-12 to 2e-15 of the mass. Its ring starting at a
    # corner on either side of the mean, the one pass gives the laid-out cut's moments
    # relative to the disc's own mass. (It once took every part on the branch of the ring's
    # first vertex: from the far corner the x-primitive is the whole marginal there, and the
    # cut's mass came out 1.7e-5 and 1.9e-4 off at 0.75 and 0.8.)
    ring = np.array([[-1.0, -0.3], [1.0, -0.3], [1.0, 0.3], [-1.0, 0.3]])
    ring = np.roll(ring, -first, axis=0)
    rid, c = np.zeros(4, dtype=np.intp), np.array([cx, 0.28])
    density = Gaussian([0.0, 0.0], [[0.01, 0.0], [0.0, 0.04]])
    got = one_pass_moments(ring, rid, c, 0.1, density)
    if got is None:
        pytest.skip("the kernels are off")
    owner = np.zeros(1, dtype=np.intp)
    laid = Discs(c[None, :], np.array([0.1])).cut_then_integrated(ring, rid, owner, 1, density)
    mass = float(laid.mass[0])
    assert 0.0 < mass < 3e-12
    assert abs(got[0] - mass) <= 1e-12 * mass
    assert np.abs(got[1] - laid.first[0]).max() <= 1e-12 * mass


@pytest.mark.parametrize("shift", [0, 1, 2])
@pytest.mark.parametrize("out", [0.0, 2.3e-16])
@pytest.mark.parametrize("kernels", [True, False])
def test_an_edge_through_the_disc_from_a_vertex_on_its_circle_is_cut(
    shift: int, out: float, kernels: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A triangle with a vertex on the unit circle (or outside it by rounding) and an edge from
    # it through the disc to a vertex outside: the part of that edge inside is kept. (A vertex
    # on the circle counts as outside, and an edge between two outside vertices was taken
    # through the disc only if its chord began after its start: from a vertex on the circle
    # it begins at it, and the excursion ran through the disc, 0.68 or 0.60 for 0.33.)
    tri = np.array([[1.0 + out, 0.0], [-3.0, 3.0], [-3.0, -0.5]])
    tri = np.roll(tri, shift, axis=0)
    rid, c = np.zeros(3, dtype=np.intp), np.zeros(2)
    density = DENSITIES[1]
    monkeypatch.setattr(compiled, "ENABLED", kernels and compiled.ENABLED)
    ref = polygon_moments([shapely.intersection(shapely.Polygon(tri), fine_disc(c, 1.0))], density)
    mass, first = cut_moments(tri, rid, c, 1.0, density)
    assert abs(mass - ref.mass[0]) <= 1e-7 * ref.mass[0]
    assert np.abs(first - ref.first[0]).max() <= 1e-7 * ref.mass[0]
    assert_near(one_pass_moments(tri, rid, c, 1.0, density), mass, first, 1e-11)


@pytest.mark.parametrize("kernels", [True, False])
def test_a_polygon_inscribed_in_the_circle_is_itself(
    kernels: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Every vertex on the circle, every edge a chord through the disc: the cut is the polygon.
    # (The edges were once taken as never entering the disc, and the polygon as the whole
    # disc around which it winds: 0.68 for 0.51.)
    diamond = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    rid, c = np.zeros(4, dtype=np.intp), np.zeros(2)
    density = DENSITIES[1]
    monkeypatch.setattr(compiled, "ENABLED", kernels and compiled.ENABLED)
    ref = polygon_moments([shapely.Polygon(diamond)], density)
    mass, first = cut_moments(diamond, rid, c, 1.0, density)
    assert abs(mass - ref.mass[0]) <= 1e-12 * ref.mass[0]
    assert np.abs(first - ref.first[0]).max() <= 1e-12 * ref.mass[0]
    assert_near(one_pass_moments(diamond, rid, c, 1.0, density), mass, first, 1e-12)


def test_a_disc_inside_the_polygon_is_one_whole_circle() -> None:
    sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    z = np.zeros(4, dtype=np.intp)
    q, _, _, caps = clip_to_discs(sq, z, np.zeros((1, 2)), np.array([0.5]))
    assert len(q) == 0 and caps.full.tolist() == [True]
    m = cap_moments(caps, np.zeros((1, 2)), np.array([0.5]), np.array([0]), 1, Uniform(1.0), 0.1, 4)
    assert abs(m.mass[0] - np.pi * 0.25) <= 1e-12


def test_a_ring_inside_its_disc_is_kept_as_it_is() -> None:
    sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    tag = np.array([7, 8, 9, 10])
    q, rid, t, caps = clip_to_discs(
        sq, np.zeros(4, dtype=np.intp), np.zeros((1, 2)), np.array([1.5]), tag
    )
    np.testing.assert_array_equal(q, sq)
    assert t.tolist() == tag.tolist() and rid.tolist() == [0] * 4 and len(caps.ring) == 0


def correlated(
    rng: np.random.Generator, sigma: float, rho: float
) -> tuple[Gaussian, tuple[float, float], np.ndarray]:
    """A Gaussian of standard deviations about ``sigma`` and correlation ``rho``, and a centre
    for a circle near it."""
    sx, sy = sigma * rng.uniform(0.5, 2.0, 2)
    cov = [[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]]
    return Gaussian(rng.uniform(-1, 1, 2), cov), (sx, sy), rng.uniform(-1.5, 1.5, (1, 2))


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.005, 3.0),
    st.floats(0.05, 1.0),
    st.floats(-0.9, 0.9),
    st.integers(1, 2),
)
def test_whole_circles_take_the_trapezoidal_rule_to_rounding(
    seed: int, radius: float, sigma: float, rho: float, turns: int
) -> None:
    # Against Gauss-Legendre on sub-arcs of 1 mm (the same circle as a cap whose chord has no
    # length): correlated Gaussians, circles from far inside one to far around it.
    rng = np.random.default_rng(seed)
    density, (sx, sy), c = correlated(rng, sigma, rho)
    r = np.array([radius])
    on = c + np.array([[radius, 0.0]])
    sweep = np.array([2.0 * np.pi * turns])
    whole = Caps(on, on, np.array([0]), np.array([True]), sweep)
    fine = Caps(on, on, np.array([0]), np.array([False]), sweep)
    z = np.array([0])
    got = cap_moments(whole, c, r, z, 1, density, min(0.05, 0.2 * density.length_scale), 4)
    want = cap_moments(fine, c, r, z, 1, density, 1e-3, 4)
    peak = 1.0 / (2.0 * np.pi * sx * sy * np.sqrt(1.0 - rho * rho))
    # (the reference sums up to 60,000 terms: its own rounding is ~1e-13)
    tol = 1e-12 * abs(want.mass[0]) + 1e-16 * turns * np.pi * radius**2 * peak
    assert abs(got.mass[0] - want.mass[0]) <= tol
    assert np.abs(got.first[0] - want.first[0]).max() <= tol * (1.0 + 2.0 * np.abs(c).max())


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.005, 3.0),
    st.floats(0.05, 1.0),
    st.floats(-0.9, 0.9),
    st.floats(-12.0, 12.0),
)
def test_arcs_take_their_rule_to_the_edges_accuracy(
    seed: int, radius: float, sigma: float, rho: float, sweep: float
) -> None:
    # Arcs of any turn, on the rule the partition takes (Gauss-Legendre of 4 points on pi / 8,
    # or of 8 on pi / 2, sub-arcs of at most 5 cm and 0.2 length scales, as the partition's
    # max_edge), against 4 points on 1 mm sub-arcs.
    rng = np.random.default_rng(seed)
    density, (sx, sy), c = correlated(rng, sigma, rho)
    r = np.array([radius])
    t0 = rng.uniform(0.0, 2.0 * np.pi)
    on = c + radius * np.array([[np.cos(t0), np.sin(t0)]])
    arc = Caps(on, on, np.array([0]), np.array([False]), np.array([sweep]), c + 0.3)
    z = np.array([0])
    got = cap_moments(arc, c, r, z, 1, density, min(0.05, 0.2 * density.length_scale), 4)
    want = cap_moments(arc, c, r, z, 1, density, 1e-3, 4)
    # An open arc's integral cancels: rounding goes with the integrand's size along it (the
    # x-primitives are at most the marginal density, times the moments' x and y).
    peak = 1.0 / (np.sqrt(2.0 * np.pi) * min(sx, sy))
    size = abs(sweep) * radius * peak * (1.0 + np.abs(c).max() + radius) ** 2
    # The density varies along a sub-arc as along a polygon's sub-edge: the edges' accuracy,
    # ~1e-12 (quadrature.polygon_moments' Notes). python -m benchmarks.arcs draws these arcs:
    # the worst of 30,000 is 1.7e-12 of the size, and 1e-13 fails about 5 in 3,000.
    assert abs(got.mass[0] - want.mass[0]) <= 2e-12 * size
    assert np.abs(got.first[0] - want.first[0]).max() <= 2e-12 * size
