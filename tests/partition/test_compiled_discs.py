"""The compiled cut to discs and cap integrals against the numpy code, which stays the reference."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.partition import compiled
from terracover.partition.arcs import cap_moments, clip_to_discs
from terracover.partition.limited import polygon_rings
from terracover.world.density import Gaussian, GaussianMixture

pytestmark = pytest.mark.skipif(not compiled.ENABLED, reason="numba is not installed")

DENSITY = GaussianMixture(
    [0.7, 0.3],
    (
        Gaussian([0.2, -0.1], [[0.2, 0.05], [0.05, 0.1]]),
        Gaussian([-0.4, 0.3], [[0.05, 0.0], [0.0, 0.05]]),
    ),
)


@contextmanager
def numpy_only() -> Iterator[None]:
    """The numpy path for the block (hypothesis tests cannot take ``monkeypatch``)."""
    flag = compiled.ENABLED
    compiled.ENABLED = False
    try:
        yield
    finally:
        compiled.ENABLED = flag


def regions(rng: np.random.Generator) -> np.ndarray:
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
    coords, rid, _ = polygon_rings(regions(rng))
    k = int(rid.max()) + 1
    centre = rng.uniform(-0.8, 0.8, (k, 2))
    radius = np.where(rng.random(k) < 0.2, np.inf, rng.uniform(0.05, 1.2, k))
    got = clip_to_discs(coords, rid, centre, radius)
    with numpy_only():
        want = clip_to_discs(coords, rid, centre, radius)
    # The same rings, vertex for vertex (the numpy code lists the untouched rings first).
    assert (np.diff(got[1]) >= 0).all()  # the compiled loop keeps the rings in order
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
    coords, rid, _ = polygon_rings(regions(rng))
    k = int(rid.max()) + 1
    centre = rng.uniform(-0.8, 0.8, (k, 2))
    radius = rng.uniform(0.05, 1.2, k)
    caps = clip_to_discs(coords, rid, centre, radius)[3]
    owner = rng.integers(0, 3, k).astype(np.intp)
    got = cap_moments(caps, centre, radius, owner, 3, DENSITY, edge, 4)
    with numpy_only():
        want = cap_moments(caps, centre, radius, owner, 3, DENSITY, edge, 4)
    np.testing.assert_allclose(got.mass, want.mass, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(got.first, want.first, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(got.second, want.second, rtol=1e-11, atol=1e-14)
