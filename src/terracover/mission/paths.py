"""Shortest paths inside an accessible domain: a visibility graph of its (shrunk) polygon.

In a non-convex domain the straight line to an event can leave the domain, and a go-to-goal
pushed against the barrier can stall at a reflex corner. :class:`DomainPaths` shrinks the
domain's polygon by a clearance (the filter's margin and a band where the barrier slows a robot
down), so that every waypoint is a point the safety filter lets a robot reach, and finds the
shortest path between two points inside it: the shortest path in a polygon is a polyline whose
inner vertices are reflex vertices of the polygon (a classical result: pull a string taut),
so the visibility graph of the polygon's vertices, with the two end points added, holds it.
Its all-pairs distances are computed once per domain (``scipy.sparse.csgraph``); a query only
tests which vertices its end points see (one vectorised ``shapely.covers``) and takes the best
pair, so the path can be re-planned at every sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_array
from scipy.sparse.csgraph import shortest_path
from shapely.geometry.base import BaseGeometry

from terracover.errors import ArgumentError

__all__ = ["DomainPaths", "Path"]

#: Points this close (m) to the shrunk polygon count as inside it (covers tests along edges).
_SLACK = 1e-7


@dataclass(frozen=True, eq=False)
class Path:
    """A polyline from a start to a goal: ``points`` ``(k, 2)``, its ``length`` (m)."""

    points: NDArray[np.float64]

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    @property
    def straight(self) -> float:
        """The straight-line distance from the first point to the last (m)."""
        return float(np.linalg.norm(self.points[-1] - self.points[0]))


class DomainPaths:
    """Shortest paths inside ``geometry`` shrunk by ``clearance`` (m).

    The shrunk polygon is simplified (by at most a fifth of the clearance, after shrinking by
    that much more, so it stays inside the polygon shrunk by ``clearance``) to keep the graph
    small. A start or goal outside the shrunk polygon is first moved to its nearest point in it
    (that leg is part of the path). :meth:`path` returns ``None`` where no path exists (start
    and goal in different pieces of a shrunk polygon that a neck split).

    Examples
    --------
    An L-shaped room: from the bottom-right to the top-left, around the inner corner (1, 1).

    >>> room = shapely.Polygon([(0, 0), (3, 0), (3, 1), (1, 1), (1, 3), (0, 3)])
    >>> paths = DomainPaths(room, clearance=0.1)
    >>> p = paths.path([2.5, 0.5], [0.5, 2.5])
    >>> len(p.points), round(p.length, 3), round(p.straight, 3)
    (3, 3.328, 2.828)
    >>> [round(float(v), 2) for v in p.points[1]]  # the inner corner, >= 0.1 m from the walls
    [0.88, 0.88]
    >>> paths.path([2.5, 0.5], [2.9, 0.9]).points.shape  # in sight: one leg
    (2, 2)
    """

    def __init__(self, geometry: BaseGeometry, clearance: float) -> None:
        if not (np.isfinite(clearance) and clearance >= 0):
            raise ArgumentError(f"clearance must be a finite number >= 0 (m), got {clearance!r}")
        simplify = clearance / 5
        shrunk = geometry.buffer(-(clearance + simplify), join_style="mitre")
        shrunk = shrunk.simplify(simplify, preserve_topology=True)
        shrunk = shapely.make_valid(shrunk) if not shrunk.is_valid else shrunk
        self.geometry: BaseGeometry = shrunk
        self.clearance = float(clearance)
        self._region = shrunk.buffer(_SLACK)
        shapely.prepare(self._region)

    @cached_property
    def vertices(self) -> NDArray[np.float64]:
        """``(V, 2)``: the vertices of every ring of the shrunk polygon."""
        rings = []
        for poly in getattr(self.geometry, "geoms", [self.geometry]):
            if poly.is_empty or poly.geom_type != "Polygon":
                continue
            for ring in (poly.exterior, *poly.interiors):
                rings.append(np.asarray(ring.coords)[:-1])
        return np.vstack(rings) if rings else np.zeros((0, 2))

    @cached_property
    def _graph(self) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """All-pairs shortest distances ``(V, V)`` and predecessors over visible pairs."""
        v = self.vertices
        i, j = np.triu_indices(len(v), k=1)
        seen = self._sees(v[i], v[j])
        i, j = i[seen], j[seen]
        w = np.linalg.norm(v[i] - v[j], axis=1)
        graph = coo_array((w, (i, j)), shape=(len(v), len(v))).tocsr()
        dist, pred = shortest_path(graph, directed=False, return_predecessors=True)
        return dist, pred

    def _sees(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each segment ``a[k] b[k]`` lies inside the shrunk polygon."""
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        return np.asarray(shapely.covers(self._region, lines), dtype=bool)

    def inside(self, point: ArrayLike) -> NDArray[np.float64]:
        """``point`` ``(2,)`` if the shrunk polygon holds it, else its nearest point there."""
        q = np.asarray(point, dtype=float).reshape(2)
        if self._region.covers(shapely.Point(q)) or self.geometry.is_empty:
            return q
        line = shapely.shortest_line(self.geometry, shapely.Point(q))
        return np.asarray(line.coords[0], dtype=float)

    def path(self, start: ArrayLike, goal: ArrayLike) -> Path | None:
        """The shortest path from ``start`` to ``goal`` inside the domain, or ``None``.

        Both ends are first moved into the shrunk polygon (:meth:`inside`); the path's first
        and last points are ``start`` and that goal point.
        """
        if self.geometry.is_empty:
            return None
        p0 = np.asarray(start, dtype=float).reshape(2)
        s, g = self.inside(p0), self.inside(goal)
        head = [p0] if np.linalg.norm(s - p0) > 0 else []
        if self._sees(s[None], g[None])[0]:
            return Path(np.array([*head, s, g]))
        v = self.vertices
        if len(v) == 0:
            return None
        dist, pred = self._graph
        from_s = np.flatnonzero(self._sees(np.repeat(s[None], len(v), 0), v))
        to_g = np.flatnonzero(self._sees(v, np.repeat(g[None], len(v), 0)))
        if len(from_s) == 0 or len(to_g) == 0:
            return None
        total = (
            np.linalg.norm(v[from_s] - s, axis=1)[:, None]
            + dist[np.ix_(from_s, to_g)]
            + np.linalg.norm(v[to_g] - g, axis=1)[None, :]
        )
        k = np.unravel_index(int(np.argmin(total)), total.shape)
        if not np.isfinite(total[k]):
            return None
        a, b = int(from_s[k[0]]), int(to_g[k[1]])
        chain = [b]
        while chain[-1] != a:
            chain.append(int(pred[a, chain[-1]]))
        return Path(np.array([*head, s, *v[chain[::-1]], g]))
