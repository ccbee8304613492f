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

Everything is numpy over all rings: one pass per half-plane index, no Python loop over cells.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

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
) -> tuple[FloatArray, IntArray]:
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

    Returns
    -------
    coords, rid
        The clipped rings (rings clipped away have no vertices left), each contiguous.
    """
    if len(rid) == 0:
        return np.empty((0, 2)), np.empty(0, dtype=np.intp)
    if box is not None:
        keep = drop_far_vertices(coords, rid, box)
        coords, rid = coords[keep], rid[keep]
    # Rings with more half-planes first: those whose planes are used up form a tail to set aside.
    need = plane_n[rid]
    if len(need) and need.min() != need.max():
        by_planes = np.argsort(-need, kind="stable")
        coords, rid, need = coords[by_planes], rid[by_planes], need[by_planes]
    base = plane_lo[rid]
    done_c: list[FloatArray] = []
    done_r: list[IntArray] = []
    p = 0
    while len(rid):
        end = int(np.searchsorted(-need, -p, side="left"))  # need > p for the first `end`
        if end < len(rid):
            done_c.append(coords[end:])
            done_r.append(rid[end:])
            coords, rid, need, base = coords[:end], rid[:end], need[:end], base[:end]
            if end == 0:
                break
        plane = base + p
        d = normal[plane]
        s = offset[plane] - d[:, 0] * coords[:, 0] - d[:, 1] * coords[:, 1]
        p += 1
        inside = s >= 0.0
        if inside.all():
            continue
        nxt = _next_in_ring(rid)
        sn = s[nxt]  # the next vertex is on the same ring, so against the same plane
        cross = s * sn < 0.0
        count = inside.astype(np.intp) + cross
        at = np.cumsum(count) - count  # where each vertex's output starts
        out = np.empty((int(count.sum()), 2))
        out[at[inside]] = coords[inside]
        ci = np.flatnonzero(cross)
        t = s[ci] / (s[ci] - sn[ci])
        out[at[ci] + inside[ci]] = coords[ci] + t[:, None] * (coords[nxt[ci]] - coords[ci])
        coords = out
        rid = np.repeat(rid, count)
        need = np.repeat(need, count)
        base = np.repeat(base, count)
    c = np.concatenate(done_c) if done_c else np.empty((0, 2))
    r = np.concatenate(done_r) if done_r else np.empty(0, dtype=np.intp)
    return c, r
