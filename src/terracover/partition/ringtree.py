"""A piece's boundary rings as a tree of vertex runs, for cutting them down to many boxes at once.

Clipping a piece's rings by a Voronoi cell (:func:`terracover.partition.clip.clip_rings`) costs
per vertex, and only the winding numbers inside the cell matter. A run of consecutive vertices
that lies wholly beyond one side of the cell's bounding box (left of it, right of it, below or
above) can be replaced by its chord, first vertex to last: run and chord lie in one outer
half-plane, so the ring winds alike around every point of the box. A ring wholly beyond one side
winds around none of it and is left out.

:class:`RingTree` splits every ring into runs of :data:`LEAF` vertices and groups them
:data:`FANOUT` at a time up to one root per ring, then the rings (in Z-order) up to a single
root, each node with its bounding box (built once per piece). :meth:`RingTree.near` walks it for
many boxes at once, level by level: a group of whole rings whose box misses the query box on one
side is left out, a run of one ring that does becomes its chord, any other node its children, a
leaf its vertices. The result keeps every ring's order, so it is a valid input for the clipping,
and its size grows with the boundary near the box, not with the whole terrain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from terracover.partition import compiled

__all__ = ["FANOUT", "LEAF", "RingTree"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Vertices per leaf run, and children per node (16 and 4 measured best of 4-32 and 4-8 at
#: n = 100 on paper-exp2, by a little; 10,000 does not mind).
LEAF = 16
FANOUT = 4


@dataclass(frozen=True, eq=False)
class _Level:
    """Nodes of one level: vertex range ``lo .. hi`` (inclusive), bounding box, children."""

    lo: IntArray
    hi: IntArray
    box: FloatArray  # (nodes, 4): xmin, ymin, xmax, ymax
    child_lo: IntArray  # first child in the level below (leaves: their first vertex)
    child_n: IntArray


def _beyond(node: FloatArray, box: FloatArray) -> NDArray[np.bool_]:
    """Whether each node's box lies wholly beyond one side of the query box (row by row)."""
    return (
        (node[:, 2] < box[:, 0])
        | (node[:, 0] > box[:, 2])
        | (node[:, 3] < box[:, 1])
        | (node[:, 1] > box[:, 3])
    )


def _within(count: IntArray) -> IntArray:
    """``concatenate([arange(c) for c in count])``: each item's place in its group."""
    return np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)


def _group(ring: IntArray, size: int) -> tuple[IntArray, IntArray]:
    """Split items (ordered, ``ring`` non-decreasing) into groups of at most ``size`` items of
    one ring: each group's first item and item count."""
    n = len(ring)
    new_ring = np.ones(n, dtype=bool)
    new_ring[1:] = ring[1:] != ring[:-1]
    ring_first = np.flatnonzero(new_ring)
    pos = np.arange(n) - np.repeat(ring_first, np.diff(np.append(ring_first, n)))
    first = np.flatnonzero(pos % size == 0)
    return first, np.diff(np.append(first, n))


def _spread(v: IntArray) -> IntArray:
    """The 16 low bits of ``v`` moved to the even bit positions (for Morton codes)."""
    v = v & 0xFFFF
    v = (v | (v << 8)) & 0x00FF00FF
    v = (v | (v << 4)) & 0x0F0F0F0F
    v = (v | (v << 2)) & 0x33333333
    return (v | (v << 1)) & 0x55555555


def _morton(centre: FloatArray) -> IntArray:
    """Z-order codes of points (rows), on a 2^16 grid over their bounding box."""
    lo, hi = centre.min(axis=0), centre.max(axis=0)
    cell = np.floor((centre - lo) / np.maximum(hi - lo, 1e-300) * 65535.0).astype(np.int64)
    return _spread(cell[:, 0]) | (_spread(cell[:, 1]) << 1)


def _level(lo: IntArray, hi: IntArray, box: FloatArray, first: IntArray, count: IntArray) -> _Level:
    """Nodes that group ``count`` consecutive nodes from ``first`` of a level below (vertex
    ranges ``lo .. hi``, boxes ``box``)."""
    return _Level(
        lo[first],
        hi[first + count - 1],
        np.column_stack(
            [
                np.minimum.reduceat(box[:, 0], first),
                np.minimum.reduceat(box[:, 1], first),
                np.maximum.reduceat(box[:, 2], first),
                np.maximum.reduceat(box[:, 3], first),
            ]
        ),
        first,
        count,
    )


class RingTree:
    """The rings of ``geometry`` (polygons; exteriors counter-clockwise, holes clockwise).

    Above the rings' roots, groups of :data:`FANOUT` rings (in Z-order of their centres) up to
    a single root, so that a box far from many small rings (a map's islands) leaves them all
    out at once.

    Examples
    --------
    >>> tree = RingTree(shapely.box(0.0, 0.0, 1.0, 1.0))
    >>> coords, rid, box_of = tree.near(np.array([[0.2, 0.2, 0.4, 0.4], [5.0, 5.0, 6.0, 6.0]]))
    >>> len(coords), rid.tolist(), box_of.tolist()  # the far box gets no ring
    (4, [0, 0, 0, 0], [0])
    """

    def __init__(self, geometry: BaseGeometry) -> None:
        polys = shapely.get_parts(shapely.orient_polygons(geometry))
        rings = shapely.get_rings(polys)
        coords, owner = shapely.get_coordinates(rings, return_index=True)
        keep = np.ones(len(coords), dtype=bool)
        keep[np.flatnonzero(np.diff(np.append(owner, -1)))] = False  # closing vertices
        coords, owner = coords[keep], owner[keep]
        self.n_rings = len(np.unique(owner))
        if self.n_rings:
            # Rings renumbered in Z-order of their boxes' centres, vertices kept in order.
            ids, owner = np.unique(owner, return_inverse=True)
            bounds = shapely.bounds(rings[ids])
            mid = 0.5 * (bounds[:, :2] + bounds[:, 2:])
            rank = np.empty(self.n_rings, dtype=np.intp)
            rank[np.argsort(_morton(mid), kind="stable")] = np.arange(self.n_rings)
            by_ring = np.argsort(rank[owner], kind="stable")
            coords, owner = coords[by_ring], rank[owner][by_ring]
        self.coords: FloatArray = coords
        self.ring: IntArray = owner.astype(np.intp)
        self._levels: list[_Level] = []
        self._ring_level = 0
        if not self.n_rings:
            return
        x, y = self.coords[:, 0], self.coords[:, 1]
        first, count = _group(self.ring, LEAF)
        vertex_box = np.column_stack([x, y, x, y])
        levels = [_level(np.arange(len(x)), np.arange(len(x)), vertex_box, first, count)]
        # Within rings up to one node per ring, then across rings up to one node.
        node_ring = self.ring[first]
        while len(node_ring) > self.n_rings:
            first, count = _group(node_ring, FANOUT)
            below = levels[-1]
            levels.append(_level(below.lo, below.hi, below.box, first, count))
            node_ring = node_ring[first]
        self._ring_level = len(levels) - 1
        while len(levels[-1].lo) > 1:
            below = levels[-1]
            first, count = _group(np.zeros(len(below.lo), dtype=np.intp), FANOUT)
            levels.append(_level(below.lo, below.hi, below.box, first, count))
        self._levels = levels
        sizes = np.array([len(level.lo) for level in levels])
        self._flat = (
            np.concatenate([[0], np.cumsum(sizes)]).astype(np.intp),
            np.concatenate([level.lo for level in levels]).astype(np.intp),
            np.concatenate([level.hi for level in levels]).astype(np.intp),
            np.ascontiguousarray(np.concatenate([level.box for level in levels])),
            np.concatenate([level.child_lo for level in levels]).astype(np.intp),
            np.concatenate([level.child_n for level in levels]).astype(np.intp),
        )

    @property
    def n_vertices(self) -> int:
        return len(self.coords)

    @property
    def successor(self) -> IntArray:
        """Each vertex's successor on its ring (the last vertex's is the ring's first)."""
        nxt = np.arange(1, self.n_vertices + 1, dtype=np.intp)
        if self.n_vertices:
            last = np.flatnonzero(np.diff(np.append(self.ring, -1)))
            nxt[last] = np.concatenate([[0], last[:-1] + 1])
        return nxt

    def near(self, boxes: FloatArray) -> tuple[FloatArray, IntArray, IntArray]:
        """The rings cut down to each box ``(xmin, ymin, xmax, ymax)`` (see the module docstring).

        Returns
        -------
        coords, rid, box_of
            The reduced rings' vertices, each ring contiguous and implicitly closed, each
            vertex's ring (``0 .. R - 1``, in order of box, then ring), and each ring's box.
        """
        return self.near_vertices(boxes)[:3]

    def near_vertices(
        self,
        boxes: FloatArray,
        planes: tuple[IntArray, IntArray, FloatArray, FloatArray] | None = None,
    ) -> tuple[FloatArray, IntArray, IntArray, IntArray]:
        """:meth:`near`, and which of :attr:`coords` each vertex is.

        A chord's ends are vertices of the tree, so two consecutive vertices of a reduced ring
        are a whole edge of the tree's rings exactly when the second is the first's
        :attr:`successor`.

        ``planes`` (``plane_lo, plane_n, normal, offset``, as for
        :func:`~terracover.partition.clip.clip_rings`): where each box holds a convex region of
        half-planes, the compiled walk also treats a node beyond one of them as beyond a side
        of the box (the same argument: run and chord lie in one outer half-plane of the
        region), so less is left to clip; the region's clipped rings wind alike. The numpy walk
        ignores them.
        """
        none = np.empty(0, dtype=np.intp)
        if len(boxes) == 0 or self.n_rings == 0:
            return np.empty((0, 2)), none, none, none
        if compiled.ENABLED:
            return compiled.near(
                self._flat, self._ring_level, self.ring, self.coords, boxes, planes
            )
        # Items in ring order: a node still to look at (open), or a final vertex range. From
        # the single root down: a node of whole rings (at or above the rings' roots) beyond one
        # side of a box winds around nothing in it and is left out; a run of one ring beyond
        # one side becomes its chord; a leaf left open keeps all its vertices.
        top = len(self._levels) - 1
        box = np.arange(len(boxes), dtype=np.intp)
        node = np.zeros(len(boxes), dtype=np.intp)
        lo = np.zeros(len(boxes), dtype=np.intp)
        hi = np.zeros(len(boxes), dtype=np.intp)
        chord = np.zeros(len(boxes), dtype=bool)
        open_ = np.ones(len(boxes), dtype=bool)
        for depth in range(top, -1, -1):
            level = self._levels[depth]
            at = np.flatnonzero(open_)
            far = _beyond(level.box[node[at]], boxes[box[at]])
            lo[at], hi[at] = level.lo[node[at]], level.hi[node[at]]
            if depth >= self._ring_level:
                keep = np.ones(len(box), dtype=bool)
                keep[at[far]] = False
                box, node, lo, hi, chord, open_ = (
                    a[keep] for a in (box, node, lo, hi, chord, open_)
                )
            else:
                chord[at[far]] = True
                open_[at[far]] = False
            if depth == 0:
                break
            # Open nodes become their children, which are looked at one level down.
            count = np.where(open_, level.child_n[node], 1)
            offset = _within(count)
            box, lo, hi, chord = (np.repeat(a, count) for a in (box, lo, hi, chord))
            node = np.where(
                np.repeat(open_, count), np.repeat(level.child_lo[node], count) + offset, 0
            )
            open_ = np.repeat(open_, count)
        # Every item is a vertex range now: a chord (its two ends) or a leaf (all of it).
        ring = self.ring[lo]
        n_out = np.where(chord, np.minimum(hi - lo + 1, 2), hi - lo + 1)
        item = np.repeat(np.arange(len(lo)), n_out)
        k = _within(n_out)
        vertex = np.where(chord[item], np.where(k == 0, lo[item], hi[item]), lo[item] + k)
        # Rings of the output: one per (box, ring) pair left.
        pair = box[item] * self.n_rings + ring[item]
        new = np.ones(len(pair), dtype=bool)
        new[1:] = pair[1:] != pair[:-1]
        rid = np.cumsum(new) - 1
        return self.coords[vertex], rid, box[item][new], vertex
