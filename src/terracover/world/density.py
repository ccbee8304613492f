"""The density ``phi`` of the coverage cost: how much each point of the arena matters.

A :class:`Density` evaluates ``phi`` at points. Densities that allow it also give *x-primitives*
``F_k(x, y)`` with ``dF_k/dx = w_k(x, y) phi(x, y)`` for the six weights
``w = [1, x, y, x*x, x*y, y*y]``. By Green's theorem the mass, first and second moments of
``phi`` over a region ``V`` are then boundary integrals, ``∫_V w_k phi dA = ∮_{∂V} F_k dy``
(``∂V`` counter-clockwise), which :mod:`terracover.partition.quadrature` evaluates exactly up to a
1-D Gauss-Legendre rule on the cell edges.

``F_k`` is only fixed up to a function of ``y`` (an integration "constant" in ``x``), which
integrates to zero around any closed curve. The optional ``anchor`` of
:meth:`Density.x_primitives` lets a density choose that function per closed curve so that ``F_k``
stays small near the curve, which avoids cancellation in the boundary integral: Gaussians then
integrate from ``+inf`` instead of ``-inf`` for curves right of the mean, so cells far out in
the right tail keep their relative accuracy.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr

from terracover.errors import ArgumentError
from terracover.settings import setting, validate

__all__ = ["CallableDensity", "Density", "Gaussian", "GaussianMixture", "Uniform"]

_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)
#: Relative tolerance on ``|Sigma_xy - Sigma_yx|`` for a covariance to count as symmetric.
_SYMMETRY_RTOL = 1e-12

Anchor = tuple[ArrayLike, ArrayLike]


def _floats(value: Any, what: str, *, copy: bool = False) -> NDArray[np.float64]:
    """``value`` as a float array (a new one if ``copy``), or an ArgumentError naming ``what``."""
    try:
        return np.array(value, dtype=np.float64) if copy else np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{what} must be an array of numbers: {exc}") from None


def _as_points(points: ArrayLike) -> NDArray[np.float64]:
    """``points`` as a finite float ``(m, 2)`` array, or an ArgumentError saying what is wrong."""
    arr = _floats(points, "density points")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ArgumentError(
            f"density points must have shape (m, 2), one row per point; got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise ArgumentError(f"density points[{bad}] is not finite: {arr[bad].tolist()}")
    return arr


def _readonly(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr.flags.writeable = False
    return arr


def _broadcast(
    x: ArrayLike, y: ArrayLike, anchor: Anchor | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``x`` and ``y`` broadcast to one float shape, and the anchor (default: the origin).

    The anchor is only checked to broadcast against that shape, not expanded: it is typically
    one point per curve, and densities work on it at its own (smaller) shape.
    """
    try:
        ax, ay = (0.0, 0.0) if anchor is None else anchor
    except (TypeError, ValueError):
        raise ArgumentError(f"anchor must be a pair (ax, ay), got {anchor!r}") from None
    xa, ya = _floats(x, "x"), _floats(y, "y")
    axa, aya = _floats(ax, "anchor x"), _floats(ay, "anchor y")
    try:
        shape = np.broadcast_shapes(xa.shape, ya.shape)
    except ValueError:
        raise ArgumentError(
            f"x of shape {xa.shape} and y of shape {ya.shape} do not broadcast"
        ) from None
    try:
        fits = np.broadcast_shapes(shape, axa.shape, aya.shape) == shape
    except ValueError:
        fits = False
    if not fits:
        raise ArgumentError(
            f"anchor of shapes {axa.shape}, {aya.shape} does not broadcast to the points' "
            f"shape {shape}"
        )
    return np.broadcast_to(xa, shape), np.broadcast_to(ya, shape), axa, aya


class Density(abc.ABC):
    """A non-negative density ``phi`` on the plane.

    Subclasses implement :meth:`_evaluate` (on validated points) and :attr:`length_scale`, and
    override :meth:`x_primitives` when they have closed-form primitives.

    Examples
    --------
    >>> class Bowl(Density):
    ...     def _evaluate(self, points):
    ...         return points[:, 0] ** 2 + points[:, 1] ** 2
    ...
    ...     @property
    ...     def length_scale(self):
    ...         return math.inf
    >>> Bowl()([[3.0, 4.0]]).tolist()
    [25.0]
    >>> Bowl().x_primitives([0.0], [0.0]) is None  # moments then come from triangles
    True
    """

    def __call__(self, points: ArrayLike) -> NDArray[np.float64]:
        """``phi`` at each row of an ``(m, 2)`` array of points, as an ``(m,)`` array ``>= 0``.

        Raises
        ------
        ArgumentError
            If ``points`` is not an ``(m, 2)`` array of finite numbers.
        """
        return self._evaluate(_as_points(points))

    @abc.abstractmethod
    def _evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``phi`` at validated ``(m, 2)`` points."""

    def x_primitives(
        self, x: ArrayLike, y: ArrayLike, *, anchor: Anchor | None = None
    ) -> NDArray[np.float64] | None:
        """Primitives in ``x`` of ``w_k phi``, or ``None`` if the density has none in closed form.

        Parameters
        ----------
        x, y
            Coordinates, broadcast against each other.
        anchor
            Optional pair ``(ax, ay)`` broadcast against ``x``: a reference point that must be
            the same for all points of one closed curve (e.g. the curve's first vertex). The
            density may use it to pick the integration constant (a function of ``y``) per
            curve; ``∮ F_k dy`` is the same for any anchor, only its rounding error changes.

        Returns
        -------
        numpy.ndarray or None
            ``F`` of shape ``(6, *shape)`` with ``dF[k]/dx = w_k phi`` for
            ``w = [1, x, y, x*x, x*y, y*y]``, so that ``∫_V w_k phi dA = ∮_{∂V} F[k] dy`` for a
            region ``V`` with counter-clockwise boundary (Green's theorem).
        """
        return None

    def edge_integrals(
        self, start: NDArray[np.float64], step: NDArray[np.float64], anchor: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        """Exact ``∫ F_k dy`` along edges, or ``None`` to let the quadrature's Gauss rule do it.

        ``start``, ``step`` and ``anchor`` are ``(m, 2)``: edge ``i`` runs from ``start[i]`` to
        ``start[i] + step[i]`` on a closed curve anchored at ``anchor[i]`` (see
        :meth:`x_primitives`). Densities whose primitives are not smooth along edges (rasters:
        :class:`~terracover.world.raster_density.RasterDensity`) return ``(6, m)`` here.
        """
        return None

    def box_masses(self, centres: ArrayLike, hx: float, hy: float) -> NDArray[np.float64]:
        """``∫ phi`` over each ``hx`` by ``hy`` box centred at a row of ``centres`` (``(m,)``).

        The midpoint rule, ``phi(centre) hx hy``, unless the density knows better (a raster
        integrates its pixels exactly). The ``grid`` backend's cell weights.

        Examples
        --------
        >>> Uniform(2.0).box_masses([[0.0, 0.0]], 0.5, 0.25).tolist()
        [0.25]
        """
        return self(centres) * (hx * hy)

    def quadrature_tolerance(self) -> float | None:
        """Relative accuracy asked of the adaptive triangle quadrature, or ``None``.

        Only used for densities without x-primitives (integrated on triangles,
        :mod:`terracover.partition.adaptive`); ``None`` keeps the fixed rule of ``max_edge``
        and ``triangle_order``. :class:`CallableDensity` declares it as its ``tolerance``.
        """
        return None

    def kernel_terms(self) -> NDArray[np.float64] | None:
        """The density as a Gaussian mixture for the compiled quadrature, or ``None``.

        ``(C, 6)``: per component its weight, mean ``(mu_x, mu_y)``, ``sigma_y``, the slope
        ``beta`` of ``x`` on ``y`` and the conditional ``sigma`` of ``x`` given ``y`` (see
        :func:`terracover.partition.compiled.gaussian_edge_sums`). Other densities keep the
        numpy quadrature of their :meth:`x_primitives`.
        """
        return None

    @property
    @abc.abstractmethod
    def length_scale(self) -> float:
        """A length (m) on which ``phi`` varies (``inf`` if it is constant or unknown)."""

    @property
    def settles(self) -> float:
        """The time (s) from which the density no longer changes (0 for a static one)."""
        return 0.0

    def at(self, time: float) -> Density:
        """The density at ``time`` (s): a static density is itself at every time.

        A density that moves (:class:`terracover.world.motion.MovingDensity`) returns an
        ordinary static density here, so that partitions and kernels never see time.
        """
        return self


@dataclass(frozen=True, init=False, eq=False)
class Gaussian(Density):
    """The bivariate normal density of the paper's eq. (5).

    ``phi(q) = exp(-(q - mu)^T Sigma^{-1} (q - mu) / 2) / (2 pi sqrt(det Sigma))`` with any mean
    ``mu`` and any symmetric positive-definite covariance ``Sigma`` (correlation allowed).

    Its x-primitives come from the conditional decomposition
    ``phi(x, y) = N(y; mu_y, s_y^2) N(x; m(y), s^2)`` with
    ``m(y) = mu_x + rho s_x / s_y (y - mu_y)`` and ``s^2 = s_x^2 (1 - rho^2)``: with
    ``t = (x - m) / s``, ``∫ N dx = Phi(t)``, ``∫ x N dx = m Phi(t) - s phi(t)`` and
    ``∫ x^2 N dx = (m^2 + s^2) Phi(t) - (2 m s + s^2 t) phi(t)`` (``phi(t)`` here the standard
    normal pdf); multiplying by ``N(y)`` and by ``y`` or ``y^2`` gives the six primitives.

    Parameters
    ----------
    mean
        ``(2,)`` mean ``mu``.
    covariance
        ``(2, 2)`` covariance ``Sigma``; symmetric to a relative ``1e-12`` (then symmetrised).

    Raises
    ------
    ArgumentError
        If a shape is wrong, a value is not finite, or ``Sigma`` is not symmetric positive
        definite.

    Examples
    --------
    >>> g = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
    >>> round(float(g([[0.0, 0.0]])[0]), 6)  # 1 / (2 pi 0.3)
    0.530516
    >>> round(g.length_scale, 6)
    0.547723
    >>> g.x_primitives([0.0], [0.0]).shape
    (6, 1)
    """

    mean: NDArray[np.float64]
    covariance: NDArray[np.float64]
    # Derived at construction: s_y, the regression slope beta = rho s_x / s_y, the conditional
    # standard deviation s, and Sigma's smallest eigenvalue.
    _sy: float = field(init=False, repr=False, compare=False)
    _beta: float = field(init=False, repr=False, compare=False)
    _s: float = field(init=False, repr=False, compare=False)
    _lmin: float = field(init=False, repr=False, compare=False)

    def __init__(self, mean: ArrayLike, covariance: ArrayLike) -> None:
        mu = _floats(mean, "Gaussian mean", copy=True)
        cov = _floats(covariance, "Gaussian covariance", copy=True)
        if mu.shape != (2,):
            raise ArgumentError(f"Gaussian mean must have shape (2,), got {mu.shape}")
        if not np.isfinite(mu).all():
            raise ArgumentError(f"Gaussian mean must be finite, got {mu.tolist()}")
        if cov.shape != (2, 2):
            raise ArgumentError(f"Gaussian covariance must have shape (2, 2), got {cov.shape}")
        if not np.isfinite(cov).all():
            raise ArgumentError(f"Gaussian covariance must be finite, got {cov.tolist()}")
        scale = float(np.abs(cov).max())
        if abs(cov[0, 1] - cov[1, 0]) > _SYMMETRY_RTOL * scale:
            raise ArgumentError(f"Gaussian covariance must be symmetric, got {cov.tolist()}")
        cov[0, 1] = cov[1, 0] = 0.5 * (cov[0, 1] + cov[1, 0])
        sxx, sxy, syy = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
        det = sxx * syy - sxy * sxy
        if not (sxx > 0.0 and syy > 0.0 and det > 0.0):
            raise ArgumentError(
                f"Gaussian covariance must be positive definite, got {cov.tolist()} "
                f"(determinant {det:.6g})"
            )
        object.__setattr__(self, "mean", _readonly(mu))
        object.__setattr__(self, "covariance", _readonly(cov))
        # Conditional decomposition: x | y ~ N(m(y), s^2) with m(y) = mu_x + beta (y - mu_y).
        object.__setattr__(self, "_sy", math.sqrt(syy))
        object.__setattr__(self, "_beta", sxy / syy)
        object.__setattr__(self, "_s", math.sqrt(det / syy))
        # Smallest eigenvalue as det / largest: no cancellation even when nearly singular.
        lmax = 0.5 * (sxx + syy + math.hypot(sxx - syy, 2.0 * sxy))
        object.__setattr__(self, "_lmin", det / lmax)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Gaussian):
            return NotImplemented
        return bool(
            np.array_equal(self.mean, other.mean)
            and np.array_equal(self.covariance, other.covariance)
        )

    def __hash__(self) -> int:
        return hash((Gaussian, self.mean.tobytes(), self.covariance.tobytes()))

    def __reduce__(self) -> tuple[type[Gaussian], tuple[NDArray[np.float64], NDArray[np.float64]]]:
        # Rebuild through __init__ so that a pickled copy is validated and read-only again.
        return (Gaussian, (self.mean, self.covariance))

    def __repr__(self) -> str:
        return f"Gaussian(mean={self.mean.tolist()}, covariance={self.covariance.tolist()})"

    @property
    def length_scale(self) -> float:
        """The smallest standard deviation, ``sqrt`` of ``Sigma``'s smallest eigenvalue."""
        return math.sqrt(self._lmin)

    def kernel_terms(self) -> NDArray[np.float64]:
        """One component of weight 1 (see :meth:`Density.kernel_terms`).

        Examples
        --------
        >>> Gaussian([1.0, 2.0], [[4.0, 0.0], [0.0, 1.0]]).kernel_terms().tolist()
        [[1.0, 1.0, 2.0, 1.0, 0.0, 2.0]]
        """
        mx, my = float(self.mean[0]), float(self.mean[1])
        return np.array([[1.0, mx, my, self._sy, self._beta, self._s]])

    def _conditional(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``N(y; mu_y, s_y^2)``, ``m(y)`` and ``t = (x - m(y)) / s``."""
        uy = (y - self.mean[1]) / self._sy
        ny = np.exp(-0.5 * uy * uy) * (_INV_SQRT_2PI / self._sy)
        m = self.mean[0] + self._beta * (y - self.mean[1])
        return ny, m, (x - m) / self._s

    def _evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        ny, _, t = self._conditional(points[:, 0], points[:, 1])
        return np.asarray(ny * np.exp(-0.5 * t * t) * (_INV_SQRT_2PI / self._s))

    def x_primitives(
        self, x: ArrayLike, y: ArrayLike, *, anchor: Anchor | None = None
    ) -> NDArray[np.float64]:
        """Closed-form x-primitives (see :meth:`Density.x_primitives`).

        Without an anchor ``F`` vanishes at ``x = -inf``. Where the anchor lies right of the
        conditional mean ``m(ay)``, ``F`` vanishes at ``x = +inf`` instead (``Phi(t) - 1`` in
        place of ``Phi(t)``, computed as ``-Phi(-t)``), so it stays small in the right tail.

        Examples
        --------
        >>> g = Gaussian([0.0, 0.0], [[1.0, 0.5], [0.5, 1.0]])
        >>> F = g.x_primitives([50.0], [0.0])  # at x = +inf, F[0] is the marginal of y
        >>> round(float(F[0, 0]), 12) == round(1 / (2 * math.pi) ** 0.5, 12)
        True
        """
        xb, yb, axb, ayb = _broadcast(x, y, anchor)
        s = self._s
        ny, m, t = self._conditional(xb, yb)
        pdf = np.exp(-0.5 * t * t) * _INV_SQRT_2PI
        if anchor is None:
            cdf = ndtr(t)
        else:
            # Phi(t) - 1 = -Phi(-t), without cancellation in the right tail; the branch follows
            # the anchor, so it is the same along a curve.
            _, _, ta = self._conditional(axb, ayb)
            sign = np.where(ta > 0.0, -1.0, 1.0)
            cdf = sign * ndtr(sign * t)
        out = np.empty((6, *xb.shape))
        # out[k, ...], not out[k]: a view even for 0-d points (out[k] is then a float).
        a0 = np.multiply(ny, cdf, out=out[0, ...])
        a1 = np.multiply(ny, m * cdf - s * pdf, out=out[1, ...])
        np.multiply(ny, (m * m + s * s) * cdf - s * (m + xb) * pdf, out=out[3, ...])
        np.multiply(yb, a0, out=out[2, ...])
        np.multiply(yb, a1, out=out[4, ...])
        np.multiply(yb, out[2, ...], out=out[5, ...])
        return out


@dataclass(frozen=True, init=False, eq=False)
class GaussianMixture(Density):
    """A weighted sum of Gaussians, ``phi = sum_j w_j N_j`` (weights need not sum to one).

    Parameters
    ----------
    weights
        ``(n,)`` positive finite weights.
    components
        ``n`` :class:`Gaussian` components.

    Raises
    ------
    ArgumentError
        If there are no components, the counts differ, a weight is not positive and finite,
        or a component is not a :class:`Gaussian`.

    Examples
    --------
    >>> g = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
    >>> mix = GaussianMixture([1.0, 2.0], (g, g))
    >>> bool(np.isclose(mix([[0.0, 0.0]])[0], 3 * g([[0.0, 0.0]])[0]))
    True
    """

    weights: NDArray[np.float64]
    components: tuple[Gaussian, ...]

    def __init__(self, weights: ArrayLike, components: tuple[Gaussian, ...]) -> None:
        w = _floats(weights, "mixture weights", copy=True)
        try:
            comps = tuple(components)
        except TypeError:
            raise ArgumentError(
                f"mixture components must be a sequence of Gaussians, got {components!r}"
            ) from None
        if w.ndim != 1 or len(w) == 0:
            raise ArgumentError(f"mixture weights must be a non-empty 1-D array, got {w.shape}")
        if len(comps) != len(w):
            raise ArgumentError(f"mixture has {len(w)} weights but {len(comps)} components")
        if not (np.isfinite(w).all() and (w > 0.0).all()):
            raise ArgumentError(f"mixture weights must be positive and finite, got {w.tolist()}")
        for j, c in enumerate(comps):
            if not isinstance(c, Gaussian):
                raise ArgumentError(
                    f"mixture component {j} must be a Gaussian, got {type(c).__name__}"
                )
        object.__setattr__(self, "weights", _readonly(w))
        object.__setattr__(self, "components", comps)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GaussianMixture):
            return NotImplemented
        return bool(
            np.array_equal(self.weights, other.weights) and self.components == other.components
        )

    def __hash__(self) -> int:
        return hash((GaussianMixture, self.weights.tobytes(), self.components))

    def __reduce__(
        self,
    ) -> tuple[type[GaussianMixture], tuple[NDArray[np.float64], tuple[Gaussian, ...]]]:
        return (GaussianMixture, (self.weights, self.components))

    def __repr__(self) -> str:
        return f"GaussianMixture(weights={self.weights.tolist()}, components={self.components!r})"

    @property
    def length_scale(self) -> float:
        """The smallest length scale of the components."""
        return min(c.length_scale for c in self.components)

    def _evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.zeros(len(points))
        for w, c in zip(self.weights, self.components, strict=True):
            out += w * c._evaluate(points)
        return out

    def kernel_terms(self) -> NDArray[np.float64]:
        """The components, each with its weight (see :meth:`Density.kernel_terms`)."""
        terms = np.concatenate([c.kernel_terms() for c in self.components])
        terms[:, 0] = self.weights
        return terms

    def x_primitives(
        self, x: ArrayLike, y: ArrayLike, *, anchor: Anchor | None = None
    ) -> NDArray[np.float64]:
        """The weighted sum of the components' x-primitives (each picks its own branch)."""
        out: NDArray[np.float64] | None = None
        for w, c in zip(self.weights, self.components, strict=True):
            f = w * c.x_primitives(x, y, anchor=anchor)
            out = f if out is None else out + f
        if out is None:  # unreachable: a mixture has at least one component
            raise ArgumentError("mixture has no components")
        return out


@dataclass(frozen=True)
class Uniform(Density):
    """The constant density ``phi = value``.

    Raises
    ------
    ArgumentError
        If ``value`` is not a positive finite number.

    Examples
    --------
    >>> Uniform(2.0)([[0.0, 0.0], [1.0, 1.0]]).tolist()
    [2.0, 2.0]
    >>> Uniform().x_primitives(2.0, 3.0).tolist()  # [x, x²/2, x y, x³/3, x² y/2, x y²]
    [2.0, 2.0, 6.0, 2.6666666666666665, 6.0, 18.0]
    """

    value: float = 1.0

    def __post_init__(self) -> None:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise ArgumentError(f"uniform density value must be a number, got {v!r}")
        if not (math.isfinite(v) and v > 0):
            raise ArgumentError(f"uniform density value must be positive and finite, got {v!r}")
        object.__setattr__(self, "value", float(v))

    @property
    def length_scale(self) -> float:
        """``inf``: the density does not vary."""
        return math.inf

    def _evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full(len(points), self.value)

    def x_primitives(
        self, x: ArrayLike, y: ArrayLike, *, anchor: Anchor | None = None
    ) -> NDArray[np.float64]:
        """``value * [x, x²/2, x y, x³/3, x² y/2, x y²]``, measured from ``x = ax`` if anchored.

        Integrating from the anchor's ``x`` rather than from ``0`` keeps the terms of the
        boundary integral of the size of the cell, not of its distance from the origin.
        """
        xb, yb, axb, _ = _broadcast(x, y, anchor)
        d = xb - axb
        d1 = d * (xb + axb) * 0.5  # (x² - ax²) / 2
        d2 = d * (xb * xb + xb * axb + axb * axb) * (1.0 / 3.0)  # (x³ - ax³) / 3
        return self.value * np.stack([d, d1, d * yb, d2, d1 * yb, d * yb * yb])


@dataclass(frozen=True)
class CallableDensity(Density):
    """Any vectorised callable ``(m, 2) -> (m,)`` as a density (integrated on triangles).

    Its moments over a polygon come from the adaptive triangle quadrature of
    :mod:`terracover.partition.adaptive`: triangles are refined until each polygon's estimated
    error is at most ``tolerance`` relative to its mass (and to mass times size for the
    moments), so smooth functions cost a few rules per triangle and only rough ones more.
    ``tolerance = 0`` asks for the fixed rule instead (``max_edge`` and ``triangle_order`` of
    :func:`~terracover.partition.quadrature.polygon_moments`).

    Parameters
    ----------
    func
        Maps an ``(m, 2)`` float array to ``m`` finite values ``>= 0``.
    name
        Named in error messages.
    length_scale
        Optional length (m) on which ``func`` varies; ``inf`` (unknown) by default. If finite,
        no triangle longer than it is accepted, so features of that size are seen.
    tolerance
        Relative accuracy of the adaptive quadrature (0: the fixed rule).

    Raises
    ------
    ArgumentError
        At construction if ``func`` is not callable, ``name`` is empty or ``length_scale`` is
        not positive; when called, if ``func`` returns the wrong shape or a value that is
        negative or not finite.

    Examples
    --------
    >>> ring = CallableDensity(lambda q: np.hypot(q[:, 0], q[:, 1]), name="ring")
    >>> ring([[3.0, 4.0]]).tolist()
    [5.0]
    >>> ring.x_primitives([0.0], [0.0]) is None
    True
    """

    func: Callable[[NDArray[np.float64]], Any]
    name: str = "callable"
    length_scale: float = math.inf
    tolerance: float = setting(
        1e-9,
        "Relative accuracy asked of the adaptive quadrature of a callable density: each "
        "cell's estimated error at most this times its mass (its moments: times its mass and "
        "size); 0: the fixed rule of max_edge and triangle_order instead.",
        minimum=0.0,
        maximum=0.1,
    )

    def __post_init__(self) -> None:
        if not callable(self.func):
            raise ArgumentError(f"density {self.name!r}: func must be callable, got {self.func!r}")
        if not isinstance(self.name, str) or not self.name.strip():
            raise ArgumentError(f"a callable density needs a non-empty name, got {self.name!r}")
        ls = self.length_scale
        if isinstance(ls, bool) or not isinstance(ls, int | float) or not ls > 0:
            raise ArgumentError(
                f"density {self.name!r}: length_scale must be positive (inf allowed), got {ls!r}"
            )
        object.__setattr__(self, "length_scale", float(ls))
        validate(self)

    def quadrature_tolerance(self) -> float | None:
        """``tolerance``, or ``None`` (the fixed rule) if it is 0."""
        return self.tolerance if self.tolerance > 0.0 else None

    def _evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        raw = self.func(points)
        try:
            out = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(
                f"density {self.name!r} returned {type(raw).__name__}, not numbers: {exc}"
            ) from exc
        if out.shape != (len(points),):
            raise ArgumentError(
                f"density {self.name!r} returned shape {out.shape} for {len(points)} points; "
                f"expected ({len(points)},)"
            )
        bad = ~(np.isfinite(out) & (out >= 0.0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ArgumentError(
                f"density {self.name!r} must be finite and >= 0, got {out[i]!r} at "
                f"point {points[i].tolist()}"
            )
        return out
