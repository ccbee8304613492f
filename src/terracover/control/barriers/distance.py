"""Barriers synthesised from a region's geometry, for terrain given as maps (paper, Assumption 1).

The paper writes each accessible domain as an intersection of smooth superlevel sets and notes
that any domain can be under-approximated by such functions. For a domain given as a polygon
(GeoJSON, a classified image, or a union of regions with no smooth description), this module
builds one continuously differentiable ``h`` with ``{h >= 0}`` inside the true domain:

1. the signed distance to the domain's boundary (positive inside) on nodes of ``spacing``,
   computed from a densely resampled boundary with a KD-tree and clamped to ``band``;
2. smoothed by a Gaussian of standard deviation ``smoothing`` -- it must be at least about
   ``2 v_max dt`` so that one step cannot jump over the rounded corners (a prototype let robots
   out by ~2 mm in an acute corner with less) -- and represented by a bicubic B-spline (C2;
   :mod:`terracover.control.barriers.tiles`);
3. minus a safety ``margin`` that the builder computes: on a check grid finer than the
   nodes, every point outside the true domain must have ``h < 0``; the margin is the largest
   smoothed value found outside, plus the spline's gradient times half the check spacing's
   diagonal (so that no point between check points can have ``h >= 0`` either).

Only the tiles within ``band`` (plus the Gaussian's reach) of the boundary are computed and
stored; elsewhere the smoothed, clamped distance is exactly ``+band`` or ``-band``. Every
length has a scale-free default: ``spacing`` is the arena's longer side / 640 (the Robotarium's
5 mm on its 3.2 m arena), ``check_spacing`` a fifth of it and ``band`` 50 times it. Before
anything is allocated, the memory the synthesis needs is bounded from the boundary's length and
refused (:class:`~terracover.errors.TerrainError`, naming ``filter.barrier_spacing`` and
``filter.memory_budget``) when over the budget.

The report gives the margin, the area given up and how deep the deepest point of the true
domain left outside ``{h >= 0}`` lies."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from numbers import Integral, Real

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from terracover.control.barriers.base import Barrier, points_array
from terracover.control.barriers.tiles import TILE, TiledField, coefficients
from terracover.errors import ArgumentError, TerrainError
from terracover.world.arena import Arena
from terracover.world.world import World

__all__ = [
    "DistanceBarrier",
    "SynthesisReport",
    "default_spacing",
    "domain_barrier",
    "synthesise_barrier",
]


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
    """``h(p) = S(p) - margin`` with ``S`` the smoothed signed distance's tiled bicubic spline.

    ``bend`` is the largest negative curvature ``-lambda_min(Hess S)`` found near the boundary
    at synthesis; the step-size-aware rows use it as a constant (the filter still checks ``h``
    after each step, as for every barrier that is not quadratic).
    """

    def __init__(self, spline: TiledField, margin: float, name: str, bend: float) -> None:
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


def _bend(spline: TiledField, x: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Largest ``-lambda_min`` of the spline's Hessian at the given points (0 if convex)."""
    hxx = spline.ev(x, y, dx=2)
    hyy = spline.ev(x, y, dy=2)
    hxy = spline.ev(x, y, dx=1, dy=1)
    lam_min = 0.5 * (hxx + hyy) - np.sqrt(0.25 * (hxx - hyy) ** 2 + hxy**2)
    return float(np.maximum(0.0, -lam_min).max(initial=0.0))


#: The default node spacing as a fraction of the arena's longer side: 5 mm on the Robotarium's
#: 3.2 m arena. The check grid is a fifth of the spacing, the band 50 times it (1 mm, 0.25 m).
SPACING_RATIO = 1.0 / 640.0
CHECK_RATIO = 0.2
BAND_RATIO = 50.0
#: Bytes per boundary sample (coordinates and KD-tree), per node computed in a tile (points,
#: distances, indices, smoothed values) and per check point kept in the band: generous counts
#: of the arrays below (on ``field-lake`` the bound is 156 MB, the measured peak rise 94 MB).
_PER_SAMPLE, _PER_NODE, _PER_CHECK = 64, 96, 96


def default_spacing(arena: Arena) -> float:
    """The node spacing of a synthesised barrier when none is set: the longer side / 640.

    >>> round(default_spacing(Arena()), 12)
    0.005
    """
    return max(arena.xmax - arena.xmin, arena.ymax - arena.ymin) * SPACING_RATIO


def _buffer_area(length: float, parts: int, r: float) -> float:
    """An upper bound of the area within ``r`` of ``parts`` curves of total ``length``."""
    return 2.0 * length * r + math.pi * r * r * parts


def _require(need: float, budget_mb: float, name: str, spacing: float) -> None:
    if need > budget_mb * 1e6:
        raise TerrainError(
            f"{name}: a synthesised barrier at {spacing:.3g} m spacing would need about "
            f"{need / 1e6:,.0f} MB, over the memory budget of {budget_mb:g} MB; set a coarser "
            "filter.barrier_spacing (or a larger filter.memory_budget)"
        )


def synthesise_barrier(
    geometry: BaseGeometry,
    arena: Arena,
    *,
    smoothing: float,
    spacing: float | None = None,
    check_spacing: float | None = None,
    band: float | None = None,
    memory_budget: float | None = None,
    name: str = "synthesised",
) -> tuple[DistanceBarrier, SynthesisReport]:
    """Build a C2 barrier with ``{h >= 0}`` inside ``geometry``; see the module docstring.

    ``spacing``, ``check_spacing`` and ``band`` default to the scale-free lengths of the module
    docstring; ``memory_budget`` (MB) to ``FilterConfig().memory_budget``.

    Raises
    ------
    TerrainError
        The domain is too thin for the smoothing: nothing of it is left with ``h >= 0``; or the
        synthesis would need more memory than ``memory_budget``.
    ArgumentError
        ``geometry`` not a non-empty shapely polygon, ``arena`` not an :class:`Arena`, or a
        length that is not a finite number (``spacing``, ``check_spacing``, ``band`` and
        ``memory_budget`` > 0, ``smoothing`` >= 0).

    Examples
    --------
    >>> barrier, report = synthesise_barrier(shapely.box(-1, -0.5, 1, 0.5), Arena(), smoothing=0.02)
    >>> barrier.value(np.array([[0.0, 0.0], [1.01, 0.0]])) > 0
    array([ True, False])
    >>> round(report.spacing, 9), bool(report.worst_outside < 0)
    (0.005, True)
    """
    if not isinstance(arena, Arena):
        raise ArgumentError(f"arena must be an Arena, got {arena!r}")
    if memory_budget is None:
        from terracover.control.filter import FilterConfig

        memory_budget = FilterConfig().memory_budget
    s = default_spacing(arena) if spacing is None else spacing
    lengths = {
        "spacing": s,
        "check_spacing": CHECK_RATIO * s if check_spacing is None else check_spacing,
        "band": BAND_RATIO * s if band is None else band,
        "memory_budget": memory_budget,
    }
    if not all(
        not isinstance(v, bool) and isinstance(v, Real) and 0 < v < math.inf
        for v in lengths.values()
    ) or not (
        not isinstance(smoothing, bool)
        and isinstance(smoothing, Real)
        and 0 <= smoothing < math.inf
    ):
        raise ArgumentError(
            "spacing, check_spacing, band and memory_budget must be > 0, smoothing >= 0 "
            "(finite numbers); got "
            + ", ".join(f"{k} {v!r}" for k, v in {**lengths, "smoothing": smoothing}.items())
        )
    if not isinstance(geometry, BaseGeometry) or geometry.is_empty or geometry.area <= 0:
        raise ArgumentError(f"geometry must be a shapely polygon with area, got {geometry!r}")
    cs, band_ = float(lengths["check_spacing"]), float(lengths["band"])
    s, smoothing = float(s), float(smoothing)
    plan = _Plan(geometry, arena, s, cs, band_, smoothing)
    _require(plan.estimate(), float(memory_budget), name, s)
    return plan.run(name)


class _Plan:
    """The tiles, check grid and boundary samples of one synthesis, sized before any is made."""

    def __init__(
        self,
        geometry: BaseGeometry,
        arena: Arena,
        s: float,
        cs: float,
        band: float,
        smoothing: float,
    ) -> None:
        self.geometry, self.arena = geometry, arena
        self.s, self.cs, self.band, self.smoothing = s, cs, band, smoothing
        self.step = min(cs, s) / 2
        pad = 4 * s + 3 * smoothing
        self.x0, self.y0 = arena.xmin - pad, arena.ymin - pad
        span = TILE * s
        self.ntx = max(1, math.ceil((arena.xmax - arena.xmin + 2 * pad) / span))
        self.nty = max(1, math.ceil((arena.ymax - arena.ymin + 2 * pad) / span))
        #: The Gaussian's radius in nodes (as scipy truncates it, at 4 sigma).
        self.radius = int(4.0 * smoothing / s + 0.5)
        # Only check points near the boundary can change sign (see run): those within
        # ``near`` of it, found by the nearest node's distance.
        self.near = 1.26 * smoothing + 3 * s + 2 * cs
        boundary = geometry.boundary
        self.length = float(boundary.length)
        self.parts = max(1, int(shapely.get_num_geometries(boundary)))

    def estimate(self) -> float:
        """Bytes the synthesis would hold at once (upper bound), from the boundary's length."""
        span = TILE * self.s
        reach = self.band + (self.radius + 3) * self.s + math.sqrt(2.0) * span
        tiles = min(
            float(self.ntx) * self.nty, _buffer_area(self.length, self.parts, reach) / span**2
        )
        side = TILE + 5 + 2 * self.radius
        checks = _buffer_area(self.length, self.parts, self.near + 2 * self.s) / self.cs**2
        per_tile_checks = (span / self.cs + 1) ** 2
        return (
            float(self.ntx) * self.nty * 200  # slot table and the tiles' boxes
            + (tiles + 2) * (TILE + 3) ** 2 * 8
            + (self.length / self.step + 4 * self.parts) * _PER_SAMPLE
            + float(side) ** 2 * _PER_NODE
            + (min(checks, tiles * per_tile_checks) + per_tile_checks) * _PER_CHECK
        )

    def _signed(self, tree: cKDTree, points: NDArray[np.float64]) -> NDArray[np.float64]:
        dist, _ = tree.query(points, distance_upper_bound=self.band)
        dist = np.minimum(dist, self.band)
        inside = shapely.contains_xy(self.geometry, points[:, 0], points[:, 1])
        return np.where(inside, dist, -dist)

    def _tile_nodes(self, tx: int, ty: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The x and y of nodes ``-2 - radius .. TILE + 2 + radius`` of a tile."""
        k = np.arange(-2 - self.radius, TILE + 3 + self.radius, dtype=np.float64)
        return self.x0 + self.s * (tx * TILE + k), self.y0 + self.s * (ty * TILE + k)

    def _active(self) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Tiles whose nodes come within ``band`` of the boundary, and the others' sign."""
        span, s = TILE * self.s, self.s
        tx, ty = np.meshgrid(np.arange(self.ntx), np.arange(self.nty))
        lo_x, lo_y = self.x0 + span * tx, self.y0 + span * ty
        grow = (self.radius + 2) * s
        boxes = shapely.box(lo_x - grow, lo_y - grow, lo_x + span + grow, lo_y + span + grow)
        boundary = self.geometry.boundary
        shapely.prepare(boundary)
        active = shapely.dwithin(boundary, boxes, self.band)
        inside = shapely.contains_xy(self.geometry, lo_x + span / 2, lo_y + span / 2)
        return np.asarray(active, dtype=bool), np.asarray(inside, dtype=bool)

    def _checks(self, tx: int, ty: int) -> NDArray[np.float64]:
        """The arena's check points whose cell lies in tile ``(tx, ty)``."""
        a, cs, span = self.arena, self.cs, TILE * self.s

        def axis(lo: float, hi: float, start: float, end: float) -> NDArray[np.float64]:
            n = max(0, math.ceil((hi - lo - cs / 2) / cs))
            k0 = min(n, max(0, math.ceil((start - lo - cs / 2) / cs)))
            k1 = min(n, max(0, math.ceil((end - lo - cs / 2) / cs)))
            return lo + cs / 2 + cs * np.arange(k0, k1, dtype=np.float64)

        x_lo, y_lo = self.x0 + span * tx, self.y0 + span * ty
        cx = axis(a.xmin, a.xmax, x_lo, x_lo + span)
        cy = axis(a.ymin, a.ymax, y_lo, y_lo + span)
        CX, CY = np.meshgrid(cx, cy)
        return np.column_stack([CX.ravel(), CY.ravel()])

    def run(self, name: str) -> tuple[DistanceBarrier, SynthesisReport]:
        s, band, smoothing = self.s, self.band, self.smoothing
        samples = shapely.get_coordinates(shapely.segmentize(self.geometry.boundary, self.step))
        tree = cKDTree(samples)
        active, inside = self._active()
        slots = np.where(inside, 1, 0).astype(np.int32)
        stored = np.empty((int(active.sum()) + 2, TILE + 3, TILE + 3))
        stored[0], stored[1] = -band, band
        r = self.radius
        rough_tiles: dict[tuple[int, int], NDArray[np.float64]] = {}
        for k, (ty, tx) in enumerate(zip(*np.nonzero(active), strict=True)):
            xs, ys = self._tile_nodes(int(tx), int(ty))
            X, Y = np.meshgrid(xs, ys)
            sdf = self._signed(tree, np.column_stack([X.ravel(), Y.ravel()]))
            sdf = sdf.reshape(len(ys), len(xs))
            smooth = ndimage.gaussian_filter(sdf, smoothing / s, mode="nearest", radius=r)
            inner = smooth[r : len(ys) - r, r : len(xs) - r]
            stored[k + 2] = coefficients(inner)
            slots[ty, tx] = k + 2
            rough_tiles[int(tx), int(ty)] = sdf
        field = TiledField(self.x0, self.y0, s, slots, stored)

        # Smoothing a 1-Lipschitz function by a 2-D Gaussian moves it by at most sigma*sqrt(pi/2)
        # (the mean radius), so only check points near the boundary can change sign: check
        # those, in the active tiles (the others are >= band from the boundary).
        pts_l, true_l = [], []
        kept_far = int(np.count_nonzero(inside & ~active))
        for (tx, ty), sdf in rough_tiles.items():
            pts = self._checks(tx, ty)
            if not len(pts):
                continue
            # The nearest node's value is within half a diagonal (<= spacing) of the true one.
            first = np.array([tx, ty]) * TILE - 2 - r
            idx = np.rint((pts - [self.x0, self.y0]) / s).astype(np.intp) - first
            rough = sdf[idx[:, 1], idx[:, 0]]
            kept_far += int(np.count_nonzero(rough > self.near + s))
            keep = np.abs(rough) <= self.near + s
            pts_l.append(pts[keep])
            true_l.append(self._signed(tree, pts[keep]))
        pts = np.concatenate(pts_l) if pts_l else np.empty((0, 2))
        true = np.concatenate(true_l) if true_l else np.empty(0)
        return self._finish(field, pts, true, kept_far, name)

    def _finish(
        self,
        field: TiledField,
        pts: NDArray[np.float64],
        true: NDArray[np.float64],
        kept_far: int,
        name: str,
    ) -> tuple[DistanceBarrier, SynthesisReport]:
        cs, smoothing = self.cs, self.smoothing
        value = field.ev(pts[:, 0], pts[:, 1])
        slope = float(
            np.hypot(
                field.ev(pts[:, 0], pts[:, 1], dx=1), field.ev(pts[:, 0], pts[:, 1], dy=1)
            ).max(initial=1.0)
        )
        outside = true < 0
        outside_max = float(value[outside].max()) if outside.any() else -np.inf
        # Between check points h can exceed the checked values by at most slope * half a diagonal.
        margin = max(0.0, outside_max) + slope * cs * np.sqrt(0.5)
        lost = (true > 0) & (value - margin < 0)
        if kept_far == 0 and not np.any((true > 0) & ~lost):
            raise TerrainError(
                f"{name}: no part of the domain is left inside the synthesised barrier "
                f"(spacing {self.s:.3g} m, smoothing {smoothing:.3g} m, margin {margin:.3g} m); "
                "the domain is too thin: set a finer filter.barrier_spacing (and smoothing)"
            )
        report = SynthesisReport(
            margin=float(margin),
            area=float(self.geometry.area),
            area_lost=float(np.count_nonzero(lost) * cs**2),
            deepest_lost=float(true[lost].max()) if lost.any() else 0.0,
            worst_outside=float(outside_max - margin),
            spacing=self.s,
            smoothing=smoothing,
            check_spacing=cs,
        )
        # The curvature only matters where h is small: on the check points of the band.
        near_zero = np.abs(value - margin) <= self.near
        bend = _bend(field, pts[near_zero, 0], pts[near_zero, 1])
        return DistanceBarrier(field, float(margin), f"synthesised: {name}", bend), report


def domain_barrier(
    world: World,
    domain: int,
    smoothing: float,
    spacing: float | None = None,
    check_spacing: float | None = None,
    erode: float = 0.0,
    memory_budget: float | None = None,
) -> tuple[DistanceBarrier, SynthesisReport]:
    """The synthesised barrier of one accessible domain of ``world`` (cached: ~1 s to build).

    With ``erode > 0`` the barrier is for the domain shrunk by that distance (m): its zero set
    keeps the steered point at least ``erode`` inside the true domain. ``spacing``,
    ``check_spacing`` and ``memory_budget`` as for :func:`synthesise_barrier`.

    Raises
    ------
    TerrainError
        The domain vanishes when eroded, or is too thin for the smoothing, or its barrier
        would need more memory than the budget.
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
    named = {
        "smoothing": smoothing,
        "spacing": spacing,
        "check": check_spacing,
        "memory_budget": memory_budget,
    }
    for name, value in named.items():
        if value is None and name != "smoothing":
            continue
        if not isinstance(value, Real) or isinstance(value, bool):  # unhashable ones too
            raise ArgumentError(f"{name} must be a number, got {value!r}")
    return _domain_barrier(
        world, int(domain), smoothing, spacing, check_spacing, erode, memory_budget
    )


@lru_cache(maxsize=64)
def _domain_barrier(
    world: World,
    domain: int,
    smoothing: float,
    spacing: float | None,
    check_spacing: float | None,
    erode: float,
    memory_budget: float | None,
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
        memory_budget=memory_budget,
        name=f"{d.species} in {d.name}",
    )
