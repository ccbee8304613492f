"""Compiled loops (numba) for the partition's per-step work; the numpy code stays the reference.

At a few hundred robots a partition step is a few hundred numpy calls on small arrays, each
costing microseconds whatever its size, and the boundary quadrature evaluates ``exp`` and
``erfc`` through a dozen temporaries. The kernels here do the same arithmetic in single loops:

* :func:`gaussian_edge_sums`: ``∮ F_j dy`` of a Gaussian mixture over many edges (what
  :func:`terracover.partition.quadrature._ring_sums` does with ``Gaussian.x_primitives``);
* :func:`clip_rings`: Sutherland-Hodgman of many rings by their cells' half-planes (what
  :func:`terracover.partition.clip.clip_rings` does pass by pass);
* :func:`clip_to_discs` and :func:`gaussian_cap_sums`: closed polylines cut to discs, and
  the circular caps' integrals (what :mod:`terracover.partition.arcs` does in numpy);
  :func:`discs_inside` and :func:`gaussian_cut_sums`: the same cut integrated as the rings are
  walked, with no cut polyline laid out (:func:`terracover.partition.arcs.cut_ring_moments`);
* :func:`near`: a piece's boundary rings cut down to many boxes (what
  :meth:`terracover.partition.ringtree.RingTree.near` does level by level);
* :func:`fans`: each site's triangles in order around it (what
  :func:`terracover.partition.voronoi.fans` does by pointer jumping);
* :func:`cells_in_order` and :func:`bisectors`: a carried-over triangulation's circumcentres
  and Voronoi rings in the caller's order, and the rings' edges' bisectors (what
  :func:`terracover.partition.voronoi.circumcentres` and
  :meth:`terracover.partition.voronoi.Rings.half_planes` do with a dozen temporaries each);
* :func:`ring_bounds` and :func:`take_rings`: rings' boxes, and a subset of rings (what
  :class:`terracover.partition.voronoi.Rings` does with ``reduceat`` and fancy indexing);
* :func:`twin_edges`: which edges two cells share, so that :func:`gaussian_ring_sums` sums
  each once.

Loops that are sequential by nature (the edge flips of :mod:`terracover.partition.kinetic`)
are written once, compiled with :data:`jit` and called through :func:`run`, which interprets
their Python source where the kernels are not enabled.

They are used when numba can be imported and the environment variable ``TERRACOVER_COMPILED``
is not ``0`` (:data:`ENABLED`); the callers keep their numpy path, and the tests run both and
compare them (``tests/partition/test_compiled.py``). numba compiles each kernel on its first
call and caches the machine code beside this file (``__pycache__``), so only the first run on a
machine pays the compilation (a few seconds).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ENABLED",
    "bisectors",
    "carried_twins",
    "cells_in_order",
    "classify",
    "clip_rings",
    "clip_to_discs",
    "discs_inside",
    "fans",
    "gaussian_cap_sums",
    "gaussian_cut_sums",
    "gaussian_edge_sums",
    "gaussian_ring_sums",
    "jit",
    "near",
    "ring_bounds",
    "rings_leaving",
    "run",
    "split_leaving",
    "take_rings",
    "twin_edges",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

try:  # pragma: no cover - which branch depends on the installation
    import numba

    _jit: Callable[..., Any] = numba.njit(cache=True, nogil=True)
    _HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _HAVE_NUMBA = False

    def _jit(f: Any) -> Any:
        return f


#: Whether the compiled kernels are used (numba importable, ``TERRACOVER_COMPILED`` not ``0``).
ENABLED = _HAVE_NUMBA and os.environ.get("TERRACOVER_COMPILED", "1") != "0"

#: Compile a loop written in the subset of Python numba takes (lazily, cached on disk).
jit = _jit


def run(kernel: Any, *args: Any) -> Any:
    """``kernel(*args)``: compiled if :data:`ENABLED`, else its Python source, interpreted."""
    return (kernel if ENABLED else getattr(kernel, "py_func", kernel))(*args)


#: A node is outside a half-plane ``n . q <= c`` where its box's nearest corner is beyond it by
#: more than this fraction of ``1 + |c|``: far above the rounding of the clip's own test.
_PLANE_SLACK = 1e-12

_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)
_INV_SQRT_2 = 1.0 / math.sqrt(2.0)


@_jit
def _primitives(
    x: float, y: float, mux: float, muy: float, sy: float, beta: float, s: float, sign: float
) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """One component's x-primitives ``F_0, F_1, F_3`` at ``(x, y)`` on the branch ``sign``
    (``F_2 = y F_0``, ``F_4 = y F_1``, ``F_5 = y^2 F_0``)."""
    uy = (y - muy) / sy
    ny = math.exp(-0.5 * uy * uy) * (_INV_SQRT_2PI / sy)
    m = mux + beta * (y - muy)
    tt = (x - m) / s
    pdf = math.exp(-0.5 * tt * tt) * _INV_SQRT_2PI
    cdf = sign * 0.5 * math.erfc(-(sign * tt) * _INV_SQRT_2)
    return ny * cdf, ny * (m * cdf - s * pdf), ny * ((m * m + s * s) * cdf - s * (m + x) * pdf)


@_jit
def _component_sums(
    out: FloatArray,
    col: int,
    x0: float,
    y0: float,
    dx: float,
    dy: float,
    n: int,
    f: float,
    u: FloatArray,
    wu: FloatArray,
    comp: FloatArray,
    c: int,
    sign: float,
) -> None:  # pragma: no cover - compiled
    """Add component ``c``'s ``factor * sum_sub sum_q wu_q F`` of one edge to ``out[:, col]``,
    on the branch ``sign`` of the x-primitive."""
    w, mux, muy, sy, beta, s = (
        comp[c, 0],
        comp[c, 1],
        comp[c, 2],
        comp[c, 3],
        comp[c, 4],
        comp[c, 5],
    )
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    for sub in range(n):
        for q in range(len(u)):
            t = (sub + u[q]) / n
            x = x0 + t * dx
            y = y0 + t * dy
            p0, p1, p3 = _primitives(x, y, mux, muy, sy, beta, s, sign)
            wq = wu[q]
            a0 += wq * p0
            a1 += wq * p1
            a2 += wq * y * p0
            a3 += wq * p3
            a4 += wq * y * p1
            a5 += wq * y * y * p0
    g = w * f
    out[0, col] += g * a0
    out[1, col] += g * a1
    out[2, col] += g * a2
    out[3, col] += g * a3
    out[4, col] += g * a4
    out[5, col] += g * a5


@_jit
def _branch(comp: FloatArray, c: int, ax: float, ay: float) -> float:  # pragma: no cover
    """The branch of component ``c``'s x-primitive for a ring anchored at ``(ax, ay)``: the
    one whose value at the anchor is small (see ``Gaussian.x_primitives``)."""
    m = comp[c, 1] + comp[c, 4] * (ay - comp[c, 2])
    return -1.0 if (ax - m) / comp[c, 5] > 0.0 else 1.0


@_jit
def _edge_sums(
    out: FloatArray,
    r: int,
    x0: float,
    y0: float,
    dx: float,
    dy: float,
    ax: float,
    ay: float,
    n: int,
    f: float,
    u: FloatArray,
    wu: FloatArray,
    comp: FloatArray,
) -> None:  # pragma: no cover - compiled
    """Add one edge's ``factor * sum_sub sum_q wu_q F`` to row ``r`` of ``out``."""
    for c in range(comp.shape[0]):
        _component_sums(out, r, x0, y0, dx, dy, n, f, u, wu, comp, c, _branch(comp, c, ax, ay))


@_jit
def gaussian_edge_sums(
    seg: FloatArray,
    where: IntArray,
    factor: FloatArray,
    n_sub: IntArray,
    k: int,
    u: FloatArray,
    wu: FloatArray,
    comp: FloatArray,
) -> FloatArray:  # pragma: no cover - compiled
    """``(6, k)``: per row, ``sum_e factor_e sum_sub sum_q wu_q F(x, y)`` of a Gaussian mixture.

    ``seg`` is ``(E, 6)``: each edge's start, its step and its ring's anchor
    (``x0 y0 dx dy ax ay``); edge ``e`` is cut into ``n_sub[e]`` equal sub-edges, each with the
    Gauss-Legendre nodes ``u`` on ``[0, 1]`` and weights ``wu``, and adds to row ``where[e]``.
    ``comp`` is ``(C, 6)``: per component its weight, mean, ``sigma_y``, the regression slope
    ``beta`` of ``x`` on ``y`` and the conditional ``sigma`` (see ``Gaussian.kernel_terms``).
    The arrays must be C-contiguous, ``where`` and ``n_sub`` of ``numpy.intp``.
    """
    out = np.zeros((6, k))
    for e in range(len(where)):
        _edge_sums(
            out, where[e], seg[e, 0], seg[e, 1], seg[e, 2], seg[e, 3], seg[e, 4], seg[e, 5],
            n_sub[e], factor[e], u, wu, comp,
        )  # fmt: skip
    return out


@_jit
def gaussian_ring_sums(
    coords: FloatArray,
    first: IntArray,
    ring_owner: IntArray,
    k: int,
    max_edge: float,
    u: FloatArray,
    wu: FloatArray,
    comp: FloatArray,
    tag: IntArray,
    succ: IntArray,
    table: FloatArray,
    twin: IntArray,
    inside: NDArray[np.bool_],
    anchor: FloatArray,
) -> FloatArray:  # pragma: no cover - compiled
    """``(6, k)``: ``∮ F_j dy`` of closed polylines taken as they run, summed by owner.

    Ring ``r`` is ``coords[first[r]:first[r + 1]]`` (implicitly closed, anchored at its first
    vertex) and adds to row ``ring_owner[r]``; each edge is cut into sub-edges of at most
    ``max_edge``. What :func:`terracover.partition.quadrature.oriented_ring_moments` lays out
    in numpy before its edge sums.

    Static edges are summed once: a vertex's ``tag`` names the static vertex it is (``-1``:
    none; ``-2``: the edge from it is left out, a chord for an arc), ``succ`` each static
    vertex's successor on its ring. An edge from static vertex ``e``
    to ``succ[e]`` is a whole static edge, whose sums per component ``c`` and branch ``b`` (0:
    the ``+`` branch) are column ``(e * C + c) * 2 + b`` of ``table`` (``(6, E * C * 2)``),
    computed the first time they are needed (NaN until then) and kept. With ``succ`` empty
    every edge is summed.

    Edges shared by two rings are summed once: ``twin[i]`` (``-1``: none; empty: none at all)
    is the vertex whose edge is vertex ``i``'s edge run backwards (two Voronoi cells' common
    edge), in another ring. The first of the two sums it, per component, and the second ring
    takes the negative where it uses the same branch of the x-primitive (else it sums its own).
    An edge whose twin is left out (a chord) sums its own.

    With ``inside`` (per vertex; empty: all), only the edges with both ends inside are summed
    (the rest of the rings cut to discs is :func:`gaussian_cut_sums`'), and twins only where
    both are. ``anchor`` (``(R, 2)``; empty: each ring's first vertex) picks each ring's branch.
    """
    out = np.zeros((6, k))
    n_comp = comp.shape[0]
    cache = len(succ) > 0
    tagged = len(tag) > 0
    twins = len(twin) > 0
    cut = len(inside) > 0
    anchored = len(anchor) > 0
    ring_of = _ring_of(first) if twins else np.empty(0, dtype=np.intp)
    one = np.zeros((6, 1))
    for r in range(len(first) - 1):
        lo, hi = first[r], first[r + 1]
        ax, ay = (anchor[r, 0], anchor[r, 1]) if anchored else (coords[lo, 0], coords[lo, 1])
        own = ring_owner[r]
        for i in range(lo, hi):
            if tagged and tag[i] == -2:
                continue  # a chord for an arc (quadrature.ARC_CHORD)
            j = i + 1 if i + 1 < hi else lo
            if cut and not (inside[i] and inside[j]):
                continue  # not whole in its disc: gaussian_cut_sums
            dx = coords[j, 0] - coords[i, 0]
            dy = coords[j, 1] - coords[i, 1]
            if dy == 0.0:
                continue
            n = max(math.ceil(math.hypot(dx, dy) / max_edge), 1)
            x0, y0 = coords[i, 0], coords[i, 1]
            t = twin[i] if twins else -1
            if t >= 0 and cut and not _whole(inside, t, first, ring_of):
                t = -1  # the twin comes out cut: each sums its own
            if t >= 0 and tagged and tag[t] == -2:
                t = -1  # the twin is left out (a chord): this edge sums its own
            if t >= 0:
                if t < i:
                    continue  # summed with its twin, or below when the branches differ
                tr = ring_of[t]
                if anchored:
                    tx, ty = anchor[tr, 0], anchor[tr, 1]
                else:  # (anchor is empty: no read of it)
                    tx, ty = coords[first[tr], 0], coords[first[tr], 1]
                for c in range(n_comp):
                    sign = _branch(comp, c, ax, ay)
                    for row in range(6):
                        one[row, 0] = 0.0
                    _component_sums(one, 0, x0, y0, dx, dy, n, dy / n, u, wu, comp, c, sign)
                    for row in range(6):
                        out[row, own] += one[row, 0]
                    if _branch(comp, c, tx, ty) == sign:
                        for row in range(6):
                            out[row, ring_owner[tr]] -= one[row, 0]
                    else:  # the twin's ring takes the other branch: its own sum
                        t1 = t + 1 if t + 1 < first[tr + 1] else first[tr]
                        tdx = coords[t1, 0] - coords[t, 0]
                        tdy = coords[t1, 1] - coords[t, 1]
                        _component_sums(
                            out, ring_owner[tr], coords[t, 0], coords[t, 1], tdx, tdy, n,
                            tdy / n, u, wu, comp, c, -sign,
                        )  # fmt: skip
                continue
            e = tag[i] if cache else -1
            if e < 0 or tag[j] < 0 or succ[e] != tag[j]:
                _edge_sums(out, own, x0, y0, dx, dy, ax, ay, n, dy / n, u, wu, comp)
                continue
            for c in range(n_comp):
                sign = _branch(comp, c, ax, ay)
                col = (e * n_comp + c) * 2 + (0 if sign > 0.0 else 1)
                if table[0, col] != table[0, col]:
                    for row in range(6):
                        table[row, col] = 0.0
                    _component_sums(table, col, x0, y0, dx, dy, n, dy / n, u, wu, comp, c, sign)
                for row in range(6):
                    out[row, own] += table[row, col]
    return out


@_jit
def _ring_of(first: IntArray) -> IntArray:  # pragma: no cover - compiled
    """Each vertex's ring, the rings ``first[r]:first[r + 1]``."""
    out = np.empty(first[-1], dtype=np.intp)
    for r in range(len(first) - 1):
        for i in range(first[r], first[r + 1]):
            out[i] = r
    return out


@_jit
def _clip_rings(
    x: FloatArray,
    y: FloatArray,
    tag: IntArray,
    first: IntArray,
    plane_lo: IntArray,
    plane_n: IntArray,
    normal: FloatArray,
    offset: FloatArray,
    box: FloatArray,
) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:  # pragma: no cover - compiled
    n_rings = len(first) - 1
    side = np.zeros(16, dtype=np.int8)
    cap = 2 * len(x) + 16
    ox = np.empty(cap)
    oy = np.empty(cap)
    orid = np.empty(cap, dtype=np.intp)
    otag = np.empty(cap, dtype=np.intp)
    size = 0
    bx = np.empty(16)
    by = np.empty(16)
    bt = np.empty(16, dtype=np.intp)
    cx = np.empty(16)  # the ring before each pass, buffers reused from ring to ring
    cy = np.empty(16)
    ct = np.empty(16, dtype=np.intp)
    for r in range(n_rings):
        m = first[r + 1] - first[r]
        if len(bx) < 2 * m + 4:
            bx = np.empty(2 * m + 4)
            by = np.empty(2 * m + 4)
            bt = np.empty(2 * m + 4, dtype=np.intp)
        if len(box):
            # drop_far_vertices: a vertex beyond the same side of the box as both neighbours.
            if len(side) < m:
                side = np.zeros(m, dtype=np.int8)
            x0, y0, x1, y1 = box[r, 0], box[r, 1], box[r, 2], box[r, 3]
            for i in range(m):
                vx, vy = x[first[r] + i], y[first[r] + i]
                side[i] = 1 if vx < x0 else 2 if vx > x1 else 3 if vy < y0 else 4 if vy > y1 else 0
            kept = 0
            for i in range(m):
                s0 = side[i]
                if s0 == 0 or side[i - 1 if i > 0 else m - 1] != s0 or side[(i + 1) % m] != s0:
                    bx[kept] = x[first[r] + i]
                    by[kept] = y[first[r] + i]
                    bt[kept] = tag[first[r] + i]
                    kept += 1
            m = kept
        else:
            for i in range(m):
                bx[i] = x[first[r] + i]
                by[i] = y[first[r] + i]
                bt[i] = tag[first[r] + i]
        for p in range(plane_lo[r], plane_lo[r] + plane_n[r]):
            if m == 0:
                break
            nx, ny, off = normal[p, 0], normal[p, 1], offset[p]
            need = 0
            for i in range(m):
                if off - nx * bx[i] - ny * by[i] >= 0.0:
                    need += 1
            if need == m:
                continue  # the ring lies on the inner side
            # Vertices in place: the output of vertex i never overtakes vertex i + 1's input
            # unless an edge crosses, so work on a copy of the ring.
            if len(cx) < m:
                cx = np.empty(2 * m + 4)
                cy = np.empty(2 * m + 4)
                ct = np.empty(2 * m + 4, dtype=np.intp)
            for i in range(m):
                cx[i], cy[i], ct[i] = bx[i], by[i], bt[i]
            if len(bx) < 2 * m + 4:
                bx = np.empty(2 * m + 4)
                by = np.empty(2 * m + 4)
                bt = np.empty(2 * m + 4, dtype=np.intp)
            out = 0
            s = off - nx * cx[0] - ny * cy[0]
            for i in range(m):
                j = i + 1 if i + 1 < m else 0
                sn = off - nx * cx[j] - ny * cy[j]
                if s >= 0.0:
                    bx[out] = cx[i]
                    by[out] = cy[i]
                    bt[out] = ct[i]
                    out += 1
                if s * sn < 0.0:
                    t = s / (s - sn)
                    bx[out] = cx[i] + t * (cx[j] - cx[i])
                    by[out] = cy[i] + t * (cy[j] - cy[i])
                    bt[out] = -1
                    out += 1
                s = sn
            m = out
        if size + m > cap:
            cap = 2 * (size + m)
            nx_ = np.empty(cap)
            ny_ = np.empty(cap)
            nr_ = np.empty(cap, dtype=np.intp)
            nt_ = np.empty(cap, dtype=np.intp)
            for i in range(size):
                nx_[i], ny_[i], nr_[i], nt_[i] = ox[i], oy[i], orid[i], otag[i]
            ox, oy, orid, otag = nx_, ny_, nr_, nt_
        for i in range(m):
            ox[size] = bx[i]
            oy[size] = by[i]
            orid[size] = r
            otag[size] = bt[i]
            size += 1
    return ox[:size], oy[:size], orid[:size], otag[:size]


def clip_rings(
    coords: FloatArray,
    first: IntArray,
    plane_lo: IntArray,
    plane_n: IntArray,
    normal: FloatArray,
    offset: FloatArray,
    box: FloatArray | None = None,
    tag: IntArray | None = None,
) -> tuple[FloatArray, IntArray, IntArray]:
    """Rings ``coords[first[r]:first[r + 1]]`` clipped by their half-planes, in ring order.

    The same passes as :func:`terracover.partition.clip.clip_rings`: first, if ``box`` is
    given, the vertices :func:`~terracover.partition.clip.drop_far_vertices` leaves out; then
    against each half-plane ``normal . q <= offset`` a vertex is kept if inside (``s >= 0``),
    and the crossing point is added where an edge has its ends strictly on both sides. Each
    output vertex carries the ``tag`` of the vertex it was kept from (default: its index),
    or ``-1`` for a crossing point.
    """
    x, y, rid, out_tag = _clip_rings(
        coords[:, 0].copy(),
        coords[:, 1].copy(),
        np.arange(len(coords), dtype=np.intp) if tag is None else tag.astype(np.intp),
        first,
        plane_lo,
        plane_n,
        normal,
        offset,
        np.empty((0, 4)) if box is None else np.ascontiguousarray(box, dtype=np.float64),
    )
    return np.column_stack([x, y]), rid, out_tag


@_jit
def _near(
    off: IntArray,
    lo: IntArray,
    hi: IntArray,
    nbox: FloatArray,
    child_lo: IntArray,
    child_n: IntArray,
    ring_level: int,
    ring: IntArray,
    coords: FloatArray,
    boxes: FloatArray,
    plane_lo: IntArray,
    plane_n: IntArray,
    normal: FloatArray,
    offset: FloatArray,
) -> tuple[FloatArray, IntArray, IntArray, IntArray]:  # pragma: no cover - compiled
    top = len(off) - 2
    planes = len(plane_n) > 0
    cap = 1024
    out = np.empty((cap, 2))
    rid = np.empty(cap, dtype=np.intp)
    vid = np.empty(cap, dtype=np.intp)
    box_of = np.empty(cap, dtype=np.intp)
    size = 0
    n_out_rings = 0
    stack_d = np.empty(64 * (top + 2), dtype=np.intp)
    stack_i = np.empty(64 * (top + 2), dtype=np.intp)
    emit = np.empty(2, dtype=np.intp)
    for b in range(len(boxes)):
        bx0, by0, bx1, by1 = boxes[b, 0], boxes[b, 1], boxes[b, 2], boxes[b, 3]
        last_ring = -1
        sp = 0
        stack_d[0] = top
        stack_i[0] = 0
        sp = 1
        while sp > 0:
            sp -= 1
            d = stack_d[sp]
            g = off[d] + stack_i[sp]
            beyond = nbox[g, 2] < bx0 or nbox[g, 0] > bx1 or nbox[g, 3] < by0 or nbox[g, 1] > by1
            if planes and not beyond:
                for h in range(plane_lo[b], plane_lo[b] + plane_n[b]):
                    nx, ny, c = normal[h, 0], normal[h, 1], offset[h]
                    low = nx * (nbox[g, 0] if nx > 0.0 else nbox[g, 2])
                    low += ny * (nbox[g, 1] if ny > 0.0 else nbox[g, 3])
                    if low > c + _PLANE_SLACK * (1.0 + abs(c)):
                        beyond = True  # the node's box lies wholly outside this half-plane
                        break
            if beyond and d >= ring_level:
                continue  # whole rings beyond one side: nothing of the box inside them
            v0, v1 = lo[g], hi[g]
            n_emit = 0
            if beyond:  # a run of one ring: its chord
                emit[0] = v0
                emit[1] = v1
                n_emit = 1 if v1 == v0 else 2
            elif d > 0:
                # children in reverse, so that they are taken in order
                c0 = child_lo[g]
                for c in range(child_n[g] - 1, -1, -1):
                    if sp >= len(stack_d):
                        grow_d = np.empty(2 * len(stack_d), dtype=np.intp)
                        grow_i = np.empty(2 * len(stack_i), dtype=np.intp)
                        for i in range(sp):
                            grow_d[i], grow_i[i] = stack_d[i], stack_i[i]
                        stack_d, stack_i = grow_d, grow_i
                    stack_d[sp] = d - 1
                    stack_i[sp] = c0 + c
                    sp += 1
                continue
            count = n_emit if beyond else v1 - v0 + 1
            if size + count > cap:
                cap = 2 * (size + count)
                o2 = np.empty((cap, 2))
                r2 = np.empty(cap, dtype=np.intp)
                v2 = np.empty(cap, dtype=np.intp)
                b2 = np.empty(cap, dtype=np.intp)
                for i in range(size):
                    o2[i, 0], o2[i, 1], r2[i], v2[i] = out[i, 0], out[i, 1], rid[i], vid[i]
                for i in range(n_out_rings):
                    b2[i] = box_of[i]
                out, rid, vid, box_of = o2, r2, v2, b2
            for e in range(count):
                v = emit[e] if beyond else v0 + e
                r = ring[v]
                if r != last_ring:
                    last_ring = r
                    box_of[n_out_rings] = b
                    n_out_rings += 1
                out[size, 0] = coords[v, 0]
                out[size, 1] = coords[v, 1]
                rid[size] = n_out_rings - 1
                vid[size] = v
                size += 1
    return out[:size], rid[:size], box_of[:n_out_rings], vid[:size]


def near(
    levels: tuple[IntArray, IntArray, IntArray, FloatArray, IntArray, IntArray],
    ring_level: int,
    ring: IntArray,
    coords: FloatArray,
    boxes: FloatArray,
    planes: tuple[IntArray, IntArray, FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, IntArray, IntArray, IntArray]:
    """:meth:`terracover.partition.ringtree.RingTree.near_vertices` as one walk per box,
    depth first.

    ``levels`` are the tree's levels laid end to end (``off[d]`` the first node of level
    ``d``; each node's vertex range, box, first child and child count). ``planes``: each box's
    convex region as half-planes ``normal . q <= offset`` (box ``b``'s are ``plane_lo[b] ..
    plane_lo[b] + plane_n[b] - 1``); a node whose box lies wholly outside one of them is
    treated as a node beyond a side of the box (see the ringtree module).
    """
    none = np.empty(0, dtype=np.intp)
    lo, n, normal, offset = (
        (none, none, np.empty((0, 2)), np.empty(0)) if planes is None else planes
    )
    out: tuple[FloatArray, IntArray, IntArray, IntArray] = _near(
        *levels,
        ring_level,
        ring,
        coords,
        np.ascontiguousarray(boxes, dtype=np.float64),
        lo,
        n,
        normal,
        offset,
    )
    return out


@_jit
def _fans(
    simp: IntArray, nbr: IntArray, k: int
) -> tuple[bool, IntArray, IntArray, IntArray]:  # pragma: no cover - compiled
    m = len(simp)
    first_tri = np.full(k, -1, dtype=np.intp)
    counts = np.zeros(k, dtype=np.intp)
    for t in range(m):
        for c in range(3):
            v = simp[t, c]
            if v < k:
                counts[v] += 1
                if first_tri[v] < 0:
                    first_tri[v] = t
    start = np.zeros(k + 1, dtype=np.intp)
    for v in range(k):
        if counts[v] < 3:
            return False, start, start, start
        start[v + 1] = start[v] + counts[v]
    fan_tri = np.empty(start[k], dtype=np.intp)
    other = np.empty(start[k], dtype=np.intp)
    for v in range(k):
        t = first_tri[v]
        for slot in range(start[v], start[v + 1]):
            c = 0
            while c < 3 and simp[t, c] != v:
                c += 1
            if c == 3:
                return False, start, start, start  # the walk left the site's triangles
            fan_tri[slot] = t
            other[slot] = simp[t, (c + 2) % 3]
            t = nbr[t, (c + 1) % 3]
            if t < 0:
                return False, start, start, start  # a real site on the hull: its fan is open
            if t == first_tri[v] and slot != start[v + 1] - 1:
                return False, start, start, start  # a fan closes before all its triangles
        if t != first_tri[v]:
            return False, start, start, start  # the fan does not close where it began
    return True, start, fan_tri, other


def fans(simp: IntArray, nbr: IntArray, k: int) -> tuple[IntArray, IntArray, IntArray] | None:
    """:func:`terracover.partition.voronoi.fans` as one walk around each site."""
    ok, start, fan_tri, other = _fans(simp, nbr, k)
    return (start, fan_tri, other) if ok else None


@_jit
def _cells_in_order(
    pts: FloatArray,
    simp: IntArray,
    start: IntArray,
    fan_tri: IntArray,
    other: IntArray,
    local: IntArray,
) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:  # pragma: no cover - compiled
    m = len(simp)
    centres = np.empty((m, 2))
    for t in range(m):
        a, b, c = simp[t, 0], simp[t, 1], simp[t, 2]
        ax, ay = pts[a, 0], pts[a, 1]
        bax, bay = pts[b, 0] - ax, pts[b, 1] - ay
        cax, cay = pts[c, 0] - ax, pts[c, 1] - ay
        inv = 0.5 / (bax * cay - bay * cax)
        bb = bax**2 + bay**2
        cc = cax**2 + cay**2
        centres[t, 0] = ax + (cay * bb - bay * cc) * inv
        centres[t, 1] = ay + (bax * cc - cax * bb) * inv
    k = len(local)
    label = np.empty(len(pts), dtype=np.intp)
    for j in range(k, len(pts)):
        label[j] = j
    ring_start = np.empty(k + 1, dtype=np.intp)
    ring_start[0] = 0
    for i in range(k):
        label[local[i]] = i
        ring_start[i + 1] = ring_start[i] + start[local[i] + 1] - start[local[i]]
    coords = np.empty((ring_start[k], 2))
    across = np.empty(ring_start[k], dtype=np.intp)
    for i in range(k):
        s = start[local[i]]
        for e in range(ring_start[i + 1] - ring_start[i]):
            t = fan_tri[s + e]
            coords[ring_start[i] + e, 0] = centres[t, 0]
            coords[ring_start[i] + e, 1] = centres[t, 1]
            across[ring_start[i] + e] = label[other[s + e]]
    return centres, coords, ring_start, across


def cells_in_order(
    pts: FloatArray,
    simp: IntArray,
    start: IntArray,
    fan_tri: IntArray,
    other: IntArray,
    local: IntArray,
) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:
    """:func:`terracover.partition.voronoi.circumcentres` of the triangles and the Voronoi
    rings in the caller's order (what ``kinetic._in_order`` does), in one pass.

    Site ``i`` of the caller is site ``local[i]`` of the triangulation (``pts`` its sites then
    its guards; ``start, fan_tri, other`` its fans). Returns the triangles' circumcentres and
    the rings' ``coords, start`` and, for each vertex, the caller's number of the site across
    the edge that leaves it (guards keep theirs).
    """
    out: tuple[FloatArray, FloatArray, IntArray, IntArray] = _cells_in_order(
        pts, simp, start, fan_tri, other, local
    )
    return out


@_jit
def _bisectors(
    points: FloatArray, start: IntArray, other: IntArray, cells: IntArray
) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled
    size = 0
    for i in cells:
        size += start[i + 1] - start[i]
    normal = np.empty((size, 2))
    offset = np.empty(size)
    at = 0
    for i in cells:
        ox, oy = points[i, 0], points[i, 1]
        for e in range(start[i], start[i + 1]):
            fx, fy = points[other[e], 0], points[other[e], 1]
            dx, dy = fx - ox, fy - oy
            h = math.hypot(dx, dy)
            dx, dy = dx / h, dy / h
            normal[at, 0], normal[at, 1] = dx, dy
            offset[at] = dx * (0.5 * (ox + fx)) + dy * (0.5 * (oy + fy))
            at += 1
    return normal, offset


def bisectors(
    points: FloatArray, start: IntArray, other: IntArray, cells: IntArray
) -> tuple[FloatArray, FloatArray]:
    """:meth:`terracover.partition.voronoi.Rings.half_planes` of the rings ``cells`` as one
    loop over their edges, laid end to end in that order (ring ``i``'s site is ``points[i]``,
    its edge ``e`` lies on the bisector with ``points[other[e]]``)."""
    out: tuple[FloatArray, FloatArray] = _bisectors(
        points, start, other, np.ascontiguousarray(cells, dtype=np.intp)
    )
    return out


@_jit
def _ring_bounds(coords: FloatArray, start: IntArray) -> FloatArray:  # pragma: no cover
    out = np.empty((len(start) - 1, 4))
    for i in range(len(start) - 1):
        if start[i + 1] == start[i]:
            out[i, :] = np.nan  # no vertex: nothing is known of the ring
            continue
        x0 = x1 = coords[start[i], 0]
        y0 = y1 = coords[start[i], 1]
        for v in range(start[i] + 1, start[i + 1]):
            x, y = coords[v, 0], coords[v, 1]
            x0, x1 = min(x0, x), max(x1, x)
            y0, y1 = min(y0, y), max(y1, y)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = x0, y0, x1, y1
    return out


def ring_bounds(coords: FloatArray, start: IntArray) -> FloatArray:
    """:attr:`terracover.partition.voronoi.Rings.bounds` as one loop: ``xmin, ymin, xmax,
    ymax`` of each ring (NaN for a ring without vertices)."""
    out: FloatArray = _ring_bounds(coords, start)
    return out


@_jit
def _take_rings(
    coords: FloatArray, start: IntArray, index: IntArray
) -> tuple[FloatArray, IntArray]:  # pragma: no cover - compiled
    out_start = np.empty(len(index) + 1, dtype=np.intp)
    out_start[0] = 0
    for i in range(len(index)):
        out_start[i + 1] = out_start[i] + start[index[i] + 1] - start[index[i]]
    out = np.empty((out_start[-1], 2))
    for i in range(len(index)):
        s = start[index[i]]
        for v in range(out_start[i + 1] - out_start[i]):
            out[out_start[i] + v, 0] = coords[s + v, 0]
            out[out_start[i] + v, 1] = coords[s + v, 1]
    return out, out_start


def take_rings(coords: FloatArray, start: IntArray, index: IntArray) -> tuple[FloatArray, IntArray]:
    """:meth:`terracover.partition.voronoi.Rings.subset` as one loop: the rings ``index``'
    ``coords, start``."""
    out: tuple[FloatArray, IntArray] = _take_rings(
        coords, start, np.ascontiguousarray(index, dtype=np.intp)
    )
    return out


@_jit
def _twin_edges(
    start: IntArray, other: IntArray, rings: IntArray
) -> IntArray:  # pragma: no cover - compiled
    k = len(start) - 1
    pos = np.full(k, -1, dtype=np.intp)
    sub = np.empty(len(rings) + 1, dtype=np.intp)
    sub[0] = 0
    for a in range(len(rings)):
        pos[rings[a]] = a
        sub[a + 1] = sub[a] + start[rings[a] + 1] - start[rings[a]]
    twin = np.full(sub[-1], -1, dtype=np.intp)
    for a in range(len(rings)):
        i = rings[a]
        for s in range(start[i], start[i + 1]):
            j = other[s]
            if j >= k or pos[j] < 0:
                continue  # a guard, or a cell not among these rings
            for s2 in range(start[j], start[j + 1]):
                if other[s2] == i:
                    twin[sub[a] + s - start[i]] = sub[pos[j]] + s2 - start[j]
                    break
    return twin


def twin_edges(start: IntArray, other: IntArray, rings: IntArray) -> IntArray:
    """For the rings ``rings`` of Voronoi cells laid end to end (as
    :meth:`~terracover.partition.voronoi.Rings.subset` lays them), each vertex's *twin*: the
    vertex whose edge is its edge run backwards, in the ring of the cell across it, where that
    cell is among ``rings`` too (``-1`` otherwise).

    ``start`` and ``other`` are the diagram's (:class:`~terracover.partition.voronoi.Rings`):
    the edge leaving slot ``s`` of cell ``i`` is dual to the Delaunay edge from ``i`` to
    ``other[s]``, and the cells around a Delaunay edge run it in opposite directions.
    """
    out: IntArray = _twin_edges(start, other, np.ascontiguousarray(rings, dtype=np.intp))
    return out


@_jit
def _tile(v: float, n: int) -> int:  # pragma: no cover - compiled
    """``floor(v)`` clamped to ``-1 .. n + 1``, as floats first (a huge ``v`` converts safely)."""
    return math.floor(min(max(v, -1.0), n + 1.0))


@_jit
def _classify(
    bounds: FloatArray,
    grid: FloatArray,
    not_inside: IntArray,
    not_outside: IntArray,
    codes: NDArray[np.int8],
) -> NDArray[np.int8]:  # pragma: no cover - compiled
    x0, y0, tw, th = grid[0], grid[1], grid[2], grid[3]
    ny, nx = not_inside.shape[0] - 1, not_inside.shape[1] - 1
    out = np.empty(len(bounds), dtype=np.int8)
    for r in range(len(bounds)):
        b = bounds[r]
        if not (b[0] == b[0] and b[1] == b[1] and b[2] == b[2] and b[3] == b[3]):
            out[r] = codes[2]  # NaN: nothing is known of the box
            continue
        i0, j0 = _tile((b[0] - x0) / tw, nx), _tile((b[1] - y0) / th, ny)
        i1, j1 = _tile((b[2] - x0) / tw, nx), _tile((b[3] - y0) / th, ny)
        beyond = i0 < 0 or j0 < 0 or i1 >= nx or j1 >= ny
        a0, b0 = min(max(i0, 0), nx), min(max(j0, 0), ny)
        a1, b1 = min(max(i1 + 1, 0), nx), min(max(j1 + 1, 0), ny)
        if a1 <= a0 or b1 <= b0:
            out[r] = codes[0]  # wholly outside the arena
            continue
        n_out = not_outside[b1, a1] - not_outside[b0, a1] - not_outside[b1, a0]
        if n_out + not_outside[b0, a0] == 0:
            out[r] = codes[0]
            continue
        n_in = not_inside[b1, a1] - not_inside[b0, a1] - not_inside[b1, a0]
        out[r] = codes[1] if n_in + not_inside[b0, a0] == 0 and not beyond else codes[2]
    return out


def classify(
    bounds: FloatArray,
    grid: tuple[float, float, float, float],
    not_inside: IntArray,
    not_outside: IntArray,
    codes: NDArray[np.int8],
) -> NDArray[np.int8]:
    """:meth:`terracover.partition.pieces.PieceIndex.classify` as one loop over the boxes.

    ``grid`` is the tiles' origin and size ``(x0, y0, tw, th)``; the tables count the tiles
    not inside and not outside the piece (summed-area tables); ``codes`` are the outside,
    inside and mixed codes.
    """
    out: NDArray[np.int8] = _classify(
        np.ascontiguousarray(bounds, dtype=np.float64),
        np.array(grid, dtype=np.float64),
        not_inside,
        not_outside,
        codes,
    )
    return out


@_jit
def rings_leaving(
    coords: FloatArray,
    start: IntArray,
    centre: FloatArray,
    radius: FloatArray,
    only: NDArray[np.bool_],
) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    """Which rings ``coords[start[r]:start[r + 1]]`` have a vertex outside the open disc
    ``B(centre[r], radius[r])`` (the rings :func:`clip_to_discs` changes); with ``only``
    non-empty, only the rings it marks are scanned (the others: ``False``)."""
    k = len(start) - 1
    out = np.zeros(k, dtype=np.bool_)
    every = len(only) == 0
    for r in range(k):
        if not (every or only[r]):
            continue
        cx, cy, R2 = centre[r, 0], centre[r, 1], radius[r] * radius[r]
        for i in range(start[r], start[r + 1]):
            dx, dy = coords[i, 0] - cx, coords[i, 1] - cy
            if dx * dx + dy * dy >= R2:
                out[r] = True
                break
    return out


@_jit
def split_leaving(
    rid: IntArray, leaving: NDArray[np.bool_], tag: IntArray, twin: IntArray
) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray]:  # pragma: no cover - compiled
    """What :func:`terracover.partition.limited.split_leaving` does, in two passes."""
    n = len(rid)
    stay_tag = np.empty(n, dtype=np.intp)
    new = np.full(n, -1, dtype=np.intp)
    count = 0
    for i in range(n):
        if leaving[rid[i]]:
            stay_tag[i] = -2  # quadrature.ARC_CHORD: left out
            new[i] = count
            count += 1
        else:
            stay_tag[i] = tag[i] if len(tag) else -1
    sel = np.empty(count, dtype=np.intp)
    sub_rid = np.empty(count, dtype=np.intp)
    ring_rank = np.cumsum(leaving) - 1
    twins = len(twin) > 0
    stay_twin = np.full(n if twins else 0, -1, dtype=np.intp)
    sub_twin = np.full(count if twins else 0, -1, dtype=np.intp)
    for i in range(n):
        q = new[i]
        t = twin[i] if twins else -1
        if q >= 0:
            sel[q] = i
            sub_rid[q] = ring_rank[rid[i]]
            if t >= 0:
                sub_twin[q] = new[t]
        elif t >= 0 and new[t] < 0:
            stay_twin[i] = t
    return stay_tag, stay_twin, sel, sub_rid, sub_twin


@_jit
def carried_twins(
    twin: IntArray, rid: IntArray, source: IntArray
) -> IntArray:  # pragma: no cover - compiled
    """What :func:`terracover.partition.arcs.carried_twins` does, in one pass each way."""
    n = len(rid)
    pos = np.full(n, -1, dtype=np.intp)
    for o in range(len(source)):
        if source[o] >= 0:
            pos[source[o]] = o
    nxt = np.empty(n, dtype=np.intp)  # each vertex's successor on its ring
    last = n - 1
    for i in range(n - 1, -1, -1):
        if i == n - 1 or rid[i + 1] != rid[i]:
            last = i  # the last vertex of its ring
        nxt[i] = i + 1 if i < last else i
        if i == 0 or rid[i - 1] != rid[i]:
            nxt[last] = i  # the last vertex's successor: the first
    out = np.full(len(source), -1, dtype=np.intp)
    for i in range(n):
        t = twin[i]
        if t < 0 or pos[i] < 0 or pos[t] < 0 or pos[nxt[i]] < 0 or pos[nxt[t]] < 0:
            continue
        out[pos[i]] = pos[t]
    return out


@_jit
def _clip_to_discs(
    xy: FloatArray,
    tag: IntArray,
    first: IntArray,
    centre: FloatArray,
    radius: FloatArray,
    leaving: NDArray[np.bool_],
) -> tuple[FloatArray, IntArray, IntArray, FloatArray, IntArray]:  # pragma: no cover - compiled
    n_rings = len(first) - 1
    n_out = 0
    for r in range(n_rings):
        n_out += (3 if leaving[r] else 1) * (first[r + 1] - first[r])
    out = np.empty((n_out, 2))
    orid = np.empty(n_out, dtype=np.intp)
    otag = np.empty(n_out, dtype=np.intp)
    size = 0
    caps = np.empty((n_out + n_rings, 8))  # start x y, end x y, sweep, full, anchor x y
    cring = np.empty(n_out + n_rings, dtype=np.intp)
    nc = 0
    bx = np.empty(48)  # one ring's points (vertices, enterings, leavings), reused
    by = np.empty(48)
    bk = np.empty(48, dtype=np.int8)
    bt = np.empty(48, dtype=np.intp)
    before = np.empty(48)
    xs = np.empty(48, dtype=np.intp)
    for r in range(n_rings):
        lo, hi = first[r], first[r + 1]
        if not leaving[r]:
            for i in range(lo, hi):
                out[size, 0], out[size, 1], orid[size], otag[size] = xy[i, 0], xy[i, 1], r, tag[i]
                size += 1
            continue
        cx, cy, R = centre[r, 0], centre[r, 1], radius[r]
        R2 = R * R
        if len(bx) < 3 * (hi - lo):
            bx = np.empty(6 * (hi - lo))
            by = np.empty(6 * (hi - lo))
            bk = np.empty(6 * (hi - lo), dtype=np.int8)
            bt = np.empty(6 * (hi - lo), dtype=np.intp)
            before = np.empty(6 * (hi - lo))
            xs = np.empty(6 * (hi - lo), dtype=np.intp)
        # The points along the ring (as in terracover.partition.arcs.clip_to_discs).
        m = 0
        for i in range(lo, hi):
            j = i + 1 if i + 1 < hi else lo
            ax, ay = xy[i, 0] - cx, xy[i, 1] - cy
            dx, dy = xy[j, 0] - xy[i, 0], xy[j, 1] - xy[i, 1]
            A = dx * dx + dy * dy
            B = 2.0 * (dx * ax + dy * ay)
            C = ax * ax + ay * ay - R2
            ina = C < 0.0
            inb = (xy[j, 0] - cx) ** 2 + (xy[j, 1] - cy) ** 2 < R2
            disc = B * B - 4.0 * A * C
            sq = math.sqrt(max(disc, 0.0))
            A2 = 2.0 * A if A > 0.0 else 1.0
            t0, t1 = (-B - sq) / A2, (-B + sq) / A2
            through = (not ina) and (not inb) and A > 0.0 and disc > 0.0
            through = through and 0.0 < -B / A2 < 1.0 and t0 < t1  # the chord's midpoint
            bx[m], by[m], bk[m], bt[m] = xy[i, 0], xy[i, 1], 0 if ina else 1, tag[i]
            m += 1
            if ((not ina) and inb) or through:
                t = min(max(t0, 0.0), 1.0)
                bx[m], by[m], bk[m], bt[m] = xy[i, 0] + t * dx, xy[i, 1] + t * dy, 2, -1
                m += 1
            if (ina and not inb) or through:
                t = min(max(t1, 0.0), 1.0)
                bx[m], by[m], bk[m], bt[m] = xy[i, 0] + t * dx, xy[i, 1] + t * dy, 3, -2
                m += 1
        # The angle turned around the centre before each point, and the crossings.
        total = 0.0
        nx = 0
        for k in range(m):
            before[k] = total
            if bk[k] == 1 or bk[k] == 3:  # a step outside the disc (inside ones count 0)
                kn = k + 1 if k + 1 < m else 0
                ux, uy = bx[k] - cx, by[k] - cy
                vx, vy = bx[kn] - cx, by[kn] - cy
                total += math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
            if bk[k] >= 2:
                xs[nx] = k
                nx += 1
        if nx == 0:
            winds = round(total / (2.0 * math.pi))
            if winds != 0:
                caps[nc, 0], caps[nc, 1], caps[nc, 2], caps[nc, 3] = cx + R, cy, cx + R, cy
                caps[nc, 4], caps[nc, 5] = 2.0 * math.pi * winds, 1.0
                caps[nc, 6], caps[nc, 7] = cx, cy  # a whole circle: anchored at its centre
                cring[nc] = r
                nc += 1
            continue
        ring_caps, ring_start = nc, size
        for q in range(nx):
            k = xs[q]
            if bk[k] != 3:
                continue
            e = xs[q + 1 if q + 1 < nx else 0]
            sweep = before[e] - before[k] if e > k else total - before[k] + before[e]
            caps[nc, 0], caps[nc, 1], caps[nc, 2], caps[nc, 3] = bx[k], by[k], bx[e], by[e]
            caps[nc, 4], caps[nc, 5] = sweep, 0.0
            cring[nc] = r
            nc += 1
        for k in range(m):
            if bk[k] != 1:
                out[size, 0], out[size, 1], orid[size], otag[size] = bx[k], by[k], r, bt[k]
                size += 1
        for q in range(ring_caps, nc):  # arcs: anchored at their ring's first vertex
            caps[q, 6], caps[q, 7] = out[ring_start, 0], out[ring_start, 1]
    return out[:size], orid[:size], otag[:size], caps[:nc], cring[:nc]


def clip_to_discs(
    coords: FloatArray,
    first: IntArray,
    tag: IntArray,
    centre: FloatArray,
    radius: FloatArray,
    leaving: NDArray[np.bool_],
) -> tuple[FloatArray, IntArray, IntArray, FloatArray, IntArray]:
    """Rings ``coords[first[r]:first[r + 1]]`` cut to the discs ``B(centre[r], radius[r])``;
    only the rings ``leaving`` (:func:`rings_leaving`) can change.

    The same points, tags and caps as :func:`terracover.partition.arcs.clip_to_discs`, in ring
    order; the caps as ``(m, 8)`` rows ``start x, y, end x, y, sweep, full, anchor x, y`` and
    their rings (the anchor of :meth:`terracover.partition.arcs.Caps.anchored`).
    """
    return _clip_to_discs(
        np.ascontiguousarray(coords, dtype=np.float64),
        tag.astype(np.intp),
        first.astype(np.intp),
        np.ascontiguousarray(centre, dtype=np.float64),
        np.ascontiguousarray(radius, dtype=np.float64),
        leaving,
    )


@_jit
def gaussian_cap_sums(
    caps: FloatArray,
    centre: FloatArray,
    radius: FloatArray,
    owner: IntArray,
    pieces: IntArray,
    k: int,
    nodes: FloatArray,
    weights: FloatArray,
    count: IntArray,
    comp: FloatArray,
) -> FloatArray:  # pragma: no cover - compiled
    """``(6, k)``: ``∮ F_j dy`` of a Gaussian mixture on circular caps, summed by owner.

    ``caps`` rows are ``start x, y, end x, y, sweep, full, rule, anchor x, y`` (those of
    :func:`clip_to_discs`, the rule and the x-primitives' anchor), cap ``i`` on the circle
    ``centre[i]``, ``radius[i]`` and adding to row ``owner[i]``: the arc from the start turning
    by the sweep, on ``pieces[i]`` equal pieces, each with the ``count[rule]`` nodes
    ``nodes[rule]`` and weights ``weights[rule]`` on ``[0, 1]``. What
    :func:`terracover.partition.arcs.cap_moments` does with ``Gaussian.x_primitives``.
    """
    out = np.zeros((6, k))
    for i in range(len(caps)):
        cx, cy = centre[i, 0], centre[i, 1]
        th0 = math.atan2(caps[i, 1] - cy, caps[i, 0] - cx)
        rule = int(caps[i, 6])
        _arc_sums(
            out, owner[i], cx, cy, radius[i], th0, caps[i, 4], pieces[i], nodes[rule],
            weights[rule], count[rule], caps[i, 7], caps[i, 8], comp,
        )  # fmt: skip
    return out


@_jit
def _arc_sums(
    out: FloatArray,
    row: int,
    cx: float,
    cy: float,
    R: float,
    th0: float,
    sweep: float,
    n: int,
    nodes: FloatArray,
    weights: FloatArray,
    count: int,
    ax: float,
    ay: float,
    comp: FloatArray,
) -> None:  # pragma: no cover - compiled
    """Add ``∮ F_j dy`` of the arc of ``B(c, R)`` from angle ``th0`` turning by ``sweep``, on
    ``n`` equal pieces of ``count`` nodes each, to ``out[:, row]``, on the x-primitives'
    branch of the anchor ``(ax, ay)``."""
    step = sweep / n
    for c in range(comp.shape[0]):
        sign = _branch(comp, c, ax, ay)
        w, mux, muy, sig_y, beta, s = (
            comp[c, 0], comp[c, 1], comp[c, 2], comp[c, 3], comp[c, 4], comp[c, 5],
        )  # fmt: skip
        for sub in range(n):
            for q in range(count):
                t = th0 + step * (sub + nodes[q])
                x = cx + R * math.cos(t)
                y = cy + R * math.sin(t)
                g = w * R * math.cos(t) * step * weights[q]
                p0, p1, p3 = _primitives(x, y, mux, muy, sig_y, beta, s, sign)
                for j, v in enumerate((p0, p1, y * p0, p3, y * p1, y * y * p0)):
                    out[j, row] += g * v


@_jit
def _turn(ux: float, uy: float, vx: float, vy: float) -> float:  # pragma: no cover - compiled
    """The angle from ``u`` to ``v`` (both from a circle's centre), in ``(-pi, pi]``."""
    return math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)


@_jit
def _arc_rule(
    turn: float, R: float, max_edge: float, low_angle: float, high_angle: float
) -> tuple[int, int]:  # pragma: no cover - compiled
    """An arc's pieces and rule (0: the lower Gauss-Legendre rule on sub-arcs of at most
    ``low_angle``, 1: the higher on ``high_angle``, whichever takes fewer points), both on
    sub-arcs of at most ``max_edge``: what :func:`terracover.partition.arcs._cap_pieces`
    does."""
    low = max(math.ceil(turn * max(R / max_edge, 1.0 / low_angle)), 1)
    high = max(math.ceil(turn * max(R / max_edge, 1.0 / high_angle)), 1)
    return (high, 1) if 2 * high < low else (low, 0)


@_jit
def _whole(
    inside: NDArray[np.bool_], v: int, first: IntArray, ring_of: IntArray
) -> bool:  # pragma: no cover - compiled
    """Whether vertex ``v``'s edge has both ends in its disc (``inside``)."""
    r = ring_of[v]
    w = v + 1 if v + 1 < first[r + 1] else first[r]
    return inside[v] and inside[w]


@_jit
def discs_inside(
    coords: FloatArray,
    first: IntArray,
    ring_owner: IntArray,
    centre: FloatArray,
    radius: FloatArray,
    maybe: NDArray[np.bool_],
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:  # pragma: no cover - compiled
    """Which vertices of the rings ``first[r]:first[r + 1]`` lie in their rows' open discs
    ``B(centre[row], radius[row])`` (``row = ring_owner[r]``), and which rings leave theirs;
    ``maybe`` (per ring; empty: all): the rings that may, the others not scanned."""
    n_rings = len(first) - 1
    inside = np.ones(len(coords), dtype=np.bool_)
    leaving = np.zeros(n_rings, dtype=np.bool_)
    every = len(maybe) == 0
    for r in range(n_rings):
        if every or maybe[r]:
            f = ring_owner[r]
            cx, cy, R2 = centre[f, 0], centre[f, 1], radius[f] * radius[f]
            for i in range(first[r], first[r + 1]):
                dx, dy = coords[i, 0] - cx, coords[i, 1] - cy
                if dx * dx + dy * dy >= R2:
                    inside[i] = False
                    leaving[r] = True
    return inside, leaving


@_jit
def gaussian_cut_sums(
    coords: FloatArray,
    first: IntArray,
    ring_owner: IntArray,
    k: int,
    max_edge: float,
    u: FloatArray,
    wu: FloatArray,
    comp: FloatArray,
    tag: IntArray,
    inside: NDArray[np.bool_],
    leaving: NDArray[np.bool_],
    centre: FloatArray,
    radius: FloatArray,
    nodes: FloatArray,
    weights: FloatArray,
    count: IntArray,
    rules: FloatArray,
) -> FloatArray:  # pragma: no cover - compiled
    """``(6, k)``: the rest of ``∮ F_j dy`` of the rings ``leaving`` their rows' discs, cut to
    them (:func:`discs_inside`), beyond their whole edges (:func:`gaussian_ring_sums` with
    ``inside``): the parts of the other edges inside, and the arcs.

    What :func:`clip_to_discs` and the quadrature of its rings and caps give
    (:func:`gaussian_ring_sums`, :func:`gaussian_cap_sums`), without laying the cut rings out:
    each ring is walked once, the parts of its edges inside its disc summed as they come, and
    each arc where the ring enters the disc again, turning by the angle the ring turned outside
    (summed as :func:`clip_to_discs` sums it). Everything is on the ring's branch of the
    x-primitives, its disc's centre's (the ``anchor`` of its whole edges in
    :func:`gaussian_ring_sums`): all that is left of the ring lies in the disc, where the
    primitives on that branch are as small as the disc's mass allows (on the branch of a first
    vertex far outside they can be the whole marginal, and a disc in a tail lost its mass to
    rounding). A ring that never enters its disc becomes whole circles, as often as it winds
    around it, on the same branch.

    The arcs take the rules ``nodes``, ``weights``, ``count`` (lower and higher Gauss-Legendre,
    trapezoidal) of :func:`terracover.partition.arcs._rules`; ``rules`` is ``(longest sub-arc of
    the lower rule, of the higher, circle digits, least circle nodes, ell)`` of
    :mod:`terracover.partition.arcs`.
    """
    out = np.zeros((6, k))
    tagged = len(tag) > 0
    for r in range(len(first) - 1):
        if not leaving[r]:
            continue
        lo, hi = first[r], first[r + 1]
        own = ring_owner[r]
        cx, cy, R = centre[own, 0], centre[own, 1], radius[own]
        ax, ay = cx, cy  # the ring's anchor: what is left of it lies in the disc
        R2 = R * R
        # The excursion under way (from where the ring left the disc, the angle turned since),
        # the turn before the first entry (when the ring starts outside), and whether it came.
        away, lx, ly, turned = False, 0.0, 0.0, 0.0
        head, entered = 0.0, False
        for i in range(lo, hi):
            j = i + 1 if i + 1 < hi else lo
            ina, inb = inside[i], inside[j]
            if ina and inb:
                continue  # a whole edge: gaussian_ring_sums
            # Where the edge crosses the circle (as clip_to_discs finds it).
            x0, y0 = coords[i, 0], coords[i, 1]
            dx, dy = coords[j, 0] - x0, coords[j, 1] - y0
            px, py = x0 - cx, y0 - cy
            A = dx * dx + dy * dy
            B = 2.0 * (dx * px + dy * py)
            C = px * px + py * py - R2
            disc = B * B - 4.0 * A * C
            sq = math.sqrt(max(disc, 0.0))
            A2 = 2.0 * A if A > 0.0 else 1.0
            t0, t1 = (-B - sq) / A2, (-B + sq) / A2
            through = (not ina) and (not inb) and A > 0.0 and disc > 0.0
            through = through and 0.0 < -B / A2 < 1.0 and t0 < t1  # the chord's midpoint
            enter = ((not ina) and inb) or through
            leave = (ina and not inb) or through
            ex, ey = coords[j, 0], coords[j, 1]  # the end of the step from vertex i
            if enter:
                te = min(max(t0, 0.0), 1.0)
                ex, ey = x0 + te * dx, y0 + te * dy
            if not ina:  # a step outside, from vertex i
                a = _turn(px, py, ex - cx, ey - cy)
                if away:
                    turned += a
                else:
                    head += a
            if enter:
                if away:
                    _disc_arc(
                        out, own, cx, cy, R, lx, ly, turned, ax, ay, max_edge, nodes, weights,
                        count, rules, comp,
                    )  # fmt: skip
                    away = False
                entered = True
            gx, gy = coords[j, 0], coords[j, 1]  # the end of the part inside
            if leave:
                tl = min(max(t1, 0.0), 1.0)
                gx, gy = x0 + tl * dx, y0 + tl * dy
            # The part inside, from vertex i or from the entry (from a chord's vertex: none).
            if enter or (ina and not (tagged and tag[i] == -2)):
                sx, sy = (x0, y0) if ina else (ex, ey)
                sdx, sdy = gx - sx, gy - sy
                if sdy != 0.0:
                    n = max(math.ceil(math.hypot(sdx, sdy) / max_edge), 1)
                    _edge_sums(out, own, sx, sy, sdx, sdy, ax, ay, n, sdy / n, u, wu, comp)
            if leave:
                away, lx, ly = True, gx, gy
                turned = _turn(gx - cx, gy - cy, coords[j, 0] - cx, coords[j, 1] - cy)
        if away and entered:  # the excursion across the ring's start, to the first entry
            _disc_arc(
                out, own, cx, cy, R, lx, ly, turned + head, ax, ay, max_edge, nodes, weights,
                count, rules, comp,
            )  # fmt: skip
        elif not entered:  # never in the disc: whole circles, as often as it winds
            winds = round(head / (2.0 * math.pi))
            if winds != 0:
                q = rules[4] / R
                need = (rules[2] + 2.0 * math.log1p(q)) / math.asinh(q)
                m = max(math.ceil(need), int(rules[3])) * abs(winds)
                _arc_sums(
                    out, own, cx, cy, R, 0.0, 2.0 * math.pi * winds, m, nodes[2], weights[2],
                    count[2], cx, cy, comp,
                )  # fmt: skip
    return out


@_jit
def _disc_arc(
    out: FloatArray,
    row: int,
    cx: float,
    cy: float,
    R: float,
    sx: float,
    sy: float,
    sweep: float,
    ax: float,
    ay: float,
    max_edge: float,
    nodes: FloatArray,
    weights: FloatArray,
    count: IntArray,
    rules: FloatArray,
    comp: FloatArray,
) -> None:  # pragma: no cover - compiled
    """Add the arc of ``B(c, R)`` from ``(sx, sy)`` turning by ``sweep`` on its rule."""
    n, rule = _arc_rule(abs(sweep), R, max_edge, rules[0], rules[1])
    th0 = math.atan2(sy - cy, sx - cx)
    _arc_sums(
        out, row, cx, cy, R, th0, sweep, n, nodes[rule], weights[rule], count[rule], ax, ay, comp
    )
