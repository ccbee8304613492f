"""Where a piece is: a raster of inside / outside / boundary tiles and blocks of the piece.

A *piece* is a union of terrain components reached by one set of robots (the partition needs one
Voronoi diagram per piece). :class:`PieceIndex` answers, for many boxes at once and in O(1)
each (summed-area tables), whether a box lies inside the piece, misses it, or may cross its
boundary; and hands out the piece cut to a small aligned block around a box, so that cutting a
Voronoi cell to the piece is an overlay with a few dozen vertices rather than with the whole
terrain polyline (thousands).
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy import ndimage
from shapely.geometry.base import BaseGeometry

from terracover.partition.quadrature import _polygons

__all__ = ["INSIDE", "MIXED", "OUTSIDE", "PieceIndex"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

OUTSIDE, INSIDE, MIXED = 0, 1, 2

#: Tiles along the arena's longer side (about 6 mm on the Robotarium's 3.2 m).
TILES = 512
#: Tiles per side of a block (see :meth:`PieceIndex.block_ids`): smaller blocks, less to clip.
BLOCK = 9
#: Blocks kept at most (block ids are valid until the next call of ``block_ids``).
MAX_BLOCKS = 20_000
#: Deepest block level: blocks of 2 x 2 tiles of ``arena / 2**level``.
_MAX_LEVEL = 20


class PieceIndex:
    """Tiles and blocks of one piece ``geometry`` inside the arena box ``bounds``.

    Tiles are ``OUTSIDE``, ``INSIDE`` or ``MIXED``: a tile that the piece's boundary may touch
    (every tile a boundary segment passes through, and their 8 neighbours) is ``MIXED``; every
    other tile lies wholly on one side, found by one point test per connected region of such
    tiles. The arena outside the box counts as outside (pieces lie in the arena).
    """

    def __init__(
        self, geometry: BaseGeometry, bounds: tuple[float, float, float, float], tiles: int = TILES
    ) -> None:
        self.geometry = geometry
        shapely.prepare(geometry)
        x0, y0, x1, y1 = (float(v) for v in bounds)
        self.x0, self.y0 = x0, y0
        self.width, self.height = x1 - x0, y1 - y0
        side = max(self.width, self.height) / tiles
        self.nx = max(1, math.ceil(self.width / side))
        self.ny = max(1, math.ceil(self.height / side))
        self.tw, self.th = self.width / self.nx, self.height / self.ny
        status = self._tiles()
        self.status = status
        # Summed-area tables of "not inside" and "not outside" tiles, padded by a zero row/col.
        self._not_inside = _table(status != INSIDE)
        self._not_outside = _table(status != OUTSIDE)
        self._clear_blocks()

    def _clear_blocks(self) -> None:
        self._block_id: dict[int, int] = {}
        self._geoms = np.empty(0, dtype=object)
        self._coords = np.empty((0, 2))
        self._ring_start = np.zeros(1, dtype=np.intp)
        self._block_start = np.zeros(1, dtype=np.intp)

    def _tiles(self) -> NDArray[np.int8]:
        status = np.zeros((self.ny, self.nx), dtype=np.int8)
        coords, ring = shapely.get_coordinates(
            shapely.get_rings(shapely.get_parts(self.geometry)), return_index=True
        )
        if len(coords) == 0:
            return status
        # Points along every boundary segment, at most half a tile apart: each tile a segment
        # passes through holds one of them or is next to one that does.
        same = ring[1:] == ring[:-1]
        a, b = coords[:-1][same], coords[1:][same]
        step = 0.5 * min(self.tw, self.th)
        n = np.maximum(np.ceil(np.hypot(*(b - a).T) / step), 1).astype(np.intp)
        seg = np.repeat(np.arange(len(a)), n)
        t = (np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n)) / n[seg]
        pts = np.vstack([a[seg] + t[:, None] * (b - a)[seg], coords])
        i, j = self._tile_of(pts)
        ok = (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)
        edge = np.zeros((self.ny, self.nx), dtype=bool)
        edge[j[ok], i[ok]] = True
        edge = ndimage.binary_dilation(edge, structure=np.ones((3, 3), dtype=bool))
        labels, count = ndimage.label(~edge)
        if count:
            # One tile centre per region decides the whole region.
            flat = labels.ravel()
            first = np.full(count + 1, -1, dtype=np.intp)
            idx = np.flatnonzero(flat)
            first[flat[idx][::-1]] = idx[::-1]
            rep = first[1:]
            cx = self.x0 + (rep % self.nx + 0.5) * self.tw
            cy = self.y0 + (rep // self.nx + 0.5) * self.th
            inside = shapely.contains_xy(self.geometry, cx, cy)
            lut = np.concatenate([[OUTSIDE], np.where(inside, INSIDE, OUTSIDE)]).astype(np.int8)
            status = lut[labels]
        status[edge] = MIXED
        return status

    def _tile_of(self, pts: FloatArray) -> tuple[IntArray, IntArray]:
        i = np.floor((pts[:, 0] - self.x0) / self.tw).astype(np.intp)
        j = np.floor((pts[:, 1] - self.y0) / self.th).astype(np.intp)
        return i, j

    def classify(self, bounds: FloatArray) -> NDArray[np.int8]:
        """``OUTSIDE``, ``INSIDE`` or ``MIXED`` for each box ``(xmin, ymin, xmax, ymax)``.

        ``INSIDE``: the box lies in the piece; ``OUTSIDE``: it does not meet the piece;
        ``MIXED``: either may be wrong (the box is near the piece's boundary).
        """
        if len(bounds) == 0:
            return np.zeros(0, dtype=np.int8)
        i0 = np.floor((bounds[:, 0] - self.x0) / self.tw)
        j0 = np.floor((bounds[:, 1] - self.y0) / self.th)
        i1 = np.floor((bounds[:, 2] - self.x0) / self.tw)
        j1 = np.floor((bounds[:, 3] - self.y0) / self.th)
        # Boxes reaching out of the arena cannot be inside; the part within it decides the rest.
        beyond = (i0 < 0) | (j0 < 0) | (i1 >= self.nx) | (j1 >= self.ny)
        a0 = np.clip(i0, 0, self.nx).astype(np.intp)
        b0 = np.clip(j0, 0, self.ny).astype(np.intp)
        a1 = np.clip(i1 + 1, 0, self.nx).astype(np.intp)
        b1 = np.clip(j1 + 1, 0, self.ny).astype(np.intp)
        empty = (a1 <= a0) | (b1 <= b0)  # wholly outside the arena

        def count(table: IntArray) -> IntArray:
            return table[b1, a1] - table[b0, a1] - table[b1, a0] + table[b0, a0]

        out = np.full(len(bounds), MIXED, dtype=np.int8)
        out[(count(self._not_inside) == 0) & ~beyond & ~empty] = INSIDE
        out[(count(self._not_outside) == 0) | empty] = OUTSIDE
        return out

    def block_ids(self, bounds: FloatArray) -> IntArray:
        """For each box, the block of the piece that holds the box's part in the arena.

        The block is ``BLOCK x BLOCK`` tiles of the finest quadtree level whose tiles are no
        smaller than ``1 / (BLOCK - 1)`` of the box each way (so it is at most
        ``2 BLOCK / (BLOCK - 1)`` times the box's size each way). Blocks are cut once and kept:
        their geometry (:attr:`block_geoms`) and their rings, exteriors counter-clockwise and
        holes clockwise, without the closing vertex (:meth:`block_rings`).
        """
        if len(bounds) == 0:
            return np.empty(0, dtype=np.intp)
        x0 = np.clip(bounds[:, 0], self.x0, self.x0 + self.width)
        y0 = np.clip(bounds[:, 1], self.y0, self.y0 + self.height)
        x1 = np.clip(bounds[:, 2], self.x0, self.x0 + self.width)
        y1 = np.clip(bounds[:, 3], self.y0, self.y0 + self.height)
        tiny = 1e-300
        ratio = np.minimum(
            self.width / np.maximum(x1 - x0, tiny), self.height / np.maximum(y1 - y0, tiny)
        )
        fit = np.floor(np.log2(np.maximum(ratio * (BLOCK - 1), 1.0)))
        level = np.clip(fit, 0, _MAX_LEVEL).astype(np.intp)
        tw = self.width / 2.0**level
        th = self.height / 2.0**level
        i = np.maximum(np.floor((x0 - self.x0) / tw), 0).astype(np.intp)
        j = np.maximum(np.floor((y0 - self.y0) / th), 0).astype(np.intp)
        if len(self._block_id) > MAX_BLOCKS:
            self._clear_blocks()  # a long run visits ever new blocks: start the cache afresh
        # One integer per block: level, then the tile indices (each < 2**_MAX_LEVEL).
        code = (level << (2 * _MAX_LEVEL + 2)) | (i << (_MAX_LEVEL + 1)) | j
        uniq, inv = np.unique(code, return_inverse=True)
        new = [int(c) for c in uniq.tolist() if c not in self._block_id]
        if new:
            arr = np.array(new, dtype=np.int64)
            lv = arr >> (2 * _MAX_LEVEL + 2)
            bi = (arr >> (_MAX_LEVEL + 1)) & ((1 << (_MAX_LEVEL + 1)) - 1)
            bj = arr & ((1 << (_MAX_LEVEL + 1)) - 1)
            w, h = self.width / 2.0**lv, self.height / 2.0**lv
            boxes = shapely.box(
                self.x0 + bi * w,
                self.y0 + bj * h,
                self.x0 + (bi + BLOCK) * w,
                self.y0 + (bj + BLOCK) * h,
            )
            cut = shapely.orient_polygons(shapely.intersection(self.geometry, boxes))
            self._add_blocks(new, cut)
        ids = np.array([self._block_id[int(c)] for c in uniq.tolist()], dtype=np.intp)
        return ids[inv.ravel()]

    def _add_blocks(self, codes: list[int], geoms: NDArray[np.object_]) -> None:
        base = len(self._geoms)
        polys, owner = _polygons(np.asarray(geoms, dtype=object))
        by_block = np.argsort(owner, kind="stable")
        polys, owner = polys[by_block], owner[by_block]
        rings, ring_of = shapely.get_rings(polys, return_index=True)
        coords, vertex_of = shapely.get_coordinates(rings, return_index=True)
        counts = np.bincount(vertex_of, minlength=len(rings))
        last = np.cumsum(counts) - 1
        keep = np.ones(len(coords), dtype=bool)
        keep[last] = False  # closing vertices
        block = owner[ring_of]
        per_block = np.bincount(block, minlength=len(codes))
        self._coords = np.vstack([self._coords, coords[keep]])
        self._ring_start = np.concatenate(
            [self._ring_start, self._ring_start[-1] + np.cumsum(counts - 1)]
        )
        self._block_start = np.concatenate(
            [self._block_start, self._block_start[-1] + np.cumsum(per_block)]
        )
        self._geoms = np.concatenate([self._geoms, np.asarray(geoms, dtype=object)])
        for k, c in enumerate(codes):
            self._block_id[c] = base + k

    def block_size(self, ids: IntArray) -> IntArray:
        """Vertices of each block's rings."""
        lo = self._ring_start[self._block_start[ids]]
        hi = self._ring_start[self._block_start[ids + 1]]
        return hi - lo

    @property
    def block_geoms(self) -> NDArray[np.object_]:
        """The blocks' geometries, by block id."""
        return self._geoms

    def block_rings(self) -> tuple[FloatArray, IntArray, IntArray]:
        """``(coords, ring_start, block_start)`` of all blocks' rings.

        Ring ``r`` is ``coords[ring_start[r]:ring_start[r + 1]]``; block ``b`` has the rings
        ``block_start[b] .. block_start[b + 1] - 1``.
        """
        return self._coords, self._ring_start, self._block_start


def _table(mask: NDArray[np.bool_]) -> IntArray:
    out = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.intp)
    out[1:, 1:] = mask.cumsum(axis=0).cumsum(axis=1)
    return out
