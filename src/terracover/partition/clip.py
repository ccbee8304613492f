"""Many rings clipped by many convex cells at once: Sutherland-Hodgman on flat arrays.

The exact backend needs ``∫_{cell ∩ piece} w phi`` for the Voronoi cells that cross a piece's
boundary. By Green's theorem that is a boundary integral over ``∂(cell ∩ piece)``, and clipping
each of the piece's rings by the cell's half-planes one after another (Sutherland-Hodgman) gives
closed polylines with exactly that integral: against one half-plane ``H``, the clipped ring is
the ring's part in ``H`` closed up by segments on ``H``'s line, and its winding number is the
ring's at every point of ``H``'s interior and 0 elsewhere. That holds for non-convex rings too
(the result may then run back and forth along a line, which integrates to nothing), so rings of
any shape work as long as exteriors run counter-clockwise and holes clockwise. The results are
not valid polygons in general: they are for integration only (the partition makes real cell
polygons with GEOS only when they are asked for).

Everything is numpy over all rings: one pass per half-plane index, no Python loop over cells;
with numba, :func:`terracover.partition.compiled.clip_rings` takes the rings one by one instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from terracover.partition import compiled

__all__ = ["clip_rings", "drop_far_vertices"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _next_in_ring(rid: IntArray) -> IntArray:
    """Index of each vertex's successor on its ring (rings contiguous in ``rid``)."""
    n = len(rid)
    nxt = np.arange(1, n + 1, dtype=np.intp)
    if n == 0:
        return nxt
    cut = np.flatnonzero(rid[1:] != rid[:-1])
    first = np.concatenate([[0], cut + 1])
    last = np.concatenate([cut, [n - 1]])
    nxt[last] = first
    return nxt


def drop_far_vertices(coords: FloatArray, rid: IntArray, box: FloatArray) -> NDArray[np.bool_]:
    """Which vertices to keep when the region clipped to lies in ``box[rid]`` (per ring).

    Each vertex outside the box is given one side it lies beyond (left, else right, else below,
    else above). A vertex given the same side as both its neighbours is left out: in a run of
    such vertices the two kept ends lie beyond that side too, so the detour through the run and
    the chord that replaces it lie in one outer half-plane, and the ring winds alike around
    every point of the box. A ring wholly beyond one side vanishes.
    """
    b = box[rid]
    x, y = coords[:, 0], coords[:, 1]
    side = np.where(
        x < b[:, 0],
        1,
        np.where(x > b[:, 2], 2, np.where(y < b[:, 1], 3, np.where(y > b[:, 3], 4, 0))),
    ).astype(np.int8)
    nxt = _next_in_ring(rid)
    prv = np.empty_like(nxt)
    prv[nxt] = np.arange(len(nxt))
    return (side == 0) | (side[prv] != side) | (side[nxt] != side)


def clip_rings(
    coords: FloatArray,
    rid: IntArray,
    plane_lo: IntArray,
    plane_n: IntArray,
    normal: FloatArray,
    offset: FloatArray,
    box: FloatArray | None = None,
    tag: IntArray | None = None,
) -> tuple[FloatArray, IntArray, IntArray]:
    """Clip rings by convex regions ``normal . q <= offset``.

    Parameters
    ----------
    coords, rid
        The rings' vertices, each ring contiguous (implicitly closed), and each vertex's ring
        (``0 .. R - 1``).
    plane_lo, plane_n
        Per ring: its region is the half-planes ``plane_lo[r] .. plane_lo[r] + plane_n[r] - 1``.
    normal, offset
        ``(m, 2)`` and ``(m,)``: the half-planes.
    box
        Optional ``(R, 4)``: a box ``xmin, ymin, xmax, ymax`` holding each ring's region;
        vertices far outside it are dropped first (:func:`drop_far_vertices`).
    tag
        Optional ``(n,)`` integers, one per vertex (default: its index).

    Returns
    -------
    coords, rid, tag
        The clipped rings (rings clipped away have no vertices left), each contiguous and in
        the order of their numbers, and the tag of the vertex each output vertex was kept from
        (``-1``: a crossing point).
    """
    if len(rid) == 0:
        return np.empty((0, 2)), np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    tag = np.arange(len(rid), dtype=np.intp) if tag is None else np.asarray(tag, dtype=np.intp)
    if compiled.ENABLED and (len(rid) < 2 or bool((rid[1:] >= rid[:-1]).all())):
        # Rings numbered in order: the compiled loop takes them one by one.
        first = np.searchsorted(rid, np.arange(len(plane_n) + 1))
        return compiled.clip_rings(coords, first, plane_lo, plane_n, normal, offset, box, tag)
    if box is not None:
        keep = drop_far_vertices(coords, rid, box)
        coords, rid, tag = coords[keep], rid[keep], tag[keep]
    # Rings renumbered by falling number of half-planes: those still to clip at pass p are then
    # the rings 0 .. active(p) - 1, the vertices a prefix; the others are set aside.
    order = np.argsort(-plane_n, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    rid = rank[rid]
    by_ring = np.argsort(rid, kind="stable")
    rid, tag = rid[by_ring], tag[by_ring]
    x, y = coords[by_ring, 0], coords[by_ring, 1]
    need, base = plane_n[order], plane_lo[order]
    nx, ny = normal[:, 0], normal[:, 1]
    done: list[tuple[FloatArray, FloatArray, IntArray, IntArray]] = []
    for p in range(int(need[0]) if len(need) else 0):
        active = int(np.searchsorted(-need, -p, side="left"))  # rings with need > p
        end = int(np.searchsorted(rid, active, side="left"))
        if end < len(rid):
            done.append((x[end:], y[end:], rid[end:], tag[end:]))
            x, y, rid, tag = x[:end], y[:end], rid[:end], tag[:end]
        plane = base[rid] + p
        s = offset[plane] - nx[plane] * x - ny[plane] * y
        inside = s >= 0.0
        if inside.all():
            continue
        nxt = _next_in_ring(rid)
        sn = s[nxt]  # the next vertex is on the same ring, so against the same plane
        cross = s * sn < 0.0
        # Each vertex's output: itself if inside, then the crossing point if its edge crosses.
        count = inside.astype(np.intp) + cross
        src = np.repeat(np.arange(len(s)), count)
        ci = np.flatnonzero(cross)
        slot = np.cumsum(count)[ci] - 1
        t = s[ci] / (s[ci] - sn[ci])
        cx = x[ci] + t * (x[nxt[ci]] - x[ci])
        cy = y[ci] + t * (y[nxt[ci]] - y[ci])
        x, y, rid, tag = x[src], y[src], rid[src], tag[src]
        x[slot], y[slot], tag[slot] = cx, cy, -1
    done.append((x, y, rid, tag))
    out = np.column_stack(
        [np.concatenate([d[0] for d in done]), np.concatenate([d[1] for d in done])]
    )
    out_rid = order[np.concatenate([d[2] for d in done])]
    by_id = np.argsort(out_rid, kind="stable")  # rings in order, as the compiled loop gives them
    return out[by_id], out_rid[by_id], np.concatenate([d[3] for d in done])[by_id]
