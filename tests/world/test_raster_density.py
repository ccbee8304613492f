"""Raster densities: exact moments over polygons, against pixel-by-pixel intersections."""

from __future__ import annotations

import itertools
import math
import pickle

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.errors import ArgumentError
from terracover.partition.quadrature import (
    oriented_ring_moments,
    polygon_moments,
    ring_moments,
)
from terracover.world.arena import Arena
from terracover.world.density import Gaussian
from terracover.world.raster_density import RasterDensity


def _shoelace(ring: np.ndarray) -> np.ndarray:
    """Area, ∫x, ∫y, ∫xx, ∫xy, ∫yy of a closed ring (first vertex repeated), signed.

    The classical polygon moment formulas in the cross products ``x_i y_{i+1} - x_{i+1} y_i``;
    independent of the x-primitives under test.
    """
    x0, y0 = ring[:-1, 0], ring[:-1, 1]
    x1, y1 = ring[1:, 0], ring[1:, 1]
    c = x0 * y1 - x1 * y0
    return np.array(
        [
            c.sum() / 2,
            (c * (x0 + x1)).sum() / 6,
            (c * (y0 + y1)).sum() / 6,
            (c * (x0 * x0 + x0 * x1 + x1 * x1)).sum() / 12,
            (c * (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0)).sum() / 24,
            (c * (y0 * y0 + y0 * y1 + y1 * y1)).sum() / 12,
        ]
    )


def _geometry_moments(geom: shapely.Geometry) -> np.ndarray:
    out = np.zeros(6)
    for part in shapely.get_parts(geom):
        if part.geom_type != "Polygon" or part.is_empty:
            continue
        part = shapely.geometry.polygon.orient(part, 1.0)
        out += _shoelace(np.asarray(part.exterior.coords))
        for hole in part.interiors:
            out += _shoelace(np.asarray(hole.coords))  # clockwise after orient: subtracts
    return out


def _reference(density: RasterDensity, geom: shapely.Geometry) -> np.ndarray:
    """The six moments as a sum over pixels of value times moments of ``geom ∩ pixel``."""
    ny, nx = density.values.shape
    e = density.extent
    xe = np.linspace(e.xmin, e.xmax, nx + 1)
    ye = np.linspace(e.ymax, e.ymin, ny + 1)  # row 0 at the top
    out = np.zeros(6)
    for row in range(ny):
        boxes = shapely.box(xe[:-1], ye[row + 1], xe[1:], ye[row])
        pieces = shapely.intersection(boxes, geom)
        for col in np.flatnonzero(~shapely.is_empty(pieces)):
            out += density.values[row, col] * _geometry_moments(pieces[col])
    return out


def _as_six(m) -> np.ndarray:
    return np.array(
        [
            m.mass[0],
            m.first[0, 0],
            m.first[0, 1],
            m.second[0, 0, 0],
            m.second[0, 0, 1],
            m.second[0, 1, 1],
        ]
    )


def _close(got: np.ndarray, want: np.ndarray, scale: float, rtol: float = 1e-9) -> None:
    # Relative to each moment, with a floor of rtol times the size of the problem (a moment
    # that cancels to zero has no relative accuracy to speak of).
    err = np.abs(got - want)
    assert (err <= rtol * np.maximum(np.abs(want), scale)).all(), (got, want, err)


def _coord(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi).map(lambda v: round(v, 6))


@st.composite
def _raster(draw: st.DrawFn) -> RasterDensity:
    ny, nx = draw(st.integers(1, 9)), draw(st.integers(1, 11))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    values = rng.uniform(0.0, 5.0, (ny, nx)) * (rng.uniform(size=(ny, nx)) > 0.2)
    values[0, 0] += 0.5  # some mass
    # Rounded: GEOS (the reference) mishandles subnormal coordinates.
    x0, y0 = draw(_coord(-3, 3)), draw(_coord(-3, 3))
    w, h = draw(_coord(0.5, 4)), draw(_coord(0.5, 4))
    return RasterDensity(values, Arena(x0, x0 + w, y0, y0 + h))


@st.composite
def _polygon(draw: st.DrawFn, density: RasterDensity) -> shapely.Polygon:
    """A star-shaped polygon (often not convex) around a point near the raster, maybe holed."""
    e = density.extent
    cx = draw(_coord(e.xmin - 0.3 * e.width, e.xmax + 0.3 * e.width))
    cy = draw(_coord(e.ymin - 0.3 * e.height, e.ymax + 0.3 * e.height))
    k = draw(st.integers(3, 12))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0, 2 * math.pi, k))
    r = rng.uniform(0.2, 1.0, k) * max(e.width, e.height) * 0.6
    ring = np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)])
    poly = shapely.make_valid(shapely.Polygon(ring))
    if draw(st.booleans()):
        poly = poly.difference(shapely.Point(cx, cy).buffer(0.15 * r.min()))
    return poly


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_moments_match_pixel_by_pixel_intersections(data: st.DataObject) -> None:
    d = data.draw(_raster())
    poly = data.draw(_polygon(d))
    want = _reference(d, poly)
    got = _as_six(polygon_moments([poly], d))
    span = max(abs(d.extent.xmin), abs(d.extent.xmax), abs(d.extent.ymin), abs(d.extent.ymax))
    scale = float(d.values.max()) * poly.area * max(1.0, span) ** 2
    _close(got, want, 1e-3 * scale)


@settings(max_examples=25, deadline=None)
@given(st.data())
def test_ring_entry_points_agree(data: st.DataObject) -> None:
    d = data.draw(_raster())
    poly = data.draw(_polygon(d))
    poly = max(shapely.get_parts(poly), key=lambda p: p.area)
    ccw = shapely.geometry.polygon.orient(shapely.Polygon(poly.exterior), 1.0)
    coords = np.asarray(ccw.exterior.coords)[:-1]
    want = _reference(d, shapely.Polygon(coords))
    span = max(abs(d.extent.xmin), abs(d.extent.xmax), abs(d.extent.ymin), abs(d.extent.ymax))
    scale = 1e-3 * float(d.values.max()) * poly.area * max(1.0, span) ** 2
    # Clockwise and implicitly closed: ring_moments reads the orientation off the area.
    got = _as_six(ring_moments(coords[::-1].copy(), np.array([0, len(coords)]), d))
    _close(got, want, scale)
    # Taken as it runs: clockwise subtracts.
    rid = np.zeros(len(coords), dtype=np.intp)
    got = _as_six(oriented_ring_moments(coords[::-1].copy(), rid, np.array([0]), 1, d))
    _close(got, -want, scale)


def test_cells_far_right_keep_their_accuracy() -> None:
    # A thin cell at the right end of a long row: anchoring the primitives at the cell's
    # column keeps the row's mass to its left out of the boundary sum.
    d = RasterDensity(np.full((2, 1000), 1e6), Arena(0.0, 1000.0, 0.0, 2.0))
    cell = shapely.box(999.25, 0.5, 999.5, 1.5)
    got = _as_six(polygon_moments([cell], d))
    _close(got, _reference(d, cell), 0.0, rtol=1e-12)


def test_a_sampled_gaussian_converges_to_the_gaussian() -> None:
    g = Gaussian([0.1, -0.2], [[0.3, 0.1], [0.1, 0.2]])
    polys = [
        shapely.Polygon([(-0.9, -0.8), (0.7, -0.5), (0.4, 0.9), (-0.3, 0.3)]),
        shapely.box(0.0, -0.3, 1.3, 0.6),
    ]
    want = polygon_moments(polys, g)
    errors = []
    for n in (16, 32, 64, 128, 256):
        # Pixel-centre samples on [-3, 3]^2; row 0 at the top.
        xs = -3.0 + 6.0 * (np.arange(n) + 0.5) / n
        X, Y = np.meshgrid(xs, xs[::-1])
        values = g(np.column_stack([X.ravel(), Y.ravel()])).reshape(n, n)
        got = polygon_moments(polys, RasterDensity(values, Arena(-3.0, 3.0, -3.0, 3.0)))
        errors.append(
            max(
                float(np.abs(got.mass - want.mass).max()),
                float(np.abs(got.first - want.first).max()),
                float(np.abs(got.second - want.second).max()),
            )
        )
    # Midpoint sampling with exact cells: second order in the pixel size.
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < errors[0] / 50, errors
    assert errors[-1] < 2e-4, errors


def test_evaluation_and_primitives() -> None:
    d = RasterDensity([[1.0, 2.0, 0.0], [3.0, 4.0, 5.0]], Arena(0.0, 3.0, -1.0, 1.0))
    pts = np.array([[0.5, 0.5], [2.5, 0.5], [2.5, -0.5], [-1.0, 0.0], [1.0, 7.0]])
    assert d(pts).tolist() == [1.0, 0.0, 5.0, 0.0, 0.0]
    # dF/dx is w phi inside a pixel, for every weight, anchored or not.
    x = np.array([0.3, 1.4, 2.6])
    y = np.array([0.2, -0.7, -0.1])
    h = 1e-6
    for anchor in (None, (np.full(3, 1.2), np.zeros(3))):
        f = d.x_primitives(x + h, y, anchor=anchor) - d.x_primitives(x - h, y, anchor=anchor)
        phi = d(np.column_stack([x, y]))
        w = np.stack([np.ones(3), x, y, x * x, x * y, y * y])
        np.testing.assert_allclose(f / (2 * h), w * phi, rtol=1e-6, atol=1e-9)
    assert d.length_scale == 1.0 and d.shape == (2, 3)


def test_horizontal_edges_add_nothing() -> None:
    d = RasterDensity([[1.0, 2.0]], Arena(0.0, 2.0, 0.0, 1.0))
    out = d.edge_integrals(np.array([[0.0, 0.5]]), np.array([[2.0, 0.0]]), np.zeros((1, 2)))
    assert out.tolist() == [[0.0]] * 6


@pytest.mark.parametrize(
    ("values", "words"),
    [
        ([[1.0, -1.0]], "must be >= 0, found -1.0 at row 0, column 1"),
        ([[1.0], [math.nan]], "must be finite, found nan at row 1, column 0"),
        ([1.0, 2.0], "2-D array"),
        (np.zeros((0, 3)), "2-D array"),
        ([[0.0, 0.0]], "all zero"),
        ([["a"]], "array of numbers"),
    ],
)
def test_bad_values_are_refused(values: object, words: str) -> None:
    with pytest.raises(ArgumentError, match=words.replace("(", r"\(")):
        RasterDensity(values, Arena(0.0, 1.0, 0.0, 1.0))


def test_bad_extent_and_crs_are_refused() -> None:
    with pytest.raises(ArgumentError, match="extent must be an Arena"):
        RasterDensity([[1.0]], (0.0, 1.0, 0.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="crs must be a string"):
        RasterDensity([[1.0]], Arena(), crs=3857)  # type: ignore[arg-type]


def test_value_semantics_and_pickle() -> None:
    a = RasterDensity([[1.0, 2.0]], Arena(), crs="EPSG:32633")
    b = RasterDensity(np.array([[1.0, 2.0]]), Arena(), crs="EPSG:32633")
    assert a == b and hash(a) == hash(b)
    assert a != RasterDensity([[1.0, 2.0]], Arena())
    c = pickle.loads(pickle.dumps(a))
    assert c == a and not c.values.flags.writeable
    assert "1 x 2 pixels" in repr(a)


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_box_masses_match_pixel_by_pixel_intersections(data: st.DataObject) -> None:
    d = data.draw(_raster())
    e = d.extent
    cx = data.draw(_coord(e.xmin - 0.5, e.xmax + 0.5))
    cy = data.draw(_coord(e.ymin - 0.5, e.ymax + 0.5))
    hx, hy = data.draw(_coord(0.01, 2.0)), data.draw(_coord(0.01, 2.0))
    box = shapely.box(cx - hx / 2, cy - hy / 2, cx + hx / 2, cy + hy / 2)
    want = _reference(d, box)[0]
    got = d.box_masses([[cx, cy]], hx, hy)[0]
    assert abs(got - want) <= 1e-9 * max(want, float(d.values.max()) * hx * hy * 1e-3)


def test_the_default_box_masses_are_the_midpoint_rule() -> None:
    g = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
    pts = np.array([[0.1, 0.2], [-1.0, 0.5]])
    assert g.box_masses(pts, 0.5, 0.25).tolist() == (g(pts) * 0.125).tolist()


@pytest.mark.parametrize(("n", "definition"), [(8, "capable"), (40, "capable"), (40, "paper")])
def test_exact_partitions_integrate_the_raster_exactly(
    exp2, domain_sampler, n: int, definition: str
) -> None:
    """Every path of the exact backend (whole pieces, inside cells, clipped rings, GEOS's cut
    cells) against the pixel-by-pixel reference over the cells it returns."""
    import dataclasses

    from terracover.partition import make_partitioner

    rng = np.random.default_rng(n)
    values = rng.uniform(0.0, 3.0, (40, 64))
    d = RasterDensity(values, exp2.arena)
    world = dataclasses.replace(exp2, density=d).world
    species = ["rabbit" if i % 2 else "turtle" for i in range(n)]
    pos = []
    for s in species:
        dom = next(k for k, dd in enumerate(world.domains) if dd.species == s)
        pos.append(domain_sampler(dom, *rng.uniform(size=3)))
    p = np.array(pos)
    part = make_partitioner(world, "exact", definition)(p, world.locate(species, p))
    for i, cell in enumerate(part.cells):
        want = _reference(d, cell)
        share = part.mass[i]
        assert abs(share - want[0]) <= 1e-9 * max(want[0], 1e-12), (i, share, want[0])
    if definition == "capable":  # the capable cells cover what the team can reach
        assert abs(part.mass.sum() - part.accessible_mass) <= 1e-9 * part.accessible_mass
