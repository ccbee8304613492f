"""Tests of terracover.world.density: values, validation and the x-primitives."""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.stats import multivariate_normal

from terracover.errors import ArgumentError
from terracover.world.density import (
    CallableDensity,
    Density,
    Gaussian,
    GaussianMixture,
    Uniform,
)

Array = NDArray[np.float64]


@st.composite
def gaussians(draw: st.DrawFn) -> Gaussian:
    """Gaussians with any mean, scales 0.1-1 and correlation up to +-0.95."""
    mean = [draw(st.floats(-1.5, 1.5)), draw(st.floats(-1.5, 1.5))]
    sx, sy = draw(st.floats(0.1, 1.0)), draw(st.floats(0.1, 1.0))
    rho = draw(st.floats(-0.95, 0.95))
    return Gaussian(mean, [[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]])


@st.composite
def mixtures(draw: st.DrawFn) -> GaussianMixture:
    comps = tuple(draw(st.lists(gaussians(), min_size=1, max_size=3)))
    weights = [draw(st.floats(0.1, 3.0)) for _ in comps]
    return GaussianMixture(weights, comps)


def weights(x: Array, y: Array) -> Array:
    return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y])


def peak(density: Density) -> float:
    """An upper bound of phi, to scale the tolerances."""
    if isinstance(density, Gaussian):
        return 1.0 / (2 * math.pi * math.sqrt(np.linalg.det(density.covariance)))
    if isinstance(density, GaussianMixture):
        return float(
            sum(w * peak(c) for w, c in zip(density.weights, density.components, strict=True))
        )
    if isinstance(density, Uniform):
        return density.value
    raise TypeError(density)


def richardson_dx(f: Callable[[Array], Array], x: Array, h: float) -> Array:
    """d f / dx by Richardson-extrapolated central differences (error O(h^4))."""

    def central(step: float) -> Array:
        return (f(x + step) - f(x - step)) / (2 * step)

    return (4 * central(h / 2) - central(h)) / 3


def sample_points(density: Density, seed: int) -> tuple[Array, Array]:
    """Points near each Gaussian (within 4 sd) and across [-3, 3]^2."""
    rng = np.random.default_rng(seed)
    comps = density.components if isinstance(density, GaussianMixture) else (density,)
    xs, ys = [rng.uniform(-3, 3, 20)], [rng.uniform(-3, 3, 20)]
    for c in comps:
        if isinstance(c, Gaussian):
            p = c.mean + rng.uniform(-4, 4, (20, 2)) * np.sqrt(np.diag(c.covariance))
            xs.append(p[:, 0])
            ys.append(p[:, 1])
    return np.concatenate(xs), np.concatenate(ys)


def check_primitives(density: Density, seed: int, anchored: bool) -> None:
    x, y = sample_points(density, seed)
    anchor = None
    if anchored:
        rng = np.random.default_rng(seed + 1)
        anchor = (rng.uniform(-4, 4, len(x)), rng.uniform(-4, 4, len(x)))
    scale = min(density.length_scale, 1.0)

    def prim(xx: Array) -> Array:
        out = density.x_primitives(xx, y, anchor=anchor)
        assert out is not None
        return out

    got = richardson_dx(prim, x, 5e-3 * scale)
    want = weights(x, y) * density(np.column_stack([x, y]))
    atol = 1e-8 * peak(density) * (1 + x * x + y * y)
    assert prim(x).shape == (6, len(x))
    np.testing.assert_array_less(np.abs(got - want), np.broadcast_to(atol + 1e-12, got.shape))


@settings(max_examples=60, deadline=None)
@given(gaussians(), st.integers(0, 2**31), st.booleans())
def test_gaussian_primitives_differentiate_to_weighted_density(
    g: Gaussian, seed: int, anchored: bool
) -> None:
    check_primitives(g, seed, anchored)


@settings(max_examples=30, deadline=None)
@given(mixtures(), st.integers(0, 2**31), st.booleans())
def test_mixture_primitives_differentiate_to_weighted_density(
    mix: GaussianMixture, seed: int, anchored: bool
) -> None:
    check_primitives(mix, seed, anchored)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.1, 10.0), st.integers(0, 2**31), st.booleans())
def test_uniform_primitives_differentiate_to_weighted_density(
    value: float, seed: int, anchored: bool
) -> None:
    check_primitives(Uniform(value), seed, anchored)


@settings(max_examples=40, deadline=None)
@given(gaussians(), st.integers(0, 2**31))
def test_gaussian_primitive_limits_are_the_conditional_moments(g: Gaussian, seed: int) -> None:
    """Unanchored F vanishes at x = -inf; anchored right of the mean it vanishes at +inf.

    So their difference is the full x-integral, N(y) * [1, m, y, m^2 + s^2, y m, y^2], with the
    conditional mean m(y) and variance s^2 of x given y.
    """
    rng = np.random.default_rng(seed)
    (sxx, sxy), (_, syy) = g.covariance
    y = g.mean[1] + rng.uniform(-3, 3, 10) * math.sqrt(syy)
    far = g.mean[0] + 60 * math.sqrt(sxx) + 40 * abs(sxy / syy) * math.sqrt(syy)
    lower = g.x_primitives(np.full(10, -far + 2 * g.mean[0]), y)
    upper = g.x_primitives(np.full(10, far), y, anchor=(far, y))
    np.testing.assert_allclose(lower, 0.0, atol=1e-300)
    np.testing.assert_allclose(upper, 0.0, atol=1e-300)
    x = g.mean[0] + rng.uniform(-3, 3, 10) * math.sqrt(sxx)
    diff = g.x_primitives(x, y) - g.x_primitives(x, y, anchor=(far, y))
    ny = np.exp(-0.5 * (y - g.mean[1]) ** 2 / syy) / math.sqrt(2 * math.pi * syy)
    m = g.mean[0] + sxy / syy * (y - g.mean[1])
    s2 = sxx - sxy * sxy / syy
    want = ny * np.stack([np.ones_like(y), m, y, m * m + s2, y * m, y * y])
    np.testing.assert_allclose(diff, want, rtol=1e-12, atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(gaussians(), st.integers(0, 2**31))
def test_gaussian_matches_scipy(g: Gaussian, seed: int) -> None:
    p = np.random.default_rng(seed).uniform(-3, 3, (50, 2))
    want = multivariate_normal(g.mean, g.covariance).logpdf(p)
    got = g(p)
    # Compare logarithms: far out, exp(-E) carries a relative error of about E * eps.
    live = want > -700
    np.testing.assert_allclose(np.log(got[live]), want[live], rtol=1e-13, atol=1e-12)
    assert (got[~live] < 1e-300).all()


def test_gaussian_eq_5_value_and_length_scale() -> None:
    g = Gaussian([0.5, -0.2], [[0.5, 0.2], [0.2, 0.3]])
    det = 0.5 * 0.3 - 0.04
    assert g([[0.5, -0.2]])[0] == pytest.approx(1 / (2 * math.pi * math.sqrt(det)), rel=1e-14)
    assert g.length_scale == pytest.approx(math.sqrt(np.linalg.eigvalsh(g.covariance)[0]))
    assert g.length_scale < math.sqrt(0.3)


def test_gaussian_arrays_are_read_only_floats_and_symmetrised() -> None:
    g = Gaussian([0, 1], [[1, 0.5 + 1e-14], [0.5, 2]])
    assert g.mean.dtype == np.float64 and g.covariance.dtype == np.float64
    assert g.covariance[0, 1] == g.covariance[1, 0]
    with pytest.raises(ValueError):
        g.mean[0] = 3.0
    with pytest.raises(ValueError):
        g.covariance[0, 0] = 3.0


def test_pickle_round_trip_keeps_arrays_read_only() -> None:
    g = Gaussian([0, 1], [[1, 0.2], [0.2, 2]])
    mix = GaussianMixture([1.0, 2.0], (g, Gaussian([1, 1], np.eye(2))))
    for d in (g, mix, Uniform(3.0)):
        assert pickle.loads(pickle.dumps(d)) == d
    copy = pickle.loads(pickle.dumps(mix))
    assert not copy.weights.flags.writeable
    assert not copy.components[0].covariance.flags.writeable


def test_gaussian_equality_and_hash() -> None:
    a = Gaussian([0, 0], np.eye(2))
    b = Gaussian([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]])
    assert a == b and hash(a) == hash(b)
    assert a != Gaussian([0, 0], 2 * np.eye(2))
    assert "Gaussian(mean=[0.0, 0.0]" in repr(a)


@pytest.mark.parametrize(
    ("mean", "cov", "match"),
    [
        ([0.0], np.eye(2), "mean must have shape"),
        ([0.0, np.nan], np.eye(2), "mean must be finite"),
        ([0.0, 0.0], np.eye(3), "covariance must have shape"),
        ([0.0, 0.0], [[1.0, np.inf], [0.0, 1.0]], "covariance must be finite"),
        ([0.0, 0.0], [[1.0, 0.5], [0.4, 1.0]], "symmetric"),
        ([0.0, 0.0], [[1.0, 1e-11], [0.0, 1.0]], "symmetric"),
        ([0.0, 0.0], [[1.0, 1.0], [1.0, 1.0]], "positive definite"),
        ([0.0, 0.0], [[-1.0, 0.0], [0.0, 1.0]], "positive definite"),
        ([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]], "positive definite"),
    ],
)
def test_gaussian_validation(mean: object, cov: object, match: str) -> None:
    with pytest.raises(ArgumentError, match=match):
        Gaussian(mean, cov)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "points",
    [np.zeros(2), np.zeros((3, 3)), np.zeros((2, 2, 2)), [[0.0, np.nan]], [[np.inf, 0.0]]],
)
def test_call_validates_points(points: object) -> None:
    for density in (Gaussian([0, 0], np.eye(2)), Uniform(), CallableDensity(lambda q: q[:, 0])):
        with pytest.raises(ArgumentError, match=r"shape \(m, 2\)|not finite"):
            density(points)  # type: ignore[arg-type]


def test_call_on_no_points() -> None:
    assert Gaussian([0, 0], np.eye(2))(np.empty((0, 2))).shape == (0,)
    assert Uniform()(np.empty((0, 2))).shape == (0,)


def test_primitives_broadcast_and_check_the_anchor() -> None:
    g = Gaussian([0, 0], np.eye(2))
    out = g.x_primitives(np.zeros((3, 4)), np.zeros(4), anchor=(np.zeros((3, 1)), 0.0))
    assert out.shape == (6, 3, 4)
    with pytest.raises(ArgumentError, match="anchor"):
        g.x_primitives(np.zeros(4), np.zeros(4), anchor=(np.zeros(5), 0.0))


@settings(max_examples=30, deadline=None)
@given(mixtures(), st.integers(0, 2**31))
def test_mixture_is_the_weighted_sum(mix: GaussianMixture, seed: int) -> None:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-3, 3, (30, 2))
    anchor = (rng.uniform(-3, 3, 30), rng.uniform(-3, 3, 30))
    want = sum(w * c(p) for w, c in zip(mix.weights, mix.components, strict=True))
    np.testing.assert_allclose(mix(p), want, rtol=1e-13, atol=1e-300)
    prims = sum(
        w * c.x_primitives(p[:, 0], p[:, 1], anchor=anchor)
        for w, c in zip(mix.weights, mix.components, strict=True)
    )
    np.testing.assert_allclose(mix.x_primitives(p[:, 0], p[:, 1], anchor=anchor), prims)
    assert mix.length_scale == min(c.length_scale for c in mix.components)


def test_mixture_validation_and_equality() -> None:
    g = Gaussian([0, 0], np.eye(2))
    with pytest.raises(ArgumentError, match="non-empty"):
        GaussianMixture([], ())
    with pytest.raises(ArgumentError, match="2 weights but 1"):
        GaussianMixture([1.0, 2.0], (g,))
    with pytest.raises(ArgumentError, match="positive"):
        GaussianMixture([0.0], (g,))
    with pytest.raises(ArgumentError, match="positive"):
        GaussianMixture([np.inf], (g,))
    with pytest.raises(ArgumentError, match="must be a Gaussian"):
        GaussianMixture([1.0], (Uniform(),))  # type: ignore[arg-type]
    mix = GaussianMixture([1, 2], [g, g])  # type: ignore[arg-type]
    assert mix.components == (g, g) and mix.weights.dtype == np.float64
    assert mix == GaussianMixture([1.0, 2.0], (g, g))
    assert hash(mix) == hash(GaussianMixture([1.0, 2.0], (g, g)))
    with pytest.raises(ValueError):
        mix.weights[0] = 5.0


def test_uniform() -> None:
    u = Uniform(2)
    assert u.value == 2.0 and isinstance(u.value, float)
    assert u([[1.0, 2.0]]).tolist() == [2.0]
    assert u.length_scale == math.inf
    x, y = np.array([1.5]), np.array([-2.0])
    want = 2.0 * np.array([x, x**2 / 2, x * y, x**3 / 3, x**2 * y / 2, x * y**2])
    np.testing.assert_allclose(u.x_primitives(x, y), want, rtol=1e-15)
    # Anchored primitives differ by a function of y only (here: the value at x = ax).
    anchored = u.x_primitives(x, y, anchor=(0.7, 5.0))
    at_anchor = u.x_primitives(np.array([0.7]), y)
    np.testing.assert_allclose(anchored, want - at_anchor, rtol=1e-14)
    for bad in (0.0, -1.0, math.inf, math.nan, True, "1"):
        with pytest.raises(ArgumentError):
            Uniform(bad)  # type: ignore[arg-type]


def test_callable_density() -> None:
    d = CallableDensity(lambda q: 1.0 + q[:, 0] ** 2, name="bowl")
    assert d([[2.0, 0.0], [0.0, 1.0]]).tolist() == [5.0, 1.0]
    assert d.x_primitives(np.zeros(3), np.zeros(3)) is None
    assert d.length_scale == math.inf
    assert CallableDensity(np.sum, length_scale=0.5).length_scale == 0.5


@pytest.mark.parametrize(
    ("func", "match"),
    [
        (lambda q: np.ones(len(q) + 1), "returned shape"),
        (lambda q: 1.0, "returned shape"),
        (lambda q: -np.ones(len(q)), "finite and >= 0"),
        (lambda q: np.full(len(q), np.nan), "finite and >= 0"),
        (lambda q: ["a"] * len(q), "not numbers"),
    ],
)
def test_callable_density_checks_its_output(func: Callable[..., object], match: str) -> None:
    d = CallableDensity(func, name="wobbly")
    with pytest.raises(ArgumentError, match=match) as info:
        d(np.zeros((2, 2)))
    assert "wobbly" in str(info.value)


def test_callable_density_validation() -> None:
    with pytest.raises(ArgumentError, match="callable"):
        CallableDensity(3.0)  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="name"):
        CallableDensity(np.sum, name=" ")
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ArgumentError, match="length_scale"):
            CallableDensity(np.sum, length_scale=bad)
