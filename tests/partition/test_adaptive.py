"""The adaptive triangle quadrature of callable densities: accuracy as asked, cost as needed."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from terracover.errors import ArgumentError
from terracover.partition import adaptive
from terracover.partition.quadrature import polygon_moments
from terracover.world.density import CallableDensity, Gaussian

MIX = Gaussian([0.2, -0.1], [[0.09, 0.02], [0.02, 0.05]])


def _polygon(seed: int) -> shapely.Geometry:
    """A star-shaped polygon (often not convex) in [-1.6, 1.6] x [-1, 1]."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(3, 10))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    r = rng.uniform(0.2, 0.9, k)
    c = rng.uniform([-0.8, -0.4], [0.8, 0.4])
    ring = np.column_stack([c[0] + 1.5 * r * np.cos(ang), c[1] + r * np.sin(ang)])
    return shapely.make_valid(shapely.Polygon(ring))


class _Counted:
    """A density function that counts its evaluations."""

    def __init__(self, func) -> None:
        self.func, self.points = func, 0

    def __call__(self, q: np.ndarray) -> np.ndarray:
        self.points += len(q)
        return self.func(q)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(0, 10**6), min_size=1, max_size=4), st.sampled_from([1e-4, 1e-6, 1e-8]))
def test_the_asked_accuracy_is_met(seeds: list[int], tol: float) -> None:
    polys = [_polygon(s) for s in seeds]
    want = polygon_moments(polys, MIX)  # closed form (Green's theorem)
    got = polygon_moments(polys, CallableDensity(MIX, tolerance=tol))
    r = np.abs(shapely.bounds(polys)).max(axis=1)
    assert (np.abs(got.mass - want.mass) <= tol * want.mass + 1e-15).all()
    assert (np.abs(got.first - want.first) <= (tol * want.mass * r)[:, None] + 1e-15).all()
    err2 = np.abs(got.second - want.second).max(axis=(1, 2))
    assert (err2 <= tol * want.mass * r * r + 1e-15).all()


def test_looser_tolerances_cost_less() -> None:
    polys = [_polygon(s) for s in range(6)]
    counts = []
    for tol in (1e-10, 1e-7, 1e-4):
        f = _Counted(MIX)
        polygon_moments(polys, CallableDensity(f, tolerance=tol))
        counts.append(f.points)
    fixed = _Counted(MIX)
    polygon_moments(polys, CallableDensity(fixed, tolerance=0.0))
    assert counts[0] > counts[1] > counts[2], counts
    assert fixed.points > counts[0], (fixed.points, counts)


def test_a_kink_runs_into_the_cap_and_stays_close(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(adaptive, "MAX_POINTS", 1 << 16)
    box = shapely.box(-1.0, -1.0, 1.0, 1.0)
    f = _Counted(lambda q: np.abs(q[:, 0] - 0.3))
    m = polygon_moments([box], CallableDensity(f, tolerance=1e-12))
    # ∫∫ |x - 0.3| over the box: 2 * (1.3^2 + 0.7^2) / 2.
    assert abs(m.mass[0] - (1.3**2 + 0.7**2)) < 1e-6
    first_round = 2 * (8 * 8 + 6 * 6)  # two triangles, both rules
    assert f.points <= (1 << 16) + first_round


def test_a_finite_length_scale_finds_a_narrow_bump() -> None:
    narrow = Gaussian([0.31, 0.17], [[1e-5, 0.0], [0.0, 1e-5]])  # sd 3 mm
    # Two triangles over the arena whose rules' nodes all lie in the bump's far tails: both
    # rules agree on (nearly) nothing, and the bump is missed.
    arena = shapely.box(-1.6, -1.0, 1.6, 1.0)
    assert polygon_moments([arena], CallableDensity(narrow)).mass[0] < 0.5
    # Cut first to pieces of the length scale, it is found (a smaller box: fewer pieces).
    box = shapely.box(0.11, 0.01, 0.53, 0.37)
    m = polygon_moments([box], CallableDensity(narrow, length_scale=narrow.length_scale))
    assert abs(m.mass[0] - 1.0) < 1e-9
    np.testing.assert_allclose(m.first[0], narrow.mean * m.mass[0], atol=1e-9)


@pytest.mark.parametrize("bad", [-1e-3, 0.5, float("nan")])
def test_bad_tolerances_are_refused(bad: float) -> None:
    with pytest.raises(
        ArgumentError, match=r"CallableDensity.tolerance: expected a (finite )?number"
    ):
        CallableDensity(MIX, tolerance=bad)
