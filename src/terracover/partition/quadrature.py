"""Mass, first and second moments of a density over many polygons at once.

The coverage controller needs, for every cell ``V_i`` of a partition, ``∫ phi``, ``∫ q phi``
and ``∫ q q^T phi`` (the mass, the unnormalised centroid and the second moment). Two methods:

* **Green's theorem** when the density has closed-form x-primitives
  (:meth:`~terracover.world.density.Density.x_primitives`): ``∫_V w_k phi dA = ∮_{∂V} F_k dy``
  for ``w = [1, x, y, x x, x y, y y]``. Every ring's edges are split into sub-edges no longer than
  ``max_edge`` and integrated with ``order``-point Gauss-Legendre. Since ``F_k`` is smooth on the
  scale of :attr:`~terracover.world.density.Density.length_scale`, the default sub-edge
  (a fifth of it) with 4 points gives the moments to about rounding (see the Notes of
  :func:`polygon_moments`).
* **Triangles** otherwise: each polygon is cut into triangles (``shapely``'s constrained Delaunay
  triangulation, which respects holes). A density that asks for a tolerance
  (:meth:`~terracover.world.density.Density.quadrature_tolerance`, e.g. a
  :class:`~terracover.world.density.CallableDensity`) has them refined adaptively until the
  estimated error meets it (:mod:`terracover.partition.adaptive`). Otherwise triangles longer
  than ``max_edge`` are split uniformly, and each piece gets a collapsed (Duffy)
  ``triangle_order x triangle_order`` Gauss-Legendre rule, exact for polynomials of degree
  ``2 triangle_order - 2``.
* A density may integrate boundary edges itself, exactly
  (:meth:`~terracover.world.density.Density.edge_integrals`: rasters), in place of the
  Green path's edge rule.

Both are vectorised over all polygons: a handful of shapely calls extract every coordinate at
once and ``numpy.bincount`` sums the contributions per polygon.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any, NamedTuple

import numpy as np
import shapely
import shapely.errors
from numpy.typing import NDArray

from terracover.errors import ArgumentError, PartitionError
from terracover.partition import compiled
from terracover.partition.adaptive import adaptive_triangle_sums
from terracover.partition.static_edges import StaticEdges
from terracover.world.density import Density

__all__ = ["Moments", "oriented_ring_moments", "polygon_moments", "ring_moments"]

#: Largest default sub-edge / triangle edge (m), and its fraction of the density's length scale.
#: Partitioners, which know the arena, scale the first with it
#: (:class:`~terracover.partition.exact.ExactPartitioner`).
_MAX_EDGE = 0.1
EDGE_PER_LENGTH_SCALE = 0.2
#: :data:`_MAX_EDGE` as a fraction of the Robotarium arena's longer side (3.2 m).
EDGE_PER_ARENA = _MAX_EDGE / 3.2

#: Most quadrature points the triangle path evaluates at once: bounds memory (~100 bytes per
#: point) and keeps the temporaries small enough to be reused rather than paged in.
_MAX_POINTS = 1 << 18

_POLYGON = 3
_COLLECTIONS = (6, 7)  # MultiPolygon and GeometryCollection may hold polygons

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class Moments:
    """Raw moments of a density over ``k`` regions (about the origin, not the centroid).

    Attributes
    ----------
    mass
        ``(k,)``: ``∫ phi``.
    first
        ``(k, 2)``: ``∫ q phi``.
    second
        ``(k, 2, 2)``: ``∫ q q^T phi`` (symmetric).

    Examples
    --------
    >>> from terracover.world.density import Uniform
    >>> m = polygon_moments([shapely.box(0.0, 0.0, 2.0, 1.0)], Uniform())
    >>> np.round(m.mass, 12).tolist(), np.round(m.first, 12).tolist()
    ([2.0], [[2.0, 1.0]])
    >>> len(m), m.second.shape
    (1, (1, 2, 2))
    """

    mass: FloatArray
    first: FloatArray
    second: FloatArray

    def __len__(self) -> int:
        return len(self.mass)


def polygon_moments(
    geoms: Sequence[Any] | NDArray[np.object_],
    density: Density,
    *,
    max_edge: float | None = None,
    order: int = 4,
    triangle_order: int = 8,
) -> Moments:
    """Mass, first and second moments of ``density`` over each geometry.

    Parameters
    ----------
    geoms
        A sequence or 1-D object array of shapely geometries or ``None``. Polygons and
        MultiPolygons (and the polygons in a GeometryCollection) are integrated; ``None``,
        empty geometries, points and lines (zero area) give zeros. Polygons must be valid
        (no self-intersections); they may have holes and either orientation.
    density
        The density ``phi``.
    max_edge
        Longest sub-edge (Green path) or triangle edge (triangle path), in metres. Default
        ``min(0.1, 0.2 * density.length_scale)``. The adaptive triangle path starts from
        triangles no longer than ``max_edge`` if given, else than a finite
        ``density.length_scale``, else from the triangulation's own.
    order
        Gauss-Legendre points per sub-edge on the Green path.
    triangle_order
        Gauss-Legendre points per direction of the collapsed rule on the triangle path (the
        adaptive path compares it with ``triangle_order - 2``).

    Returns
    -------
    Moments
        Row ``j`` belongs to ``geoms[j]``.

    Raises
    ------
    ArgumentError
        If ``geoms`` is not 1-D, holds something that is not a geometry, or has a non-finite
        coordinate; if ``order``, ``triangle_order`` or ``max_edge`` is out of range.
    TypeError
        If ``density`` is not a :class:`~terracover.world.density.Density`.
    PartitionError
        If a shapely (GEOS) operation fails.

    Notes
    -----
    Accuracy with the defaults, for Gaussians of standard deviation 0.2-1 m (measured): boxes
    agree with closed forms and with a fine tensor rule to ~5e-14 absolute; the triangle and
    Green paths agree to ~3e-14 absolute in all moments and to ~1e-12 relative in mass for
    cells near the mean. On the Green path the ``x``-dependence is exact (primitives taken
    from the nearer infinity per ring), so cells far out in ``x`` keep ~1e-12 relative accuracy
    even with masses of 1e-34; far out in ``y`` the edge rule sees ``N(y)`` vary on
    ``sd / |y - mu_y|`` and the relative error of a cell of tiny mass grows (~1e-9 to 1e-7 at
    12 sd; ~7e-9 seen for a 5e-8 cell): pass a smaller ``max_edge`` if such cells matter
    (``0.1 * length_scale`` gives ~1e-11).

    Cost: the Green path is a handful of shapely calls plus numpy on ``order`` points per
    sub-edge (~3 ms for 1000 Voronoi cells); the triangle path adds a constrained Delaunay
    triangulation and ``triangle_order**2`` density values per (split) triangle.

    Examples
    --------
    >>> from terracover.world.density import Gaussian
    >>> g = Gaussian([0.0, 0.0], [[0.3, 0.0], [0.0, 0.3]])
    >>> m = polygon_moments([shapely.box(-10, -10, 10, 10), None], g)
    >>> np.round(m.mass, 12).tolist()
    [1.0, 0.0]
    >>> np.round(m.second[0], 12).tolist()  # Sigma + mu mu^T
    [[0.3, 0.0], [0.0, 0.3]]
    """
    arr = _geometry_array(geoms)
    if not isinstance(density, Density):
        raise TypeError(f"density must be a terracover Density, got {type(density).__name__}")
    order = _positive_int(order, "order")
    triangle_order = _positive_int(triangle_order, "triangle_order")
    edge = _edge_length(density, max_edge)

    k = len(arr)
    polys, owner = _polygons(arr)
    if density.x_primitives(np.zeros(1), np.zeros(1)) is not None:
        sums = _green(polys, owner, k, density, edge, order)
    else:
        split = math.inf if max_edge is None else edge
        if max_edge is None and math.isfinite(density.length_scale):
            split = float(density.length_scale)
        sums = _triangles(polys, owner, k, density, edge, triangle_order, split)
    return _moments_of(sums, k)


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ArgumentError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _geometry_array(geoms: Any) -> NDArray[np.object_]:
    """``geoms`` as a 1-D object array of geometries or ``None``, or an ArgumentError."""
    if isinstance(geoms, shapely.Geometry):
        raise ArgumentError("geoms must be a sequence of geometries; wrap a single one in a list")
    try:
        arr = np.asarray(geoms, dtype=object)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"geoms must be a 1-D sequence of geometries: {exc}") from exc
    if arr.ndim != 1:
        raise ArgumentError(f"geoms must be a 1-D sequence of geometries, got shape {arr.shape}")
    ok = shapely.is_valid_input(arr)
    if not ok.all():
        j = int(np.flatnonzero(~ok)[0])
        raise ArgumentError(f"geoms[{j}] is not a shapely geometry or None: {arr[j]!r}")
    return arr


def _polygons(arr: NDArray[np.object_]) -> tuple[NDArray[np.object_], IntArray]:
    """The non-empty polygons in ``arr`` (parts of multi-geometries too) and their row."""
    polys: list[NDArray[np.object_]] = [np.empty(0, dtype=object)]
    owners: list[IntArray] = [np.empty(0, dtype=np.intp)]
    cur, idx = arr, np.arange(len(arr), dtype=np.intp)
    try:
        # One pass per level of nesting (MultiPolygon, GeometryCollection), not per polygon.
        while len(cur):
            tid = shapely.get_type_id(cur)
            full = ~shapely.is_empty(cur) & (tid >= 0)
            keep = full & (tid == _POLYGON)
            polys.append(cur[keep])
            owners.append(idx[keep])
            multi = full & np.isin(tid, _COLLECTIONS)
            if not multi.any():
                break
            parts, j = shapely.get_parts(cur[multi], return_index=True)
            cur, idx = parts, idx[multi][j]
    except shapely.errors.ShapelyError as exc:
        raise PartitionError(f"could not split the geometries into polygons: {exc}") from exc
    if len(polys) == 2:
        return polys[1], owners[1]
    return np.concatenate(polys), np.concatenate(owners)


def _check_finite(coords: FloatArray, owner: IntArray) -> None:
    if not np.isfinite(coords).all():
        j = int(owner[np.flatnonzero(~np.isfinite(coords).all(axis=1))[0]])
        raise ArgumentError(f"geoms[{j}] has a coordinate that is not finite")


@lru_cache(maxsize=32)
def _gauss_legendre01(order: int) -> tuple[FloatArray, FloatArray]:
    """``order``-point Gauss-Legendre nodes and weights on ``[0, 1]``."""
    x, w = np.polynomial.legendre.leggauss(order)
    nodes, weights = 0.5 * (x + 1.0), 0.5 * w
    nodes.flags.writeable = False
    weights.flags.writeable = False
    return nodes, weights


def _green(
    polys: NDArray[np.object_],
    owner: IntArray,
    k: int,
    density: Density,
    max_edge: float,
    order: int,
) -> FloatArray:
    """``(6, k)`` sums of ``∮ F_j dy`` over every ring of every polygon."""
    try:
        simple = shapely.get_num_interior_rings(polys) == 0
        # A polygon without holes is its own ring (its coordinates are its exterior's); only
        # polygons with holes are split into rings. get_rings lists the exterior first.
        rings, j = shapely.get_rings(polys[~simple], return_index=True)
        coords, rid = shapely.get_coordinates(
            np.concatenate([polys[simple], rings]), return_index=True
        )
    except shapely.errors.ShapelyError as exc:
        raise PartitionError(f"could not extract the polygons' rings: {exc}") from exc
    ring_owner = np.concatenate([owner[simple], owner[~simple][j]])
    hole = np.zeros(len(ring_owner), dtype=bool)
    if len(j):
        hole[int(simple.sum()) + 1 :] = j[1:] == j[:-1]
    if not np.isfinite(coords).all():
        _check_finite(coords, ring_owner[rid])

    # Consecutive coordinates of one ring are its edges (rings are closed); pairs that straddle
    # two rings are not. Horizontal edges add nothing to ∮ F dy (nor to the area ∮ x dy).
    step = np.diff(coords, axis=0)
    edge = np.flatnonzero((rid[1:] == rid[:-1]) & (step[:, 1] != 0.0))
    seg_ring = rid[edge]
    # Anchor every ring at its first vertex: the density's choice of integration constant is
    # then per ring, and the signed area is computed with numbers of the ring's size.
    anchor = coords[np.searchsorted(rid, seg_ring)]
    return _ring_sums(
        coords[edge], step[edge], anchor, seg_ring, ring_owner, hole, k, density, max_edge, order
    )


def ring_moments(
    coords: FloatArray,
    start: IntArray,
    density: Density,
    *,
    max_edge: float | None = None,
    order: int = 4,
) -> Moments:
    """Moments of ``density`` over simple polygons given as implicitly closed rings.

    Ring ``i`` has the vertices ``coords[start[i]:start[i + 1]]`` (the last joins the first),
    in either orientation, without holes. The same Green path as :func:`polygon_moments`, for
    callers that have coordinates and no shapely geometries (the Voronoi cells of
    :mod:`terracover.partition.voronoi`).

    Examples
    --------
    >>> from terracover.world.density import Uniform
    >>> m = ring_moments(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]),
    ...                  np.array([0, 4]), Uniform())
    >>> np.round(m.mass, 12).tolist(), np.round(m.first, 12).tolist()
    ([2.0], [[2.0, 1.0]])
    """
    k = len(start) - 1
    order = _positive_int(order, "order")
    edge_len = _edge_length(density, max_edge)
    if k == 0 or density.x_primitives(np.zeros(1), np.zeros(1)) is None:
        if k == 0:
            return Moments(np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2, 2)))
        counts = np.diff(start)
        rid = np.repeat(np.arange(k), counts)
        polys = shapely.polygons(shapely.linearrings(coords, indices=rid))
        return polygon_moments(polys, density, max_edge=edge_len, order=order)
    counts = np.diff(start)
    rid = np.repeat(np.arange(k, dtype=np.intp), counts)
    nxt = np.arange(1, len(coords) + 1, dtype=np.intp)
    nxt[start[1:] - 1] = start[:-1]
    step = coords[nxt] - coords
    edge = np.flatnonzero(step[:, 1] != 0.0)
    seg_ring = rid[edge]
    anchor = coords[start[seg_ring]]
    sums = _ring_sums(
        coords[edge],
        step[edge],
        anchor,
        seg_ring,
        np.arange(k, dtype=np.intp),
        np.zeros(k, dtype=bool),
        k,
        density,
        edge_len,
        order,
    )
    return _moments_of(sums, k)


#: A vertex tag: the edge from this vertex is a chord that stands for a circular arc, whose
#: integral is added on its own (:mod:`terracover.partition.arcs`); the edge is left out.
ARC_CHORD = -2


def oriented_ring_moments(
    coords: FloatArray,
    rid: IntArray,
    owner: IntArray,
    k: int,
    density: Density,
    *,
    max_edge: float | None = None,
    order: int = 4,
    tag: IntArray | None = None,
    static: StaticEdges | None = None,
    twin: IntArray | None = None,
) -> Moments:
    """Moments over closed polylines taken as they run: ``∮ F dy`` summed into ``owner`` rows.

    ``coords`` are vertices of rings, each contiguous in ``rid`` (implicitly closed); ring ``r``
    adds to row ``owner[r]`` of ``k``. Unlike :func:`ring_moments` no orientation is read off a
    ring's area: a counter-clockwise ring adds the moments of what it winds around, a clockwise
    one subtracts them, and a ring that runs back and forth adds nothing. That makes it the
    integrator of the clipped (not necessarily simple) rings of
    :func:`terracover.partition.clip.clip_rings`. Densities must have x-primitives.

    ``tag`` names each vertex's number in ``static`` (``-1``: none): edges that are whole
    edges of those rings reuse the sums kept there (:mod:`terracover.partition.static_edges`);
    the moments are the same up to rounding. An edge from a vertex tagged :data:`ARC_CHORD`
    is left out: it stands for a circular arc integrated with the ring's branch elsewhere
    (:func:`terracover.partition.arcs.cap_moments`). ``twin`` names, for each vertex, the
    vertex whose edge is its own run backwards in another ring (``-1``: none;
    :func:`terracover.partition.compiled.twin_edges`): the compiled sums take such an edge
    once for both rings, the same up to rounding.
    """
    order = _positive_int(order, "order")
    edge_len = _edge_length(density, max_edge)
    if len(coords) == 0:
        return Moments(np.zeros(k), np.zeros((k, 2)), np.zeros((k, 2, 2)))
    terms = density.kernel_terms() if compiled.ENABLED else None
    if terms is not None:
        args = ring_kernel_args(coords, rid, owner, terms, edge_len, order, tag, static, twin)
        return _moments_of(args.sums(k), k)
    n = len(coords)
    cut = np.flatnonzero(rid[1:] != rid[:-1])
    first = np.concatenate([[0], cut + 1])
    last = np.concatenate([cut, [n - 1]])
    nxt = np.arange(1, n + 1, dtype=np.intp)
    nxt[last] = first
    ring_first = np.repeat(first, np.diff(np.concatenate([first, [n]])))
    step = coords[nxt] - coords
    skip = np.zeros(n, dtype=bool) if tag is None else np.asarray(tag) == ARC_CHORD
    edge = np.flatnonzero((step[:, 1] != 0.0) & ~skip)
    # Rings renumbered 0..R-1 in order, so that per-ring arrays stay small.
    local = np.cumsum(np.concatenate([[0], (rid[1:] != rid[:-1]).astype(np.intp)]))
    seg_ring = local[edge]
    ring_owner = owner[rid[first]]
    sums = _ring_sums(
        coords[edge],
        step[edge],
        coords[ring_first[edge]],
        seg_ring,
        ring_owner,
        np.zeros(len(first), dtype=bool),
        k,
        density,
        edge_len,
        order,
        signs=np.ones(len(first)),
    )
    return _moments_of(sums, k)


class RingKernelArgs(NamedTuple):
    """What :func:`~terracover.partition.compiled.gaussian_ring_sums` is given of closed
    polylines (see :func:`oriented_ring_moments`), but ``k``, ``inside`` and ``anchor``:
    :meth:`sums` passes the last two empty (every vertex inside, every ring anchored at its
    first vertex)."""

    coords: FloatArray
    first: IntArray
    ring_owner: IntArray
    max_edge: float
    u: FloatArray
    wu: FloatArray
    comp: FloatArray
    tag: IntArray
    succ: IntArray
    table: FloatArray
    twin: IntArray

    def sums(
        self,
        k: int,
        inside: NDArray[np.bool_] | None = None,
        anchor: FloatArray | None = None,
    ) -> FloatArray:
        """``(6, k)``: :func:`~terracover.partition.compiled.gaussian_ring_sums` of these."""
        inside = np.empty(0, dtype=np.bool_) if inside is None else inside
        anchor = np.empty((0, 2)) if anchor is None else anchor
        return compiled.gaussian_ring_sums(*self[:3], k, *self[3:], inside, anchor)


def ring_kernel_args(
    coords: FloatArray,
    rid: IntArray,
    owner: IntArray,
    terms: FloatArray,
    edge_len: float,
    order: int,
    tag: IntArray | None,
    static: StaticEdges | None,
    twin: IntArray | None,
) -> RingKernelArgs:
    """The compiled quadrature's arguments for rings ``rid`` of ``owner`` (see
    :func:`oriented_ring_moments`)."""
    cut = np.flatnonzero(rid[1:] != rid[:-1])
    first = np.concatenate([[0], cut + 1, [len(coords)]])
    u, wu = _gauss_legendre01(order)
    none = np.empty(0, dtype=np.intp)
    given = none if tag is None else tag.astype(np.intp)
    cache: tuple[IntArray, IntArray, FloatArray] = (given, none, np.empty((6, 0)))
    if static is not None and tag is not None and static.n:
        cache = (tag, static.successor, static.table(terms, edge_len, order))
    pairs = none if twin is None else np.ascontiguousarray(twin, dtype=np.intp)
    ring_owner = owner[rid[first[:-1]]]
    return RingKernelArgs(coords, first, ring_owner, edge_len, u, wu, terms, *cache, pairs)


def _moments_of(sums: FloatArray, k: int) -> Moments:
    """The moments of ``k`` regions from their ``(6, k)`` sums of ``w_j phi``."""
    sums = np.asarray(sums, dtype=float)  # bincount over no edge at all gives integers
    second = np.stack([sums[3], sums[4], sums[4], sums[5]], axis=-1).reshape(k, 2, 2)
    return Moments(mass=sums[0], first=np.stack([sums[1], sums[2]], axis=-1), second=second)


def _edge_length(density: Density, max_edge: float | None) -> float:
    if max_edge is None:
        return min(_MAX_EDGE, EDGE_PER_LENGTH_SCALE * float(density.length_scale))
    if isinstance(max_edge, bool) or not isinstance(
        max_edge, int | float | np.integer | np.floating
    ):
        raise ArgumentError(f"max_edge must be a number, got {max_edge!r}")
    edge = float(max_edge)
    if not (math.isfinite(edge) and edge > 0.0):
        raise ArgumentError(f"max_edge must be positive and finite, got {edge!r}")
    return edge


def _ring_sums(
    start: FloatArray,
    step: FloatArray,
    anchor: FloatArray,
    seg_ring: IntArray,
    ring_owner: IntArray,
    hole: NDArray[np.bool_],
    k: int,
    density: Density,
    max_edge: float,
    order: int,
    signs: FloatArray | None = None,
) -> FloatArray:
    """``(6, k)`` sums of ``∮ F_j dy`` over edges ``start -> start + step`` of rings.

    ``seg_ring`` is each edge's ring, ``anchor`` its ring's anchor point; ring ``r`` belongs to
    row ``ring_owner[r]`` and subtracts if ``hole[r]``. Every ring's orientation is read off its
    signed area, so rings may come either way round, unless ``signs`` (per ring) are given.
    """
    seg = np.concatenate([start, step, anchor], axis=1)  # x0 y0 dx dy ax ay
    if signs is None:
        area = np.bincount(
            seg_ring, (seg[:, 0] - seg[:, 4] + 0.5 * seg[:, 2]) * seg[:, 3], len(ring_owner)
        )
        # A ring as given integrates to its orientation times the integral over its interior;
        # holes subtract.
        sign = np.where(area < 0.0, -1.0, 1.0) * np.where(hole, -1.0, 1.0)
    else:
        sign = signs

    where = ring_owner[seg_ring]
    exact = density.edge_integrals(seg[:, 0:2], seg[:, 2:4], seg[:, 4:6])
    if exact is not None:  # the density integrates its edges itself (rasters)
        signed = exact * sign[seg_ring]
        return np.stack([np.bincount(where, c, minlength=k) for c in signed])
    n = np.maximum(np.ceil(np.hypot(seg[:, 2], seg[:, 3]) / max_edge), 1.0)
    factor = seg[:, 3] * sign[seg_ring] / n  # dy of one sub-edge, orientation included
    u, wu = _gauss_legendre01(order)
    terms = density.kernel_terms() if compiled.ENABLED else None
    if terms is not None:
        return compiled.gaussian_edge_sums(seg, where, factor, n.astype(np.intp), k, u, wu, terms)
    if len(n) == 0 or n.max() == 1.0:
        # Every edge is short enough (the usual case): no sub-edges to lay out.
        t = np.broadcast_to(u, (len(n), order))
    else:
        counts = n.astype(np.intp)
        sub = np.repeat(np.arange(len(n)), counts)
        local = np.arange(len(sub)) - np.repeat(np.cumsum(counts) - counts, counts)
        seg, factor, where = seg[sub], factor[sub], where[sub]
        t = (local[:, None] + u[None, :]) / n[sub][:, None]
    x = seg[:, 0:1] + t * seg[:, 2:3]
    y = seg[:, 1:2] + t * seg[:, 3:4]
    f = density.x_primitives(x, y, anchor=(seg[:, 4:5], seg[:, 5:6]))
    if f is None or f.shape != (6, *x.shape):
        got = None if f is None else f.shape
        raise ArgumentError(f"{density!r}.x_primitives gave shape {got}, expected {(6, *x.shape)}")
    contrib = (f @ wu) * factor
    return np.stack([np.bincount(where, c, minlength=k) for c in contrib])


@lru_cache(maxsize=32)
def _duffy(order: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Collapsed ``order x order`` Gauss rule on the unit triangle: ``(u, v, weight)``.

    ``(xi, eta)`` in ``[0, 1]^2`` maps to ``(xi, eta (1 - xi))`` with Jacobian ``1 - xi``; the
    weights sum to the triangle's area ``1/2`` and the rule is exact to degree ``2 order - 2``.
    """
    g, w = _gauss_legendre01(order)
    u = np.repeat(g, order)
    v = np.tile(g, order) * (1.0 - u)
    wuv = np.repeat(w, order) * np.tile(w, order) * (1.0 - u)
    for o in (u, v, wuv):
        o.flags.writeable = False
    return u, v, wuv


def _pieces(n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The unit triangle cut into ``n * n`` similar pieces: ``(ci, cj, sign)`` per piece.

    Piece ``p`` has the corner ``(ci, cj) / n`` and edges ``sign (1, 0) / n``, ``sign (0, 1) / n``
    (in the triangle's ``(u, v)`` coordinates): the upward pieces at grid corners ``(i, j)``,
    ``i + j <= n - 1``, and the downward ones at ``(i + 1, j + 1)``, ``i + j <= n - 2``.
    """
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = i + j <= n - 1
    down = i + j <= n - 2
    ci = np.concatenate([i[up], i[down] + 1]).astype(np.float64)
    cj = np.concatenate([j[up], j[down] + 1]).astype(np.float64)
    sgn = np.concatenate([np.ones(int(up.sum())), -np.ones(int(down.sum()))])
    return ci, cj, sgn


def _triangles(
    polys: NDArray[np.object_],
    owner: IntArray,
    k: int,
    density: Density,
    max_edge: float,
    order: int,
    split: float = math.inf,
) -> FloatArray:
    """``(6, k)`` sums of ``∫ w_j phi`` over a triangulation of every polygon.

    Adaptive (:mod:`terracover.partition.adaptive`, from pieces no longer than ``split``) if
    the density asks for a tolerance, else each triangle cut into pieces no longer than
    ``max_edge``.
    """
    try:
        tris = shapely.constrained_delaunay_triangles(polys)
        coords, idx = shapely.get_coordinates(tris, return_index=True)
    except shapely.errors.ShapelyError as exc:
        # GEOS refuses NaN/inf; say which geometry has them rather than what GEOS tripped on.
        raw, raw_idx = shapely.get_coordinates(polys, return_index=True)
        _check_finite(raw, owner[raw_idx])
        raise PartitionError(f"could not triangulate the polygons: {exc}") from exc
    if len(coords) % 4:
        raise PartitionError("the triangulation returned pieces that are not triangles")
    if not np.isfinite(coords).all():
        _check_finite(coords, owner[idx])
    tri_owner = owner[idx[::4]]
    corners = coords.reshape(-1, 4, 2)
    a = corners[:, 0]
    e1 = corners[:, 1] - a
    e2 = corners[:, 2] - a
    longest = np.max(np.hypot(*np.stack([e1, e2, e2 - e1], 0).transpose(2, 0, 1)), axis=0)
    rtol = density.quadrature_tolerance()
    if rtol is not None:
        if math.isfinite(split):  # first cut into pieces no longer than split, then adapt
            level = np.maximum(np.ceil(longest / split), 1.0).astype(np.intp)
            a, e1, e2, tri_owner = _split_triangles(a, e1, e2, tri_owner, level)
        lo = max(order - 2, 1)
        return adaptive_triangle_sums(
            a,
            e1,
            e2,
            tri_owner,
            k,
            partial(_rule_sums, density, lo),
            partial(_rule_sums, density, order),
            order * order + lo * lo,
            rtol,
        )
    jac = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    n = np.maximum(np.ceil(longest / max_edge), 1.0).astype(np.intp)

    du, dv, dw = _duffy(order)
    chunk = max(1, _MAX_POINTS // len(dw))  # pieces per density call: bounded memory
    out = np.zeros((6, k))
    # One pass per distinct subdivision level (a handful), not per triangle.
    for level in np.unique(n):
        tri = np.flatnonzero(n == level)
        ci, cj, sgn = _pieces(int(level))
        count = len(tri) * len(ci)
        for lo in range(0, count, chunk):
            flat = np.arange(lo, min(lo + chunk, count))
            t, piece = tri[flat // len(ci)], flat % len(ci)
            s = sgn[piece, None] / level
            ua = ci[piece, None] / level + s * du  # (pieces, points) in the triangle's (u, v)
            va = cj[piece, None] / level + s * dv
            x = a[t, 0:1] + ua * e1[t, 0:1] + va * e2[t, 0:1]
            y = a[t, 1:2] + ua * e1[t, 1:2] + va * e2[t, 1:2]
            sums = _weighted_sums(density, x, y, dw * (jac[t] / (level * level))[:, None])
            for row, c in enumerate(sums):
                out[row] += np.bincount(tri_owner[t], c, minlength=k)
    return out


def _split_triangles(
    a: FloatArray, e1: FloatArray, e2: FloatArray, owner: IntArray, level: IntArray
) -> tuple[FloatArray, FloatArray, FloatArray, IntArray]:
    """Each triangle cut into ``level**2`` similar pieces (:func:`_pieces`), as triangles."""
    parts: list[tuple[FloatArray, FloatArray, FloatArray, IntArray]] = []
    for n in np.unique(level):
        tri = np.flatnonzero(level == n)
        ci, cj, sgn = _pieces(int(n))
        t = np.repeat(tri, len(ci))
        u, v, s = (np.tile(c, len(tri))[:, None] / n for c in (ci, cj, sgn))
        parts.append((a[t] + u * e1[t] + v * e2[t], s * e1[t], s * e2[t], owner[t]))
    a, e1, e2 = (np.concatenate([p[i] for p in parts]) for i in range(3))
    return a, e1, e2, np.concatenate([p[3] for p in parts])


def _weighted_sums(
    density: Density, x: FloatArray, y: FloatArray, weight: FloatArray
) -> FloatArray:
    """``(6, p)``: per row ``p`` of the ``(p, points)`` nodes, ``sum weight * w_j * phi``."""
    phi = density(np.column_stack([x.ravel(), y.ravel()])).reshape(x.shape)
    wq = phi * weight
    wx, wy = wq * x, wq * y
    # x and y kept apart: contiguous (pieces, points) arrays are much faster than a trailing
    # axis of 2.
    return np.stack(
        [
            wq.sum(axis=1),
            wx.sum(axis=1),
            wy.sum(axis=1),
            np.einsum("pq,pq->p", wx, x),
            np.einsum("pq,pq->p", wx, y),
            np.einsum("pq,pq->p", wy, y),
        ]
    )


def _rule_sums(
    density: Density, order: int, a: FloatArray, e1: FloatArray, e2: FloatArray
) -> FloatArray:
    """``(6, m)``: the collapsed rule of ``order`` on each triangle ``a, a + e1, a + e2``."""
    du, dv, dw = _duffy(order)
    jac = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    out = np.empty((6, len(a)))
    chunk = max(1, _MAX_POINTS // len(dw))
    for lo in range(0, len(a), chunk):
        t = slice(lo, lo + chunk)
        x = a[t, 0:1] + du * e1[t, 0:1] + dv * e2[t, 0:1]
        y = a[t, 1:2] + du * e1[t, 1:2] + dv * e2[t, 1:2]
        out[:, t] = _weighted_sums(density, x, y, dw * jac[t, None])
    return out
