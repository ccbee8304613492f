"""Where a piece is: a raster of inside / outside / boundary tiles, and its boundary rings.

A *piece* is a union of terrain components reached by one set of robots (the partition needs one
Voronoi diagram per piece). :class:`PieceIndex` answers, for many boxes at once and in O(1)
each (summed-area tables), whether a box lies inside the piece, misses it, or may cross its
boundary; and keeps the piece's rings as a :class:`~terracover.partition.ringtree.RingTree`,
which cuts them down to the part near a box, so that clipping a Voronoi cell to the piece
handles the boundary near the cell rather than the whole terrain polyline (thousands of
vertices).
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy import ndimage
from shapely.geometry.base import BaseGeometry

from terracover.partition import compiled
from terracover.partition.ringtree import RingTree

__all__ = ["INSIDE", "MIXED", "OUTSIDE", "PieceIndex"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

OUTSIDE, INSIDE, MIXED = 0, 1, 2
_CODES = np.array([OUTSIDE, INSIDE, MIXED], dtype=np.int8)

#: Tiles along the arena's longer side (about 6 mm on the Robotarium's 3.2 m).
TILES = 512


class PieceIndex:
    """Tiles and boundary rings of one piece ``geometry`` inside the arena box ``bounds``.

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
        if compiled.ENABLED:
            grid = (self.x0, self.y0, self.tw, self.th)
            return compiled.classify(bounds, grid, self._not_inside, self._not_outside, _CODES)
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

    @cached_property
    def tree(self) -> RingTree:
        """The piece's boundary rings as a :class:`~terracover.partition.ringtree.RingTree`."""
        return RingTree(self.geometry)


def _table(mask: NDArray[np.bool_]) -> IntArray:
    out = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.intp)
    out[1:, 1:] = mask.cumsum(axis=0).cumsum(axis=1)
    return out
