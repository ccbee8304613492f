"""Delaunay triangulations carried from one step to the next: robots move little per step.

A control step moves every robot by ``dt * |u|``, a few millimetres, and the Delaunay
triangulation of the sites rarely changes from one step to the next; building it again with
Qhull costs nearly all of a Voronoi diagram (``python -m benchmarks.voronoi``: 1.7 ms at 500
sites, 22-29 ms at 5,000, against 0.4 and 8.5 ms carried over for steps of 1% of the
spacing). :class:`Triangulations` keeps, per diagram (a piece, or the team), the last
triangulation and each site's fan, and reuses them for the new sites when they still form a
Delaunay triangulation once repaired by edge flips; otherwise it builds a new one, exactly as
:func:`~terracover.partition.voronoi.voronoi_rings` does. With the compiled kernels the check
and the flips are one loop (:func:`_carry`).

Why the check suffices. The kept triangulation has the same vertices (the same robots, in any
order, and the same four guard sites, which bound the convex hull). If every triangle is still
counter-clockwise (and not flat, by the same test as a new one), the triangles tile the guards'
square without folding: a triangulated disk whose triangles are all positively oriented and
whose boundary is a convex polygon is embedded. If besides every interior edge is *locally
Delaunay* (the vertex across it lies strictly outside the triangle's circumcircle), the
triangulation is a Delaunay triangulation (Delaunay's lemma), and its dual is the Voronoi
diagram. Where a vertex lies on a circumcircle to within rounding (cocircular sites), the check
does not decide and Qhull is asked again, so what is returned is never less sure than a new
build. Nothing else is approximated: the circumcentres are computed from the new sites by the
same formula.

Examples
--------
>>> import numpy as np
>>> kept = Triangulations()
>>> rng = np.random.default_rng(0)
>>> sites = rng.uniform(0.0, 1.0, (50, 2))
>>> ids = np.arange(50)
>>> a = kept.rings("team", ids, sites, (0.0, 0.0, 1.0, 1.0))
>>> b = kept.rings("team", ids, sites + 1e-6, (0.0, 0.0, 1.0, 1.0))
>>> kept.reused, np.array_equal(a.counts, b.counts)
(1, True)
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from terracover.partition import compiled
from terracover.partition.voronoi import (
    Rings,
    Triangulation,
    circumcentres,
    delaunay,
    fans,
    guard_sites,
    orientation,
)

__all__ = ["Triangulations", "site_ids", "steady_subset"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: A vertex within this fraction of the in-circle determinant's magnitude of a circumcircle is
#: undecided (the determinant's rounding error is below 1e-15 of it; Shewchuk's bound).
_INCIRCLE_SLACK = 1e-12


@dataclass(frozen=True, eq=False)
class _Kept:
    """A triangulation at the sites' last positions, and the identity of its sites."""

    tri: Triangulation
    ids: IntArray  # the id of each of its sites
    where: IntArray  # id -> its site (-1: not one)

    @classmethod
    def of(cls, tri: Triangulation, ids: IntArray) -> _Kept:
        where = np.full(int(ids.max()) + 1, -1, dtype=np.intp)
        where[ids] = np.arange(len(ids))
        return cls(tri, ids.copy(), where)

    def moved(
        self, ids: IntArray, sites: FloatArray, box: tuple[float, float, float, float]
    ) -> tuple[_Kept, Rings] | None:
        """This triangulation for the same sites moved to ``sites`` (ids ``ids``), repaired by
        edge flips, and the Voronoi rings in the caller's order; ``None``: build anew."""
        k = len(self.ids)
        if len(ids) != k or int(ids.max()) >= len(self.where):
            return None
        local = self.where[ids]
        if (local < 0).any():
            return None  # ids are distinct: all found means the same set
        tri = self.tri
        guards = guard_sites(sites, box)
        if not np.array_equal(guards, tri.points[k:]):
            return None
        pts = np.empty((k + 4, 2))
        pts[local] = sites
        pts[k:] = guards
        if compiled.ENABLED:
            simp, nbr = tri.simplices.copy(), tri.neighbors.copy()
            budget = _FLIPS_PER_SITE * k + 16
            status = _carry(tri.points, pts, simp, nbr, _HALVINGS, _INCIRCLE_SLACK, budget)
            if status < 0:
                return None
            flipped = status > 0
        else:
            topology = _advance(tri.points, tri.simplices, tri.neighbors, pts, _HALVINGS)
            if topology is None:
                return None
            simp, nbr, flipped = topology
        if flipped:
            fan = fans(simp, nbr, k)
            if fan is None:
                return None
            start, fan_tri, other = fan
        else:
            start, fan_tri, other = tri.start, tri.fan_tri, tri.other
        if compiled.ENABLED:
            centres, coords, ring_start, across = compiled.cells_in_order(
                pts, simp, start, fan_tri, other, local
            )
            tri = Triangulation(pts, simp, nbr, start, fan_tri, other, centres)
            rings = Rings(coords, ring_start, np.vstack([sites, guards]), across)
        else:
            tri = Triangulation(pts, simp, nbr, start, fan_tri, other, circumcentres(pts, simp))
            rings = _in_order(tri, local, sites, guards)
        return _Kept(tri, self.ids, self.where), rings


#: How many times a step may be halved where it folds a triangle over.
_HALVINGS = 6


def _advance(
    old: FloatArray, simp: IntArray, nbr: IntArray, new: FloatArray, halvings: int
) -> tuple[IntArray, IntArray, bool] | None:
    """The Delaunay triangulation at ``new`` from the one at ``old`` (same vertices), by flips:
    ``simplices, neighbors, whether any edge flipped``.

    Where the step folds a triangle over (a site crossed the opposite edge), it is taken in two
    halves, each repaired in turn, at most ``halvings`` times deep.
    """
    if _unfolded(new, simp):
        return _repair(new, simp, nbr)
    if halvings == 0:
        return None
    mid = 0.5 * (old + new)
    first = _advance(old, simp, nbr, mid, halvings - 1)
    if first is None:
        return None
    second = _advance(mid, first[0], first[1], new, halvings - 1)
    if second is None:
        return None
    return second[0], second[1], first[2] or second[2]


def _unfolded(pts: FloatArray, simp: IntArray) -> bool:
    """Whether every triangle is counter-clockwise and not flat (the test of a new build)."""
    det, scale = orientation(pts, simp)
    return bool((det > 1e-14 * scale).all())


def _repair(
    pts: FloatArray, simp: IntArray, nbr: IntArray
) -> tuple[IntArray, IntArray, bool] | None:
    """The unfolded triangulation made Delaunay by flips (``None``: undecided or stuck)."""
    t, j = np.nonzero(nbr >= 0)
    u = nbr[t, j]
    once = t < u
    t, j, u = t[once], j[once], u[once]
    far = simp[u, np.argmax(nbr[u] == t[:, None], axis=1)]
    side = _incircle(pts, simp[t], far)
    if (np.abs(side) <= _INCIRCLE_SLACK).any():
        return None  # cocircular to within rounding: Qhull decides
    bad = side > 0.0
    if not bad.any():
        return simp, nbr, False
    return _flip(pts, simp.copy(), nbr.copy(), t[bad], j[bad])


def _in_order(tri: Triangulation, local: IntArray, sites: FloatArray, guards: FloatArray) -> Rings:
    """The rings of ``tri`` (its sites' order) in the caller's: site ``i`` is ``local[i]``."""
    k = len(local)
    if bool((local == np.arange(k)).all()):  # the usual case: the order has not changed
        return tri.rings()
    counts = np.diff(tri.start)[local]
    start = np.zeros(k + 1, dtype=np.intp)
    np.cumsum(counts, out=start[1:])
    take = np.repeat(tri.start[local] - start[:-1], counts) + np.arange(start[-1])
    label = np.empty(k + 4, dtype=np.intp)
    label[local] = np.arange(k)
    label[k:] = np.arange(k, k + 4)
    return Rings(
        tri.centres[tri.fan_tri[take]], start, np.vstack([sites, guards]), label[tri.other[take]]
    )


def _incircle(pts: FloatArray, tri: IntArray, far: IntArray) -> FloatArray:
    """Where each vertex ``far`` lies against the circumcircle of its triangle ``tri``
    (counter-clockwise): the in-circle determinant relative to its magnitude, in ``[-1, 1]``,
    positive inside."""
    d = pts[far]
    a, b, c = pts[tri[:, 0]] - d, pts[tri[:, 1]] - d, pts[tri[:, 2]] - d
    la = a[:, 0] ** 2 + a[:, 1] ** 2
    lb = b[:, 0] ** 2 + b[:, 1] ** 2
    lc = c[:, 0] ** 2 + c[:, 1] ** 2
    bc = b[:, 0] * c[:, 1] - c[:, 0] * b[:, 1]
    ca = c[:, 0] * a[:, 1] - a[:, 0] * c[:, 1]
    ab = a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]
    det = la * bc + lb * ca + lc * ab
    # The permanent: what the determinant's rounding error is relative to (Shewchuk).
    size = (
        la * (np.abs(b[:, 0] * c[:, 1]) + np.abs(c[:, 0] * b[:, 1]))
        + lb * (np.abs(c[:, 0] * a[:, 1]) + np.abs(a[:, 0] * c[:, 1]))
        + lc * (np.abs(a[:, 0] * b[:, 1]) + np.abs(b[:, 0] * a[:, 1]))
    )
    out: FloatArray = det / size
    return out


#: Most edge flips per site in one repair before building anew.
_FLIPS_PER_SITE = 4


def _flip(
    pts: FloatArray, simp: IntArray, nbr: IntArray, bad_tri: IntArray, bad_corner: IntArray
) -> tuple[IntArray, IntArray, bool] | None:
    """Lawson's flips from the edges found not locally Delaunay, until none is left.

    Each flip replaces the two triangles on an edge by the two on the quadrilateral's other
    diagonal (an edge that is surely not locally Delaunay always has a convex quadrilateral);
    the four outer edges are then checked in turn. Flips only ever lower the triangulation's
    lifting onto the paraboloid, so they end, at the Delaunay triangulation; an edge found
    undecided (cocircular within rounding) or too many flips return ``None``: the caller
    builds anew. ``simp`` and ``nbr`` are changed in place.
    """
    k = len(pts) - 4
    budget = _FLIPS_PER_SITE * k + 16
    ok = compiled.run(_lawson, pts, simp, nbr, bad_tri, bad_corner, budget, _INCIRCLE_SLACK)
    if not ok or not _unfolded(pts, simp):
        return None
    return simp, nbr, True


@compiled.jit
def _side(pts: FloatArray, a: int, b: int, c: int, d: int) -> float:
    """:func:`_incircle` of the vertex ``d`` and the triangle ``a, b, c``."""
    dx, dy = pts[d, 0], pts[d, 1]
    ax, ay = pts[a, 0] - dx, pts[a, 1] - dy
    bx, by = pts[b, 0] - dx, pts[b, 1] - dy
    cx, cy = pts[c, 0] - dx, pts[c, 1] - dy
    la, lb, lc = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    det = la * (bx * cy - cx * by) + lb * (cx * ay - ax * cy) + lc * (ax * by - bx * ay)
    size = (
        la * (abs(bx * cy) + abs(cx * by))
        + lb * (abs(cx * ay) + abs(ax * cy))
        + lc * (abs(ax * by) + abs(bx * ay))
    )
    out: float = det / size
    return out


@compiled.jit
def _folded(pts: FloatArray, simp: IntArray) -> bool:
    """Whether a triangle is not counter-clockwise or is flat (not :func:`_unfolded`)."""
    for t in range(len(simp)):
        a, b, c = simp[t, 0], simp[t, 1], simp[t, 2]
        bx, by = pts[b, 0] - pts[a, 0], pts[b, 1] - pts[a, 1]
        cx, cy = pts[c, 0] - pts[a, 0], pts[c, 1] - pts[a, 1]
        if not bx * cy - by * cx > 1e-14 * math.hypot(bx, by) * math.hypot(cx, cy):
            return True
    return False


@compiled.jit
def _across(nbr: IntArray, u: int, t: int) -> int:
    """The corner of triangle ``u`` opposite its edge shared with ``t`` (-1: none)."""
    for jj in range(3):
        if nbr[u, jj] == t:
            return jj
    return -1


@compiled.jit
def _carry(
    old: FloatArray,
    new: FloatArray,
    simp: IntArray,
    nbr: IntArray,
    halvings: int,
    slack: float,
    budget: int,
) -> int:  # pragma: no cover - compiled; _advance is its numpy twin
    """:func:`_advance` as one compiled loop: ``-1`` give up, ``0`` no flip, ``1`` flipped.

    The step from ``old`` to ``new`` is taken whole, or, where it folds a triangle over, in
    parts along the same line, each at least ``2**-halvings`` of it; ``simp`` and ``nbr`` are
    changed in place.
    """
    m = len(simp)
    pts = new.copy()
    bad_t = np.empty(3 * m, dtype=np.intp)
    bad_j = np.empty(3 * m, dtype=np.intp)
    flipped = 0
    done, part = 0.0, 1.0
    while done < 1.0:
        trial = min(done + part, 1.0)
        for v in range(len(pts)):  # element by element: no broadcasting checks to compile
            for c in range(2):
                pts[v, c] = (
                    new[v, c] if trial == 1.0 else old[v, c] + trial * (new[v, c] - old[v, c])
                )
        if _folded(pts, simp):
            part *= 0.5
            if part < 0.5**halvings:
                return -1
            continue
        nb = 0
        for t in range(m):
            for j in range(3):
                u = nbr[t, j]
                if u > t:
                    jj = _across(nbr, u, t)
                    if jj < 0:
                        return -1  # an inconsistent table: build anew
                    side = _side(
                        pts, simp[t, j], simp[t, (j + 1) % 3], simp[t, (j + 2) % 3], simp[u, jj]
                    )
                    if abs(side) <= slack:
                        return -1  # cocircular to within rounding: Qhull decides
                    if side > 0.0:
                        bad_t[nb], bad_j[nb] = t, j
                        nb += 1
        if nb:
            if not _lawson(pts, simp, nbr, bad_t[:nb], bad_j[:nb], budget, slack):
                return -1
            if _folded(pts, simp):
                return -1  # a flip left a triangle flat: as the numpy path, build anew
            flipped = 1
        done = trial
    return flipped


@compiled.jit
def _lawson(
    pts: FloatArray,
    simp: IntArray,
    nbr: IntArray,
    bad_tri: IntArray,
    bad_corner: IntArray,
    budget: int,
    slack: float,
) -> bool:
    """The flips of :func:`_flip` (compiled where numba is, else run as Python)."""
    stack_t = np.empty(len(bad_tri) + 4 * budget + 4, dtype=np.intp)
    stack_j = np.empty(len(stack_t), dtype=np.intp)
    sp = len(bad_tri)
    for i in range(sp):
        stack_t[i], stack_j[i] = bad_tri[i], bad_corner[i]
    while sp > 0:
        sp -= 1
        t, j = stack_t[sp], stack_j[sp]
        u = nbr[t, j]
        if u < 0:
            continue
        a, b, c = simp[t, j], simp[t, (j + 1) % 3], simp[t, (j + 2) % 3]
        jj = _across(nbr, u, t)
        if jj < 0:
            return False
        d = simp[u, jj]
        side = _side(pts, a, b, c, d)
        if side < -slack:
            continue  # Delaunay by now
        if side <= slack or budget == 0:
            return False
        budget -= 1
        n_tb, n_tc = nbr[t, (j + 1) % 3], nbr[t, (j + 2) % 3]
        n_uc, n_ub = nbr[u, (jj + 1) % 3], nbr[u, (jj + 2) % 3]
        # t becomes (a, b, d), u becomes (a, d, c); each keeps its slot.
        simp[t, 0], simp[t, 1], simp[t, 2] = a, b, d
        nbr[t, 0], nbr[t, 1], nbr[t, 2] = n_uc, u, n_tc
        simp[u, 0], simp[u, 1], simp[u, 2] = a, d, c
        nbr[u, 0], nbr[u, 1], nbr[u, 2] = n_ub, n_tb, t
        for q in range(3):
            if n_uc >= 0 and nbr[n_uc, q] == u:
                nbr[n_uc, q] = t
            if n_tb >= 0 and nbr[n_tb, q] == t:
                nbr[n_tb, q] = u
        for tt, jq in ((t, 0), (t, 2), (u, 0), (u, 1)):
            stack_t[sp], stack_j[sp] = tt, jq
            sp += 1
    return True


class Triangulations:
    """The last Delaunay triangulation of each diagram, reused while it stays Delaunay.

    ``reused`` and ``built`` count the calls answered each way.
    """

    def __init__(self) -> None:
        self._kept: dict[Hashable, _Kept] = {}
        self.reused = 0
        self.built = 0

    def rings(
        self,
        key: Hashable,
        ids: IntArray | None,
        sites: FloatArray,
        box: tuple[float, float, float, float],
    ) -> Rings | None:
        """:func:`~terracover.partition.voronoi.voronoi_rings` of ``sites``, whose identities
        (distinct integers >= 0, e.g. robot indices) are ``ids``; ``None`` ids: not kept.

        The triangulation kept under ``key`` is used if it is one of these sites (see the
        module docstring); otherwise a new one is built, and kept.
        """
        kept = self._kept.get(key)
        if kept is not None and ids is not None:
            moved = kept.moved(ids, sites, box)
            if moved is not None:
                self.reused += 1
                self._kept[key], rings = moved
                return rings
        self.built += 1
        tri = delaunay(sites, box)
        if tri is None or ids is None:
            self._kept.pop(key, None)
            return None if tri is None else tri.rings()
        self._kept[key] = _Kept.of(tri, ids)
        return tri.rings()


def site_ids(robots: IntArray, site_of: IntArray) -> IntArray | None:
    """The robot at each site, where no two robots share one (else ``None``): the ``ids`` of
    :meth:`Triangulations.rings` for ``robots`` at sites ``site_of``.

    Examples
    --------
    >>> site_ids(np.array([4, 7, 9]), np.array([2, 0, 1])).tolist()
    [7, 9, 4]
    >>> site_ids(np.array([4, 7, 9]), np.array([0, 0, 1])) is None
    True
    """
    if len(site_of) == 0 or np.bincount(site_of, minlength=len(site_of)).max() != 1:
        return None
    ids = np.empty(len(site_of), dtype=np.intp)
    ids[site_of] = robots
    return ids


def steady_subset(previous: IntArray | None, required: IntArray, allowed: IntArray) -> IntArray:
    """``previous`` if it still lies between ``required`` and ``allowed``, else ``required``.

    For sets of robots (sorted indices) where any set between the two gives the same result
    and a set kept from the last step lets its triangulation be carried over: e.g. the robots
    of a piece's diagram, where ``allowed`` are those that reach the piece and ``required``
    those left after culling the ones whose cells surely miss it.

    Examples
    --------
    >>> steady_subset(np.array([1, 2, 5]), np.array([1, 5]), np.array([1, 2, 3, 5])).tolist()
    [1, 2, 5]
    >>> steady_subset(np.array([1, 2]), np.array([1, 5]), np.array([1, 2, 3, 5])).tolist()
    [1, 5]
    """
    if previous is None or len(previous) < len(required) or len(previous) > len(allowed):
        return required
    if len(previous) == 0:
        return previous  # and required is empty too
    top = int(required.max()) if len(required) else 0
    size = 1 + max(int(previous.max()), int(allowed.max()), top)
    mine = np.zeros(size, dtype=bool)
    mine[previous] = True
    ok = np.zeros(size, dtype=bool)
    ok[allowed] = True
    if mine[required].all() and ok[previous].all():
        return previous
    return required
