"""The tiled B-spline field: exact on cubics, and one seamless spline across its tiles."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from terracover.control.barriers.tiles import TILE, TiledField, coefficients

coef = st.floats(-3.0, 3.0, allow_nan=False)


def _tiled(nodes: np.ndarray, x0: float, y0: float, s: float) -> TiledField:
    """A 2 x 2 tile field from node values of global nodes -2 .. 2 TILE + 2 (both axes)."""
    stored, slots = [], np.zeros((2, 2), dtype=np.int32)
    for ty in range(2):
        for tx in range(2):
            block = nodes[ty * TILE : ty * TILE + TILE + 5, tx * TILE : tx * TILE + TILE + 5]
            slots[ty, tx] = len(stored)
            stored.append(coefficients(block))
    return TiledField(x0, y0, s, slots, np.array(stored))


@settings(max_examples=25, deadline=None)
@given(c=st.lists(coef, min_size=10, max_size=10), s=st.floats(0.01, 100.0))
def test_cubic_polynomials_are_reproduced_with_their_derivatives(c: list[float], s: float) -> None:
    k = np.arange(-2, 2 * TILE + 3) * s
    Y, X = np.meshgrid(k, k, indexing="ij")
    a = np.array(c) / np.array([1, s, s, s**2, s**2, s**2, s**3, s**3, s**3, s**3])

    def p(x, y):
        return (
            a[0]
            + a[1] * x
            + a[2] * y
            + a[3] * x * x
            + a[4] * x * y
            + a[5] * y * y
            + a[6] * x**3
            + a[7] * x * x * y
            + a[8] * x * y * y
            + a[9] * y**3
        )

    field = _tiled(p(X, Y), 0.0, 0.0, s)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 2 * TILE * s, (2, 200))
    scale = float(np.abs(c).sum()) + 1.0
    assert np.allclose(field.ev(x, y), p(x, y), atol=1e-9 * scale)
    px = a[1] + 2 * a[3] * x + a[4] * y + 3 * a[6] * x * x + 2 * a[7] * x * y + a[8] * y * y
    assert np.allclose(field.ev(x, y, dx=1) * s, px * s, atol=1e-8 * scale)
    pxy = a[4] + 2 * a[7] * x + 2 * a[8] * y
    assert np.allclose(field.ev(x, y, dx=1, dy=1) * s * s, pxy * s * s, atol=1e-7 * scale)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**16), s=st.floats(0.001, 10.0))
def test_tiles_are_one_spline_with_no_seam(seed: int, s: float) -> None:
    rng = np.random.default_rng(seed)
    nodes = rng.normal(size=(2 * TILE + 5, 2 * TILE + 5))
    x0, y0 = -3.0 * s, 7.0 * s
    field = _tiled(nodes, x0, y0, s)
    # Reference: the plain tensor B-spline sum over the global coefficients (scipy's basis).
    glob = coefficients(nodes)  # coefficients of global nodes -1 .. 2 TILE + 1
    b = BSpline.basis_element(np.arange(5.0), extrapolate=False)
    # Points on both sides of the seams x = TILE and y = TILE (in nodes) and elsewhere.
    g = np.concatenate([TILE + np.array([-1e-9, 1e-9, -0.5, 0.5]), rng.uniform(1, 2 * TILE - 1, 6)])
    gx, gy = np.meshgrid(g, g)
    gx, gy = gx.ravel(), gy.ravel()
    want = np.zeros(len(gx))
    for m in range(len(gx)):
        i, j = int(np.floor(gx[m])), int(np.floor(gy[m]))
        for a in range(i - 1, i + 3):
            for bb in range(j - 1, j + 3):
                w = b(gx[m] - a + 2) * b(gy[m] - bb + 2)  # B centred on node a
                want[m] += glob[bb + 1, a + 1] * w
    got = field.ev(x0 + s * gx, y0 + s * gy)
    assert np.allclose(got, want, atol=1e-12)
