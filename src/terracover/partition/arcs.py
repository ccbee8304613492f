"""Convex polygons cut to discs, integrated with their circular arcs exactly.

Let ``P`` be a convex polygon (counter-clockwise) holding the centre ``c`` of a disc
``D = B(c, R)``. Seen from ``c``, ``P ∩ D`` is star-shaped: its boundary at angle ``theta`` is
at ``min(rho_P(theta), R)``. So it is the polygon ``Q`` whose vertices are, edge by edge, where
each edge of ``P`` enters and leaves ``D`` (:func:`cut_to_disc`), plus one *cap* for every
stretch where ``P`` reaches beyond ``R``: the region between the chord from the point where
an edge leaves ``D`` to the point where the next one enters, and the circle's arc between them.
If no edge meets ``D``, ``D`` lies in ``P`` and is one cap round the whole circle.

A cap's moments are Green's theorem on its closed boundary, the arc counter-clockwise then the
chord back (:func:`cap_moments`): ``∮ F_k dy`` with the density's x-primitives ``F_k``,
Gauss-Legendre on sub-arcs and sub-chords no longer than the quadrature's ``max_edge`` (and
sub-arcs of at most ``pi / 8``), the same rule the polygon edges get
(:mod:`terracover.partition.quadrature`). There is no polygonal approximation of the circle:
against the cut polygon with the circle as a 20,000-gon (whose own area is short by
1.6e-8), 200 random polygons and discs agree to 2e-8 relative in mass and first moment, for a
uniform density and a Gaussian (``tests/partition/test_arcs.py``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from terracover.partition.quadrature import Moments
from terracover.world.density import Density

__all__ = ["Caps", "cap_moments", "cut_to_disc"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Longest sub-arc (rad), whatever the radius: the rule then integrates cos and sin to rounding.
_MAX_ANGLE = np.pi / 8


class Caps:
    """Circular caps: ``start`` (where the arc starts, on the circle), ``end`` (where it ends),
    each cap's ring ``ring``; ``full`` caps are whole circles (``start`` = ``end``)."""

    def __init__(
        self, start: FloatArray, end: FloatArray, ring: IntArray, full: NDArray[np.bool_]
    ) -> None:
        self.start, self.end, self.ring, self.full = start, end, ring, full


def cut_to_disc(
    coords: FloatArray, rid: IntArray, centre: FloatArray, radius: FloatArray
) -> tuple[FloatArray, IntArray, Caps]:
    """Convex rings (each contiguous in ``rid``, counter-clockwise, holding its disc's centre)
    cut to their discs ``B(centre[r], radius[r])``: the polygons ``Q`` and the caps.

    Returns
    -------
    coords, rid
        ``Q``'s vertices and rings (a ring wholly outside its disc's reach has none).
    caps : Caps

    Examples
    --------
    >>> sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    >>> q, r, caps = cut_to_disc(sq, np.zeros(4, dtype=np.intp), np.zeros((1, 2)), np.array([1.2]))
    >>> len(q), len(caps.ring)  # eight points where the edges cross the circle, four caps
    (8, 4)
    """
    n = len(coords)
    if n == 0:
        empty = np.empty((0, 2))
        return empty, np.empty(0, dtype=np.intp), Caps(empty, empty, rid[:0], np.zeros(0, bool))
    cut = np.flatnonzero(rid[1:] != rid[:-1]) + 1
    first = np.concatenate([[0], cut])
    last = np.concatenate([cut - 1, [n - 1]])
    nxt = np.arange(1, n + 1)
    nxt[last] = first
    a, d = coords, coords[nxt] - coords
    c, R = centre[rid], radius[rid]
    f = a - c
    A = np.einsum("ij,ij->i", d, d)
    B = 2.0 * np.einsum("ij,ij->i", d, f)
    C = np.einsum("ij,ij->i", f, f) - R * R
    disc = B * B - 4.0 * A * C
    ok = (A > 0.0) & (disc > 0.0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    A2 = np.where(ok, 2.0 * A, 1.0)
    t0 = np.maximum((-B - sq) / A2, 0.0)
    t1 = np.minimum((-B + sq) / A2, 1.0)
    ok &= t0 < t1
    idx = np.flatnonzero(ok)
    enter = a[idx] + t0[idx, None] * d[idx]
    leave = a[idx] + t1[idx, None] * d[idx]
    q = np.stack([enter, leave], axis=1).reshape(-1, 2)
    q_rid = np.repeat(rid[idx], 2)
    # Caps: from where an edge leaves the disc to where the next edge (of those inside) enters.
    ring = rid[idx]
    if len(idx):
        cut_k = np.flatnonzero(ring[1:] != ring[:-1]) + 1
        g_first = np.concatenate([[0], cut_k])
        g_last = np.concatenate([cut_k - 1, [len(idx) - 1]])
        following = np.arange(1, len(idx) + 1)
        following[g_last] = g_first
    else:
        following = np.empty(0, dtype=np.intp)
    scale = R[idx] if len(idx) else np.empty(0)
    gap = np.hypot(*(enter[following] - leave).T) if len(idx) else np.empty(0)
    open_ = (t1[idx] < 1.0) & (gap > 1e-12 * scale)
    start, end = leave[open_], enter[following[open_]]
    cap_ring = ring[open_]
    # Rings with vertices but no edge meeting the disc hold it whole.
    has = np.zeros(int(rid.max()) + 1, dtype=bool)
    has[rid] = True
    met = np.zeros_like(has)
    met[ring] = True
    whole = np.flatnonzero(has & ~met)
    on = centre[whole] + np.column_stack([radius[whole], np.zeros(len(whole))])
    caps = Caps(
        np.concatenate([start, on]),
        np.concatenate([end, on]),
        np.concatenate([cap_ring, whole]).astype(np.intp),
        np.concatenate([np.zeros(len(start), bool), np.ones(len(whole), bool)]),
    )
    return q, q_rid, caps


def _within(counts: IntArray) -> IntArray:
    """``0 .. counts[i] - 1`` for each ``i``, concatenated."""
    total = int(counts.sum())
    return np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)


def cap_moments(
    caps: Caps,
    centre: FloatArray,
    radius: FloatArray,
    owner: IntArray,
    k: int,
    density: Density,
    edge: float,
    order: int,
) -> Moments:
    """Moments of the caps, summed into ``owner[caps.ring]`` of ``k`` rows (see the module).

    ``density`` must have x-primitives; ``edge`` is the longest sub-arc / sub-chord (m).
    """
    sums = np.zeros((6, k))
    m = len(caps.ring)
    if m:
        u, w = np.polynomial.legendre.leggauss(order)
        u, w = 0.5 * (u + 1.0), 0.5 * w
        c, R = centre[caps.ring], radius[caps.ring]
        th0 = np.arctan2(caps.start[:, 1] - c[:, 1], caps.start[:, 0] - c[:, 0])
        th1 = np.arctan2(caps.end[:, 1] - c[:, 1], caps.end[:, 0] - c[:, 0])
        sweep = np.where(caps.full, 2.0 * np.pi, np.mod(th1 - th0, 2.0 * np.pi))
        row = owner[caps.ring]
        # The arc, counter-clockwise: q = c + R (cos t, sin t), dy = R cos t dt.
        pieces = np.maximum(np.ceil(sweep * np.maximum(R / edge, 1.0 / _MAX_ANGLE)), 1)
        pieces = pieces.astype(np.intp)
        cap = np.repeat(np.arange(m), pieces * order)
        j = np.repeat(_within(pieces), order)
        uu = np.tile(u, int(pieces.sum()))
        ww = np.tile(w, int(pieces.sum()))
        t = th0[cap] + sweep[cap] * (j + uu) / pieces[cap]
        x = c[cap, 0] + R[cap] * np.cos(t)
        y = c[cap, 1] + R[cap] * np.sin(t)
        dy = R[cap] * np.cos(t) * sweep[cap] / pieces[cap] * ww
        F = density.x_primitives(x, y, anchor=(c[cap, 0], c[cap, 1]))
        assert F is not None
        for kk in range(6):
            sums[kk] += np.bincount(row[cap], F[kk] * dy, minlength=k)
        # The chord back, from the arc's end to its start (none for a whole circle).
        chord = np.flatnonzero(~caps.full)
        if len(chord):
            a, b = caps.end[chord], caps.start[chord]
            length = np.hypot(*(b - a).T)
            pieces = np.maximum(np.ceil(length / edge), 1).astype(np.intp)
            cap = np.repeat(np.arange(len(chord)), pieces * order)
            j = np.repeat(_within(pieces), order)
            uu = np.tile(u, int(pieces.sum()))
            ww = np.tile(w, int(pieces.sum()))
            s = (j + uu) / pieces[cap]
            x = a[cap, 0] + s * (b[cap, 0] - a[cap, 0])
            y = a[cap, 1] + s * (b[cap, 1] - a[cap, 1])
            dy = (b[cap, 1] - a[cap, 1]) / pieces[cap] * ww
            cc = c[chord]
            F = density.x_primitives(x, y, anchor=(cc[cap, 0], cc[cap, 1]))
            assert F is not None
            for kk in range(6):
                sums[kk] += np.bincount(row[chord][cap], F[kk] * dy, minlength=k)
    second = np.stack([sums[3], sums[4], sums[4], sums[5]], axis=-1).reshape(k, 2, 2)
    return Moments(sums[0].copy(), np.column_stack([sums[1], sums[2]]), second)
