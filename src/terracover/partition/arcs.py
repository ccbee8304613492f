"""Closed polylines cut to discs, integrated with their circular arcs exactly.

The exact backend integrates a region by Green's theorem on closed polylines whose winding
number is the region's indicator (:mod:`terracover.partition.clip`). To cut such a region to a
disc ``D = B(c, R)``, each polyline is cut to ``D`` (:func:`clip_to_discs`): its parts inside
``D`` are kept, and each *excursion* (from a point where it leaves ``D`` to the point where it
next enters) is replaced by an arc of the circle. The arc is the one homotopic to the excursion
in the plane less the open disc: it starts where the excursion leaves, ends where it enters,
and turns by the angle the excursion turns around ``c`` (the sum of the angles its segments
subtend at ``c``, each in ``(-pi, pi)`` since no segment outside ``D`` passes through ``c``;
negative: clockwise; it may exceed a whole turn). A polyline that never meets the circle is kept
if inside ``D``; outside it, it winds ``w`` times around the whole of ``D`` (its angle around
``c`` over ``2 pi``) and becomes ``w`` whole circles.

**Why the winding numbers are right.** Outside ``D`` the new curve, which lies in the convex
``D``, has winding number 0. At a point ``x`` inside ``D`` each excursion was replaced by a path
homotopic to it in the plane less the open disc, which does not hold ``x``; so the winding
number around ``x`` is unchanged. Hence the new curves wind exactly once around the points of
``region ∩ D`` and their integrals are the region's cut to the disc, whatever the region's
shape (convex cells, cells clipped to terrain, with holes).

**Integrating the arcs.** The moments are Green's theorem, ``∮ F_k dy`` with the density's
x-primitives ``F_k`` (:mod:`terracover.partition.quadrature`). The cut polyline keeps, where an
arc was, the chord from the arc's start to its end; that chord is tagged
:data:`~terracover.partition.quadrature.ARC_CHORD` and left out of the polyline's integral, and
the arc is integrated instead (:func:`cap_moments`) on the same branch of the x-primitives as
its polyline (the one of the polyline's first vertex, its *anchor*), so that the polyline and
its arcs close up (any point would serve as the anchor in exact arithmetic: the branches differ
by a function of ``y`` alone, whose integral round a closed curve is zero; but the rounding of
the sums is that of the primitives' size, so the anchor is a point where what is integrated
lies). There is no polygonal approximation of the circle. For a Gaussian mixture, with the
compiled kernels, the cut and the integrals are one pass (:func:`cut_ring_moments`): the cut
polylines are not laid out; each ring is walked once, its edges whole in the disc summed as the
uncut ring's are, the parts of the others inside the disc and the arcs as they come, all on the
branch of the disc's centre for a ring that leaves its disc (the ring's first vertex may lie far
outside, on the other side of a component's mean, where the primitives in the disc are the whole
marginal and a disc in a tail lost its mass to rounding). An arc is cut into sub-arcs no longer
than the quadrature's ``max_edge`` nor ``pi / 8``, each with Gauss-Legendre of ``order`` points
(the rule of the polygon edges; on ``pi / 8`` 4 points integrate ``cos`` and ``sin`` to 1e-13),
or, where that takes fewer points, into sub-arcs no longer than ``max_edge`` nor ``pi / 2`` with
twice the points (the error of 8 points on ``pi / 2`` is ``(pi/2)^17 (8!)^4 / (17 (16!)^3)
|f^(16)|``, 3.7e-20 for ``cos``; on ``max_edge`` it is finer than 4 points).

**Whole circles** (a disc inside its region, the common case at small radii) take the
periodic trapezoidal rule instead, which converges geometrically on analytic periodic
integrands (Trefethen and Weideman, "The exponentially convergent trapezoidal rule", SIAM
Review 2014, Theorem 3.2: error ``<= 4 pi M / (exp(N tau) - 1)`` for an integrand analytic and
bounded by ``M`` in the strip ``|Im t| < tau``). For a Gaussian mixture the x-primitives are
entire (Gaussians and ``erfc``), and on ``c + R e^{it}`` with ``R sinh(tau) = ell`` (``ell``
the smallest conditional or marginal standard deviation over ``1 + |beta|``, ``beta`` the
regression slope of a component) the arguments leave the real line by at most about one
standard deviation, so ``M`` stays near the integrand's size on the circle times
``cosh(tau) ~ ell / R``; :func:`circle_nodes` takes ``N`` with ``N tau >= 46 + 2 ln(1 + ell /
R)`` (``exp(-46) = 1e-20``), at least 8: 14 nodes for ``R = 0.025`` m on paper-exp2's density,
against 64 for Gauss-Legendre on sub-arcs of ``pi / 8``. Other densities keep Gauss-Legendre.

**Measured.** Against the region cut to the circle as a 20,000-gon (whose own area is short by
1.6e-8), random convex polygons, star-shaped polygons with holes and discs agree to 1e-7
relative in mass and first moment, for a uniform density and a Gaussian; whole circles by the
trapezoidal rule agree with Gauss-Legendre on 1 mm sub-arcs to 1e-12 for correlated Gaussians
and radii from 5 mm to 3 m, and so do arcs of any turn on their rule, to 2e-12 of the
integrand's size, the accuracy of the polygon edges' rule on the same sub-edges
(``tests/partition/test_arcs.py``; the worst of 30,000 random arcs, ``python -m
benchmarks.arcs --seed S`` for S = 1 .. 10: 1.7e-12, short arcs of a few tenths of a radian).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from terracover.errors import ArgumentError
from terracover.partition import compiled
from terracover.partition.quadrature import (
    ARC_CHORD,
    Moments,
    _gauss_legendre01,
    _moments_of,
    ring_kernel_args,
)
from terracover.partition.static_edges import StaticEdges
from terracover.world.density import Density

__all__ = [
    "Caps",
    "cap_moments",
    "carried_twins",
    "circle_nodes",
    "clip_to_discs",
    "cut_ring_moments",
    "leaving_rings",
    "ring_starts",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Longest sub-arc (rad), whatever the radius: the rule then integrates cos and sin to rounding.
_MAX_ANGLE = np.pi / 8

#: The trapezoidal rule on whole circles: ``N tau >= _CIRCLE_DIGITS + 2 ln(1 + ell / R)``
#: (``exp(-46)`` is 1e-20), and at least ``_CIRCLE_MIN`` nodes.
_CIRCLE_DIGITS = 46.0
_CIRCLE_MIN = 8

# The kinds of the points along a polyline cut to its disc.
_IN, _OUT, _ENTER, _LEAVE = 0, 1, 2, 3


class Caps:
    """Circular arcs: from ``start`` (on the circle) turning by ``sweep`` (rad,
    counter-clockwise if positive) to ``end``; each one's ring ``ring``; ``full`` arcs are
    whole circles, ``sweep / (2 pi)`` times. An arc is integrated with the x-primitives'
    branch of ``anchor`` (default: its circle's centre), its ring's: the ring's chord from
    ``start`` to ``end`` is left out (tagged :data:`~terracover.partition.quadrature.ARC_CHORD`),
    so that the arcs and the rest of the ring close up."""

    def __init__(
        self,
        start: FloatArray,
        end: FloatArray,
        ring: IntArray,
        full: NDArray[np.bool_],
        sweep: FloatArray,
        anchor: FloatArray | None = None,
    ) -> None:
        self.start, self.end, self.ring, self.full, self.sweep = start, end, ring, full, sweep
        self.anchor = anchor

    @classmethod
    def none(cls) -> Caps:
        """No caps."""
        empty = np.empty((0, 2))
        return cls(empty, empty, np.empty(0, dtype=np.intp), np.zeros(0, bool), np.empty(0))

    def anchored(self, coords: FloatArray, rid: IntArray, centre: FloatArray) -> Caps:
        """These caps anchored at the first vertex of their ring in ``coords`` (rings
        contiguous in ``rid``), whole circles at their centre (``centre[ring]``)."""
        anchor = centre[self.ring].astype(float)
        part = np.flatnonzero(~self.full)
        if len(part):
            starts = _firsts(rid)
            at = np.zeros(len(centre), dtype=np.intp)
            at[rid[starts]] = starts
            anchor[part] = coords[at[self.ring[part]]]
        return Caps(self.start, self.end, self.ring, self.full, self.sweep, anchor)


def _firsts(rid: IntArray) -> IntArray:
    """The first index of each run of equal ``rid`` (rings contiguous)."""
    return np.concatenate([[0], np.flatnonzero(rid[1:] != rid[:-1]) + 1]).astype(np.intp)


def _following(rid: IntArray) -> IntArray:
    """Each element's successor in its run of equal ``rid``, cyclically."""
    n = len(rid)
    nxt = np.arange(1, n + 1, dtype=np.intp)
    if n:
        first = _firsts(rid)
        last = np.concatenate([first[1:] - 1, [n - 1]])
        nxt[last] = first
    return nxt


def _run_sums(values: FloatArray, first: IntArray) -> tuple[FloatArray, FloatArray]:
    """Per element, the sum of the earlier ``values`` of its run; per run, its sum."""
    total = np.add.reduceat(values, first) if len(values) else np.zeros(0)
    before = np.cumsum(values) - values
    count = np.diff(np.concatenate([first, [len(values)]]))
    return before - np.repeat(before[first], count), total


def leaving_rings(
    coords: FloatArray,
    start: IntArray,
    centre: FloatArray,
    radius: FloatArray,
    only: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    """``(K,)``: which rings ``coords[start[r]:start[r + 1]]`` have a vertex outside the open
    disc ``B(centre[r], radius[r])``: the rings :func:`clip_to_discs` changes. With ``only``
    ``(K,)``, the rings it does not mark are known to stay in their discs: not scanned,
    ``False``.

    Examples
    --------
    >>> sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> leaving_rings(sq, np.array([0, 4]), np.zeros((1, 2)), np.array([1.2])).tolist()
    [True]
    >>> leaving_rings(sq, np.array([0, 4]), np.zeros((1, 2)), np.array([1.5])).tolist()
    [False]
    """
    start = np.asarray(start, dtype=np.intp)
    if compiled.ENABLED:
        mask = np.zeros(0, dtype=np.bool_) if only is None else np.asarray(only, dtype=np.bool_)
        return compiled.rings_leaving(np.ascontiguousarray(coords), start, centre, radius, mask)
    rid = np.repeat(np.arange(len(start) - 1, dtype=np.intp), np.diff(start))
    f = coords - centre[rid]
    out = np.zeros(len(radius), dtype=bool)
    out[rid[np.einsum("ij,ij->i", f, f) >= radius[rid] ** 2]] = True
    return out if only is None else out & only


def ring_starts(rid: IntArray, k: int) -> IntArray:
    """``(k + 1,)``: where each of ``k`` rings starts in ``rid`` (rings contiguous, in order).

    Raises
    ------
    ArgumentError
        Rings not in order: their starts would be another ring's (checked, since a scan by
        these starts would otherwise read vertices against the wrong rings).

    Examples
    --------
    >>> ring_starts(np.array([0, 0, 0, 2, 2]), 3).tolist()
    [0, 3, 3, 5]
    >>> ring_starts(np.array([1, 1, 0]), 2)
    Traceback (most recent call last):
    ...
    terracover.errors.ArgumentError: rings must be numbered in order: ring 0 follows ring 1
    """
    back = np.flatnonzero(rid[1:] < rid[:-1])
    if len(back):
        i = int(back[0])
        raise ArgumentError(
            f"rings must be numbered in order: ring {int(rid[i + 1])} follows ring {int(rid[i])}"
        )
    first = np.zeros(k + 1, dtype=np.intp)
    np.cumsum(np.bincount(rid, minlength=k), out=first[1:])
    return first


def carried_twins(twin: IntArray, rid: IntArray, source: IntArray) -> IntArray:
    """The twin edges (:func:`terracover.partition.compiled.twin_edges`) of rings in order
    (``rid``) after :func:`clip_to_discs`, whose vertex ``o`` is the input vertex ``source[o]``
    (negative: a point on a circle, as :func:`clip_to_discs` gives with ``tag`` the input's
    indices): an edge and its twin are kept, renumbered, where both come out whole, else
    dropped.

    An edge comes out whole when both its ends are kept: both lie in the open disc, which is
    convex, so the edge crosses no circle and nothing comes between its ends; the edge and its
    twin are the same points, so their sums still cancel. An edge of a ring that stays in its
    disc always comes out whole.

    Examples
    --------
    A unit square and a 2 x 1 rectangle sharing the edge x = 1, the rectangle cut to a disc
    around (1.5, 0.5): of radius 0.75 it holds the shared edge (both ends at 0.71) but not the
    far corners; of radius 0.6, neither end (three of its edges pass through the disc):

    >>> sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> wide = np.array([[1.0, 0.0], [3.0, 0.0], [3.0, 1.0], [1.0, 1.0]])
    >>> coords, rid = np.concatenate([sq, wide]), np.repeat([0, 1], 4)
    >>> twin = np.array([-1, 7, -1, -1, -1, -1, -1, 1])  # edge 1 is edge 7 run backwards
    >>> centre = np.array([[0.5, 0.5], [1.5, 0.5]])
    >>> for r in (0.75, 0.6):
    ...     out, out_rid, source, caps = clip_to_discs(
    ...         coords, rid, centre, np.array([np.inf, r]), np.arange(8))
    ...     kept = carried_twins(twin, rid, source)
    ...     print(r, source.tolist(), [(int(o), int(kept[o])) for o in np.flatnonzero(kept >= 0)])
    0.75 [0, 1, 2, 3, 4, -2, -1, 7] [(1, 7), (7, 1)]
    0.6 [0, 1, 2, 3, -1, -2, -1, -2, -1, -2] []
    """
    if compiled.ENABLED:
        out: IntArray = compiled.carried_twins(twin.astype(np.intp), rid, source.astype(np.intp))
        return out
    pos = np.full(len(rid), -1, dtype=np.intp)
    kept = np.flatnonzero(source >= 0)
    pos[source[kept]] = kept
    whole = (pos >= 0) & (pos[_following(rid)] >= 0)
    ok = np.flatnonzero((twin >= 0) & whole)
    ok = ok[whole[twin[ok]]]
    out = np.full(len(source), -1, dtype=np.intp)
    out[pos[ok]] = pos[twin[ok]]
    return out


def clip_to_discs(
    coords: FloatArray,
    rid: IntArray,
    centre: FloatArray,
    radius: FloatArray,
    tag: IntArray | None = None,
    leaving: NDArray[np.bool_] | None = None,
) -> tuple[FloatArray, IntArray, IntArray, Caps]:
    """Closed polylines cut to their discs ``B(centre[r], radius[r])`` (see the module).

    Parameters
    ----------
    coords, rid
        The polylines' vertices, each ring contiguous in ``rid`` (implicitly closed).
    centre, radius
        ``(K, 2)`` and ``(K,)``, indexed by ``rid``; ``radius`` ``inf``: no disc.
    tag
        Optional ``(n,)`` integers, one per vertex (default: its index).
    leaving
        Optional: :func:`leaving_rings`, if known.

    Returns
    -------
    coords, rid, tag
        The cut polylines (each ring contiguous; a ring wholly outside its disc has no
        vertices left), each vertex's tag (``-1``: a point on the circle).
    caps : Caps
        The arcs, as caps, with their rings.

    Examples
    --------
    >>> sq = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    >>> z = np.zeros(4, dtype=np.intp)
    >>> q, r, t, caps = clip_to_discs(sq, z, np.zeros((1, 2)), np.array([1.2]))
    >>> len(q), len(caps.ring)  # eight points where the edges cross the circle, four caps
    (8, 4)
    >>> q, r, t, caps = clip_to_discs(sq[::-1], z, np.array([[0.2, 0.0]]), np.array([0.5]))
    >>> len(q), caps.sweep.round(6).tolist()  # clockwise: once round the disc, negatively
    (0, [-6.283185])
    """
    n = len(coords)
    tag = np.arange(n, dtype=np.intp) if tag is None else np.asarray(tag, dtype=np.intp)
    if n == 0:
        return np.empty((0, 2)), np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp), Caps.none()
    if compiled.ENABLED and (n < 2 or bool((rid[1:] >= rid[:-1]).all())):
        # Rings numbered in order: the compiled loop takes those that leave their discs.
        first = ring_starts(rid, len(radius))
        if leaving is None:
            leaving = leaving_rings(coords, first, centre, radius)
        if not leaving.any():
            return coords, rid, tag, Caps.none()
        out, out_rid, out_tag, cap, ring = compiled.clip_to_discs(
            coords, first, tag, centre, radius, leaving
        )
        full = cap[:, 5] != 0.0
        return (
            out,
            out_rid,
            out_tag,
            Caps(cap[:, 0:2], cap[:, 2:4], ring, full, cap[:, 4], cap[:, 6:8]),
        )
    c, R = centre[rid], radius[rid]
    f = coords - c
    inside = np.einsum("ij,ij->i", f, f) < R * R
    first = _firsts(rid)
    whole = np.repeat(np.logical_and.reduceat(inside, first), np.diff(np.append(first, n)))
    keep = np.flatnonzero(whole)
    work = np.flatnonzero(~whole)
    if len(work) == 0:
        return coords, rid, tag, Caps.none()
    # The polylines that leave their discs, edge by edge: where each edge crosses the circle.
    a, w_rid, ca, Rw = coords[work], rid[work], c[work], R[work]
    nxt = _following(w_rid)
    d = a[nxt] - a
    fa = a - ca
    A = np.einsum("ij,ij->i", d, d)
    B = 2.0 * np.einsum("ij,ij->i", d, fa)
    C = np.einsum("ij,ij->i", fa, fa) - Rw * Rw
    disc = B * B - 4.0 * A * C
    sq = np.sqrt(np.maximum(disc, 0.0))
    A2 = np.where(A > 0.0, 2.0 * A, 1.0)
    t0, t1 = (-B - sq) / A2, (-B + sq) / A2
    ina = inside[work]
    inb = ina[nxt]
    # Both ends outside (or on the circle): the chord lies wholly in the edge or wholly off it,
    # and its midpoint says which (its ends may round to the edge's, from a vertex on the circle).
    mid = -B / A2
    through = ~ina & ~inb & (A > 0.0) & (disc > 0.0) & (mid > 0.0) & (mid < 1.0) & (t0 < t1)
    enter = (~ina & inb) | through
    leave = (ina & ~inb) | through
    t_enter = np.clip(t0, 0.0, 1.0)
    t_leave = np.clip(t1, 0.0, 1.0)
    # The points along each polyline: each vertex, then where its edge enters and leaves.
    count = 1 + enter.astype(np.intp) + leave
    base = np.cumsum(count) - count
    m = int(count.sum())
    pts = np.empty((m, 2))
    kind = np.empty(m, dtype=np.int8)
    ptag = np.full(m, -1, dtype=np.intp)
    pts[base], kind[base], ptag[base] = a, np.where(ina, _IN, _OUT), tag[work]
    e = np.flatnonzero(enter)
    pts[base[e] + 1], kind[base[e] + 1] = a[e] + t_enter[e, None] * d[e], _ENTER
    s = np.flatnonzero(leave)
    at = base[s] + 1 + enter[s]
    pts[at], kind[at], ptag[at] = a[s] + t_leave[s, None] * d[s], _LEAVE, ARC_CHORD
    p_rid = np.repeat(w_rid, count)
    # The angle each step from a point to the next subtends at the centre.
    p_first = _firsts(p_rid)
    u = pts - centre[p_rid]
    v = u[_following(p_rid)]
    turn = np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], np.einsum("ij,ij->i", u, v))
    turn[(kind == _IN) | (kind == _ENTER)] = 0.0  # only the steps outside are summed
    before, total = _run_sums(turn, p_first)
    ring_total = np.repeat(total, np.diff(np.append(p_first, m)))
    # Caps: from where a polyline leaves its disc to where it next enters (crossings alternate).
    x = np.flatnonzero(kind >= _ENTER)
    x_next = x[_following(p_rid[x])] if len(x) else x
    out_ = kind[x] == _LEAVE
    lo, hi = x[out_], x_next[out_]
    sweep = np.where(hi > lo, before[hi] - before[lo], ring_total[lo] - before[lo] + before[hi])
    # Polylines that never meet their circle (all outside): whole circles, as often as they wind.
    met = np.zeros(len(total), dtype=bool)
    met[np.searchsorted(p_first, x, side="right") - 1] = True
    winds = np.rint(total / (2.0 * np.pi))
    round_ = np.flatnonzero(~met & (winds != 0.0))
    r_round = p_rid[p_first[round_]]
    on = centre[r_round] + np.column_stack([radius[r_round], np.zeros(len(r_round))])
    caps = Caps(
        np.concatenate([pts[lo], on]),
        np.concatenate([pts[hi], on]),
        np.concatenate([p_rid[lo], r_round]).astype(np.intp),
        np.concatenate([np.zeros(len(lo), bool), np.ones(len(r_round), bool)]),
        np.concatenate([sweep, 2.0 * np.pi * winds[round_]]),
    )
    shown = kind != _OUT
    out = np.concatenate([coords[keep], pts[shown]])
    out_rid = np.concatenate([rid[keep], p_rid[shown]]).astype(np.intp)
    out_tag = np.concatenate([tag[keep], ptag[shown]])
    return out, out_rid, out_tag, caps.anchored(out, out_rid, centre)


def _within(counts: IntArray) -> IntArray:
    """``0 .. counts[i] - 1`` for each ``i``, concatenated."""
    total = int(counts.sum())
    return np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)


def circle_nodes(radius: FloatArray, density: Density) -> IntArray | None:
    """Nodes of the periodic trapezoidal rule on whole circles of ``radius`` (see the module),
    or ``None`` where the density is no Gaussian mixture (whole circles then take the arcs'
    rule).

    Examples
    --------
    >>> from terracover.world.density import Gaussian, Uniform
    >>> circle_nodes(np.array([0.025, 0.25, 2.5]), Gaussian([0.0, 0.0], 0.3 * np.eye(2))).tolist()
    [14, 32, 214]
    >>> circle_nodes(np.array([0.1]), Uniform(1.0)) is None
    True
    """
    terms = density.kernel_terms()
    if terms is None:
        return None
    q = _circle_scale(terms) / np.asarray(radius, dtype=float)
    need = (_CIRCLE_DIGITS + 2.0 * np.log1p(q)) / np.arcsinh(q)
    return np.maximum(np.ceil(need), _CIRCLE_MIN).astype(np.intp)


def _circle_scale(terms: FloatArray) -> float:
    """``ell`` of a Gaussian mixture's kernel terms (see the module): the x-primitives are
    entire, and along ``z = c + R e^{it}`` with ``|Im t| <= tau``, ``R sinh(tau) = ell``, their
    arguments move off the real line by at most about one length scale."""
    return float(np.min(np.minimum(terms[:, 3], terms[:, 5]) / (1.0 + np.abs(terms[:, 4]))))


#: The rules of the arcs (see :func:`_cap_pieces`).
_GAUSS, _GAUSS_HIGH, _TRAPEZOID = 0, 1, 2

#: Longest sub-arc (rad) of the higher Gauss-Legendre rule (twice the points).
_MAX_ANGLE_HIGH = np.pi / 2


def _cap_pieces(
    caps: Caps, R: FloatArray, density: Density, edge: float
) -> tuple[IntArray, NDArray[np.int8]]:
    """Per arc, its rule and its pieces: Gauss-Legendre of ``order`` points on sub-arcs no
    longer than ``edge`` nor ``_MAX_ANGLE``, or, where that takes fewer points, of twice the
    points on sub-arcs no longer than ``edge`` nor ``_MAX_ANGLE_HIGH`` (as accurate on each
    count: 8 points on ``pi / 2`` integrate ``cos`` to 3.7e-20); for whole circles of a Gaussian
    mixture, the trapezoidal rule's nodes."""
    turn = np.abs(caps.sweep)
    low = np.maximum(np.ceil(turn * np.maximum(R / edge, 1.0 / _MAX_ANGLE)), 1).astype(np.intp)
    high = np.maximum(np.ceil(turn * np.maximum(R / edge, 1.0 / _MAX_ANGLE_HIGH)), 1)
    high = high.astype(np.intp)
    rule = np.where(2 * high < low, _GAUSS_HIGH, _GAUSS).astype(np.int8)
    pieces = np.where(rule == _GAUSS_HIGH, high, low)
    whole = np.flatnonzero(caps.full)
    nodes = circle_nodes(R[whole], density) if len(whole) else None
    if nodes is not None:
        turns = np.rint(turn[whole] / (2.0 * np.pi)).astype(np.intp)
        pieces[whole] = nodes * np.maximum(turns, 1)
        rule[whole] = _TRAPEZOID
    return pieces, rule


def _rules(order: int) -> tuple[FloatArray, FloatArray, IntArray]:
    """The rules' nodes and weights on ``[0, 1]``, ``(3, 2 order)`` padded, and their counts."""
    nodes, weights = np.zeros((3, 2 * order)), np.zeros((3, 2 * order))
    nodes[0, :order], weights[0, :order] = _gauss_legendre01(order)
    nodes[1], weights[1] = _gauss_legendre01(2 * order)
    weights[2, 0] = 1.0
    return nodes, weights, np.array([order, 2 * order, 1], dtype=np.intp)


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
    """Moments of the arcs, summed into ``owner[caps.ring]`` of ``k`` rows (see the module):
    what they add to their rings, whose chords (``ARC_CHORD``) are left out.

    ``density`` must have x-primitives; ``edge`` is the longest sub-arc (m).
    """
    sums = np.zeros((6, k))
    m = len(caps.ring)
    terms = density.kernel_terms() if compiled.ENABLED and m else None
    nodes, weights, count = _rules(order)
    if terms is not None:
        R = np.ascontiguousarray(radius[caps.ring], dtype=np.float64)
        pieces, rule = _cap_pieces(caps, R, density, edge)
        anchor = centre[caps.ring] if caps.anchor is None else caps.anchor
        rows = np.column_stack([caps.start, caps.end, caps.sweep, caps.full, rule, anchor])
        sums = compiled.gaussian_cap_sums(
            np.ascontiguousarray(rows, dtype=np.float64),
            np.ascontiguousarray(centre[caps.ring]),
            R,
            owner[caps.ring].astype(np.intp),
            pieces,
            k,
            nodes,
            weights,
            count,
            terms,
        )
    elif m:
        c, R = centre[caps.ring], radius[caps.ring]
        th0 = np.arctan2(caps.start[:, 1] - c[:, 1], caps.start[:, 0] - c[:, 0])
        sweep = caps.sweep
        row = owner[caps.ring]
        # The arc, counter-clockwise: q = c + R (cos t, sin t), dy = R cos t dt, each piece with
        # its rule's nodes (the trapezoidal rule: one node per piece).
        pieces, rule = _cap_pieces(caps, R, density, edge)
        per = count[rule]
        cap = np.repeat(np.arange(m), pieces * per)
        j = np.repeat(_within(pieces), per[np.repeat(np.arange(m), pieces)])
        node = _within(np.repeat(per, pieces))
        uu, ww = nodes[rule[cap], node], weights[rule[cap], node]
        t = th0[cap] + sweep[cap] * (j + uu) / pieces[cap]
        x = c[cap, 0] + R[cap] * np.cos(t)
        y = c[cap, 1] + R[cap] * np.sin(t)
        dy = R[cap] * np.cos(t) * sweep[cap] / pieces[cap] * ww
        at = c if caps.anchor is None else caps.anchor
        F = density.x_primitives(x, y, anchor=(at[cap, 0], at[cap, 1]))
        assert F is not None
        for kk in range(6):
            sums[kk] += np.bincount(row[cap], F[kk] * dy, minlength=k)
    second = np.stack([sums[3], sums[4], sums[4], sums[5]], axis=-1).reshape(k, 2, 2)
    return Moments(sums[0].copy(), np.column_stack([sums[1], sums[2]]), second)


def cut_ring_moments(
    coords: FloatArray,
    rid: IntArray,
    owner: IntArray,
    k: int,
    terms: FloatArray,
    centre: FloatArray,
    radius: FloatArray,
    *,
    edge: float,
    order: int,
    tag: IntArray | None = None,
    static: StaticEdges | None = None,
    twin: IntArray | None = None,
    maybe: NDArray[np.bool_] | None = None,
) -> Moments:
    """The moments of closed polylines cut to their rows' discs, in one compiled pass.

    What :func:`clip_to_discs` and the quadrature of the cut polylines and their arcs
    (:func:`~terracover.partition.quadrature.oriented_ring_moments` with the chords left out,
    :func:`cap_moments`) give, for a Gaussian mixture of kernel terms ``terms``: ring ``r``
    (numbered in order) of row ``owner[r]`` of ``k`` is cut to ``B(centre[row], radius[row])``
    (``(k, 2)`` and ``(k,)``; ``inf``: no disc) and integrated as it is walked
    (:func:`~terracover.partition.compiled.gaussian_cut_sums`), each arc on its ring's
    branch of the x-primitives (a ring that leaves its disc: the centre's, in the disc as the
    laid-out cut's anchor is); ``edge`` is the longest (sub-)edge, ``tag``, ``static`` and
    ``twin`` as for ``oriented_ring_moments``; ``maybe`` (per ring): the rings that may leave
    their discs, if known. The same moments up to rounding.
    """
    if len(coords) == 0:  # no ring at all: no first vertex to anchor or flag
        return _moments_of(np.zeros((6, k)), k)
    args = ring_kernel_args(coords, rid, owner, terms, edge, order, tag, static, twin)
    first, ring_owner = args.first, args.ring_owner
    flags = np.zeros(0, dtype=np.bool_) if maybe is None else maybe[rid[first[:-1]]]
    c = np.ascontiguousarray(centre, dtype=np.float64)
    R = np.ascontiguousarray(radius, dtype=np.float64)
    inside, leaving = compiled.discs_inside(coords, first, ring_owner, c, R, flags)
    # The rings that leave their discs take their disc's centre's branch (see gaussian_cut_sums).
    anchor = np.ascontiguousarray(coords[first[:-1]], dtype=np.float64)
    anchor[leaving] = c[ring_owner[leaving]]
    sums = args.sums(k, inside, anchor)
    if leaving.any():
        nodes, weights, count = _rules(order)
        rules = np.array(
            [_MAX_ANGLE, _MAX_ANGLE_HIGH, _CIRCLE_DIGITS, _CIRCLE_MIN, _circle_scale(terms)]
        )
        sums += compiled.gaussian_cut_sums(
            coords, first, ring_owner, k, edge, args.u, args.wu, terms, args.tag, inside, leaving,
            c, R, nodes, weights, count, rules,
        )  # fmt: skip
    return _moments_of(sums, k)
