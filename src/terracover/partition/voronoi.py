"""Voronoi cells as flat arrays of rings, built from a Delaunay triangulation (Qhull).

Both backends need, at every step and for every piece, the Voronoi cells of a few hundred to a
few thousand sites. :func:`voronoi_rings` builds them as the duals of Qhull's Delaunay
triangulation: the cell of a site is the polygon of the circumcentres of its triangles, in the
order of the triangles around it (read off the triangle adjacency, not sorted by angle, so that
near-coincident circumcentres of cocircular sites keep their combinatorial order). Four far
"guard" sites make every real cell bounded; they are far enough never to own a point of the box
they guard. Nothing but numpy works on the result, no shapely geometry is made: the exact
backend integrates the cells that lie inside a piece straight from these arrays, and the grid
backend rasterises them row by row.

A cell is the dual of a triangulation and so needs no check against the definition: GEOS 3.14's
own Voronoi diagram is wrong for many teams with cocircular sites (see
:func:`terracover.partition.exact.voronoi_cells`), which Qhull's triangulation is not. Where Qhull
fails or reports something a triangulation of distinct points cannot have (a site left out, a
flat triangle, a site without a closed fan), :func:`voronoi_rings` returns ``None`` and the
caller falls back to the checked GEOS diagram.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial import Delaunay, QhullError

from terracover.partition import compiled

__all__ = [
    "Rings",
    "Triangulation",
    "circumcentres",
    "delaunay",
    "fans",
    "guard_sites",
    "orientation",
    "rings_from_polygons",
    "voronoi_rings",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Qhull options: the defaults of ``scipy.spatial.Delaunay`` for 2-D input without ``Qc``
#: (guards and merged sites leave no coplanar points to keep; measured ~10% faster).
_QHULL = "Qbb Qz Q12 Qt"


@dataclass(frozen=True, eq=False)
class Rings:
    """Convex cells as implicitly closed, counter-clockwise rings.

    Cell ``i`` has the vertices ``coords[start[i]:start[i + 1]]`` (the last joins the first).
    """

    coords: FloatArray
    start: IntArray
    #: Where known (cells from a triangulation): the cell's own site and, for each vertex, the
    #: site on the far side of the edge that leaves it (``points`` holds sites and guards).
    #: Each edge then lies on a known bisector, which :meth:`half_planes` returns.
    points: FloatArray | None = None
    other: IntArray | None = None

    @property
    def n(self) -> int:
        return len(self.start) - 1

    @cached_property
    def counts(self) -> IntArray:
        return np.diff(self.start)

    @cached_property
    def ring(self) -> IntArray:
        """The ring of each vertex."""
        return np.repeat(np.arange(self.n, dtype=np.intp), self.counts)

    @cached_property
    def next(self) -> IntArray:
        """Index of each vertex's successor on its ring (the first for the last)."""
        nxt = np.arange(1, len(self.coords) + 1, dtype=np.intp)
        nxt[self.start[1:] - 1] = self.start[:-1]
        return nxt

    @cached_property
    def bounds(self) -> FloatArray:
        """``(n, 4)``: ``xmin, ymin, xmax, ymax`` of each cell."""
        if self.n == 0:
            return np.empty((0, 4))
        if compiled.ENABLED:
            return compiled.ring_bounds(self.coords, self.start)
        s = self.start[:-1]
        x, y = self.coords[:, 0], self.coords[:, 1]
        return np.column_stack(
            [
                np.minimum.reduceat(x, s),
                np.minimum.reduceat(y, s),
                np.maximum.reduceat(x, s),
                np.maximum.reduceat(y, s),
            ]
        )

    def _vertices(self, index: IntArray) -> tuple[IntArray, IntArray]:
        """The vertices of the rings ``index`` laid end to end, and where each ring starts."""
        counts = self.counts[index]
        start = np.zeros(len(index) + 1, dtype=np.intp)
        np.cumsum(counts, out=start[1:])
        return np.repeat(self.start[index] - start[:-1], counts) + np.arange(start[-1]), start

    def subset(self, index: IntArray) -> Rings:
        """The rings ``index``, in that order (without the bisector information)."""
        if compiled.ENABLED:
            return Rings(*compiled.take_rings(self.coords, self.start, index))
        take, start = self._vertices(index)
        return Rings(self.coords[take], start)

    def twins(self, index: IntArray) -> IntArray | None:
        """For :meth:`subset` ``(index)``: each vertex's twin, the vertex whose edge is its own
        run backwards in the ring of the cell across it, where that cell is among ``index``
        (``-1``: none; :func:`terracover.partition.compiled.twin_edges`), so that the compiled
        quadrature sums a shared edge once. ``None`` where the rings carry no bisector
        information or the kernels are off (the numpy quadrature sums every edge).
        """
        if not compiled.ENABLED or self.other is None:
            return None
        return compiled.twin_edges(self.start, self.other, index)

    def half_planes(self, index: IntArray | None = None) -> tuple[FloatArray, FloatArray]:
        """Each edge's bisector as ``(normal, offset)``: the cell is ``normal . q <= offset``;
        of the rings ``index`` only (laid end to end in that order), or of all.

        Normals are unit vectors from the cell's site towards the neighbour's, so the test is
        well-conditioned however short the edge (cocircular sites give edges of length ~0).
        """
        if self.points is None or self.other is None:
            raise ValueError("these rings carry no bisectors")
        if compiled.ENABLED:
            cells = np.arange(self.n, dtype=np.intp) if index is None else index
            return compiled.bisectors(self.points, self.start, self.other, cells)
        own = self.points[self.ring]
        far = self.points[self.other]
        d = far - own
        d /= np.hypot(d[:, 0], d[:, 1])[:, None]
        mid = 0.5 * (own + far)
        offset = np.einsum("ij,ij->i", d, mid)
        if index is None:
            return d, offset
        take, _ = self._vertices(index)
        return d[take], offset[take]

    def polygons(self, index: IntArray | None = None) -> NDArray[np.object_]:
        """The cells (all, or ``index``) as shapely polygons: the convex hulls of their vertices.

        The ring itself may not be a valid polygon: circumcentres of cocircular sites coincide
        only to rounding, and the ring can cross itself by ~1e-17 m there.
        """
        sub = self if index is None else self.subset(index)
        if sub.n == 0:
            return np.empty(0, dtype=object)
        points = shapely.multipoints(sub.coords, indices=sub.ring)
        return np.asarray(shapely.convex_hull(points), dtype=object)


def rings_from_polygons(polys: NDArray[np.object_]) -> Rings:
    """Rings of convex polygons without holes (each oriented counter-clockwise)."""
    polys = shapely.orient_polygons(polys, exterior_cw=False)
    coords, owner = shapely.get_coordinates(polys, return_index=True)
    counts = np.bincount(owner, minlength=len(polys))
    start = np.zeros(len(polys) + 1, dtype=np.intp)
    np.cumsum(counts, out=start[1:])
    keep = np.ones(len(coords), dtype=bool)
    keep[start[1:] - 1] = False  # the closing vertex repeats the first
    start = start - np.arange(len(polys) + 1)
    return Rings(coords[keep], start)


def voronoi_rings(sites: FloatArray, box: tuple[float, float, float, float]) -> Rings | None:
    """Voronoi cells of distinct ``sites`` (``(k, 2)``, ``k >= 2``), one ring per site, in order.

    Cells are exact where they meet ``box`` (``xmin, ymin, xmax, ymax``, which must hold the
    sites); outside it they are cut off somewhere by the guard sites. ``None`` where Qhull's
    triangulation cannot be used (see the module docstring).
    """
    tri = delaunay(sites, box)
    return None if tri is None else tri.rings()


def guard_sites(sites: FloatArray, box: tuple[float, float, float, float]) -> FloatArray:
    """The four far sites that bound every real cell (``(4, 2)``).

    A guard is farther than ``2 size sqrt(2)`` from every point of the box and every site is
    within the box's diagonal (``< size sqrt(2)``) of each of its points: guards own none of it.
    """
    xmin = min(box[0], float(sites[:, 0].min()))
    ymin = min(box[1], float(sites[:, 1].min()))
    xmax = max(box[2], float(sites[:, 0].max()))
    ymax = max(box[3], float(sites[:, 1].max()))
    size = max(xmax - xmin, ymax - ymin, 1e-300)
    gx = (xmin - 2.0 * size, xmax + 2.0 * size)
    gy = (ymin - 2.0 * size, ymax + 2.0 * size)
    return np.array([[gx[0], gy[0]], [gx[1], gy[0]], [gx[1], gy[1]], [gx[0], gy[1]]])


def orientation(pts: FloatArray, simp: IntArray) -> tuple[FloatArray, FloatArray]:
    """Twice each triangle's signed area, and the product of its two edge lengths from vertex 0
    (a triangle is flat where ``|det| <= 1e-14 * scale``)."""
    a, b, c = pts[simp[:, 0]], pts[simp[:, 1]], pts[simp[:, 2]]
    ba, ca = b - a, c - a
    det = ba[:, 0] * ca[:, 1] - ba[:, 1] * ca[:, 0]
    return det, np.hypot(ba[:, 0], ba[:, 1]) * np.hypot(ca[:, 0], ca[:, 1])


def circumcentres(pts: FloatArray, simp: IntArray) -> FloatArray:
    """``(m, 2)``: the circumcentre of each (counter-clockwise, not flat) triangle."""
    a, b, c = pts[simp[:, 0]], pts[simp[:, 1]], pts[simp[:, 2]]
    ba, ca = b - a, c - a
    det = ba[:, 0] * ca[:, 1] - ba[:, 1] * ca[:, 0]
    bb = ba[:, 0] ** 2 + ba[:, 1] ** 2
    cc = ca[:, 0] ** 2 + ca[:, 1] ** 2
    inv = 0.5 / det
    return np.column_stack(
        [
            a[:, 0] + (ca[:, 1] * bb - ba[:, 1] * cc) * inv,
            a[:, 1] + (ba[:, 0] * cc - ca[:, 0] * bb) * inv,
        ]
    )


@dataclass(frozen=True, eq=False)
class Triangulation:
    """A Delaunay triangulation of ``k`` sites and 4 guards, and the fan of each site.

    ``points`` are the sites then the guards; ``simplices`` (counter-clockwise) and
    ``neighbors`` as Qhull's (the neighbour opposite each corner). Site ``i``'s fan is the
    triangles ``fan_tri[start[i]:start[i + 1]]`` counter-clockwise around it; ``other[j]`` is
    the site across the Delaunay edge dual to the Voronoi edge that leaves fan slot ``j``.
    """

    points: FloatArray
    simplices: IntArray
    neighbors: IntArray
    start: IntArray
    fan_tri: IntArray
    other: IntArray
    centres: FloatArray  # of the triangles

    def rings(self) -> Rings:
        """The Voronoi cells: each site's ring of circumcentres."""
        return Rings(self.centres[self.fan_tri], self.start, self.points, self.other)


def delaunay(sites: FloatArray, box: tuple[float, float, float, float]) -> Triangulation | None:
    """The Delaunay triangulation of ``sites`` and their guards (``None``: see the module
    docstring)."""
    k = len(sites)
    pts = np.vstack([sites, guard_sites(sites, box)])
    try:
        tri = Delaunay(pts, qhull_options=_QHULL)
    except (QhullError, ValueError):
        return None
    simp = np.array(tri.simplices, dtype=np.intp)
    nbr = np.array(tri.neighbors, dtype=np.intp)
    if len(tri.coplanar) or not np.bincount(simp.ravel(), minlength=k + 4).all():
        return None  # a site left out of the triangulation
    det, scale = orientation(pts, simp)
    if not (np.abs(det) > 1e-14 * scale).all():
        return None  # a flat triangle: no circumcentre
    flip = det < 0.0  # orient every triangle counter-clockwise (swap vertices 1 and 2)
    if flip.any():
        simp[flip] = simp[flip][:, [0, 2, 1]]
        nbr[flip] = nbr[flip][:, [0, 2, 1]]
    centres = circumcentres(pts, simp)
    if not np.isfinite(centres).all():
        return None
    fan = fans(simp, nbr, k)
    if fan is None:
        return None
    return Triangulation(pts, simp, nbr, *fan, centres)


def fans(simp: IntArray, nbr: IntArray, k: int) -> tuple[IntArray, IntArray, IntArray] | None:
    """Each real site's triangles in counter-clockwise order: ``start, fan_tri, other``.

    Each fan starts at the site's lowest-numbered triangle; ``None`` where the triangles do
    not close a fan around every site (see the module docstring).
    """
    if compiled.ENABLED:
        return compiled.fans(simp, nbr, k)
    # One entry per (triangle, corner) of a real site. Around the corner's site, the next
    # triangle counter-clockwise is the neighbour across the edge to the next corner: the one
    # opposite corner (j + 1) % 3.
    m = len(simp)
    site = simp.ravel()
    entry = np.arange(3 * m, dtype=np.intp)
    tri_of, corner = entry // 3, entry % 3
    nxt_tri = nbr[tri_of, (corner + 1) % 3]
    real = site < k
    if (nxt_tri[real] < 0).any():
        return None  # a real site on the hull: its fan is open
    # The entry of the same site in the next triangle.
    safe = np.maximum(nxt_tri, 0)
    match = simp[safe] == site[:, None]
    succ = 3 * safe + np.argmax(match, axis=1)
    if not match.any(axis=1)[real].all():
        return None

    # Entries of real sites grouped by site (a stable counting sort keeps it deterministic);
    # within a group, each entry's position on its cycle by pointer jumping from the group's
    # first entry.
    ent = np.flatnonzero(real)
    order = ent[np.argsort(site[ent], kind="stable")]
    counts = np.bincount(site[order], minlength=k)
    if (counts < 3).any():
        return None
    start = np.zeros(k + 1, dtype=np.intp)
    np.cumsum(counts, out=start[1:])
    head = np.full(3 * m, -1, dtype=np.intp)
    head[order[start[:-1]]] = order[start[:-1]]
    jump = succ.copy()
    dist = np.ones(3 * m, dtype=np.intp)
    end = head[jump] >= 0  # the entry before the head: its successor closes the cycle
    jump[end] = np.flatnonzero(end)
    dist[end] = 0
    steps = int(counts.max()).bit_length() + 1
    for _ in range(steps):
        dist += dist[jump]
        jump = jump[jump]
    # dist = entries left until the cycle closes; position = count - 1 - dist.
    pos = counts[site[order]] - 1 - dist[order]
    if (pos < 0).any():
        return None
    slot = start[site[order]] + pos
    filled = np.zeros(start[-1], dtype=bool)
    filled[slot] = True
    if not filled.all():
        return None  # the fans do not close: no proper triangulation
    ring_tri = np.empty(start[-1], dtype=np.intp)
    ring_tri[slot] = tri_of[order]
    # The edge from this triangle's circumcentre to the next one's is dual to the Delaunay edge
    # from the site to the corner (j + 2) % 3: it lies on their bisector.
    other = np.empty(start[-1], dtype=np.intp)
    other[slot] = simp[tri_of[order], (corner[order] + 2) % 3]
    return start, ring_tri, other
