"""Turn inequalities ``g(x, y) >= 0`` into polygons inside the arena.

A region of the paper (one connected piece of a terrain, e.g. ``2*x**2 - y**2 - 1 >= 0`` and
``x < 0`` of experiment 2) is an intersection of superlevel sets. Each set's boundary ``g = 0`` is
traced once on a coarse grid (contourpy's marching squares), every vertex is projected onto the
true curve by Newton's method, and chords are split until their sagitta is below ``tolerance``:
the polyline is then within ``tolerance`` of the curve everywhere (up to the curvature varying
within a chord). The curves are noded with the arena's edges and ``shapely.polygonize`` gives
the faces; a face belongs to the set when ``g`` is non-negative at its representative point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Integral, Real
from typing import Protocol

import contourpy
import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError, TerrainError
from terracover.world.arena import Arena

__all__ = [
    "DEFAULT_RESOLUTION",
    "DEFAULT_TOLERANCE",
    "check_geometry_settings",
    "inequality_set",
    "intersection_set",
]

#: Largest distance (m) between a boundary polyline and the true curve.
DEFAULT_TOLERANCE = 2e-6
#: Grid cells along the arena's longer side used to find the curves' topology.
DEFAULT_RESOLUTION = 400

_MAX_REFINEMENTS = 40
_NEWTON_STEPS = 30
#: A boundary curve needing more vertices than this is refused (a singular expression).
MAX_CURVE_VERTICES = 200_000


class _Function(Protocol):
    def value(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...

    def gradient(self, points: NDArray[np.float64]) -> NDArray[np.float64]: ...


def _project(g: _Function, pts: NDArray[np.float64], max_move: float) -> NDArray[np.float64]:
    """Newton-project points onto ``g = 0``; a point whose iteration wanders off keeps its place.

    Wandering happens only near critical points of ``g`` (zero gradient), where the curve is not
    a smooth curve anyway; the grid vertex is then the best we have.
    """
    x = pts.copy()
    done = np.zeros(len(x), dtype=bool)
    for _ in range(_NEWTON_STEPS):
        todo = ~done
        if not todo.any():
            break
        v = g.value(x[todo])
        d = g.gradient(x[todo])
        n2 = np.einsum("ij,ij->i", d, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = (v / n2)[:, None] * d
        step[~np.isfinite(step).all(axis=1)] = 0.0
        x[todo] -= step
        idx = np.flatnonzero(todo)
        done[idx[np.linalg.norm(step, axis=1) < 1e-15]] = True
    bad = ~np.isfinite(x).all(axis=1) | (np.linalg.norm(x - pts, axis=1) > max_move)
    x[bad] = pts[bad]
    return x


def _refine(g: _Function, line: NDArray[np.float64], tol: float, h: float) -> NDArray[np.float64]:
    """Project a polyline onto ``g = 0`` and split chords until each sagitta is <= ``tol``."""
    line = _project(g, line, 2.0 * h)
    if len(line) > 3 and not shapely.is_simple(shapely.LineString(line)):
        _refuse_crossing(g, shapely.LineString(line))  # refuse before refining (fast)
    for _ in range(_MAX_REFINEMENTS):
        mid = 0.5 * (line[:-1] + line[1:])
        on_curve = _project(g, mid, h)
        # A chord shorter than the tolerance is within it of the curve whatever its sagitta
        # says; the sagitta of such chords is Newton noise near singular points of g.
        chord = np.linalg.norm(line[1:] - line[:-1], axis=1)
        split = (np.linalg.norm(on_curve - mid, axis=1) > tol) & (chord > tol)
        if not split.any():
            break
        if len(line) + int(split.sum()) > MAX_CURVE_VERTICES:
            k = int(np.flatnonzero(split)[0])
            raise TerrainError(
                f"the boundary curve of {_describe(g)} needs more than {MAX_CURVE_VERTICES} "
                f"vertices near ({line[k, 0]:.4g}, {line[k, 1]:.4g}); the expression is "
                "singular or oscillates there"
            )
        # Interleave the new midpoints after the vertices that start the split chords.
        out = np.empty((len(line) + int(split.sum()), 2))
        pos = np.arange(len(line)) + np.concatenate(([0], np.cumsum(split)))
        out[pos] = line
        out[pos[:-1][split] + 1] = on_curve[split]
        line = out
    return line


def _refuse_crossing(g: _Function, curve: shapely.LineString) -> None:
    """A traced level curve that crosses itself: ``g`` jumps or is singular somewhere on it."""
    pts = shapely.get_coordinates(curve)
    with np.errstate(all="ignore"):
        miss = np.abs(g.value(pts)) / np.maximum(np.linalg.norm(g.gradient(pts), axis=1), 1e-300)
    miss = np.where(np.isfinite(miss), miss, np.inf)
    k = int(np.argmax(miss))
    raise TerrainError(
        f"the boundary of {_describe(g)} crosses itself near ({pts[k, 0]:.4g}, {pts[k, 1]:.4g}): "
        "the expression is discontinuous or singular there (a division by zero?)"
    )


def _describe(g: _Function) -> str:
    text = getattr(g, "text", None)
    return repr(text) if isinstance(text, str) else "an inequality"


def check_geometry_settings(tolerance: object, resolution: object, arena: Arena) -> None:
    """Refuse a tolerance that is not a positive finite number smaller than the arena, or a
    resolution that is not an integer >= 4."""
    if (
        isinstance(tolerance, bool)
        or not isinstance(tolerance, Real)
        or not 0 < float(tolerance) < math.inf
    ):
        raise ArgumentError(f"geometry tolerance must be positive and finite, got {tolerance!r}")
    side = max(arena.width, arena.height)
    if float(tolerance) >= side:
        raise ArgumentError(
            f"geometry tolerance must be smaller than the arena's longer side ({side:g} m), "
            f"got {tolerance!r}"
        )
    if isinstance(resolution, bool) or not isinstance(resolution, Integral) or resolution < 4:
        raise ArgumentError(f"geometry resolution must be an integer >= 4, got {resolution!r}")


def _check_set_arguments(
    functions: Sequence[object], arena: object, tolerance: object, resolution: object
) -> None:
    for g in functions:
        if not (callable(getattr(g, "value", None)) and callable(getattr(g, "gradient", None))):
            raise ArgumentError(
                f"{g!r} has no value(points) and gradient(points); pass a parsed inequality "
                "(terracover.parse_inequality)"
            )
    if not isinstance(arena, Arena):
        raise ArgumentError(f"arena must be an Arena, got {arena!r}")
    check_geometry_settings(tolerance, resolution, arena)


def _grid(arena: Arena, resolution: int) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    # The grid overhangs the arena by two cells so that curves leave it cleanly; the faces are
    # cut back to the arena exactly by noding with its edges.
    h = max(arena.width, arena.height) / resolution
    xs = np.arange(arena.xmin - 2 * h, arena.xmax + 2.5 * h, h)
    ys = np.arange(arena.ymin - 2 * h, arena.ymax + 2.5 * h, h)
    return xs, ys, h


def inequality_set(
    g: _Function,
    arena: Arena,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    resolution: int = DEFAULT_RESOLUTION,
) -> BaseGeometry:
    """The part of the arena where ``g >= 0``, as a (multi)polygon; empty if there is none.

    Parameters
    ----------
    g : object with ``value(points)`` and ``gradient(points)``
        Typically a :class:`terracover.expr.Inequality`.
    arena : Arena
        The set is clipped to it.
    tolerance : float
        Largest distance (m) between the polygon's curved edges and the true curve.
    resolution : int
        Grid cells along the arena's longer side used to find the curves; features smaller than
        one cell (``max(width, height) / resolution``) may be missed.

    Raises
    ------
    TerrainError
        A boundary curve that crosses itself, needs too many vertices or cannot be traced.
    ArgumentError
        ``g`` without ``value`` and ``gradient``, ``arena`` not an :class:`Arena`, or a
        tolerance or resolution out of range.
    """
    _check_set_arguments([g], arena, tolerance, resolution)
    xs, ys, h = _grid(arena, resolution)
    X, Y = np.meshgrid(xs, ys)
    Z = g.value(np.column_stack([X.ravel(), Y.ravel()])).reshape(X.shape)
    box = arena.polygon
    if not np.any(Z < 0):
        return box
    if not np.any(Z >= 0):
        return shapely.Polygon()
    lines = contourpy.contour_generator(xs, ys, Z, line_type="Separate").lines(0.0)
    curves = []
    for line in lines:
        curve = shapely.LineString(_refine(g, np.asarray(line), tolerance, h))
        if not shapely.is_simple(curve):
            _refuse_crossing(g, curve)
        curves.append(curve)
    try:
        noded = shapely.unary_union([box.exterior, *curves])
        faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(noded)))
    except shapely.errors.GEOSException as exc:
        raise TerrainError(f"the boundary of {_describe(g)} could not be traced: {exc}") from None
    if len(faces) == 0:
        return shapely.Polygon()
    inside = shapely.within(shapely.point_on_surface(faces), box.buffer(tolerance))
    faces = faces[inside]
    probe = shapely.get_coordinates(shapely.point_on_surface(faces))
    keep = g.value(probe) >= 0.0
    return shapely.make_valid(shapely.unary_union(faces[keep]))


def intersection_set(
    functions: Sequence[_Function],
    arena: Arena,
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    resolution: int = DEFAULT_RESOLUTION,
) -> BaseGeometry:
    """The part of the arena where every ``g >= 0`` (an empty sequence gives the whole arena).

    Raises as :func:`inequality_set`.
    """
    if isinstance(functions, str) or not isinstance(functions, Sequence):
        raise ArgumentError(f"functions must be a sequence of inequalities, got {functions!r}")
    _check_set_arguments(functions, arena, tolerance, resolution)
    geom: BaseGeometry = arena.polygon
    for g in functions:
        geom = shapely.intersection(
            geom, inequality_set(g, arena, tolerance=tolerance, resolution=resolution)
        )
    return _polygonal(geom)


def _polygonal(geom: BaseGeometry) -> BaseGeometry:
    """Keep only the polygons of a geometry (intersections can leave stray lines and points)."""
    parts = shapely.get_parts(geom)
    polys = [p for p in parts if p.geom_type in ("Polygon", "MultiPolygon") and not p.is_empty]
    if not polys:
        return shapely.Polygon()
    return shapely.unary_union(polys)
