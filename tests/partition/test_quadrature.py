"""Tests of terracover.partition.quadrature.polygon_moments (Green and triangle paths)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import shapely.affinity
import shapely.errors
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy import integrate
from scipy.special import ndtr
from shapely.geometry import GeometryCollection, LineString, MultiPolygon, Point, Polygon

from terracover.errors import PartitionError
from terracover.partition import quadrature
from terracover.partition.quadrature import Moments, polygon_moments
from terracover.world.density import (
    CallableDensity,
    Density,
    Gaussian,
    GaussianMixture,
    Uniform,
)

Array = NDArray[np.float64]
ISO = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
SEEDS = st.integers(0, 2**32 - 1)


# --- references ------------------------------------------------------------------------------


def normal_1d(mu: float, sd: float, a: float, b: float) -> tuple[float, float, float]:
    """``∫_a^b [1, x, x^2] N(x; mu, sd^2) dx`` in closed form (truncated-normal moments)."""
    al, be = (a - mu) / sd, (b - mu) / sd
    pa, pb = (
        math.exp(-al * al / 2) / math.sqrt(2 * math.pi),
        math.exp(-be * be / 2) / math.sqrt(2 * math.pi),
    )
    m0 = float(ndtr(be) - ndtr(al))
    m1 = mu * m0 - sd * (pb - pa)
    m2 = (mu * mu + sd * sd) * m0 - sd * ((b + mu) * pb - (a + mu) * pa)
    return m0, m1, m2


def separable_box(g: Gaussian, x0: float, x1: float, y0: float, y1: float) -> Moments:
    """Moments of a Gaussian with diagonal covariance over a box: products of 1-D moments."""
    (sxx, _), (_, syy) = g.covariance
    ax = normal_1d(g.mean[0], math.sqrt(sxx), x0, x1)
    ay = normal_1d(g.mean[1], math.sqrt(syy), y0, y1)
    second = [[ax[2] * ay[0], ax[1] * ay[1]], [ax[1] * ay[1], ax[0] * ay[2]]]
    return Moments(
        mass=np.array([ax[0] * ay[0]]),
        first=np.array([[ax[1] * ay[0], ax[0] * ay[1]]]),
        second=np.array([second]),
    )


def tensor_box(density: Density, x0: float, x1: float, y0: float, y1: float) -> Moments:
    """Moments over a box by a composite tensor Gauss-Legendre rule (reference).

    40 x 40 panels of 20 x 20 points: the Gaussians used here are entire functions and a panel
    is at most a tenth of their standard deviation, so the rule is exact to rounding (~1e-15).
    """
    g, w = np.polynomial.legendre.leggauss(20)

    def nodes(a: float, b: float) -> tuple[Array, Array]:
        edges = np.linspace(a, b, 41)
        half = np.diff(edges)[:, None] / 2
        return ((edges[:-1, None] + half) + half * g).ravel(), (half * w).ravel()

    xs, wx = nodes(x0, x1)
    ys, wy = nodes(y0, y1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    x, y = gx.ravel(), gy.ravel()
    wq = (wx[:, None] * wy[None, :]).ravel() * density(np.column_stack([x, y]))
    s = [float(np.sum(wq * t)) for t in (np.ones_like(x), x, y, x * x, x * y, y * y)]
    return Moments(
        mass=np.array([s[0]]),
        first=np.array([[s[1], s[2]]]),
        second=np.array([[[s[3], s[4]], [s[4], s[5]]]]),
    )


def close(a: Moments, b: Moments, atol: float, rtol: float = 0.0) -> None:
    for name in ("mass", "first", "second"):
        np.testing.assert_allclose(
            getattr(a, name), getattr(b, name), atol=atol, rtol=rtol, err_msg=name
        )


def add(a: Moments, b: Moments) -> Moments:
    return Moments(a.mass + b.mass, a.first + b.first, a.second + b.second)


# --- strategies ------------------------------------------------------------------------------


@st.composite
def gaussians(draw: st.DrawFn, correlated: bool = True) -> Gaussian:
    mean = [draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0))]
    sx, sy = draw(st.floats(0.2, 1.0)), draw(st.floats(0.2, 1.0))
    rho = draw(st.floats(-0.9, 0.9)) if correlated else 0.0
    return Gaussian(mean, [[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]])


def star(rng: np.random.Generator, center: Array, rmin: float, rmax: float) -> Array:
    """Vertices of a random star-shaped polygon (angles increasing, gaps < pi: simple)."""
    n = int(rng.integers(5, 13))
    angles = 2 * np.pi * (np.arange(n) + rng.uniform(0.1, 0.9, n)) / n
    radii = rng.uniform(rmin, rmax, n)
    return center + radii[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])


def random_polygon(seed: int, holes: bool = True) -> Polygon:
    """A star polygon around a random centre, sometimes with a star hole (either orientation)."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(-1.0, 1.0, 2)
    shell = star(rng, c, 0.5, 1.5)
    if rng.random() < 0.5:
        shell = shell[::-1]
    inner: list[Array] = []
    if holes and rng.random() < 0.6:
        hole = star(rng, c, 0.1, 0.3)
        inner.append(hole if rng.random() < 0.5 else hole[::-1])
    return Polygon(shell, inner)


# --- the Green path: exactness ---------------------------------------------------------------


@pytest.mark.parametrize(
    "g", [ISO, Gaussian([0.3, -0.2], [[0.5, 0.2], [0.2, 0.3]]), Gaussian([1, 2], np.eye(2))]
)
def test_huge_box_holds_all_the_mass(g: Gaussian) -> None:
    m = polygon_moments([shapely.box(-40, -40, 40, 40)], g)
    mu = g.mean
    np.testing.assert_allclose(m.mass, [1.0], atol=1e-12)
    np.testing.assert_allclose(m.first[0], mu, atol=1e-12)
    np.testing.assert_allclose(m.second[0], g.covariance + np.outer(mu, mu), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(gaussians(correlated=False), st.lists(st.floats(-2.5, 2.5), min_size=4, max_size=4))
def test_rectangles_against_products_of_normal_cdfs(g: Gaussian, c: list[float]) -> None:
    x0, x1 = sorted(c[:2])
    y0, y1 = sorted(c[2:])
    assume(x1 - x0 > 1e-3 and y1 - y0 > 1e-3)
    got = polygon_moments([shapely.box(x0, y0, x1, y1)], g)
    close(got, separable_box(g, x0, x1, y0, y1), atol=1e-10)


def test_normal_1d_reference_against_quad() -> None:
    """The test's own 1-D closed forms, checked independently by adaptive quadrature."""
    mu, sd, a, b = 0.3, 0.7, -0.4, 1.9
    pdf = lambda x: math.exp(-0.5 * ((x - mu) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))  # noqa: E731
    for k, v in enumerate(normal_1d(mu, sd, a, b)):
        want = integrate.quad(lambda x, k=k: x**k * pdf(x), a, b, epsabs=1e-14, epsrel=1e-13)[0]
        assert v == pytest.approx(want, abs=1e-13)


@settings(max_examples=30, deadline=None)
@given(gaussians(), st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4))
def test_rectangles_with_correlation_against_tensor_rule(g: Gaussian, c: list[float]) -> None:
    x0, x1 = sorted(c[:2])
    y0, y1 = sorted(c[2:])
    assume(x1 - x0 > 1e-3 and y1 - y0 > 1e-3)
    got = polygon_moments([shapely.box(x0, y0, x1, y1)], g)
    close(got, tensor_box(g, x0, x1, y0, y1), atol=1e-12)


def test_correlated_rectangle_against_dblquad() -> None:
    g = Gaussian([0.2, -0.1], [[0.4, -0.25], [-0.25, 0.3]])
    x0, x1, y0, y1 = -0.7, 1.1, -1.2, 0.4
    got = polygon_moments([shapely.box(x0, y0, x1, y1)], g)
    weights = [lambda x, y: 1.0, lambda x, y: x, lambda x, y: y]
    weights += [lambda x, y: x * x, lambda x, y: x * y, lambda x, y: y * y]
    want = [
        integrate.dblquad(
            lambda y, x, w=w: w(x, y) * g([[x, y]])[0], x0, x1, y0, y1, epsabs=1e-13, epsrel=1e-13
        )[0]
        for w in weights
    ]
    flat = [
        got.mass[0],
        *got.first[0],
        got.second[0, 0, 0],
        got.second[0, 0, 1],
        got.second[0, 1, 1],
    ]
    np.testing.assert_allclose(flat, want, atol=1e-11)


def test_uniform_gives_area_centroid_and_inertia() -> None:
    polys = [random_polygon(s) for s in range(20)]
    m = polygon_moments(polys, Uniform(2.0))
    area = shapely.area(polys)
    cen = shapely.get_coordinates(shapely.centroid(polys))
    np.testing.assert_allclose(m.mass, 2.0 * area, rtol=1e-13)
    np.testing.assert_allclose(m.first, 2.0 * area[:, None] * cen, rtol=1e-12, atol=1e-13)
    box = polygon_moments([shapely.box(1, 2, 4, 3)], Uniform())
    np.testing.assert_allclose(box.second[0], [[21.0, 18.75], [18.75, 19.0]])


def test_uniform_far_from_the_origin_keeps_its_precision() -> None:
    """Anchoring the primitives at each ring removes the cancellation of ``∮ x dy`` far away."""
    sq = shapely.box(1e6, 1e6, 1e6 + 1e-3, 1e6 + 1e-3)
    m = polygon_moments([sq], Uniform())
    assert m.mass[0] == pytest.approx(1e-6, rel=1e-8)


@settings(max_examples=40, deadline=None)
@given(gaussians(), SEEDS, SEEDS)
def test_moments_are_additive(g: Gaussian, seed_a: int, seed_b: int) -> None:
    a, b = random_polygon(seed_a), random_polygon(seed_b)
    inter, diff = shapely.intersection(a, b), shapely.difference(a, b)
    assume(shapely.is_valid(inter) and shapely.is_valid(diff))
    whole = polygon_moments([a], g)
    parts = polygon_moments([inter, diff], g)
    summed = Moments(
        parts.mass.sum(0, keepdims=True),
        parts.first.sum(0, keepdims=True),
        parts.second.sum(0, keepdims=True),
    )
    close(whole, summed, atol=1e-10)
    # MultiPolygon and GeometryCollection results are integrated part by part.
    both = polygon_moments([GeometryCollection([inter, diff])], g)
    close(whole, both, atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(st.one_of(gaussians(), st.just(Uniform(1.5))), SEEDS, st.booleans(), st.booleans())
def test_hole_is_outer_minus_hole(
    density: Density, seed: int, cw_shell: bool, cw_hole: bool
) -> None:
    rng = np.random.default_rng(seed)
    c = rng.uniform(-1, 1, 2)
    shell, hole = star(rng, c, 0.8, 1.5), star(rng, c, 0.1, 0.4)
    shell = shell[::-1] if cw_shell else shell
    hole = hole[::-1] if cw_hole else hole
    holed = Polygon(shell, [hole])
    assert holed.is_valid
    m = polygon_moments([holed, Polygon(shell), Polygon(hole)], density)
    diff = Moments(
        m.mass[1:2] - m.mass[2:], m.first[1:2] - m.first[2:], m.second[1:2] - m.second[2:]
    )
    close(Moments(m.mass[:1], m.first[:1], m.second[:1]), diff, atol=1e-12)


def test_multipolygon_is_the_sum_of_its_parts() -> None:
    p, q = random_polygon(1, holes=False), shapely.affinity.translate(random_polygon(2), xoff=5.0)
    for density in (ISO, Uniform()):
        m = polygon_moments([MultiPolygon([p, q]), p, q], density)
        rest = Moments(
            m.mass[1:2] + m.mass[2:], m.first[1:2] + m.first[2:], m.second[1:2] + m.second[2:]
        )
        close(Moments(m.mass[:1], m.first[:1], m.second[:1]), rest, atol=1e-13)


@settings(max_examples=30, deadline=None)
@given(gaussians(), SEEDS)
def test_orientation_does_not_matter(g: Gaussian, seed: int) -> None:
    p = random_polygon(seed)
    flipped = Polygon(p.exterior.coords[::-1], [r.coords[::-1] for r in p.interiors])
    oriented = shapely.orient_polygons(p)
    m = polygon_moments([p, flipped, oriented], g)
    for name in ("mass", "first", "second"):
        v = getattr(m, name)
        np.testing.assert_allclose(v[1], v[0], atol=1e-14)
        np.testing.assert_allclose(v[2], v[0], atol=1e-14)
    assert m.mass[0] > 0


def test_mixture_is_the_weighted_sum_of_components() -> None:
    a = Gaussian([0.5, 0.0], [[0.2, 0.05], [0.05, 0.1]])
    b = Gaussian([-0.5, 0.3], 0.4 * np.eye(2))
    polys = [random_polygon(s) for s in range(10)]
    mix = polygon_moments(polys, GaussianMixture([2.0, 0.5], (a, b)))
    ma, mb = polygon_moments(polys, a), polygon_moments(polys, b)
    want = Moments(
        2 * ma.mass + 0.5 * mb.mass, 2 * ma.first + 0.5 * mb.first, 2 * ma.second + 0.5 * mb.second
    )
    close(mix, want, atol=1e-14)


@pytest.mark.parametrize(
    ("offset", "refine"),
    [
        ((12, 0), False),
        ((-12, 0), False),
        ((0, 12), True),
        ((0, -12), True),
        ((8.5, 8.5), True),
        ((-9, 6), True),
    ],
)
@pytest.mark.parametrize("g", [ISO, Gaussian([0.1, -0.2], [[0.09, 0.06], [0.06, 0.16]])])
def test_far_tail_cells_keep_relative_accuracy(
    offset: tuple[float, float], refine: bool, g: Gaussian
) -> None:
    """A cell 12 standard deviations out still gets its (tiny) mass and centroid right.

    Across ``x`` the primitives are exact (integrated from the nearer infinity), so the default
    sub-edge is enough. Along ``y`` the edge rule sees ``N(y)`` vary on ``sd / 12``; there the
    default sub-edge gives ~1e-9 (isotropic) to ~1e-7 (correlated) relative error, and a
    quarter of it gives rounding.
    """
    sd = g.length_scale
    x0 = g.mean[0] + offset[0] * math.sqrt(g.covariance[0, 0])
    y0 = g.mean[1] + offset[1] * math.sqrt(g.covariance[1, 1])
    side = 0.2 * sd
    cell = [shapely.box(x0, y0, x0 + side, y0 + side)]
    got = polygon_moments(cell, g, max_edge=0.05 * sd if refine else None)
    want = tensor_box(g, x0, x0 + side, y0, y0 + side)
    assert 0 < want.mass[0] < 1e-20
    close(got, want, atol=0.0, rtol=1e-10)


# --- the triangle path -----------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(gaussians(), st.lists(SEEDS, min_size=1, max_size=4))
def test_triangles_agree_with_green(g: Gaussian, seeds: list[int]) -> None:
    """The triangle path against the Green path.

    The fixed rule (tolerance 0: max_edge 0.1, triangle_order 8) with defaults on both: masses
    agree to 1e-8 relative except in cells of tiny mass lying in a far ``y``-tail (worst seen:
    7e-9 at mass 5e-8), where the Green edge rule limits; there they still agree to 1e-14
    absolute (worst seen: 2.2e-15). Green with half the default sub-edge agrees to 1e-9
    relative everywhere (worst seen: 1e-11). The adaptive rule (default tolerance 1e-9) holds
    the masses to its tolerance (worst seen: 9e-13 relative) and every moment to 1e-10
    absolute.
    """
    polys = [random_polygon(s) for s in seeds]
    tri = polygon_moments(polys, CallableDensity(g, name="wrapped", tolerance=0.0))
    green = polygon_moments(polys, g)
    np.testing.assert_allclose(tri.mass, green.mass, rtol=1e-8, atol=1e-14)
    close(tri, green, atol=1e-13)
    adaptive = polygon_moments(polys, CallableDensity(g, name="wrapped"))
    np.testing.assert_allclose(adaptive.mass, green.mass, rtol=1e-9, atol=1e-14)
    close(adaptive, green, atol=1e-10)
    fine = polygon_moments(polys, g, max_edge=0.1 * g.length_scale)
    np.testing.assert_allclose(tri.mass, fine.mass, rtol=1e-9)


def test_triangles_respect_holes_and_multipolygons() -> None:
    ones = CallableDensity(lambda q: np.ones(len(q)), name="ones")
    polys = [random_polygon(s) for s in range(30)]
    polys.append(MultiPolygon([random_polygon(40, holes=False), shapely.box(5, 5, 6, 7)]))
    m = polygon_moments(polys, ones)
    area = shapely.area(polys)
    np.testing.assert_allclose(m.mass, area, rtol=1e-12)
    cen = shapely.get_coordinates(shapely.centroid(polys))
    np.testing.assert_allclose(m.first, area[:, None] * cen, rtol=1e-11, atol=1e-13)
    close(m, polygon_moments(polys, Uniform()), atol=1e-12)


def test_triangle_rule_is_exact_for_polynomials_of_its_degree() -> None:
    """Duffy rule with q points per direction integrates x^a y^b, a + b <= 2q - 2, exactly."""
    q = 4
    tri = Polygon([(0.2, -0.1), (1.3, 0.4), (0.1, 0.9)])
    for a in range(2 * q - 1):
        for b in range(2 * q - 1 - a):

            def monomial(p: Array, a: int = a, b: int = b) -> Array:
                return (p[:, 0] + 1) ** a * (p[:, 1] + 1) ** b

            d = CallableDensity(monomial)
            coarse = polygon_moments([tri], d, triangle_order=q, max_edge=10.0).mass
            fine = polygon_moments([tri], d, triangle_order=12, max_edge=0.2).mass
            np.testing.assert_allclose(coarse, fine, rtol=1e-13)


def test_large_triangles_are_split() -> None:
    g = Gaussian([0.0, 0.0], [[0.05, 0.0], [0.0, 0.05]])
    big = shapely.box(-1.5, -1.0, 1.5, 1.0)
    want = polygon_moments([big], g).mass
    split = polygon_moments([big], CallableDensity(g, length_scale=g.length_scale)).mass
    fixed = CallableDensity(g, tolerance=0.0)  # the fixed rule
    coarse = polygon_moments([big], fixed, max_edge=10.0, triangle_order=3).mass
    np.testing.assert_allclose(split, want, rtol=1e-12)
    assert abs(coarse[0] - want[0]) > 1e-4  # one unsplit triangle pair is far off
    # The adaptive rule from the same two triangles refines them until the mass is known.
    adaptive = polygon_moments([big], CallableDensity(g), triangle_order=3).mass
    np.testing.assert_allclose(adaptive, want, rtol=1e-9)


# --- convergence, voronoi cells, empties, validation ------------------------------------------


def test_order_convergence() -> None:
    g = Gaussian([0.2, -0.1], [[0.3, 0.1], [0.1, 0.2]])
    poly = Polygon([(-1.5, -1.0), (1.4, -0.8), (1.0, 1.1), (-0.9, 0.7)])
    exact = polygon_moments([poly], g, order=8, max_edge=0.02).mass[0]
    green = [
        abs(polygon_moments([poly], g, order=o, max_edge=10.0).mass[0] - exact) for o in (2, 4, 8)
    ]
    assert green[0] > green[1] > green[2]
    assert green[2] < 1e-6 < green[0]
    wrapped = CallableDensity(g)
    tri = [
        abs(polygon_moments([poly], wrapped, triangle_order=o, max_edge=10.0).mass[0] - exact)
        for o in (2, 4, 8)
    ]
    assert tri[0] > tri[1] > tri[2]


@pytest.mark.parametrize("n", [10, 300])
def test_voronoi_cells_add_up_to_the_box(n: int) -> None:
    rng = np.random.default_rng(n)
    box = shapely.box(-1.6, -1.0, 1.6, 1.0)
    diagram = shapely.voronoi_polygons(
        shapely.multipoints(rng.uniform([-1.6, -1], [1.6, 1], (n, 2))), extend_to=box
    )
    cells = shapely.intersection(shapely.get_parts(diagram), box)
    m = polygon_moments(cells, ISO)
    total = polygon_moments([box], ISO)
    np.testing.assert_allclose(m.mass.sum(), total.mass[0], rtol=1e-13)
    np.testing.assert_allclose(m.first.sum(0), total.first[0], atol=1e-13)
    np.testing.assert_allclose(m.second.sum(0), total.second[0], atol=1e-13)
    tri = polygon_moments(cells, CallableDensity(ISO))
    np.testing.assert_allclose(tri.mass, m.mass, rtol=1e-9)


def test_empty_none_and_lower_dimensional_entries_give_zeros() -> None:
    p = random_polygon(3)
    geoms = [
        None,
        Polygon(),
        MultiPolygon(),
        GeometryCollection(),
        Point(0, 0),
        LineString([(0, 0), (1, 1)]),
        p,
        GeometryCollection([p, LineString([(0, 0), (3, 3)]), Point(1, 1)]),
    ]
    for density in (ISO, CallableDensity(ISO)):
        m = polygon_moments(geoms, density)
        assert len(m) == 8 and m.first.shape == (8, 2) and m.second.shape == (8, 2, 2)
        assert not m.mass[:6].any() and not m.first[:6].any() and not m.second[:6].any()
        assert m.mass[6] > 0
        np.testing.assert_allclose(m.mass[7], m.mass[6], rtol=1e-14)
        empty = polygon_moments(np.empty(0, dtype=object), density)
        assert empty.mass.shape == (0,) and empty.first.shape == (0, 2)
        assert empty.second.shape == (0, 2, 2)


def test_sub_edges_do_not_change_the_result() -> None:
    polys = [random_polygon(s) for s in range(10)]
    a = polygon_moments(polys, ISO)
    b = polygon_moments(polys, ISO, max_edge=0.013)
    close(a, b, atol=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"order": 0}, "order must be an integer >= 1"),
        ({"order": 2.0}, "order must be an integer >= 1"),
        ({"order": True}, "order must be an integer >= 1"),
        ({"triangle_order": 0}, "triangle_order must be an integer >= 1"),
        ({"max_edge": 0.0}, "max_edge must be positive and finite"),
        ({"max_edge": -1.0}, "max_edge must be positive and finite"),
        ({"max_edge": math.inf}, "max_edge must be positive and finite"),
        ({"max_edge": math.nan}, "max_edge must be positive and finite"),
        ({"max_edge": "0.1"}, "max_edge must be a number"),
    ],
)
def test_parameter_validation(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        polygon_moments([shapely.box(0, 0, 1, 1)], ISO, **kwargs)  # type: ignore[arg-type]


def test_geometry_validation() -> None:
    sq = shapely.box(0, 0, 1, 1)
    with pytest.raises(ValueError, match="wrap a single one"):
        polygon_moments(sq, ISO)
    with pytest.raises(ValueError, match="1-D"):
        polygon_moments(np.array([[sq, sq]], dtype=object), ISO)
    with pytest.raises(ValueError, match=r"geoms\[1\] is not a shapely geometry"):
        polygon_moments([sq, 5], ISO)
    with np.errstate(invalid="ignore"):  # shapely's own warning about the NaN
        bad = shapely.polygons([[0, 0], [1, 0], [1, np.nan], [0, 1]])
    for density in (ISO, CallableDensity(ISO)):
        with pytest.raises(ValueError, match=r"geoms\[1\] has a coordinate that is not finite"):
            polygon_moments([sq, bad], density)
    with pytest.raises(TypeError, match="Density"):
        polygon_moments([sq], lambda q: q[:, 0])  # type: ignore[arg-type]


def test_geos_failures_become_partition_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*args: object, **kwargs: object) -> None:
        raise shapely.errors.GEOSException("boom")

    monkeypatch.setattr(quadrature.shapely, "constrained_delaunay_triangles", boom)
    with pytest.raises(PartitionError, match=r"triangulate.*boom"):
        polygon_moments([shapely.box(0, 0, 1, 1)], CallableDensity(ISO))
    monkeypatch.setattr(quadrature.shapely, "get_rings", boom)
    with pytest.raises(PartitionError, match=r"rings.*boom"):
        polygon_moments([shapely.box(0, 0, 1, 1)], ISO)


def test_triangle_chunks_do_not_change_the_result(monkeypatch: pytest.MonkeyPatch) -> None:
    polys = [random_polygon(s) for s in range(5)]
    wrapped = CallableDensity(ISO)
    whole = polygon_moments(polys, wrapped)
    monkeypatch.setattr(quadrature, "_MAX_POINTS", 1000)
    close(polygon_moments(polys, wrapped), whole, atol=1e-14)


@pytest.mark.parametrize("compiled_on", [True, False])
def test_rings_whose_edges_are_all_left_out_have_float_zero_moments(compiled_on, monkeypatch):
    """Every edge left out (ARC_CHORD, as the cut to discs does with the rings it takes apart):
    zero moments, as floats (bincount over no edge gave int64, which in-place sums refuse)."""
    from terracover.partition import compiled
    from terracover.partition.quadrature import ARC_CHORD, oriented_ring_moments
    from terracover.world.density import Gaussian, Uniform

    monkeypatch.setattr(compiled, "ENABLED", compiled_on and compiled.ENABLED)
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    for density in (Uniform(1.0), Gaussian([0.0, 0.0], np.eye(2))):
        m = oriented_ring_moments(
            sq, np.zeros(4, dtype=np.intp), np.array([0]), 2, density, tag=np.full(4, ARC_CHORD)
        )
        for a in (m.mass, m.first, m.second):
            assert a.dtype == np.float64 and not a.any()
