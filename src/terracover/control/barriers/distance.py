"""Barriers synthesised from a region's geometry, for terrain given as maps (paper, Assumption 1).

The paper writes each accessible domain as an intersection of smooth superlevel sets and notes
that any domain can be under-approximated by such functions. For a domain given as a polygon
(GeoJSON, a classified image, or a union of regions with no smooth description), this module
builds one continuously differentiable ``h`` with ``{h >= 0}`` inside the true domain:

1. the signed distance to the domain's boundary (positive inside) on a grid of ``spacing``,
   computed from a densely resampled boundary with a KD-tree and clamped to ``band``;
2. smoothed by a Gaussian of standard deviation ``smoothing`` -- it must be at least about
   ``2 v_max dt`` so that one step cannot jump over the rounded corners (a prototype let robots
   out by ~2 mm in an acute corner with less) -- and interpolated by a bicubic spline (C2);
3. minus a safety ``margin`` that the builder computes: on a check grid finer than the
   interpolation grid, every point outside the true domain must have ``h < 0``; the margin is
   the largest smoothed value found outside, plus the spline's gradient times half the check
   spacing (so that no point between check points can have ``h >= 0`` either).

The report gives the margin, the area given up and how deep the deepest point of the true
domain left outside ``{h >= 0}`` lies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from numbers import Integral, Real

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy import ndimage
from scipy.interpolate import RectBivariateSpline
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from terracover.control.barriers.base import Barrier, points_array
from terracover.errors import ArgumentError, TerrainError
from terracover.world.arena import Arena
from terracover.world.world import World

__all__ = ["DistanceBarrier", "SynthesisReport", "domain_barrier", "synthesise_barrier"]


@dataclass(frozen=True)
class SynthesisReport:
    """How a synthesised barrier relates to the true domain.

    Attributes
    ----------
    margin : float
        Subtracted from the smoothed distance (m).
    area : float
        Area of the true domain (m^2).
    area_lost : float
        Area of the true domain where ``h < 0`` (estimated on the check grid, m^2).
    deepest_lost : float
        Largest distance (m) from the true boundary of a point of the domain with ``h < 0``.
    worst_outside : float
        Largest ``h`` found at a check point outside the true domain (< 0: none has ``h >= 0``).
    spacing, smoothing, check_spacing : float
    """

    margin: float
    area: float
    area_lost: float
    deepest_lost: float
    worst_outside: float
    spacing: float
    smoothing: float
    check_spacing: float


class DistanceBarrier(Barrier):
    """``h(p) = S(p) - margin`` with ``S`` the smoothed signed distance's bicubic spline.

    ``bend`` is the largest negative curvature ``-lambda_min(Hess S)`` found near the boundary
    at synthesis; the step-size-aware rows use it as a constant (the filter still checks ``h``
    after each step, as for every barrier that is not quadratic).
    """

    def __init__(self, spline: _XY, margin: float, name: str, bend: float) -> None:
        self.spline = spline
        self.margin = margin
        self.name = name
        self.bend = bend

    @property
    def exact_curvature(self) -> bool:
        return False

    def value(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        p = points_array(points)
        return np.asarray(self.spline.ev(p[:, 0], p[:, 1])) - self.margin

    def gradient(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        p = points_array(points)
        x, y = p[:, 0], p[:, 1]
        return np.column_stack([self.spline.ev(x, y, dx=1), self.spline.ev(x, y, dy=1)])

    def curvature(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.full(len(points_array(points)), self.bend)


def _bend(spline: _XY, x: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Largest ``-lambda_min`` of the spline's Hessian at the given points (0 if convex)."""
    hxx = spline.ev(x, y, dx=2)
    hyy = spline.ev(x, y, dy=2)
    hxy = spline.ev(x, y, dx=1, dy=1)
    lam_min = 0.5 * (hxx + hyy) - np.sqrt(0.25 * (hxx - hyy) ** 2 + hxy**2)
    return float(np.maximum(0.0, -lam_min).max(initial=0.0))


def _signed_distance(
    geometry: BaseGeometry,
    points: NDArray[np.float64],
    step: float,
    band: float,
) -> NDArray[np.float64]:
    """Signed distance (positive inside) at ``(m, 2)`` points, clamped to ``[-band, band]``.

    The boundary is resampled every ``step`` metres; the nearest sample is at most ``step / 2``
    farther than the true boundary, an error the margin absorbs (it is measured, not assumed).
    """
    samples = shapely.get_coordinates(shapely.segmentize(geometry.boundary, step))
    dist, _ = cKDTree(samples).query(points, distance_upper_bound=band)
    dist = np.minimum(dist, band)
    inside = shapely.contains_xy(geometry, points[:, 0], points[:, 1])
    return np.where(inside, dist, -dist)


def _grid_points(xs: NDArray[np.float64], ys: NDArray[np.float64]) -> NDArray[np.float64]:
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def synthesise_barrier(
    geometry: BaseGeometry,
    arena: Arena,
    *,
    smoothing: float,
    spacing: float = 0.005,
    check_spacing: float = 0.001,
    band: float = 0.25,
    name: str = "synthesised",
) -> tuple[DistanceBarrier, SynthesisReport]:
    """Build a C2 barrier with ``{h >= 0}`` inside ``geometry``; see the module docstring.

    Raises
    ------
    TerrainError
        The domain is too thin for the smoothing: nothing of it is left with ``h >= 0``.
    ArgumentError
        ``geometry`` not a non-empty shapely polygon, ``arena`` not an :class:`Arena`, or a
        length that is not a finite number (``spacing``, ``check_spacing`` and ``band`` > 0,
        ``smoothing`` >= 0).
    """
    lengths = {"spacing": spacing, "check_spacing": check_spacing, "band": band}
    if not all(
        not isinstance(v, bool) and isinstance(v, Real) and 0 < v < math.inf
        for v in lengths.values()
    ) or not (
        not isinstance(smoothing, bool)
        and isinstance(smoothing, Real)
        and 0 <= smoothing < math.inf
    ):
        raise ArgumentError(
            "spacing, check_spacing and band must be > 0, smoothing >= 0 (finite numbers); got "
            + ", ".join(f"{k} {v!r}" for k, v in {**lengths, "smoothing": smoothing}.items())
        )
    if not isinstance(geometry, BaseGeometry) or geometry.is_empty or geometry.area <= 0:
        raise ArgumentError(f"geometry must be a shapely polygon with area, got {geometry!r}")
    if not isinstance(arena, Arena):
        raise ArgumentError(f"arena must be an Arena, got {arena!r}")
    step = min(check_spacing, spacing) / 2
    pad = 4 * spacing + 3 * smoothing
    xs = np.arange(arena.xmin - pad, arena.xmax + pad + spacing / 2, spacing)
    ys = np.arange(arena.ymin - pad, arena.ymax + pad + spacing / 2, spacing)
    sdf = _signed_distance(geometry, _grid_points(xs, ys), step, band).reshape(len(ys), len(xs))
    smooth = ndimage.gaussian_filter(sdf, smoothing / spacing, mode="nearest")
    spline = _XY(RectBivariateSpline(ys, xs, smooth, kx=3, ky=3, s=0))

    # Smoothing a 1-Lipschitz function by a 2-D Gaussian moves it by at most sigma*sqrt(pi/2)
    # (the mean radius), so only check points near the boundary can change sign: check those.
    near = 1.26 * smoothing + 3 * spacing + 2 * check_spacing
    cx = np.arange(arena.xmin + check_spacing / 2, arena.xmax, check_spacing)
    cy = np.arange(arena.ymin + check_spacing / 2, arena.ymax, check_spacing)
    # The nearest coarse-grid value is within half a diagonal (<= spacing) of the true one.
    ix = np.clip(np.rint((cx - xs[0]) / spacing).astype(np.intp), 0, len(xs) - 1)
    iy = np.clip(np.rint((cy - ys[0]) / spacing).astype(np.intp), 0, len(ys) - 1)
    CX, CY = np.meshgrid(cx, cy)
    rough = sdf[iy[:, None], ix[None, :]].ravel()
    band_pts = np.abs(rough) <= near + spacing
    pts = np.column_stack([CX.ravel()[band_pts], CY.ravel()[band_pts]])
    true = _signed_distance(geometry, pts, step, band)
    value = spline.ev(pts[:, 0], pts[:, 1])
    slope = float(
        np.hypot(spline.ev(pts[:, 0], pts[:, 1], dx=1), spline.ev(pts[:, 0], pts[:, 1], dy=1)).max(
            initial=1.0
        )
    )
    outside = true < 0
    outside_max = float(value[outside].max()) if outside.any() else -np.inf
    # Between check points h can exceed the checked values by at most slope * half a diagonal.
    margin = max(0.0, outside_max) + slope * check_spacing * np.sqrt(0.5)
    lost = (true > 0) & (value - margin < 0)
    kept_far = int(np.count_nonzero(rough > near + spacing))
    if kept_far == 0 and not np.any((true > 0) & ~lost):
        raise TerrainError(
            f"{name}: no part of the domain is left inside the synthesised barrier "
            f"(smoothing {smoothing:g} m, margin {margin:.3g} m); the domain is too thin"
        )
    report = SynthesisReport(
        margin=float(margin),
        area=float(geometry.area),
        area_lost=float(np.count_nonzero(lost) * check_spacing**2),
        deepest_lost=float(true[lost].max()) if lost.any() else 0.0,
        worst_outside=float(outside_max - margin),
        spacing=spacing,
        smoothing=smoothing,
        check_spacing=check_spacing,
    )
    # The curvature only matters where h is small: on the check points of the band.
    near_zero = np.abs(value - margin) <= near
    bend = _bend(spline, pts[near_zero, 0], pts[near_zero, 1])
    return DistanceBarrier(spline, float(margin), f"synthesised: {name}", bend), report


class _XY:
    """A (y, x)-indexed spline called as ``ev(x, y, dx, dy)``."""

    def __init__(self, spline: RectBivariateSpline) -> None:
        self._s = spline

    def ev(
        self, x: NDArray[np.float64], y: NDArray[np.float64], dx: int = 0, dy: int = 0
    ) -> NDArray[np.float64]:
        return np.asarray(self._s.ev(y, x, dx=dy, dy=dx))


def domain_barrier(
    world: World,
    domain: int,
    smoothing: float,
    spacing: float = 0.005,
    check_spacing: float = 0.001,
    erode: float = 0.0,
) -> tuple[DistanceBarrier, SynthesisReport]:
    """The synthesised barrier of one accessible domain of ``world`` (cached: ~1 s to build).

    With ``erode > 0`` the barrier is for the domain shrunk by that distance (m): its zero set
    keeps the steered point at least ``erode`` inside the true domain.

    Raises
    ------
    TerrainError
        The domain vanishes when eroded, or is too thin for the smoothing.
    ArgumentError
        ``world`` not a :class:`World`, ``domain`` not the index of one of its domains, or a
        length out of range (see :func:`synthesise_barrier`; ``erode`` >= 0).
    """
    if not isinstance(world, World):
        raise ArgumentError(f"world must be a World, got {type(world).__name__}")
    if isinstance(domain, bool) or not isinstance(domain, Integral):
        raise ArgumentError(f"domain must be an index into world.domains, got {domain!r}")
    if not 0 <= domain < len(world.domains):
        raise ArgumentError(f"domain {domain} is not one of the {len(world.domains)} domains")
    if isinstance(erode, bool) or not isinstance(erode, Real) or not 0 <= erode < math.inf:
        raise ArgumentError(f"erode must be a finite number >= 0, got {erode!r}")
    for name, value in (("smoothing", smoothing), ("spacing", spacing), ("check", check_spacing)):
        if not isinstance(value, Real) or isinstance(value, bool):  # unhashable ones too
            raise ArgumentError(f"{name} must be a number, got {value!r}")
    return _domain_barrier(world, int(domain), smoothing, spacing, check_spacing, erode)


@lru_cache(maxsize=64)
def _domain_barrier(
    world: World,
    domain: int,
    smoothing: float,
    spacing: float,
    check_spacing: float,
    erode: float,
) -> tuple[DistanceBarrier, SynthesisReport]:
    d = world.domains[domain]
    geometry = d.geometry if erode == 0 else shapely.buffer(d.geometry, -erode)
    if geometry.is_empty:
        raise TerrainError(
            f"accessible domain {d.name!r} of {d.species!r} vanishes when shrunk by the "
            f"robots' margin of {erode:g} m"
        )
    return synthesise_barrier(
        geometry,
        world.arena,
        smoothing=smoothing,
        spacing=spacing,
        check_spacing=check_spacing,
        name=f"{d.species} in {d.name}",
    )
